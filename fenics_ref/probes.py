"""Point evaluation of a solved case: region, displacement, stresses.

A solved case is a :class:`Solution`: the mesh, and its displacement and
stress fields as sums of parts (a part applies only on some regions, which is
how the staged lined tunnel combines rock-only and rock+lining stages), plus
constant stresses per region (the in-situ stress of the rock).

The region of a point is decided from the exact geometry (not from the
polygonal/curved mesh boundary): ``region_of(x, y)`` of the case returns a
cell tag (ROCK, LINING, BLOCK) or 0 for points outside the solid.  The point
is then located in a mesh cell with that tag (on the rock-lining interface the
lining wins); if the exact solid point falls just outside the discrete
boundary, the closest cell of that region is used.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from dolfinx import fem, geometry

from .failure import principal_in_plane
from .meshing import REGION_NAMES, MeshInfo

OUTSIDE = 0
COLUMNS = ("ux", "uy", "sxx", "syy", "sxy", "szz", "s1", "s3")


@dataclass
class Part:
    func: fem.Function
    regions: tuple[int, ...] | None = None  # None: everywhere
    factor: float = 1.0


@dataclass
class Solution:
    info: MeshInfo
    region_of: Callable  # (x, y) -> int array of cell tags, 0 = outside
    u_parts: list[Part]
    s_parts: list[Part]
    s_const: dict[int, np.ndarray] = field(default_factory=dict)
    quarter: bool = False  # quarter model: evaluate at (|x|, |y|) and reflect
    meta: dict = field(default_factory=dict)

    @property
    def mesh(self):
        return self.info.mesh

    def cell_region(self) -> np.ndarray:
        tdim = self.mesh.topology.dim
        n = self.mesh.topology.index_map(tdim).size_local
        reg = np.zeros(n, dtype=np.int32)
        ct = self.info.cell_tags
        reg[ct.indices] = ct.values
        return reg

    def evaluate(self, x, y) -> dict:
        """Region names and COLUMNS at points (NaN outside the solid)."""
        return evaluate(self, np.asarray(x, dtype=float), np.asarray(y, dtype=float))


def locate(sol: Solution, x, y, region):
    """Cell index per point inside a cell of the requested region (-1 if none)."""
    msh = sol.mesh
    tdim = msh.topology.dim
    pts = np.column_stack([x, y, np.zeros_like(x)])
    cell_reg = sol.cell_region()
    cells = np.full(len(x), -1, dtype=np.int32)
    if len(x) == 0:
        return cells
    tree = geometry.bb_tree(msh, tdim)
    cand = geometry.compute_collisions_points(tree, pts)
    coll = geometry.compute_colliding_cells(msh, cand, pts)
    for i in range(len(x)):
        if region[i] == OUTSIDE:
            continue
        links = coll.links(i)
        ok = links[cell_reg[links] == region[i]]
        if len(ok):
            cells[i] = ok[0]
    missing = np.nonzero((cells < 0) & (region != OUTSIDE))[0]
    for reg in np.unique(region[missing]):
        idx = missing[region[missing] == reg]
        ents = np.nonzero(cell_reg == reg)[0].astype(np.int32)
        rtree = geometry.bb_tree(msh, tdim, entities=ents)
        mid = geometry.create_midpoint_tree(msh, tdim, ents)
        cells[idx] = geometry.compute_closest_entity(rtree, mid, msh, pts[idx])
    return cells


def _eval_parts(parts, pts, cells, region, ncomp):
    out = np.zeros((len(cells), ncomp))
    for part in parts:
        use = np.ones(len(cells), dtype=bool) if part.regions is None else np.isin(region, part.regions)
        if use.any():
            out[use] += part.factor * part.func.eval(pts[use], cells[use])
    return out


def evaluate(sol: Solution, x, y) -> dict:
    sx = np.sign(x) + (x == 0)  # reflection signs (quarter model)
    sy = np.sign(y) + (y == 0)
    ex, ey = (np.abs(x), np.abs(y)) if sol.quarter else (x, y)
    region = np.asarray(sol.region_of(x, y), dtype=np.int32)
    cells = locate(sol, ex, ey, region)
    inside = cells >= 0
    pts = np.column_stack([ex, ey, np.zeros_like(ex)])
    res = {c: np.full(len(x), np.nan) for c in COLUMNS}
    if inside.any():
        p, c, r = pts[inside], cells[inside], region[inside]
        u = _eval_parts(sol.u_parts, p, c, r, 2)
        s = _eval_parts(sol.s_parts, p, c, r, 4)
        for reg, s0 in sol.s_const.items():
            s[r == reg] += s0
        if sol.quarter:
            u[:, 0] *= sx[inside]
            u[:, 1] *= sy[inside]
            s[:, 2] *= sx[inside] * sy[inside]
        s1, s3 = principal_in_plane(s)
        for k, col in enumerate(("ux", "uy")):
            res[col][inside] = u[:, k]
        for k, col in enumerate(("sxx", "syy", "sxy", "szz")):
            res[col][inside] = s[:, k]
        res["s1"][inside] = s1
        res["s3"][inside] = s3
    lookup = {OUTSIDE: "outside", **REGION_NAMES}
    res["region"] = np.array([lookup[int(k)] if inside[i] else "outside"
                              for i, k in enumerate(region)], dtype=object)
    return res


def cell_node_values(sol: Solution):
    """Per-cell P2 node coordinates and field values (discontinuous layout).

    Returns (coords [ncells, 6, 2], u [ncells, 6, 2], s [ncells, 6, 4],
    region [ncells]) in basix P2 local order (vertices, then edges 12, 02, 01).
    """
    reg = sol.cell_region()
    ncells = len(reg)
    u0 = sol.u_parts[0].func
    V = u0.function_space
    dm = V.dofmap.list[:ncells]
    X = V.tabulate_dof_coordinates()[:, :2]
    coords = X[dm]
    u = np.zeros((ncells, dm.shape[1], 2))
    for part in sol.u_parts:
        assert part.func.function_space.dofmap.list.shape == V.dofmap.list.shape
        vals = part.func.x.array.reshape(-1, 2)[part.func.function_space.dofmap.list[:ncells]]
        mask = np.ones(ncells, bool) if part.regions is None else np.isin(reg, part.regions)
        u[mask] += part.factor * vals[mask]
    s = np.zeros((ncells, dm.shape[1], 4))
    for part in sol.s_parts:
        W = part.func.function_space
        vals = part.func.x.array.reshape(-1, 4)[W.dofmap.list[:ncells]]
        mask = np.ones(ncells, bool) if part.regions is None else np.isin(reg, part.regions)
        s[mask] += part.factor * vals[mask]
    for r, s0 in sol.s_const.items():
        s[reg == r] += s0
    return coords, u, s, reg
