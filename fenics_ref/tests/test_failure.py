"""Principal stresses, the cases.md criterion and the first-failure pressure."""

import math

import numpy as np
import pytest

from fenics_ref.failure import (NONE, SHEAR, TENSILE, Strength, failure_mode, first_failure_pressure,
                                principal_3d, principal_in_plane, shear_margin, tensile_margin)

C25 = Strength(4.16e6, 37.0, 1.78e6)


def test_principal():
    s = np.array([[1.0, -2.0, 0.0, 0.5], [3.0, 1.0, 1.0, 5.0]])
    s1, s3 = principal_in_plane(s)
    assert np.allclose(s1, [1.0, 2 + math.sqrt(2)]) and np.allclose(s3, [-2.0, 2 - math.sqrt(2)])
    hi, mid, lo = principal_3d(s)
    assert np.allclose(hi, [1.0, 5.0]) and np.allclose(mid, [0.5, 2 + math.sqrt(2)])
    assert np.allclose(lo, [-2.0, 2 - math.sqrt(2)])
    # against numpy's eigenvalues of the 3x3 tensor
    rng = np.random.default_rng(1)
    S = rng.normal(size=(100, 4))
    hi, mid, lo = principal_3d(S)
    for k in range(100):
        T = np.array([[S[k, 0], S[k, 2], 0], [S[k, 2], S[k, 1], 0], [0, 0, S[k, 3]]])
        ev = np.linalg.eigvalsh(T)
        assert np.allclose([lo[k], mid[k], hi[k]], ev)


def test_c25_strength_numbers():
    assert C25.ucs == pytest.approx(16.7e6, rel=2e-3)  # cases.md: MC line through f_ck
    # uniaxial tensile intercept of the MC line, 4.15 MPa (cases.md)
    assert C25.ucs / C25.K == pytest.approx(4.15e6, rel=2e-3)


def test_modes():
    st = C25
    uni_t = np.array([st.tensile_strength, 0, 0, 0])
    assert failure_mode(uni_t, st) == TENSILE
    assert failure_mode(0.999 * uni_t, st) == NONE
    uni_c = np.array([0, -st.ucs, 0, 0])
    assert failure_mode(uni_c, st) == SHEAR
    assert failure_mode(0.999 * uni_c, st) == NONE
    # szz matters: in-plane safe, szz in tension beyond sigma_t
    assert failure_mode(np.array([0, 0, 0, 1.01 * st.tensile_strength]), st) == TENSILE
    # confined compression needs more than UCS: sigma3 = -(UCS + K * 1 MPa) at sigma1 = -1 MPa
    conf = np.array([-1e6, -(st.ucs + st.K * 1e6) * 1.001, 0, -1e6])
    assert failure_mode(conf, st) == SHEAR
    conf[1] *= 0.998
    assert failure_mode(conf, st) == NONE


def test_first_failure_linear_cases():
    st = C25
    # pure tension growth sigma_xx = p * 0.5 -> p* = sigma_t / 0.5
    A = np.zeros((3, 4))
    B = np.array([[0.5, 0, 0, 0], [0, -1.0, 0, 0], [0.0, 0, 0, 0]])
    p, mode = first_failure_pressure(A, B, st, p_max=50e6)
    assert p[0] == pytest.approx(2 * st.tensile_strength, abs=2.0) and mode[0] == TENSILE
    assert p[1] == pytest.approx(st.ucs, abs=2.0) and mode[1] == SHEAR
    assert np.isinf(p[2]) and mode[2] == NONE
    # already failing at p = 0
    p0, m0 = first_failure_pressure(np.array([[2e6, 0, 0, 0]]), np.zeros((1, 4)), st)
    assert p0[0] == 0.0 and m0[0] == TENSILE


def test_first_failure_matches_dense_scan():
    """Random affine stress paths vs a brute-force scan of the criterion."""
    st = C25
    rng = np.random.default_rng(7)
    n = 300
    A = rng.normal(scale=3e6, size=(n, 4)) - np.array([2e6, 2e6, 0, 1e6])
    B = rng.normal(scale=0.6, size=(n, 4))
    p, mode = first_failure_pressure(A, B, st, p_max=20e6, n_scan=2000, tol=1.0)
    grid = np.linspace(0, 20e6, 200001)  # 100 Pa steps
    for k in range(n):
        S = A[k] + grid[:, None] * B[k]
        fail = (tensile_margin(S, st) >= 0) | (shear_margin(S, st) >= 0)
        idx = np.argmax(fail) if fail.any() else None
        if idx is None:
            assert np.isinf(p[k])
            continue
        assert abs(p[k] - grid[idx]) <= 100.0 + 1.0, k
        if idx > 0:
            m = TENSILE if tensile_margin(A[k] + p[k] * B[k], st) >= 0 else SHEAR
            assert mode[k] == m
