"""gmsh meshes of the cases, converted to DOLFINx with cell and facet tags.

Meshes are built with gmsh's built-in kernel: a rectangle (the model) with
the opening outline(s) of :mod:`fenics_ref.geometry` as holes; surfaces
sharing an outline share its curves, so the rock-lining interface is
conforming.  The element size is ``size_near`` within ``dist_near`` of the
refined entity (the opening curves, or the crack tip) and grows linearly up to
``size_far`` at distance ``dist_far`` (gmsh Distance + Threshold fields).  The
distances are geometric, so scaling both sizes by a factor scales the element
size everywhere by that factor (used for the mesh-convergence checks).
With ``order = 2`` the cells are curved (6-node triangles, mid-nodes on the
arcs), so P2 displacement is isoparametric.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

from dataclasses import dataclass

import gmsh
from mpi4py import MPI

import dolfinx
from dolfinx.io import gmsh as dgmsh

# cell tags
ROCK, LINING, BLOCK = 1, 2, 3
REGION_NAMES = {ROCK: "rock", LINING: "lining", BLOCK: "block"}
# facet tags
LEFT, RIGHT, BOTTOM, TOP = 11, 12, 13, 14
OPENING = 15   # the excavation outline: hole wall (kirsch) or rock-lining interface
INNER = 16     # the lining's inner boundary (water side)
CRACK = 17     # crack face y = 0, |x| < a (quarter model)
LIGAMENT = 18  # y = 0, x > a (quarter model symmetry line)
SYMMETRY = 19  # x = 0 (quarter model symmetry line)


@dataclass
class MeshInfo:
    mesh: dolfinx.mesh.Mesh
    cell_tags: dolfinx.mesh.MeshTags
    facet_tags: dolfinx.mesh.MeshTags
    sizes: dict
    gmsh_time: float = 0.0


def _start(name: str):
    if gmsh.isInitialized():
        gmsh.finalize()
    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.option.setNumber("General.Verbosity", 1)
    gmsh.model.add(name)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)  # Frontal-Delaunay


def _threshold(specs):
    """Background size: minimum over specs of gmsh Distance + Threshold fields.

    Each spec is (entities, size_near, size_far, dist_near, dist_far) with
    entities a dict like {"CurvesList": [...]} or {"PointsList": [...]}.
    """
    gmsh.model.geo.synchronize()
    f = gmsh.model.mesh.field
    fields = []
    for entities, size_near, size_far, dist_near, dist_far in specs:
        d = f.add("Distance")
        for key, tags in entities.items():
            f.setNumbers(d, key, tags)
        f.setNumber(d, "Sampling", 400)
        t = f.add("Threshold")
        f.setNumber(t, "InField", d)
        f.setNumber(t, "SizeMin", size_near)
        f.setNumber(t, "SizeMax", size_far)
        f.setNumber(t, "DistMin", dist_near)
        f.setNumber(t, "DistMax", dist_far)
        fields.append(t)
    if len(fields) > 1:
        mn = f.add("Min")
        f.setNumbers(mn, "FieldsList", fields)
        f.setAsBackgroundMesh(mn)
    else:
        f.setAsBackgroundMesh(fields[0])


def _finish(order: int, sizes: dict) -> MeshInfo:
    import time
    t0 = time.perf_counter()
    gmsh.model.mesh.generate(2)
    if order == 2:
        gmsh.model.mesh.setOrder(2)
    gmsh_time = time.perf_counter() - t0
    data = dgmsh.model_to_mesh(gmsh.model, MPI.COMM_SELF, 0, gdim=2)
    gmsh.finalize()
    msh = data.mesh
    msh.topology.create_connectivity(1, 2)
    return MeshInfo(msh, data.cell_tags, data.facet_tags, sizes, gmsh_time)


def _rectangle(x0, y0, x1, y1, h):
    """CCW rectangle; returns (curve loop, [bottom, right, top, left] lines)."""
    geo = gmsh.model.geo
    p = [geo.addPoint(x0, y0, 0, h), geo.addPoint(x1, y0, 0, h),
         geo.addPoint(x1, y1, 0, h), geo.addPoint(x0, y1, 0, h)]
    lines = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
    return geo.addCurveLoop(lines), lines


def _outline(outline, h):
    """Curve loop through the arcs of an outline; returns (loop, arc tags)."""
    geo = gmsh.model.geo
    arcs = outline.arcs()
    pts = [geo.addPoint(a.start[0], a.start[1], 0, h) for a in arcs]
    curves = []
    for i, a in enumerate(arcs):
        c = geo.addPoint(a.centre[0], a.centre[1], 0, h)
        curves.append(geo.addCircleArc(pts[i], c, pts[(i + 1) % len(arcs)]))
    return geo.addCurveLoop(curves), curves


def opening_mesh(width, height, outlines, *, size_near, size_far, dist_near,
                 dist_far, order=2) -> MeshInfo:
    """Model rectangle centred on the origin with one or two nested openings.

    ``outlines[0]`` bounds the rock (cells ROCK, facets OPENING); a second
    ``outlines[1]`` inside it makes the lining band (cells LINING, its inner
    boundary facets INNER).
    """
    _start("opening")
    geo = gmsh.model.geo
    sq, (bot, right, top, left) = _rectangle(-width / 2, -height / 2, width / 2, height / 2, size_far)
    loop0, arcs0 = _outline(outlines[0], size_near)
    rock = geo.addPlaneSurface([sq, loop0])
    surfaces = {ROCK: [rock]}
    dist_curves = list(arcs0)
    arcs1 = []
    if len(outlines) > 1:
        loop1, arcs1 = _outline(outlines[1], size_near)
        surfaces[LINING] = [geo.addPlaneSurface([loop0, loop1])]
        dist_curves += arcs1
    geo.synchronize()
    for tag, s in surfaces.items():
        gmsh.model.addPhysicalGroup(2, s, tag, name=REGION_NAMES[tag])
    for tag, cs, nm in ((BOTTOM, [bot], "bottom"), (RIGHT, [right], "right"), (TOP, [top], "top"),
                        (LEFT, [left], "left"), (OPENING, arcs0, "opening")):
        gmsh.model.addPhysicalGroup(1, cs, tag, name=nm)
    if arcs1:
        gmsh.model.addPhysicalGroup(1, arcs1, INNER, name="inner")
    _threshold([({"CurvesList": dist_curves}, size_near, size_far, dist_near, dist_far)])
    return _finish(order, dict(size_near=size_near, size_far=size_far, dist_near=dist_near,
                               dist_far=dist_far, geometry_order=order))


def crack_quarter_mesh(width, height, a, *, size_near, size_far, dist_near,
                       dist_far, size_crack, order=2) -> MeshInfo:
    """Quarter [0, W/2] x [0, H/2] of the cracked block.

    Size ``size_near`` within ``dist_near`` of the tip (a, 0), at most
    ``size_crack`` within a/2 of the crack face, growing to ``size_far`` at
    ``dist_far`` from the tip and the crack.
    """
    _start("crack")
    geo = gmsh.model.geo
    W, H = width / 2, height / 2
    p0 = geo.addPoint(0, 0, 0, size_near)
    ptip = geo.addPoint(a, 0, 0, size_near)
    p2 = geo.addPoint(W, 0, 0, size_far)
    p3 = geo.addPoint(W, H, 0, size_far)
    p4 = geo.addPoint(0, H, 0, size_far)
    crack = geo.addLine(p0, ptip)
    lig = geo.addLine(ptip, p2)
    right = geo.addLine(p2, p3)
    top = geo.addLine(p3, p4)
    left = geo.addLine(p4, p0)
    s = geo.addPlaneSurface([geo.addCurveLoop([crack, lig, right, top, left])])
    geo.synchronize()
    gmsh.model.addPhysicalGroup(2, [s], BLOCK, name="block")
    for tag, c, nm in ((CRACK, crack, "crack"), (LIGAMENT, lig, "ligament"), (RIGHT, right, "right"),
                       (TOP, top, "top"), (SYMMETRY, left, "symmetry")):
        gmsh.model.addPhysicalGroup(1, [c], tag, name=nm)
    _threshold([({"PointsList": [ptip]}, size_near, size_far, dist_near, dist_far),
                ({"CurvesList": [crack]}, size_crack, size_far, 0.5 * a, dist_far)])
    return _finish(order, dict(size_near=size_near, size_far=size_far, dist_near=dist_near,
                               dist_far=dist_far, size_crack=size_crack, geometry_order=order))


def mesh_counts(info: MeshInfo) -> dict:
    msh = info.mesh
    tdim = msh.topology.dim
    return {
        "cells": int(msh.topology.index_map(tdim).size_local),
        "vertices": int(msh.topology.index_map(0).size_local),
        "geometry_nodes": int(msh.geometry.x.shape[0]),
    }
