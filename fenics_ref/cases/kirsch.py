"""Case ``kirsch``: unlined circular hole in a plate, exact tractions outside.

Hole radius a centred in the W x H model, rock material, far field
(sxx, syy, sxy), internal pressure p on the hole.  The outer edges carry the
traction of the exact Kirsch solution sigma_K . n, so the finite model
reproduces the infinite plane; rigid motions are removed by three point
constraints set to the exact displacement.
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
from ..meshing import OPENING, ROCK, mesh_counts, opening_mesh
from ..probes import OUTSIDE, Part, Solution
from ..meshing import BOTTOM, LEFT, RIGHT, TOP
from .common import constant, in_box, load_imbalance, mesh_controls, outer_traction_form, rigid_pins

DEFAULT_MESH = {"size_near": 0.08, "size_far": 2.0, "geometry_order": 2}


def default_mesh(case):
    return dict(DEFAULT_MESH)


def build_mesh(case, m):
    a = case.geometry["radius"]
    return opening_mesh(case.width, case.height, [Circle(a)], size_near=m["size_near"],
                        size_far=m["size_far"], dist_near=0.25 * a, dist_far=5.0 * a,
                        order=m["geometry_order"])


def region_of(case):
    a = case.geometry["radius"]

    def f(x, y):
        solid = in_box(x, y, case.width, case.height) & (np.hypot(x, y) >= a * (1 - 1e-9))
        return np.where(solid, ROCK, OUTSIDE)
    return f


def exact_parameters(case):
    ff = case.loads["far_field"]
    return dict(a=case.geometry["radius"], sx=ff["sxx"], sy=ff["syy"], sxy=ff["sxy"],
                p=case.loads["internal_pressure"])


def exact_displacement(case):
    k = exact_parameters(case)
    rock = case.materials["rock"]
    return lambda x, y: exact.kirsch_displacement(x, y, k["a"], k["sx"], k["sy"], k["sxy"], k["p"],
                                                  rock.E, rock.nu)


def solve(case) -> Solution:
    t_start = time.perf_counter()
    m = mesh_controls(case, default_mesh(case))
    info = build_mesh(case, m)
    msh = info.mesh
    rock = case.materials["rock"]
    V = displacement_space(msh)
    E = cellwise(msh, info.cell_tags, {ROCK: rock.E})
    nu = cellwise(msh, info.cell_tags, {ROCK: rock.nu})
    lam, mu = lame(E, nu)

    k = {key: constant(msh, val) for key, val in exact_parameters(case).items()}
    x = ufl.SpatialCoordinate(msh)
    sxx, syy, sxy = exact.kirsch_stress(x[0], x[1], k["a"], k["sx"], k["sy"], k["sxy"], k["p"])
    sig_exact = ufl.as_matrix([[sxx, sxy], [sxy, syy]])

    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    n = ufl.FacetNormal(msh)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=info.facet_tags)
    dx = ufl.Measure("dx", domain=msh)
    L = outer_traction_form(sig_exact, v, n, ds) + ufl.dot(-k["p"] * n, v) * ds(OPENING)
    bcs = point_constraints(V, rigid_pins(case, exact_displacement(case)))

    solver = LinearElasticSolver(stiffness(u, v, lam, mu, dx), V, bcs, prefix="kirsch")
    uh = solver.solve(L, name="displacement")
    s = interpolate_stress(uh, lam, mu)
    solver.destroy()
    imbalance = load_imbalance([(ufl.dot(sig_exact, n), ds((LEFT, RIGHT, BOTTOM, TOP))),
                                (-k["p"] * n, ds(OPENING))])
    meta = {
        "mesh": {**mesh_counts(info), **info.sizes, "gmsh_time_s": info.gmsh_time},
        "element": {"family": "Lagrange", "degree": 2, "stress_space": "DG2 (sxx, syy, sxy, szz)"},
        "dofs": count_dofs(V),
        "time_s": {"assemble_factor": solver.setup_time, "solve": solver.solve_time,
                   "total": time.perf_counter() - t_start},
        "boundary": "exact Kirsch traction on the outer edges, pressure on the hole; "
                    "3 point constraints (exact displacement) at the bottom corners",
        "load_imbalance": imbalance,
    }
    return Solution(info, region_of(case), [Part(uh)], [Part(s)], meta=meta)
