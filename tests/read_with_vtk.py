#!/usr/bin/env python3
"""Independent reader check of .vtu files (iksph snapshots, FEM field files) with VTK.

    read_with_vtk.py FILE.vtu [--values]

Loads FILE.vtu with vtkXMLUnstructuredGridReader (headless: only the IO modules
are imported) and prints one JSON object (strict JSON, NaN / +-inf as null):
  vtk_version, n_points, n_cells,
  point_data {NAME: {components, component_names, type, sum}} in file order,
  field_data {NAME: [values]} (every field array in full),
"component_names" is null when the array has none, "sum" the sum of the finite
values per component. With --values every point array's tuples are added.
Exits non-zero if VTK cannot read the file.
"""
import json
import math
import sys

from vtkmodules.vtkCommonCore import vtkVersion
from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader


def _num(v):
    return v if (isinstance(v, int) or math.isfinite(v)) else None


def _array(a, with_values):
    n, c = a.GetNumberOfTuples(), a.GetNumberOfComponents()
    tuples = [a.GetTuple(i) for i in range(n)]
    names = [a.GetComponentName(k) for k in range(c)]
    d = {
        "components": c,
        "component_names": None if all(x is None for x in names) else names,
        "type": a.GetDataTypeAsString(),
        "sum": [math.fsum(t[k] for t in tuples if math.isfinite(t[k])) for k in range(c)],
    }
    if with_values:
        d["values"] = [[_num(x) for x in t] for t in tuples]
    return d


def main(argv):
    args = [a for a in argv[1:] if not a.startswith("--")]
    if len(args) != 1:
        print(__doc__, file=sys.stderr)
        return 2
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(args[0])
    reader.Update()
    if reader.GetErrorCode() != 0 or reader.GetOutput().GetNumberOfPoints() == 0:
        print(f"vtk could not read {args[0]}", file=sys.stderr)
        return 1
    grid = reader.GetOutput()
    pd, fd = grid.GetPointData(), grid.GetFieldData()
    field = {}
    for i in range(fd.GetNumberOfArrays()):
        a = fd.GetAbstractArray(i)
        field[a.GetName()] = [_num(a.GetTuple(k)[0]) for k in range(a.GetNumberOfTuples())]
    out = {
        "vtk_version": vtkVersion.GetVTKVersion(),
        "n_points": grid.GetNumberOfPoints(),
        "n_cells": grid.GetNumberOfCells(),
        "point_data": {pd.GetArrayName(i): _array(pd.GetArray(i), "--values" in argv[1:])
                       for i in range(pd.GetNumberOfArrays())},
        "field_data": field,
    }
    print(json.dumps(out, allow_nan=False))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
