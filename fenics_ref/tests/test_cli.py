"""Command line, case JSON checks, output files and the meshio round-trip."""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fenics_ref.case import CaseError, default_case, parse_case

ROOT = Path(__file__).resolve().parents[2]


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "fenics_ref", *map(str, args)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)


def write(path, obj):
    path.write_text(json.dumps(obj))
    return path


@pytest.mark.parametrize("name", ["kirsch", "lined-circular", "crack-block", "lined-tunnel"])
def test_defaults_parse(name):
    c = parse_case(default_case(name))
    assert c.case == name


@pytest.mark.parametrize("mutate,needle", [
    (lambda d: d.update(extra=1), "'extra'"),
    (lambda d: d["loads"].update(bogus=1), "'loads.bogus'"),
    (lambda d: d["materials"]["rock"].update(Young=1), "'materials.rock.Young'"),
    (lambda d: d["materials"].update(block={"E": 1, "nu": 0.2}), "'materials.block'"),
    (lambda d: d["geometry"].pop("radius"), "'geometry.radius'"),
    (lambda d: d["loads"]["far_field"].update(szz=0), "'loads.far_field.szz'"),
    (lambda d: d["mesh"].update(size=1) if "mesh" in d else d.update(mesh={"size": 1}), "'mesh.size'"),
    (lambda d: d.update(schema="iksph-case/2"), "schema"),
    (lambda d: d.update(case="tunnel"), "tunnel"),
    (lambda d: d.update(boundary="rollers-traction"), "exact-traction"),
    (lambda d: d["materials"]["rock"].update(nu=0.5), "materials.rock.nu"),
    (lambda d: d["materials"]["rock"].update(E="10e9"), "materials.rock.E"),
    (lambda d: d["materials"]["rock"].update(E=True), "materials.rock.E"),
    (lambda d: d["domain"].update(width=-1), "domain.width"),
    (lambda d: d["geometry"].update(radius=40.0), "geometry.radius"),
])
def test_case_errors_name_the_key(mutate, needle):
    d = default_case("kirsch")
    mutate(d)
    with pytest.raises(CaseError) as e:
        parse_case(d)
    assert needle in str(e.value)


def test_lined_tunnel_checks():
    d = default_case("lined-tunnel")
    d["geometry"]["lining_thickness"] = 3.0
    with pytest.raises(CaseError, match="lining thickness"):
        parse_case(d)
    d = default_case("lined-tunnel")
    d["loads"]["stress_release_ratio"] = 1.5
    with pytest.raises(CaseError, match="stress_release_ratio"):
        parse_case(d)
    d = default_case("lined-tunnel")
    del d["materials"]["rock"]["rho"]
    with pytest.raises(CaseError, match="materials.rock.rho"):
        parse_case(d)


def test_cli_errors_exit_2(tmp_path):
    d = default_case("crack-block")
    d["loads"]["water_pressure"] = 1e6
    bad = write(tmp_path / "bad.json", d)
    probes = tmp_path / "p.csv"
    probes.write_text("id,x,y\n1,0,0.2\n")
    r = run_cli("solve", "--case", bad, "--probes", probes, "--out", tmp_path / "o.csv")
    assert r.returncode == 2
    assert "loads.water_pressure" in r.stderr and r.stderr.count("\n") == 1
    (tmp_path / "broken.json").write_text('{"schema": "iksph-case/1",')
    r = run_cli("solve", "--case", tmp_path / "broken.json", "--probes", probes, "--out", tmp_path / "o.csv")
    assert r.returncode == 2 and "malformed JSON" in r.stderr
    good = write(tmp_path / "good.json", default_case("crack-block"))
    (tmp_path / "badp.csv").write_text("name,x,y\n1,0,0\n")
    r = run_cli("solve", "--case", good, "--probes", tmp_path / "badp.csv", "--out", tmp_path / "o.csv")
    assert r.returncode == 2 and "id,x,y" in r.stderr
    r = run_cli("first-crack", "--case", good)
    assert r.returncode == 2 and "first-crack" in r.stderr
    d = default_case("lined-tunnel")
    del d["materials"]["lining"]["tensile_strength"]
    r = run_cli("first-crack", "--case", write(tmp_path / "nostrength.json", d))
    assert r.returncode == 2 and "materials.lining.tensile_strength" in r.stderr
    assert not (tmp_path / "o.csv").exists()


def test_cli_solve_outputs_and_meshio_roundtrip(tmp_path):
    import meshio
    case = write(tmp_path / "case.json", default_case("crack-block"))
    probes = tmp_path / "probes.csv"
    probes.write_text("id,x,y\ncentre-above,0,0.05\non-crack,0.05,0\ntip-ahead,0.15,0\n"
                      "q3,-0.1,-0.1\nout,0.7,0\n")
    out = tmp_path / "res" / "out.csv"
    r = run_cli("solve", "--case", case, "--probes", probes, "--out", out)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(out.open()))
    assert list(rows[0].keys()) == ["id", "x", "y", "region", "ux", "uy", "sxx", "syy", "sxy",
                                    "szz", "s1", "s3"]
    assert [row["id"] for row in rows] == ["centre-above", "on-crack", "tip-ahead", "q3", "out"]
    assert [row["region"] for row in rows] == ["block", "outside", "block", "block", "outside"]
    assert math.isnan(float(rows[1]["sxx"])) and math.isnan(float(rows[4]["uy"]))
    for row in rows:
        if row["region"] != "outside":
            assert float(row["s1"]) >= float(row["s3"])
    meta = json.loads(out.with_suffix(".json").read_text())
    for key in ("mesh", "dofs", "element", "time_s", "case_echo", "crack_opening_x0"):
        assert key in meta
    assert meta["element"]["degree"] == 2 and meta["mesh"]["cells"] > 0
    assert meta["case_echo"] == default_case("crack-block")
    # the field file reads back with meshio and holds the FE values
    m = meshio.read(out.with_suffix(".vtu"))
    assert m.cells[0].type == "triangle6"
    assert m.cells[0].data.shape[0] == 4 * meta["mesh"]["cells"]  # quarter mirrored
    assert set(m.point_data) == {"displacement", "stress", "sigma1", "sigma3"}
    assert m.point_data["stress"].shape[1] == 6 and m.point_data["displacement"].shape[1] == 3
    assert "region" in m.cell_data
    i = np.argmin(np.hypot(m.points[:, 0] - 0.0, m.points[:, 1] - 0.05))
    row = rows[0]
    assert np.hypot(*m.points[i, :2] - [0.0, 0.05]) < 0.01
    # nearby node: same order of magnitude and sign as the probe
    assert np.sign(m.point_data["stress"][i, 1]) == np.sign(float(row["syy"]))


def test_field_file_roundtrip_exact(tmp_path):
    """write_field -> meshio.read returns the node values of the solution."""
    import meshio
    from fenics_ref.output import field_arrays, write_field
    from .conftest import solved
    _, sol, _ = solved("lined-tunnel")
    path = tmp_path / "f.vtu"
    write_field(path, sol)
    pts, conn, pdata, cdata = field_arrays(sol)
    m = meshio.read(path)
    assert np.array_equal(m.cells[0].data, conn)
    assert np.allclose(m.points, pts)
    for k, v in pdata.items():
        assert np.allclose(m.point_data[k], v, rtol=1e-6, atol=0), k
    assert np.array_equal(m.cell_data["region"][0], cdata["region"])
    # node values equal point evaluation of the solution at those nodes (continuous u
    # inside a region; pick nodes of one rock cell and one lining cell)
    from fenics_ref.meshing import LINING, ROCK
    for reg in (ROCK, LINING):
        c = int(np.nonzero(cdata["region"] == reg)[0][len(cdata["region"]) // 7 % 50])
        nodes = conn[c]
        res = sol.evaluate(pts[nodes, 0] * (1 - 1e-12), pts[nodes, 1] * (1 - 1e-12))
        assert np.allclose(res["ux"], pdata["displacement"][nodes, 0], rtol=1e-5, atol=1e-12)


def test_stress_in_vtk_order():
    from fenics_ref.output import stress_vtk
    S = np.array([[1.0, 2.0, 3.0, 4.0], [-5.0, -6.0, 0.5, -7.0]])  # (xx, yy, xy, zz)
    assert np.array_equal(stress_vtk(S), [[1, 2, 4, 3, 0, 0], [-5, -6, -7, 0.5, 0, 0]])


def test_field_file_reads_with_vtk(tmp_path):
    """The real VTK reader sees the FEM field file like an SPH snapshot: stress with 6
    named components in VTK's order, displacement with 3, sigma1 / sigma3 (Pa)."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    from fenics_ref.output import TENSOR_COMPONENTS, field_arrays, write_field
    from .conftest import solved
    _, sol, _ = solved("lined-tunnel")
    path = tmp_path / "f.vtu"
    write_field(path, sol)
    pts, conn, pdata, cdata = field_arrays(sol)
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    assert reader.GetErrorCode() == 0
    grid = reader.GetOutput()
    assert grid.GetNumberOfPoints() == len(pts) and grid.GetNumberOfCells() == len(conn)
    pd = grid.GetPointData()
    names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
    assert names == ["displacement", "stress", "sigma1", "sigma3"]
    stress = pd.GetArray("stress")
    assert stress.GetNumberOfComponents() == 6
    assert tuple(stress.GetComponentName(k) for k in range(6)) == TENSOR_COMPONENTS
    assert pd.GetArray("displacement").GetNumberOfComponents() == 3
    for k in names:
        assert np.array_equal(vtk_to_numpy(pd.GetArray(k)), pdata[k]), k
    s = vtk_to_numpy(stress)
    s1, s3 = vtk_to_numpy(pd.GetArray("sigma1")), vtk_to_numpy(pd.GetArray("sigma3"))
    assert np.all(s1 >= s3) and np.all(s3 <= np.minimum(s[:, 0], s[:, 1]) + 1e-3 * np.abs(s).max())
    assert np.array_equal(vtk_to_numpy(grid.GetCellData().GetArray("region")), cdata["region"])


def test_cli_first_crack_json(tmp_path):
    case = write(tmp_path / "lt.json", default_case("lined-tunnel"))
    r = run_cli("first-crack", "--case", case)
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    for key in ("pressure", "zone", "x", "y", "mode", "zones", "fails_at_zero", "message"):
        assert key in rep
    assert rep["mode"] in ("tensile", "shear") and rep["fails_at_zero"] is False
    assert set(rep["zones"]) == {"vault", "haunch", "arch_foot", "wall", "invert"}
    for z in rep["zones"].values():
        assert z["pressure"] >= rep["pressure"]
