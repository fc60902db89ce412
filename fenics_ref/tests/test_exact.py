"""The exact solutions satisfy their own boundary conditions and Hooke's law."""

import numpy as np
import pytest

from fenics_ref import exact

E, NU = 10e9, 0.27
MU = E / (2 * (1 + NU))
LAM = E * NU / ((1 + NU) * (1 - 2 * NU))


def strain_from_u(ufun, x, y, h=1e-5):
    ux_p, uy_p = ufun(x + h, y)
    ux_m, uy_m = ufun(x - h, y)
    vx_p, vy_p = ufun(x, y + h)
    vx_m, vy_m = ufun(x, y - h)
    exx = (ux_p - ux_m) / (2 * h)
    eyy = (vy_p - vy_m) / (2 * h)
    exy = 0.5 * ((vx_p - vx_m) / (2 * h) + (uy_p - uy_m) / (2 * h))
    return exx, eyy, exy


def hooke(exx, eyy, exy, lam=LAM, mu=MU):
    tr = exx + eyy
    return lam * tr + 2 * mu * exx, lam * tr + 2 * mu * eyy, 2 * mu * exy


@pytest.mark.parametrize("sx,sy,sxy,p", [(-1e6, -2e6, 0.0, 0.0), (-1e6, -2e6, -0.5e6, 0.7e6),
                                          (2e6, 0.0, 0.3e6, 0.0)])
def test_kirsch_boundary_and_far_field(sx, sy, sxy, p):
    a = 3.05
    t = np.linspace(0, 2 * np.pi, 37)
    r2 = np.full_like(t, a * a)
    srr, stt, srt = exact.kirsch_polar(r2, np.cos(2 * t), np.sin(2 * t), a, sx, sy, sxy, p)
    assert np.allclose(srr, -p, atol=1e-6 * 1e6)
    assert np.allclose(srt, 0.0, atol=1e-6 * 1e6)
    far = exact.kirsch_stress(1e5 * np.cos(t), 1e5 * np.sin(t), a, sx, sy, sxy, p)
    assert np.allclose(far, [[sx] * 37, [sy] * 37, [sxy] * 37], atol=1e-2 * 1e6 * 1e-3)


@pytest.mark.parametrize("sx,sy,sxy,p", [(-1e6, -2e6, 0.0, 0.0), (-1e6, -2e6, -0.5e6, 0.7e6)])
def test_kirsch_displacement_matches_stress(sx, sy, sxy, p):
    a = 3.05
    rng = np.random.default_rng(3)
    r = a * (1.05 + 3 * rng.random(50))
    t = 2 * np.pi * rng.random(50)
    x, y = r * np.cos(t), r * np.sin(t)
    u = lambda x, y: exact.kirsch_displacement(x, y, a, sx, sy, sxy, p, E, NU)
    s_from_u = hooke(*strain_from_u(u, x, y))
    s = exact.kirsch_stress(x, y, a, sx, sy, sxy, p)
    assert np.max(np.abs(np.array(s_from_u) - np.array(s))) < 1e-5 * 2e6


def test_lined_circular_interface_conditions():
    a, b, p = 2.45, 3.05, 1e6
    k = dict(a=a, b=b, p=p, E_c=28e9, nu_c=0.2, E_r=10e9, nu_r=0.27)
    q = exact.lined_tunnel_contact_pressure(**k)
    assert 0 < q < p
    # radial stress continuous and equal to -q at r = b, -p at r = a
    sr_a, _ = exact.lame_polar(a * a, a, b, p, q)
    sr_b, _ = exact.lame_polar(b * b, a, b, p, q)
    assert sr_a == pytest.approx(-p) and sr_b == pytest.approx(-q)
    # displacement continuous at r = b (this is what fixes q)
    u_in = exact.lined_circular_displacement(np.array([b * (1 - 1e-12)]), np.array([0.0]), **k)[0]
    u_out = exact.lined_circular_displacement(np.array([b * (1 + 1e-12)]), np.array([0.0]), **k)[0]
    assert u_in[0] == pytest.approx(u_out[0], rel=1e-9)
    # Hooke with the lining and the rock moduli
    for r0, (E_, nu_) in ((2.7, (28e9, 0.2)), (4.0, (10e9, 0.27))):
        x, y = np.array([r0 * 0.6]), np.array([r0 * 0.8])
        u = lambda x, y: exact.lined_circular_displacement(x, y, **k)
        lam = E_ * nu_ / ((1 + nu_) * (1 - 2 * nu_))
        mu = E_ / (2 * (1 + nu_))
        s_u = hooke(*strain_from_u(u, x, y), lam=lam, mu=mu)
        s = exact.lined_circular_stress(x, y, **k)
        assert np.max(np.abs(np.array(s_u) - np.array(s))) < 1e-5 * p


def test_griffith_faces_far_field_and_opening():
    a, p, Sx, Sy = 0.1, 1e6, -1e6, 0.0
    x = np.linspace(-0.09, 0.09, 7)
    sxx, syy, sxy = exact.griffith_stress(x, np.full_like(x, 1e-12), a, p, Sx, Sy)
    assert np.allclose(syy, -p, atol=1.0) and np.allclose(sxy, 0, atol=1.0)
    far = exact.griffith_stress(np.array([50.0]), np.array([70.0]), a, p, Sx, Sy)
    assert np.allclose(far, [[Sx], [Sy], [0.0]], atol=1e-5 * p)
    # symmetric about both axes
    s1 = exact.griffith_stress(np.array([0.13]), np.array([0.04]), a, p, Sx, Sy)
    s2 = exact.griffith_stress(np.array([-0.13]), np.array([-0.04]), a, p, Sx, Sy)
    assert np.allclose(s1, s2)
    assert exact.griffith_opening(0.0, a, p, Sy, 10e9, 0.25) == pytest.approx(4 * (1 - 0.0625) * p * a / 10e9)
    # ahead of the tip: syy = K_I / sqrt(2 pi r) - p + O(sqrt r)
    r = 1e-6
    _, syy_tip, _ = exact.griffith_stress(np.array([a + r]), np.array([0.0]), a, p, Sx, Sy)
    assert syy_tip[0] + p == pytest.approx(exact.griffith_KI(a, p, Sy) / np.sqrt(2 * np.pi * r), rel=1e-4)


def test_staged_circular_limits():
    a, b, P = 2.45, 3.05, 12.26e6
    m = dict(E_c=28e9, nu_c=0.2, E_r=10e9, nu_r=0.27)
    # beta = 1, p = 0: lining unloaded, rock = fully released hole
    sr, st = exact.staged_circular_polar(np.array([2.7, 6.1]), a, b, P, 1.0, 0.0, **m)
    assert np.allclose([sr[0], st[0]], 0.0)
    assert sr[1] == pytest.approx(-P * (1 - 0.25)) and st[1] == pytest.approx(-P * (1 + 0.25))
    # interface: radial stress jumps by the line load (1 - beta) P
    beta = 0.9
    sr_l, _ = exact.staged_circular_polar(np.array([b]), a, b, P, beta, 0.0, **m)
    sr_r, _ = exact.staged_circular_polar(np.array([b * (1 + 1e-12)]), a, b, P, beta, 0.0, **m)
    # rock at b+: -P + beta P - q_R (stages 1-3); lining at b: -q_L = -(q_R + (1 - beta) P)
    assert sr_r[0] - (-P + beta * P) == pytest.approx(sr_l[0] + (1 - beta) * P, rel=1e-9)
    # radial displacement continuity of stage 3 is built into q_L; check the share is sane
    assert -P * (1 - beta) < sr_l[0] < 0
