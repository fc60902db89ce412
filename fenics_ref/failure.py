"""Principal stresses and the lining failure criterion of cases.md (numpy).

Stress arrays have the last axis (sxx, syy, sxy, szz), tension positive.

Criterion (paper eqs. 12-13): principal stresses sigma1 >= sigma2 >= sigma3 of
the full 3x3 plane-strain tensor. Tensile failure when sigma1 >= sigma_t
(checked first); otherwise shear failure when, with compression positive
(s1 = -sigma3, s3 = -sigma1),

    s1 >= s3 (1 + sin phi)/(1 - sin phi) + 2 c cos phi/(1 - sin phi).

First crack under internal pressure p: the stress at a lining point is
A + p B (affine).  Both margins below are convex in p (max of convex
functions: the in-plane principal stresses are m(p) +/- sqrt(quadratic)), so
each point fails on a single interval [p*, inf).  The search nevertheless does
not rely on that: it scans a fine grid up to a cap and bisects the first
bracket, for each mode separately; the earlier mode wins (tensile on a tie).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

NONE, TENSILE, SHEAR = 0, 1, 2
MODE_NAMES = {NONE: "none", TENSILE: "tensile", SHEAR: "shear"}


def principal_in_plane(s):
    """(s1, s3) in-plane principal stresses, s1 >= s3."""
    s = np.asarray(s, dtype=float)
    m = 0.5 * (s[..., 0] + s[..., 1])
    rad = np.hypot(0.5 * (s[..., 0] - s[..., 1]), s[..., 2])
    return m + rad, m - rad


def principal_3d(s):
    """(sigma1, sigma2, sigma3) of the 3x3 plane-strain tensor (szz is principal)."""
    s = np.asarray(s, dtype=float)
    s1, s3 = principal_in_plane(s)
    szz = s[..., 3]
    hi = np.maximum(s1, szz)
    lo = np.minimum(s3, szz)
    mid = s1 + s3 + szz - hi - lo
    return hi, mid, lo


@dataclass(frozen=True)
class Strength:
    cohesion: float
    friction_angle_deg: float
    tensile_strength: float

    @property
    def K(self) -> float:
        """(1 + sin phi)/(1 - sin phi)."""
        sp = math.sin(math.radians(self.friction_angle_deg))
        return (1.0 + sp) / (1.0 - sp)

    @property
    def ucs(self) -> float:
        """2 c cos phi / (1 - sin phi): uniaxial compressive strength."""
        phi = math.radians(self.friction_angle_deg)
        return 2.0 * self.cohesion * math.cos(phi) / (1.0 - math.sin(phi))


def tensile_margin(s, st: Strength):
    """(sigma1 - sigma_t)/sigma_t; >= 0 means tensile failure."""
    s1, _, _ = principal_3d(s)
    return (s1 - st.tensile_strength) / st.tensile_strength


def shear_margin(s, st: Strength):
    """(s1 - K s3 - UCS)/UCS with s1 = -sigma3, s3 = -sigma1; >= 0 means shear."""
    hi, _, lo = principal_3d(s)
    return (-lo - st.K * (-hi) - st.ucs) / st.ucs


def failure_mode(s, st: Strength):
    """Array of NONE / TENSILE / SHEAR, tension cut-off checked first."""
    t = tensile_margin(s, st) >= 0.0
    sh = shear_margin(s, st) >= 0.0
    return np.where(t, TENSILE, np.where(sh, SHEAR, NONE))


def _first_root(margin, A, B, p_max, n_scan, tol):
    """Smallest p in [0, p_max] with margin(A + p B) >= 0, per row; inf if none.

    Fine scan of n_scan intervals, then bisection of the first bracket.
    """
    n = A.shape[0]
    p_first = np.full(n, np.inf)
    grid = np.linspace(0.0, p_max, n_scan + 1)
    lo = np.zeros(n)
    hi = np.full(n, np.nan)
    found = np.zeros(n, dtype=bool)
    at0 = margin(A) >= 0.0
    p_first[at0] = 0.0
    found |= at0
    for k in range(1, n_scan + 1):
        todo = ~found
        if not todo.any():
            break
        idx = np.nonzero(todo)[0]
        m = margin(A[idx] + grid[k] * B[idx]) >= 0.0
        hit = idx[m]
        lo[hit] = grid[k - 1]
        hi[hit] = grid[k]
        found[hit] = True
    br = np.nonzero(found & ~at0)[0]
    a_, b_ = lo[br], hi[br]
    while br.size and np.max(b_ - a_) > tol:
        mid = 0.5 * (a_ + b_)
        m = margin(A[br] + mid[:, None] * B[br]) >= 0.0
        b_ = np.where(m, mid, b_)
        a_ = np.where(m, a_, mid)
    p_first[br] = b_
    return p_first


def first_failure_pressure(A, B, st: Strength, p_max=50e6, n_scan=2000, tol=1.0):
    """Per point: (p_first, mode) for stress A + p B, p in [0, p_max].

    p_first is inf (mode NONE) where the point does not fail up to p_max;
    0 where it fails already at p = 0. tol is the bisection tolerance in Pa.
    """
    A = np.asarray(A, dtype=float).reshape(-1, 4)
    B = np.asarray(B, dtype=float).reshape(-1, 4)
    pt = _first_root(lambda s: tensile_margin(s, st), A, B, p_max, n_scan, tol)
    ps = _first_root(lambda s: shear_margin(s, st), A, B, p_max, n_scan, tol)
    p = np.minimum(pt, ps)
    mode = np.where(np.isinf(p), NONE, np.where(pt <= ps, TENSILE, SHEAR))
    return p, mode
