"""Probe CSV in/out, the ParaView field file (VTU) and the metadata JSON."""

from __future__ import annotations

import csv
import json
import math
import os
import re
from pathlib import Path

import numpy as np

from .case import CaseError
from .failure import principal_in_plane
from .probes import COLUMNS

OUT_COLUMNS = ("id", "x", "y", "region") + COLUMNS
# basix P2 triangle order (v0, v1, v2, e12, e02, e01) -> VTK quadratic triangle
# (v0, v1, v2, m01, m12, m20)
BASIX_TO_VTK = np.array([0, 1, 2, 5, 3, 4])
VTK_FLIP = np.array([0, 2, 1, 5, 4, 3])  # orientation reversal after a reflection
TENSOR_COMPONENTS = ("XX", "YY", "ZZ", "XY", "YZ", "XZ")  # VTK's symmetric-tensor order


class ProbeError(CaseError):
    """A malformed probes CSV."""


def read_probes(path):
    """(ids, x, y) of a probes CSV with header ``id,x,y``."""
    path = Path(path)
    try:
        f = path.open(newline="")
    except OSError as e:
        raise ProbeError(f"cannot read probes file {path}: {e.strerror}") from None
    with f:
        rows = list(csv.reader(f))
    rows = [r for r in rows if any(c.strip() for c in r)]
    if not rows or [c.strip() for c in rows[0]] != ["id", "x", "y"]:
        got = ",".join(rows[0]) if rows else "(empty file)"
        raise ProbeError(f"{path}: the header must be 'id,x,y', got '{got}'")
    ids, xs, ys = [], [], []
    for ln, r in enumerate(rows[1:], start=2):
        if len(r) != 3:
            raise ProbeError(f"{path} line {ln}: expected 3 fields id,x,y, got {len(r)}")
        try:
            x, y = float(r[1]), float(r[2])
        except ValueError:
            raise ProbeError(f"{path} line {ln}: x, y must be numbers, got '{r[1]}', '{r[2]}'") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ProbeError(f"{path} line {ln}: x, y must be finite")
        ids.append(r[0].strip())
        xs.append(x)
        ys.append(y)
    return ids, np.array(xs), np.array(ys)


def _fmt(v):
    return "NaN" if not np.isfinite(v) else repr(float(v))


def write_probes(path, ids, x, y, res):
    with Path(path).open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(OUT_COLUMNS)
        for i, pid in enumerate(ids):
            w.writerow([pid, repr(float(x[i])), repr(float(y[i])), res["region"][i]]
                       + [_fmt(res[c][i]) for c in COLUMNS])


def field_arrays(sol):
    """Points, triangle6 connectivity and node/cell data of the solution.

    Discontinuous layout: every cell has its own 6 nodes, so stresses
    (discontinuous) and the staged displacement (rock and lining differ at
    the interface) are exact at the nodes.  The quarter crack model is
    mirrored into the full block.
    """
    from .probes import cell_node_values
    coords, u, s, reg = cell_node_values(sol)
    coords, u, s = coords[:, BASIX_TO_VTK], u[:, BASIX_TO_VTK], s[:, BASIX_TO_VTK]
    blocks = [(coords, u, s, reg, False)]
    if sol.quarter:
        blocks = []
        for fx in (1, -1):
            for fy in (1, -1):
                c = coords * np.array([fx, fy])
                uu = u * np.array([fx, fy])
                ss = s.copy()
                ss[..., 2] *= fx * fy
                flip = fx * fy < 0
                if flip:
                    c, uu, ss = c[:, VTK_FLIP], uu[:, VTK_FLIP], ss[:, VTK_FLIP]
                blocks.append((c, uu, ss, reg, flip))
    C = np.concatenate([b[0] for b in blocks]).reshape(-1, 2)
    U = np.concatenate([b[1] for b in blocks]).reshape(-1, 2)
    S = np.concatenate([b[2] for b in blocks]).reshape(-1, 4)
    R = np.concatenate([b[3] for b in blocks])
    conn = np.arange(C.shape[0], dtype=np.int64).reshape(-1, 6)
    s1, s3 = principal_in_plane(S)
    points = np.column_stack([C, np.zeros(len(C))])
    f32 = np.float32  # field file for viewing: single precision halves its size
    zero = np.zeros(len(C))
    point_data = {
        "displacement": np.column_stack([U, zero]).astype(f32),
        "stress": stress_vtk(S).astype(f32),
        "sigma1": s1.astype(f32), "sigma3": s3.astype(f32),
    }
    return points, conn, point_data, {"region": R.astype(np.int32)}


def stress_vtk(S):
    """(n, 4) stresses (xx, yy, xy, zz) -> (n, 6) in VTK's symmetric-tensor order
    (XX, YY, ZZ, XY, YZ, XZ), YZ = XZ = 0 in plane strain."""
    zero = np.zeros(len(S))
    return np.column_stack([S[:, 0], S[:, 1], S[:, 3], S[:, 2], zero, zero])


def _name_components(path, array, names):
    """Adds ComponentName0.. attributes to the DataArray `array` of a meshio VTU
    (meshio 5.3 writes none); the data are inline base64, so only the tag grows."""
    text = Path(path).read_bytes()
    tag = re.compile(rb'<DataArray\b[^>]*\bName="' + re.escape(array.encode()) + rb'"[^>]*?(?=/?>)')
    attrs = b"".join(b' ComponentName%d="%s"' % (i, n.encode()) for i, n in enumerate(names))
    text, count = tag.subn(lambda m: m.group(0) + attrs, text, count=1)
    if count != 1:
        raise RuntimeError(f"{path}: no DataArray '{array}' to name the components of")
    tmp = Path(str(path) + ".tmp")
    tmp.write_bytes(text)
    os.replace(tmp, path)


def write_field(path, sol):
    """VTU (VTK XML unstructured grid) readable by ParaView, VTK and meshio, with the
    arrays of the SPH snapshots: displacement (m, 3 components), stress (Pa, 6
    components XX, YY, ZZ, XY, YZ, XZ named by ComponentName0..5), sigma1, sigma3
    (Pa); the cell data region."""
    import meshio
    points, conn, point_data, cell_data = field_arrays(sol)
    m = meshio.Mesh(points, [("triangle6", conn)], point_data=point_data,
                    cell_data={k: [v] for k, v in cell_data.items()})
    meshio.write(str(path), m, file_format="vtu", binary=True, compression="zlib")
    _name_components(path, "stress", TENSOR_COMPONENTS)


def write_json(path, data):
    Path(path).write_text(json.dumps(data, indent=2, default=_json_default) + "\n")


def _json_default(o):
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(type(o))
