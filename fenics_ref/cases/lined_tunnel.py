"""Case ``lined-tunnel``: the staged Guzeng section of cases.md.

One gmsh mesh holds the rock (model minus excavation) and the lining band
(excavation outline minus its inner outline), with a conforming interface
(facets OPENING); the core and the water are not meshed.  The stages are
separate linear problems (incremental, superposed):

1. in-situ: sigma0 = diag(sigma_h, sigma_v), sigma_zz0 = nu_r (sigma_h + sigma_v),
   sigma_v = -rho_rock g d, sigma_h = lambda sigma_v; zero displacement.
2. excavation, rock only: the core's traction sigma0 . n on the excavation
   boundary drops to (1 - beta) sigma0 . n, i.e. the increment is the load
   -beta sigma0 . n (n: outward normal of the rock).  The bilinear form is
   integrated over the rock cells only and the dofs that belong to lining
   cells alone are removed (fixed at 0: they have no stiffness and are not
   part of this problem); this is the rock-only mesh problem, algebraically.
3. lining, rock + lining: the lining is stress-free, the fictitious support
   is removed: line load -(1 - beta) sigma0 . n on the (now interior)
   rock-lining interface, an interior-facet integral with n taken from the
   rock side.
4. operation, rock + lining: unit internal pressure on the lining's inner
   boundary; scaled by p.

Boundaries in every incremental stage: left u_x = 0, bottom u_y = 0
(rollers); top and right edges carry the in-situ traction, which sigma0
already balances, so their incremental traction is zero.

Reported: rock sigma0 + ds2 + ds3 + p ds4, lining ds3 + p ds4; displacement
since the in-situ state: rock u2 + u3 + p u4, lining u3 + p u4.  Stages 3 and
4 share one factorisation.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

import time

import numpy as np
import ufl
from petsc4py import PETSc

from dolfinx import fem

from ..elasticity import (LinearElasticSolver, cellwise, count_dofs, displacement_space,
                          interpolate_stress, lame, roller, side_normal, stiffness)
from ..geometry import Horseshoe
from ..meshing import BOTTOM, INNER, LEFT, LINING, OPENING, ROCK, mesh_counts, opening_mesh
from ..probes import OUTSIDE, Part, Solution
from .common import constant, in_box, mesh_controls

DEFAULT_MESH = {"size_near": 0.1, "size_far": 2.5, "geometry_order": 2}


def outlines(case, section=None):
    """(excavation, inner) outlines; ``section`` overrides the horseshoe (tests)."""
    g = case.geometry
    exc = Horseshoe(g["span"], g["height"]) if section is None else section
    return [exc, exc.offset(g["lining_thickness"])]


def default_mesh(case):
    return dict(DEFAULT_MESH)


def build_mesh(case, m, section=None):
    exc, inner = outlines(case, section)
    scale = 2.0 * max(abs(c) for a in exc.arcs() for c in a.start)
    return opening_mesh(case.width, case.height, [exc, inner], size_near=m["size_near"],
                        size_far=m["size_far"],
                        dist_near=max(case.geometry["lining_thickness"], 0.1 * scale),
                        dist_far=2.5 * scale, order=m["geometry_order"])


def region_of(case, section=None):
    exc, inner = outlines(case, section)

    def f(x, y):
        box = in_box(x, y, case.width, case.height)
        tol = 1e-9 * max(case.width, case.height)
        in_exc = exc.contains(x, y, tol)
        water = inner.contains(x, y, -tol)
        lining = box & in_exc & ~water
        rock = box & ~in_exc
        return np.where(lining, LINING, np.where(rock, ROCK, OUTSIDE))
    return f


def in_situ_stress(case):
    """(sigma_h, sigma_v, sigma_zz0), tension positive."""
    rock = case.materials["rock"]
    L = case.loads
    sv = -rock.rho * L["gravity"] * L["depth"]
    sh = L["lateral_ratio"] * sv
    return sh, sv, rock.nu * (sh + sv)


def lining_only_dofs(V, cell_tags):
    """Block dofs touched by lining cells and by no rock cell."""
    dm = V.dofmap.list
    lin = np.unique(dm[cell_tags.find(LINING)].ravel())
    rock = np.unique(dm[cell_tags.find(ROCK)].ravel())
    return np.setdiff1d(lin, rock).astype(np.int32)


class Stages:
    """The three incremental solutions u2, u3, u4 (unit pressure) on one mesh."""

    def __init__(self, case, info):
        t0 = time.perf_counter()
        self.case, self.info = case, info
        msh = info.mesh
        rock, lin = case.materials["rock"], case.materials["lining"]
        beta = case.loads["stress_release_ratio"]
        sh, sv, _ = in_situ_stress(case)
        V = self.V = displacement_space(msh)
        E = cellwise(msh, info.cell_tags, {ROCK: rock.E, LINING: lin.E})
        nu = cellwise(msh, info.cell_tags, {ROCK: rock.nu, LINING: lin.nu})
        chi_rock = cellwise(msh, info.cell_tags, {ROCK: 1.0, LINING: 0.0})
        self.lam, self.mu = lame(E, nu)
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        n = ufl.FacetNormal(msh)
        n_rock = side_normal(n, chi_rock)
        dx = ufl.Measure("dx", domain=msh, subdomain_data=info.cell_tags)
        dS = ufl.Measure("dS", domain=msh, subdomain_data=info.facet_tags)
        ds = ufl.Measure("ds", domain=msh, subdomain_data=info.facet_tags)
        sig0 = ufl.as_matrix([[constant(msh, sh), 0.0], [0.0, constant(msh, sv)]])
        rollers = [roller(V, info.facet_tags, LEFT, 0), roller(V, info.facet_tags, BOTTOM, 1)]

        # stage 2: rock only
        b2 = constant(msh, beta)
        L2 = ufl.dot(-b2 * ufl.dot(sig0, n_rock), v("+")) * dS(OPENING)
        off = lining_only_dofs(V, info.cell_tags)
        frozen = fem.dirichletbc(np.zeros(2, dtype=PETSc.ScalarType), off, V)
        # the zero-valued lining term only puts the removed dofs' diagonal
        # entries into the sparsity pattern (the bc sets them to 1); it adds
        # exactly 0 to the matrix.
        zero = constant(msh, 0.0)
        a2 = stiffness(u, v, self.lam, self.mu, dx(ROCK)) + zero * ufl.inner(u, v) * dx(LINING)
        s2 = LinearElasticSolver(a2, V, rollers + [frozen], prefix="stage2")
        self.u2 = s2.solve(L2, name="u2")
        # stages 3 and 4: rock + lining, one factorisation
        b3 = constant(msh, 1.0 - beta)
        L3 = ufl.dot(-b3 * ufl.dot(sig0, n_rock), v("+")) * dS(OPENING)
        L4 = ufl.dot(-constant(msh, 1.0) * n, v) * ds(INNER)
        s34 = LinearElasticSolver(stiffness(u, v, self.lam, self.mu, dx), V, rollers, prefix="stage34")
        self.u3 = s34.solve(L3, name="u3")
        self.u4 = s34.solve(L4, name="u4_unit")
        self.solver_times = {"stage2_assemble_factor": s2.setup_time, "stage2_solve": s2.solve_time,
                             "stage34_assemble_factor": s34.setup_time,
                             "stage34_solve": s34.solve_time}
        s2.destroy()
        s34.destroy()
        self.sigma2 = interpolate_stress(self.u2, self.lam, self.mu)
        self.sigma3 = interpolate_stress(self.u3, self.lam, self.mu)
        self.sigma4 = interpolate_stress(self.u4, self.lam, self.mu)
        self.n_frozen = len(off)
        self.time = time.perf_counter() - t0


def solve(case, pressure=None, section=None) -> Solution:
    """Total fields at internal pressure ``pressure`` (default: the case's)."""
    t_start = time.perf_counter()
    st = solve_stages(case, section)
    p = case.loads["internal_pressure"] if pressure is None else pressure
    sh, sv, szz0 = in_situ_stress(case)
    info = st.info
    sol = solution_at(st, p, region_of(case, section))
    sol.meta = {
        "mesh": {**mesh_counts(info), **info.sizes, "gmsh_time_s": info.gmsh_time},
        "element": {"family": "Lagrange", "degree": 2, "stress_space": "DG2 (sxx, syy, sxy, szz)"},
        "dofs": count_dofs(st.V),
        "time_s": {**st.solver_times, "total": time.perf_counter() - t_start},
        "in_situ_stress": {"sxx": sh, "syy": sv, "szz": szz0},
        "internal_pressure": p,
        "stages": "2: rock only (lining-only dofs removed: %d), load -beta sigma0.n on the "
                  "excavation boundary; 3: rock+lining, line load -(1-beta) sigma0.n on the "
                  "interface; 4: unit pressure on the lining inner boundary, scaled by p"
                  % st.n_frozen,
    }
    return sol


def solve_stages(case, section=None) -> Stages:
    m = mesh_controls(case, default_mesh(case))
    return Stages(case, build_mesh(case, m, section))


def solution_at(st: Stages, p: float, region_fn) -> Solution:
    sh, sv, szz0 = in_situ_stress(st.case)
    return Solution(
        st.info, region_fn,
        u_parts=[Part(st.u2, (ROCK,)), Part(st.u3), Part(st.u4, None, p)],
        s_parts=[Part(st.sigma2, (ROCK,)), Part(st.sigma3), Part(st.sigma4, None, p)],
        s_const={ROCK: np.array([sh, sv, 0.0, szz0])},
    )
