"""lined-circular: FEM vs the exact lined circular tunnel; convergence; first crack."""

import numpy as np
import pytest

from fenics_ref import exact

from .conftest import record, relative_change, ring, solved, stress_error

AIN, B = 2.45, 3.05
ANG = [0, 30, 45, 60, 90, 135, 210, 300]
PX, PY = ring([AIN, 0.5 * (AIN + B), B, B * (1 + 1e-6), 1.5 * B, 2 * B, 3 * B], ANG)
TOL_STRESS = 5e-3
TOL_CHANGE = 5e-3
TOL_DISP = 1e-4  # measured 8e-6 (L0); margin x10
TOL_FIRST_CRACK = 1e-3  # measured 2.1e-4 (L0); margin x5


def _args(case):
    lin, rock = case.materials["lining"], case.materials["rock"]
    return dict(a=AIN, b=B, p=case.loads["internal_pressure"], E_c=lin.E, nu_c=lin.nu,
                E_r=rock.E, nu_r=rock.nu)


def test_lined_circular_vs_exact():
    case, sol, wall = solved("lined-circular")
    res = sol.evaluate(PX, PY)
    r = np.hypot(PX, PY)
    assert (res["region"][r <= B] == "lining").all() and (res["region"][r > B] == "rock").all()
    lin = res["region"] == "lining"
    err = stress_error(res, exact.lined_circular_stress(PX, PY, **_args(case), in_lining=lin))
    record("lined-circular max rel stress error (L0)", float(err.max()))
    assert err.max() < TOL_STRESS
    ux, uy = exact.lined_circular_displacement(PX, PY, **_args(case))
    uerr = np.max(np.hypot(res["ux"] - ux, res["uy"] - uy)) / np.max(np.hypot(ux, uy))
    record("lined-circular max rel displacement error (L0)", float(uerr))
    assert uerr < TOL_DISP
    # plane strain szz with each material's nu
    nu = np.where(r <= B, case.materials["lining"].nu, case.materials["rock"].nu)
    assert np.allclose(res["szz"], nu * (res["sxx"] + res["syy"]), atol=1e-3)
    record("lined-circular solve time s (L0)", round(sol.meta["time_s"]["total"], 2))
    assert wall < 30.0


def test_lined_circular_mesh_convergence():
    case0, sol0, _ = solved("lined-circular")
    case1, sol1, _ = solved("lined-circular", 1)
    r0, r1 = sol0.evaluate(PX, PY), sol1.evaluate(PX, PY)
    change = relative_change(r0, r1)
    err1 = stress_error(r1, exact.lined_circular_stress(PX, PY, **_args(case1),
                                                        in_lining=r1["region"] == "lining"))
    record("lined-circular max rel change L0->L1", float(change.max()))
    record("lined-circular max rel stress error (L1)", float(err1.max()))
    assert change.max() < TOL_CHANGE


def test_lined_circular_first_crack_vs_exact():
    """Unit-pressure lining: first crack at the inner wall, closed form."""
    from fenics_ref.case import strength_of
    from fenics_ref.firstcrack import first_crack
    case, _, _ = solved("lined-circular")
    st = strength_of(case)
    k = _args(case)
    k["p"] = 1.0
    q = exact.lined_tunnel_contact_pressure(**k)
    sr, stt = exact.lame_polar(AIN**2, AIN, B, 1.0, q)     # per unit p at r = a
    szz = case.materials["lining"].nu * (sr + stt)
    s1, s3 = max(stt, szz, sr), min(stt, szz, sr)
    p_t = st.tensile_strength / s1
    p_s = st.ucs / (-s3 + st.K * s1)
    p_exact, mode = (p_t, "tensile") if p_t <= p_s else (p_s, "shear")
    rep = first_crack(case)
    rel = abs(rep["pressure"] - p_exact) / p_exact
    record("lined-circular first-crack p (FEM, exact) MPa",
           (round(rep["pressure"] / 1e6, 5), round(p_exact / 1e6, 5)))
    record("lined-circular first-crack rel error", rel)
    assert rep["mode"] == mode
    assert np.hypot(rep["x"], rep["y"]) == pytest.approx(AIN, abs=1e-6)
    assert rel < TOL_FIRST_CRACK
