"""kirsch: FEM with exact outer tractions vs the Kirsch solution; convergence."""

import numpy as np

from fenics_ref import exact

from .conftest import record, relative_change, ring, solved, stress_error

A = 3.05
# probes away from nothing singular: on the hole wall and out to 3 radii
PX, PY = ring(A * np.array([1.0, 1.1, 1.5, 2.0, 3.0]), [0, 30, 45, 60, 90, 135, 210, 300])
TOL_STRESS = 5e-3  # issue 3: relative error below 0.5 %
TOL_CHANGE = 5e-3  # issue 3: relative change between two levels below 0.5 %
TOL_DISP = 1e-4  # measured 7e-6 (L0); margin x10


def _exact(case):
    ff = case.loads["far_field"]
    return exact.kirsch_stress(PX, PY, A, ff["sxx"], ff["syy"], ff["sxy"], case.loads["internal_pressure"])


def test_kirsch_vs_exact():
    case, sol, wall = solved("kirsch")
    res = sol.evaluate(PX, PY)
    assert (res["region"] == "rock").all()
    err = stress_error(res, _exact(case))
    record("kirsch max rel stress error (L0)", float(err.max()))
    assert err.max() < TOL_STRESS
    ff = case.loads["far_field"]
    rock = case.materials["rock"]
    ux, uy = exact.kirsch_displacement(PX, PY, A, ff["sxx"], ff["syy"], ff["sxy"], 0.0, rock.E, rock.nu)
    uerr = np.max(np.hypot(res["ux"] - ux, res["uy"] - uy)) / np.max(np.hypot(ux, uy))
    record("kirsch max rel displacement error (L0)", float(uerr))
    assert uerr < TOL_DISP
    # szz = nu (sxx + syy), s1 >= s3
    assert np.allclose(res["szz"], rock.nu * (res["sxx"] + res["syy"]), rtol=1e-9, atol=1e-3)
    assert (res["s1"] >= res["s3"]).all()
    record("kirsch solve time s (L0)", round(sol.meta["time_s"]["total"], 2))
    assert wall < 30.0


def test_kirsch_shear_far_field_and_pressure():
    """General far field (with shear) and an internal pressure, default mesh."""
    case, sol, _ = solved("kirsch", **{"loads.far_field.sxy": -0.5e6, "loads.internal_pressure": 0.7e6})
    res = sol.evaluate(PX, PY)
    err = stress_error(res, _exact(case))
    record("kirsch (sxy=-0.5MPa, p=0.7MPa) max rel stress error (L0)", float(err.max()))
    assert err.max() < TOL_STRESS


def test_kirsch_mesh_convergence():
    case0, sol0, _ = solved("kirsch")
    case1, sol1, _ = solved("kirsch", 1)
    r0, r1 = sol0.evaluate(PX, PY), sol1.evaluate(PX, PY)
    change = relative_change(r0, r1)
    err1 = stress_error(r1, _exact(case1))
    record("kirsch max rel change L0->L1", float(change.max()))
    record("kirsch max rel stress error (L1)", float(err1.max()))
    assert change.max() < TOL_CHANGE
    assert err1.max() < stress_error(r0, _exact(case0)).max()
