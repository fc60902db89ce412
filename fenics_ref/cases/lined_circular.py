"""Case ``lined-circular``: circular lining a -> b bonded to rock, internal pressure.

Excavation radius b, lining inner radius a = b - t, centred on the origin;
lining and rock bonded from the start (one mesh, conforming interface), no
in-situ stress, internal pressure p on r = a.  The outer edges carry the
traction of the exact lined-tunnel solution (rock branch: s_r = -q b^2/r^2,
s_t = q b^2/r^2), rigid motions removed by three point constraints set to the
exact displacement.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

import time

import numpy as np
import ufl

from .. import exact
from ..elasticity import (LinearElasticSolver, cellwise, count_dofs, displacement_space,
                          interpolate_stress, lame, point_constraints, stiffness)
from ..geometry import Circle
from ..meshing import INNER, LINING, ROCK, mesh_counts, opening_mesh
from ..probes import OUTSIDE, Part, Solution
from ..meshing import BOTTOM, LEFT, RIGHT, TOP
from .common import constant, in_box, load_imbalance, mesh_controls, outer_traction_form, rigid_pins

DEFAULT_MESH = {"size_near": 0.08, "size_far": 1.5, "geometry_order": 2}


def radii(case):
    b = case.geometry["excavation_radius"]
    return b - case.geometry["lining_thickness"], b


def outlines(case):
    a, b = radii(case)
    return [Circle(b), Circle(a)]


def default_mesh(case):
    return dict(DEFAULT_MESH)


def build_mesh(case, m):
    a, b = radii(case)
    return opening_mesh(case.width, case.height, outlines(case), size_near=m["size_near"],
                        size_far=m["size_far"], dist_near=0.25 * b, dist_far=5.0 * b,
                        order=m["geometry_order"])


def region_of(case):
    a, b = radii(case)

    def f(x, y):
        r = np.hypot(x, y)
        box = in_box(x, y, case.width, case.height)
        lining = box & (r >= a * (1 - 1e-9)) & (r <= b * (1 + 1e-9))  # interface: lining
        rock = box & ~(r <= b * (1 + 1e-9))
        return np.where(lining, LINING, np.where(rock, ROCK, OUTSIDE))
    return f


def exact_args(case):
    a, b = radii(case)
    lin, rock = case.materials["lining"], case.materials["rock"]
    return dict(a=a, b=b, p=case.loads["internal_pressure"], E_c=lin.E, nu_c=lin.nu,
                E_r=rock.E, nu_r=rock.nu)


def exact_displacement(case):
    k = exact_args(case)
    return lambda x, y: exact.lined_circular_displacement(x, y, **k)


def assemble_problem(case, info):
    """(V, a, L, bcs, lam, mu, load imbalance) of the lined circular tunnel on a mesh."""
    msh = info.mesh
    lin, rock = case.materials["lining"], case.materials["rock"]
    k = exact_args(case)
    q = exact.lined_tunnel_contact_pressure(**k)
    V = displacement_space(msh)
    E = cellwise(msh, info.cell_tags, {ROCK: rock.E, LINING: lin.E})
    nu = cellwise(msh, info.cell_tags, {ROCK: rock.nu, LINING: lin.nu})
    lam, mu = lame(E, nu)
    x = ufl.SpatialCoordinate(msh)
    sxx, syy, sxy = exact.lined_circular_rock_stress(x[0], x[1], constant(msh, k["b"]), constant(msh, q))
    sig_exact = ufl.as_matrix([[sxx, sxy], [sxy, syy]])
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    n = ufl.FacetNormal(msh)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=info.facet_tags)
    dx = ufl.Measure("dx", domain=msh)
    p = constant(msh, k["p"])
    L = outer_traction_form(sig_exact, v, n, ds) + ufl.dot(-p * n, v) * ds(INNER)
    bcs = point_constraints(V, rigid_pins(case, exact_displacement(case)))
    imbalance = load_imbalance([(ufl.dot(sig_exact, n), ds((LEFT, RIGHT, BOTTOM, TOP))),
                                (-p * n, ds(INNER))])
    return V, stiffness(u, v, lam, mu, dx), L, bcs, lam, mu, imbalance


def solve(case) -> Solution:
    t_start = time.perf_counter()
    m = mesh_controls(case, default_mesh(case))
    info = build_mesh(case, m)
    V, a, L, bcs, lam, mu, imbalance = assemble_problem(case, info)
    solver = LinearElasticSolver(a, V, bcs, prefix="lined_circular")
    uh = solver.solve(L, name="displacement")
    s = interpolate_stress(uh, lam, mu)
    solver.destroy()
    k = exact_args(case)
    meta = {
        "mesh": {**mesh_counts(info), **info.sizes, "gmsh_time_s": info.gmsh_time},
        "element": {"family": "Lagrange", "degree": 2, "stress_space": "DG2 (sxx, syy, sxy, szz)"},
        "dofs": count_dofs(V),
        "time_s": {"assemble_factor": solver.setup_time, "solve": solver.solve_time,
                   "total": time.perf_counter() - t_start},
        "boundary": "exact lined-tunnel traction on the outer edges, pressure on r = a; "
                    "3 point constraints (exact displacement) at the bottom corners",
        "contact_pressure_exact": exact.lined_tunnel_contact_pressure(**k),
        "load_imbalance": imbalance,
    }
    return Solution(info, region_of(case), [Part(uh)], [Part(s)], meta=meta)
