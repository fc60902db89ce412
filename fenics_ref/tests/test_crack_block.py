"""crack-block: quarter model vs Griffith/Westergaard, crack opening, convergence."""

import numpy as np
import pytest

from fenics_ref import exact
from fenics_ref.cases.crack_block import crack_opening

from .conftest import record, relative_change, solved, stress_error

# probes in units of a, all at least 0.5 a from the tips, none on the crack
UNIT = np.array([(0, 0.5), (0, 1), (0, 2), (0.5, 0.5), (1, 0.5), (1, 1), (1.5, 0), (2, 0), (2, 1),
                 (-1, 1), (1, -1), (-0.5, -0.5), (3, 0), (0, 3), (-2, -2), (0.3, 0.8)])
TOL_CHANGE = 5e-3  # issue 3: relative change between two levels below 0.5 %
# Griffith in the 1 m block with a = 0.02 (a/W = 0.02): measured 0.30 % at L0, mostly
# the finite block (it does not shrink with the mesh, but shrinks to 0.10 % at
# a = 0.01, see test_crack_block_approaches_infinite_plane); margin to 0.5 %.
TOL_GRIFFITH = 5e-3
TOL_OPENING = 3e-3  # measured 0.18 % (L0) with a = 0.02 (0.009 % with a = 0.01)
BIG = {"geometry.crack_half_length": 0.02}


def _griffith(case, x, y):
    a = case.geometry["crack_half_length"]
    return exact.griffith_stress(x, y, a, case.loads["crack_pressure"],
                                 -case.loads["confining_pressure"], 0.0)


def test_crack_block_vs_griffith_large_block():
    case, sol, wall = solved("crack-block", **BIG)
    a = case.geometry["crack_half_length"]
    x, y = UNIT[:, 0] * a, UNIT[:, 1] * a
    res = sol.evaluate(x, y)
    assert (res["region"] == "block").all()
    err = stress_error(res, _griffith(case, x, y))
    record("crack-block a=0.02 max rel stress error vs Griffith (L0)", float(err.max()))
    assert err.max() < TOL_GRIFFITH
    blk = case.materials["block"]
    w_inf = exact.griffith_opening(0.0, a, case.loads["crack_pressure"], 0.0, blk.E, blk.nu)
    rel = sol.meta["crack_opening_x0"] / w_inf - 1
    record("crack-block a=0.02 opening rel diff vs 4(1-nu^2)pa/E (L0)", float(rel))
    assert abs(rel) < TOL_OPENING
    xs = np.array([0.0, 0.25, 0.5, 0.75]) * a
    prof = crack_opening(sol, xs) / exact.griffith_opening(xs, a, case.loads["crack_pressure"], 0.0,
                                                           blk.E, blk.nu) - 1
    record("crack-block a=0.02 opening profile max rel diff (x <= 0.75a)", float(np.abs(prof).max()))
    assert np.abs(prof).max() < TOL_OPENING


def test_crack_block_default_symmetry_and_regions():
    case, sol, wall = solved("crack-block")
    a = case.geometry["crack_half_length"]
    x, y = UNIT[:, 0] * a, UNIT[:, 1] * a
    r = sol.evaluate(x, y)
    m = sol.evaluate(-x, y)
    # reflection: ux odd in x, sxy odd (on x = 0 the FE sxy is ~0, within 1e-3 p)
    assert np.allclose(m["ux"], -r["ux"], atol=1e-15) and np.allclose(m["uy"], r["uy"], rtol=1e-12)
    assert np.allclose(m["sxy"], -r["sxy"], atol=1e-3 * case.loads["crack_pressure"])
    assert np.allclose(m["sxx"], r["sxx"], rtol=1e-12)
    out = sol.evaluate(np.array([0.05, -0.05, 0.0, 0.6, 0.0]), np.array([0.0, 0.0, 0.0, 0.0, 0.51]))
    assert list(out["region"]) == ["outside"] * 5
    assert np.isnan(out["sxx"]).all()
    # far from the crack: the confining stress, top and bottom free
    far = sol.evaluate(np.array([0.49, 0.0]), np.array([0.0, 0.4999]))
    assert far["sxx"][0] == pytest.approx(-case.loads["confining_pressure"], rel=2e-2)
    assert abs(far["syy"][1]) < 2e-2 * case.loads["crack_pressure"]
    err = stress_error(r, _griffith(case, x, y))
    record("crack-block a=0.1 (default) max rel deviation from Griffith (finite block)", float(err.max()))
    blk = case.materials["block"]
    w_inf = exact.griffith_opening(0.0, a, case.loads["crack_pressure"], 0.0, blk.E, blk.nu)
    record("crack-block a=0.1 (default) opening / infinite-plane", sol.meta["crack_opening_x0"] / w_inf)
    record("crack-block solve time s (L0)", round(sol.meta["time_s"]["total"], 2))
    assert wall < 30.0


@pytest.mark.parametrize("over", [{}, BIG], ids=["a=0.1", "a=0.02"])
def test_crack_block_mesh_convergence(over):
    case, sol0, _ = solved("crack-block", **over)
    _, sol1, _ = solved("crack-block", 1, **over)
    a = case.geometry["crack_half_length"]
    x, y = UNIT[:, 0] * a, UNIT[:, 1] * a
    change = relative_change(sol0.evaluate(x, y), sol1.evaluate(x, y))
    dw = abs(sol0.meta["crack_opening_x0"] / sol1.meta["crack_opening_x0"] - 1)
    tag = "a=%g" % a
    record(f"crack-block {tag} max rel change L0->L1", float(change.max()))
    record(f"crack-block {tag} opening rel change L0->L1", float(dw))
    assert change.max() < TOL_CHANGE
    assert dw < TOL_CHANGE


def test_crack_block_approaches_infinite_plane():
    """The Griffith deviation shrinks with a/W (finite-block effect, not mesh)."""
    dev = {}
    for a in (0.02, 0.01):
        case, sol, _ = solved("crack-block", **{"geometry.crack_half_length": a})
        x, y = UNIT[:, 0] * a, UNIT[:, 1] * a
        err = stress_error(sol.evaluate(x, y), _griffith(case, x, y)).max()
        blk = case.materials["block"]
        w = sol.meta["crack_opening_x0"] / exact.griffith_opening(0.0, a, case.loads["crack_pressure"],
                                                                  0.0, blk.E, blk.nu) - 1
        dev[a] = (err, abs(w))
        record(f"crack-block a={a} (stress, opening) rel deviation from Griffith", (float(err), float(w)))
    assert dev[0.01][0] < dev[0.02][0] and dev[0.01][1] < dev[0.02][1]
