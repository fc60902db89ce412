"""Exact infinite-plane solutions of cases.md (plane strain, tension positive).

The stress formulas are written with +, -, *, / only (polar quantities through
r^2, cos 2theta = (x^2 - y^2)/r^2, sin 2theta = 2xy/r^2), so the same function
evaluates numpy arrays and UFL expressions (``SpatialCoordinate`` components):
the FEM models use them for the exact boundary tractions.

Pressures (``p``, ``q``, ``internal_pressure``) are positive magnitudes of a
compressive surface load; stresses are tension positive.
"""

from __future__ import annotations

import numpy as np


# --------------------------------------------------------------------------
# polar <-> Cartesian (rational in x, y)
# --------------------------------------------------------------------------
def _polar_trig(x, y):
    r2 = x * x + y * y
    return r2, (x * x - y * y) / r2, 2.0 * x * y / r2


def polar_to_cartesian(srr, stt, srt, c2, s2):
    """Cartesian (sxx, syy, sxy) from polar components and cos/sin 2theta."""
    mean = 0.5 * (srr + stt)
    half = 0.5 * (srr - stt)
    sxx = mean + half * c2 - srt * s2
    syy = mean - half * c2 + srt * s2
    sxy = half * s2 + srt * c2
    return sxx, syy, sxy


def plane_strain_szz(sxx, syy, nu):
    """sigma_zz = nu (sigma_xx + sigma_yy) under eps_zz = 0."""
    return nu * (sxx + syy)


# --------------------------------------------------------------------------
# Kirsch
# --------------------------------------------------------------------------
def kirsch_polar(r2, c2, s2, a, sx, sy, sxy=0.0, p=0.0):
    """(s_rr, s_tt, s_rt) around a hole of radius a in an infinite plane.

    Far field (sx, sy, sxy), internal pressure p on the hole.
    P = (sx + sy)/2, deviator Q cos 2t + T sin 2t with Q = (sx - sy)/2, T = sxy.
    """
    P = 0.5 * (sx + sy)
    Q = 0.5 * (sx - sy)
    rho = a * a / r2
    f = Q * c2 + sxy * s2
    g = -Q * s2 + sxy * c2
    srr = P * (1.0 - rho) - p * rho + f * (1.0 - 4.0 * rho + 3.0 * rho * rho)
    stt = P * (1.0 + rho) + p * rho - f * (1.0 + 3.0 * rho * rho)
    srt = g * (1.0 + 2.0 * rho - 3.0 * rho * rho)
    return srr, stt, srt


def kirsch_stress(x, y, a, sx, sy, sxy=0.0, p=0.0):
    """Cartesian (sxx, syy, sxy) of the Kirsch solution at (x, y)."""
    r2, c2, s2 = _polar_trig(x, y)
    return polar_to_cartesian(*kirsch_polar(r2, c2, s2, a, sx, sy, sxy, p), c2, s2)


def kirsch_displacement(x, y, a, sx, sy, sxy, p, E, nu):
    """Plane-strain displacement (ux, uy) of the Kirsch solution.

    The rigid motion is fixed by u -> (far-field strain) . x as r -> inf
    (no translation, no rotation).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    mu = E / (2.0 * (1.0 + nu))
    kappa = 3.0 - 4.0 * nu
    r = np.hypot(x, y)
    c, s = x / r, y / r
    c2, s2 = c * c - s * s, 2.0 * s * c
    P, Q, T = 0.5 * (sx + sy), 0.5 * (sx - sy), sxy
    ur = (P / (2 * mu) * ((1 - 2 * nu) * r + a * a / r) + p * a * a / (2 * mu * r)
          + (Q * c2 + T * s2) / (2 * mu) * (r + (kappa + 1) * a * a / r - a**4 / r**3))
    ut = (-Q * s2 + T * c2) / (2 * mu) * (r + (kappa - 1) * a * a / r + a**4 / r**3)
    return ur * c - ut * s, ur * s + ut * c


# --------------------------------------------------------------------------
# Lame thick cylinder and the lined circular tunnel
# --------------------------------------------------------------------------
def lame_coefficients(a, b, p, q):
    """A, B of s_r = A - B/r^2, s_t = A + B/r^2 for s_r(a) = -p, s_r(b) = -q."""
    A = (p * a * a - q * b * b) / (b * b - a * a)
    B = (p - q) * a * a * b * b / (b * b - a * a)
    return A, B


def lame_polar(r2, a, b, p, q):
    """(s_r, s_t) in a thick cylinder a < r < b, inner pressure p, outer q."""
    A, B = lame_coefficients(a, b, p, q)
    return A - B / r2, A + B / r2


def lined_tunnel_contact_pressure(a, b, p, E_c, nu_c, E_r, nu_r):
    """Contact pressure q between a lining a -> b and infinite rock (cases.md)."""
    k = E_c * (1.0 + nu_r) / (E_r * (1.0 + nu_c))
    return 2.0 * (1.0 - nu_c) * p * a * a / ((1.0 - 2.0 * nu_c) * b * b + a * a + k * (b * b - a * a))


def lined_circular_polar(r2, a, b, p, q, in_lining):
    """(s_r, s_t): Lame in the lining, s_r = -q b^2/r^2, s_t = +q b^2/r^2 in rock.

    ``in_lining`` is a boolean (array) or, for UFL, None to return the rock
    branch only (the outer boundary is in the rock).
    """
    rock_r = -q * b * b / r2
    rock_t = q * b * b / r2
    if in_lining is None:
        return rock_r, rock_t
    lin_r, lin_t = lame_polar(r2, a, b, p, q)
    return np.where(in_lining, lin_r, rock_r), np.where(in_lining, lin_t, rock_t)


def lined_circular_stress(x, y, a, b, p, E_c, nu_c, E_r, nu_r, in_lining=None):
    """Cartesian (sxx, syy, sxy) of the lined circular tunnel (numpy).

    ``in_lining`` selects the branch per point (default r <= b).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    q = lined_tunnel_contact_pressure(a, b, p, E_c, nu_c, E_r, nu_r)
    r2, c2, s2 = _polar_trig(x, y)
    if in_lining is None:
        in_lining = r2 <= b * b
    srr, stt = lined_circular_polar(r2, a, b, p, q, in_lining)
    return polar_to_cartesian(srr, stt, 0.0 * srr, c2, s2)


def lined_circular_rock_stress(x, y, b, q):
    """Rock branch, valid for numpy and UFL (used for the exact traction)."""
    r2, c2, s2 = _polar_trig(x, y)
    srr, stt = -q * b * b / r2, q * b * b / r2
    return polar_to_cartesian(srr, stt, 0.0 * srr, c2, s2)


def lined_circular_displacement(x, y, a, b, p, E_c, nu_c, E_r, nu_r):
    """Radial plane-strain displacement (ux, uy) of the lined circular tunnel."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    q = lined_tunnel_contact_pressure(a, b, p, E_c, nu_c, E_r, nu_r)
    mu_c = E_c / (2 * (1 + nu_c))
    mu_r = E_r / (2 * (1 + nu_r))
    A, B = lame_coefficients(a, b, p, q)
    r = np.hypot(x, y)
    ur = np.where(r <= b, ((1 - 2 * nu_c) * A * r + B / r) / (2 * mu_c), q * b * b / (2 * mu_r * r))
    return ur * x / r, ur * y / r


# --------------------------------------------------------------------------
# Griffith crack (Westergaard)
# --------------------------------------------------------------------------
def _sqrt_z2_a2(z, a):
    """sqrt(z^2 - a^2) with the branch cut on the crack [-a, a], ~ z at infinity."""
    return np.sqrt(z - a) * np.sqrt(z + a)


def griffith_stress(x, y, a, p, Sx, Sy):
    """Cartesian (sxx, syy, sxy) of a pressurised crack |x| < a, y = 0.

    Z = (p + Sy) z / sqrt(z^2 - a^2) - p,
    sxx = Re Z - y Im Z' + (Sx - Sy), syy = Re Z + y Im Z', sxy = -y Re Z'.
    Points on the crack line are evaluated on the upper face (y = +0).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    z = x + 1j * np.where(y == 0.0, 0.0, y)
    w = _sqrt_z2_a2(z, a)
    Z = (p + Sy) * z / w - p
    Zp = -(p + Sy) * a * a / w**3
    sxx = Z.real - y * Zp.imag + (Sx - Sy)
    syy = Z.real + y * Zp.imag
    sxy = -y * Zp.real
    return sxx, syy, sxy


def griffith_opening(x, a, p, Sy, E, nu):
    """Crack opening 2 u_y(x, 0+) = 4 (1 - nu^2)(p + Sy) sqrt(a^2 - x^2) / E."""
    x = np.asarray(x, dtype=float)
    return 4.0 * (1.0 - nu * nu) * (p + Sy) * np.sqrt(np.maximum(a * a - x * x, 0.0)) / E


def griffith_KI(a, p, Sy):
    """Mode-I stress intensity factor (p + Sy) sqrt(pi a)."""
    return (p + Sy) * np.sqrt(np.pi * a)


# --------------------------------------------------------------------------
# staged lined circular tunnel (the lined-tunnel stages on a circle, exact)
# --------------------------------------------------------------------------
def staged_circular_polar(r, a, b, P, beta, p, E_c, nu_c, E_r, nu_r):
    """Total (s_r, s_t) of the cases.md stages for a circular section.

    Infinite rock, hydrostatic in-situ stress -P (P > 0), excavation radius b,
    lining a -> b.  Stage 2: hole with support pressure (1 - beta) P.
    Stage 3: inward line load (1 - beta) P at r = b on the bonded
    lining + rock: the lining takes outer pressure q_L, the rock hole inner
    pressure q_R = q_L - (1 - beta) P (q_R < 0) with u continuous.
    Stage 4: internal pressure p (lined circular tunnel).
    Returns arrays, the lining branch for a <= r <= b, the rock branch beyond.
    """
    r = np.asarray(r, dtype=float)
    mu_c = E_c / (2 * (1 + nu_c))
    mu_r = E_r / (2 * (1 + nu_r))
    F = (1.0 - beta) * P
    c_L = b * ((1 - 2 * nu_c) * b * b + a * a) / (2 * mu_c * (b * b - a * a))
    c_R = b / (2 * mu_r)
    q_L = F / (1.0 + c_L / c_R)
    q_R = q_L - F
    q4 = lined_tunnel_contact_pressure(a, b, p, E_c, nu_c, E_r, nu_r)
    r2 = r * r
    lr3, lt3 = lame_polar(r2, a, b, 0.0, q_L)
    lr4, lt4 = lame_polar(r2, a, b, p, q4)
    rho = b * b / r2
    rock_r = -P + beta * P * rho - q_R * rho - q4 * rho
    rock_t = -P - beta * P * rho + q_R * rho + q4 * rho
    lin = r <= b
    return np.where(lin, lr3 + lr4, rock_r), np.where(lin, lt3 + lt4, rock_t)
