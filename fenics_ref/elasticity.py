"""Plane-strain linear elasticity with DOLFINx: the shared maths of the cases.

    eps(u)   = sym(grad u)
    sigma(u) = lambda tr(eps) I + 2 mu eps            (in-plane, eps_zz = 0)
    s_zz(u)  = lambda tr(eps) = nu (s_xx + s_yy)
    a(u, v)  = int sigma(u) : eps(v) dx,  L(v) = int t . v ds  (+ line loads)

Displacements are vector P2 (``DEGREE``); stresses are interpolated into a
discontinuous P2 space with the four components (sxx, syy, sxy, szz) --
exact on straight cells, where the P2 stress is P1 per cell.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

import time

import numpy as np
import ufl
from petsc4py import PETSc

import dolfinx.fem.petsc as fem_petsc
from dolfinx import fem

DEGREE = 2
STRESS_DEGREE = 2


def displacement_space(msh, degree=DEGREE):
    return fem.functionspace(msh, ("Lagrange", degree, (msh.geometry.dim,)))


def stress_space(msh, degree=STRESS_DEGREE):
    return fem.functionspace(msh, ("Discontinuous Lagrange", degree, (4,)))


def cellwise(msh, cell_tags, values: dict[int, float]):
    """DG0 function equal to values[tag] on the cells with that tag."""
    Q = fem.functionspace(msh, ("Discontinuous Lagrange", 0))
    f = fem.Function(Q)
    for tag, v in values.items():
        cells = cell_tags.find(tag)
        f.x.array[Q.dofmap.list[cells].ravel()] = v
    f.x.scatter_forward()
    return f


def lame(E, nu):
    """(lambda, mu) of plane strain from E, nu (numbers or UFL)."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def epsilon(u):
    return ufl.sym(ufl.grad(u))


def sigma(u, lam, mu):
    return lam * ufl.tr(epsilon(u)) * ufl.Identity(len(u)) + 2 * mu * epsilon(u)


def sigma_zz(u, lam):
    return lam * ufl.tr(epsilon(u))


def stress_vector(u, lam, mu):
    """UFL vector (sxx, syy, sxy, szz)."""
    s = sigma(u, lam, mu)
    return ufl.as_vector([s[0, 0], s[1, 1], s[0, 1], sigma_zz(u, lam)])


def stiffness(u, v, lam, mu, dx):
    return ufl.inner(sigma(u, lam, mu), epsilon(v)) * dx


def interpolate_stress(u, lam, mu, W=None):
    """DG stress function (sxx, syy, sxy, szz) of the displacement u."""
    W = W or stress_space(u.function_space.mesh)
    s = fem.Function(W, name="stress")
    s.interpolate(fem.Expression(stress_vector(u, lam, mu), W.element.interpolation_points))
    return s


def side_normal(n, chi):
    """Normal on an interior facet pointing out of the cells where chi = 1.

    chi is a DG0 indicator; on a facet between a chi=1 and a chi=0 cell,
    chi('+') n('+') + chi('-') n('-') is the outward normal of the chi=1 side.
    """
    return chi("+") * n("+") + chi("-") * n("-")


class LinearElasticSolver:
    """Assemble a(u, v) once (MUMPS LU) and solve for several right-hand sides."""

    def __init__(self, a, V, bcs, prefix="elastic"):
        self.V = V
        self.bcs = list(bcs)
        t0 = time.perf_counter()
        self.a = fem.form(a)
        self.A = fem_petsc.assemble_matrix(self.a, bcs=self.bcs)
        self.A.assemble()
        self.ksp = PETSc.KSP().create(V.mesh.comm)
        self.ksp.setOperators(self.A)
        self.ksp.setType("preonly")
        pc = self.ksp.getPC()
        pc.setType("lu")
        pc.setFactorSolverType("mumps")
        self.ksp.setOptionsPrefix(prefix + "_")
        self.ksp.setFromOptions()
        self.ksp.setUp()
        self.setup_time = time.perf_counter() - t0
        self.solve_time = 0.0

    def solve(self, L, name="u"):
        t0 = time.perf_counter()
        Lf = fem.form(L)
        b = fem_petsc.assemble_vector(Lf)
        fem_petsc.apply_lifting(b, [self.a], bcs=[self.bcs])
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        fem_petsc.set_bc(b, self.bcs)
        u = fem.Function(self.V, name=name)
        self.ksp.solve(b, u.x.petsc_vec)
        reason = self.ksp.getConvergedReason()
        if reason < 0:
            raise RuntimeError(f"linear solve failed (PETSc reason {reason})")
        u.x.scatter_forward()
        b.destroy()
        self.solve_time += time.perf_counter() - t0
        return u

    def destroy(self):
        self.ksp.destroy()
        self.A.destroy()


def point_constraints(V, points_components_values):
    """Dirichlet conditions u_c(point) = value for (point, component, value) triples."""
    bcs = []
    for p, comp, value in points_components_values:
        Vc, _ = V.sub(comp).collapse()
        dofs = fem.locate_dofs_geometrical(
            (V.sub(comp), Vc),
            lambda x, p=p: (np.abs(x[0] - p[0]) < 1e-9) & (np.abs(x[1] - p[1]) < 1e-9))
        if len(dofs[0]) != 1:
            raise RuntimeError(f"point constraint at {p}: found {len(dofs[0])} dofs")
        g = fem.Function(Vc)
        g.x.array[:] = value
        bcs.append(fem.dirichletbc(g, dofs, V.sub(comp)))
    return bcs


def roller(V, facet_tags, tag, component):
    """u_component = 0 on the facets with this tag."""
    msh = V.mesh
    facets = facet_tags.find(tag)
    dofs = fem.locate_dofs_topological(V.sub(component), msh.topology.dim - 1, facets)
    return fem.dirichletbc(PETSc.ScalarType(0.0), dofs, V.sub(component))


def count_dofs(V) -> int:
    return int(V.dofmap.index_map.size_local * V.dofmap.index_map_bs)
