#!/usr/bin/env python3
"""Independent reader check for iksph .vtu snapshots.

    read_with_meshio.py FILE.vtu [--values]

Loads FILE.vtu with meshio and prints one JSON object (strict JSON, no NaN):
  meshio_version, n_points, points {shape, dtype, sum, nan_count},
  cells [{type, count}],
  point_data {NAME: {shape, dtype, sum, nan_count, inf_count}} in file order.
"sum" is the sum of the finite entries (NaN / +-inf are skipped and counted in
"nan_count" / "inf_count"), an exact int for integer arrays. With --values every array's values are added as nested lists
(NaN and +-inf as null), for element-wise comparison.
Exits non-zero if meshio cannot read the file.
"""
import json
import sys

import meshio
import numpy as np


def _values(a):
    if np.issubdtype(a.dtype, np.integer):
        return a.tolist()
    out = a.astype(object)
    out[~np.isfinite(a)] = None
    return out.tolist()


def _summary(a, with_values):
    a = np.asarray(a)
    if np.issubdtype(a.dtype, np.integer):
        s = {"sum": int(a.astype(np.int64).sum()), "nan_count": 0, "inf_count": 0}
    else:
        fin = np.isfinite(a)
        s = {
            "sum": float(a[fin].sum()),
            "nan_count": int(np.isnan(a).sum()),
            "inf_count": int(np.isinf(a).sum()),
        }
    d = {"shape": list(a.shape), "dtype": str(a.dtype), **s}
    if with_values:
        d["values"] = _values(a)
    return d


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    with_values = "--values" in argv[1:]
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    mesh = meshio.read(args[0], file_format="vtu")
    out = {
        "meshio_version": meshio.__version__,
        "n_points": int(mesh.points.shape[0]),
        "points": _summary(mesh.points, with_values),
        "cells": [{"type": c.type, "count": int(len(c.data))} for c in mesh.cells],
        "point_data": {k: _summary(v, with_values) for k, v in mesh.point_data.items()},
    }
    print(json.dumps(out, allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
