"""Case ``crack-block``: pressurised straight crack in a confined square block.

Block W x H centred on the origin, crack y = 0, |x| < a, pressure p on both
faces, confining pressure c on x = +-W/2 (sigma_xx = -c), top and bottom
free, no body force.  Solved on the quarter x >= 0, y >= 0 (double symmetry):

    u_x = 0 on x = 0,   u_y = 0 on y = 0, x > a,
    t = -p n on the crack face y = 0, x < a,   t = -c n on x = W/2.

Probes anywhere in the block are evaluated at (|x|, |y|) and reflected
(u_x odd in x, u_y odd in y, sigma_xy odd in both).  Points on the crack line
|x| < a, y = 0 are "outside" (in the crack).  Crack opening at x = 0:
2 u_y(0, 0+).
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

import time

import numpy as np
import ufl

from .. import exact
from ..elasticity import (LinearElasticSolver, cellwise, count_dofs, displacement_space,
                          interpolate_stress, lame, roller, stiffness)
from ..meshing import BLOCK, CRACK, LIGAMENT, RIGHT, SYMMETRY, crack_quarter_mesh, mesh_counts
from ..probes import OUTSIDE, Part, Solution
from .common import constant, in_box, mesh_controls


def default_mesh(case):
    a = case.geometry["crack_half_length"]
    return {"size_near": a / 200.0, "size_far": min(case.width, case.height) / 40.0,
            "geometry_order": 2}


def build_mesh(case, m):
    a = case.geometry["crack_half_length"]
    return crack_quarter_mesh(case.width, case.height, a, size_near=m["size_near"],
                              size_far=m["size_far"], dist_near=2.0 * m["size_near"],
                              dist_far=0.5 * min(case.width, case.height),
                              size_crack=5.0 * m["size_near"], order=m["geometry_order"])


def region_of(case):
    a = case.geometry["crack_half_length"]

    def f(x, y):
        in_crack = (np.abs(y) <= 1e-12 * case.width) & (np.abs(x) < a)
        solid = in_box(x, y, case.width, case.height) & ~in_crack
        return np.where(solid, BLOCK, OUTSIDE)
    return f


def solve(case) -> Solution:
    t_start = time.perf_counter()
    m = mesh_controls(case, default_mesh(case))
    info = build_mesh(case, m)
    msh = info.mesh
    blk = case.materials["block"]
    V = displacement_space(msh)
    E = cellwise(msh, info.cell_tags, {BLOCK: blk.E})
    nu = cellwise(msh, info.cell_tags, {BLOCK: blk.nu})
    lam, mu = lame(E, nu)
    p = constant(msh, case.loads["crack_pressure"])
    c = constant(msh, case.loads["confining_pressure"])
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    n = ufl.FacetNormal(msh)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=info.facet_tags)
    dx = ufl.Measure("dx", domain=msh)
    L = ufl.dot(-p * n, v) * ds(CRACK) + ufl.dot(-c * n, v) * ds(RIGHT)
    bcs = [roller(V, info.facet_tags, SYMMETRY, 0), roller(V, info.facet_tags, LIGAMENT, 1)]
    solver = LinearElasticSolver(stiffness(u, v, lam, mu, dx), V, bcs, prefix="crack_block")
    uh = solver.solve(L, name="displacement")
    s = interpolate_stress(uh, lam, mu)
    solver.destroy()

    a = case.geometry["crack_half_length"]
    origin = np.array([[0.0, 0.0, 0.0]])
    cell0 = _cell_at(msh, origin)
    opening = 2.0 * float(uh.eval(origin, cell0)[1])
    meta = {
        "mesh": {**mesh_counts(info), **info.sizes, "gmsh_time_s": info.gmsh_time,
                 "model": "quarter x >= 0, y >= 0 (double symmetry)"},
        "element": {"family": "Lagrange", "degree": 2, "stress_space": "DG2 (sxx, syy, sxy, szz)"},
        "dofs": count_dofs(V),
        "time_s": {"assemble_factor": solver.setup_time, "solve": solver.solve_time,
                   "total": time.perf_counter() - t_start},
        "crack_opening_x0": opening,
        "crack_opening_x0_infinite_plane": float(exact.griffith_opening(
            0.0, a, case.loads["crack_pressure"], 0.0, blk.E, blk.nu)),
        "K_I_infinite_plane": float(exact.griffith_KI(a, case.loads["crack_pressure"], 0.0)),
    }
    return Solution(info, region_of(case), [Part(uh)], [Part(s)], quarter=True, meta=meta)


def _cell_at(msh, pts):
    from dolfinx import geometry
    tree = geometry.bb_tree(msh, msh.topology.dim)
    coll = geometry.compute_colliding_cells(msh, geometry.compute_collisions_points(tree, pts), pts)
    return np.array([coll.links(i)[0] for i in range(len(pts))], dtype=np.int32)


def crack_opening(sol: Solution, x):
    """2 u_y(x, 0+) along the crack face (quarter-model evaluation)."""
    x = np.abs(np.asarray(x, dtype=float))
    pts = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    cells = _cell_at(sol.mesh, pts)
    return 2.0 * sol.u_parts[0].func.eval(pts, cells)[:, 1]
