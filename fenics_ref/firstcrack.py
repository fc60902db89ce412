"""First-crack internal pressure of a homogeneous lining (elastic, affine in p).

The lining stress is A + p B with A the stress at p = 0 (stage 3 of the lined
tunnel; A = 0 for ``lined-circular``) and B the stress of a unit internal
pressure (stage 4).  Evaluation points:

* the nodes of the discontinuous P2 stress space in every lining cell
  (vertices and edge mid-nodes, each cell separately: on straight cells the
  FE stress is linear per cell and the criterion margins are convex in the
  stress, so a cell cannot fail inside before it fails at a node);
* points on the zone-boundary rays psi = +-30, 70, 110, 150 deg across the
  lining thickness (point evaluation), counted in both adjacent zones, so a
  zone whose weakest point lies on its border gets a mesh-independent value.

For each point :func:`fenics_ref.failure.first_failure_pressure` finds the
smallest p >= 0 meeting the criterion; the minimum over all points is the
first-crack pressure, the minimum over a zone's points the zone's.
"""

from __future__ import annotations

import dolfinx_solver  # noqa: F401  (must be imported before dolfinx)

import dataclasses
import math
import time

import numpy as np

from .case import CaseError, strength_of
from .failure import MODE_NAMES, NONE, first_failure_pressure
from .geometry import ZONE_LIMITS_DEG, ZONES, lining_zone_index
from .meshing import LINING, mesh_counts

RAY_POINTS = 41  # points across the thickness on each zone-boundary ray


def lining_nodes(func, cell_tags):
    """(coords [n, 2], values [n, 4]) of a DG stress function at lining cells."""
    W = func.function_space
    cells = cell_tags.find(LINING)
    dofs = W.dofmap.list[cells].ravel()
    X = W.tabulate_dof_coordinates()[dofs, :2]
    vals = func.x.array.reshape(-1, 4)[dofs]
    return X, vals


def _ray_exit(outline, y_s, psi, s_max=100.0):
    """Distance from (0, y_s) along direction psi (from straight up) to the outline."""
    d = np.array([math.sin(psi), math.cos(psi)])
    lo, hi = 0.0, s_max
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if outline.contains(d[0] * mid, y_s + d[1] * mid):
            lo = mid
        else:
            hi = mid
    return lo, d


def zone_boundary_points(outlines, y_s, n=RAY_POINTS):
    """Points across the lining on the rays psi = +-30, 70, 110, 150 deg.

    Returns (coords [m, 2], zone membership [m, len(ZONES)] bool).
    """
    exc, inner = outlines
    pts, member = [], []
    for k, lim in enumerate(ZONE_LIMITS_DEG):
        for sgn in (1.0, -1.0):
            psi = math.radians(sgn * lim)
            s_in, d = _ray_exit(inner, y_s, psi)
            s_ex, _ = _ray_exit(exc, y_s, psi)
            for s in np.linspace(s_in, s_ex, n):
                pts.append((d[0] * s, y_s + d[1] * s))
                m = np.zeros(len(ZONES), dtype=bool)
                m[[k, k + 1]] = True
                member.append(m)
    return np.array(pts), np.array(member)


def affine_lining_stress(case):
    """Evaluation points and their affine stress.

    Returns (X [n, 2], A [n, 4], B [n, 4], membership [n, zones], y_s, meta).
    """
    from .probes import Part, Solution
    if case.case == "lined-tunnel":
        from .cases import lined_tunnel
        st = lined_tunnel.solve_stages(case)
        info, V = st.info, st.V
        sA, sB = st.sigma3, st.sigma4
        outl = lined_tunnel.outlines(case)
        region = lined_tunnel.region_of(case)
    elif case.case == "lined-circular":
        from .cases import lined_circular
        from .elasticity import LinearElasticSolver, interpolate_stress
        m = lined_circular.mesh_controls(case, lined_circular.default_mesh(case))
        unit = dataclasses.replace(case, loads={**case.loads, "internal_pressure": 1.0})
        info = lined_circular.build_mesh(unit, m)
        V, a, L, bcs, lam, mu, _ = lined_circular.assemble_problem(unit, info)
        solver = LinearElasticSolver(a, V, bcs, prefix="unit")
        sB = interpolate_stress(solver.solve(L), lam, mu)
        solver.destroy()
        sA = None
        outl = lined_circular.outlines(case)
        region = lined_circular.region_of(case)
    else:
        raise CaseError(f"case: first-crack needs lined-tunnel or lined-circular, got \"{case.case}\"")
    y_s = outl[0].y_s
    X, B = lining_nodes(sB, info.cell_tags)
    A = np.zeros_like(B) if sA is None else lining_nodes(sA, info.cell_tags)[1]
    zone = lining_zone_index(X[:, 0], X[:, 1], y_s)
    member = np.zeros((len(X), len(ZONES)), dtype=bool)
    member[np.arange(len(X)), zone] = True
    # zone-boundary rays, by point evaluation of the same fields
    R, Rm = zone_boundary_points(outl, y_s)
    ev = lambda f: Solution(info, region, [], [Part(f, (LINING,))]).evaluate(R[:, 0], R[:, 1])
    rB = ev(sB)
    RB = np.column_stack([rB[k] for k in ("sxx", "syy", "sxy", "szz")])
    if sA is None:
        RA = np.zeros_like(RB)
    else:
        rA = ev(sA)
        RA = np.column_stack([rA[k] for k in ("sxx", "syy", "sxy", "szz")])
    ok = rB["region"] == "lining"
    X = np.vstack([X, R[ok]])
    A = np.vstack([A, RA[ok]])
    B = np.vstack([B, RB[ok]])
    member = np.vstack([member, Rm[ok]])
    meta = {"mesh": {**mesh_counts(info), **info.sizes},
            "dofs": int(V.dofmap.index_map.size_local * V.dofmap.index_map_bs),
            "node_points": int(len(X) - ok.sum()), "ray_points": int(ok.sum())}
    return X, A, B, member, y_s, meta


def first_crack(case, p_max=50e6, n_scan=2000, tol=1.0) -> dict:
    """First-crack report (JSON-ready dict), see the module docstring."""
    t0 = time.perf_counter()
    st = strength_of(case, "lining")
    X, A, B, member, y_s, meta = affine_lining_stress(case)
    t_fe = time.perf_counter() - t0
    p, mode = first_failure_pressure(A, B, st, p_max=p_max, n_scan=n_scan, tol=tol)
    zone = lining_zone_index(X[:, 0], X[:, 1], y_s)

    def entry(mask):
        if not mask.any() or not np.isfinite(p[mask]).any():
            return {"pressure": None, "zone": None, "x": None, "y": None, "mode": None,
                    "psi_deg": None, "fails_at_zero": False}
        idx = np.nonzero(mask)[0]
        i = idx[np.argmin(p[idx])]
        return {"pressure": float(p[i]), "zone": ZONES[zone[i]], "x": float(X[i, 0]),
                "y": float(X[i, 1]), "mode": MODE_NAMES[int(mode[i])],
                "psi_deg": float(math.degrees(math.atan2(X[i, 0], X[i, 1] - y_s))),
                "fails_at_zero": bool(p[i] == 0.0)}

    overall = entry(np.ones(len(p), dtype=bool))
    at_zero = p == 0.0
    zones = {}
    for k, z in enumerate(ZONES):
        zones[z] = entry(member[:, k])
        zones[z]["points"] = int(np.count_nonzero(member[:, k]))
        zones[z]["failed_points_at_zero"] = int(np.count_nonzero(member[:, k] & at_zero))
    if at_zero.any():
        modes0 = {MODE_NAMES[m]: int(np.count_nonzero(at_zero & (mode == m))) for m in (1, 2)}
        message = (f"the lining already fails at p = 0: {int(at_zero.sum())} of {len(p)} lining "
                   f"points ({modes0['tensile']} tensile, {modes0['shear']} shear) in zones "
                   + ", ".join(z for k, z in enumerate(ZONES) if (at_zero & member[:, k]).any()))
    elif overall["pressure"] is None:
        message = f"no lining point fails for p <= {p_max:g} Pa"
    else:
        message = (f"first crack at p = {overall['pressure'] / 1e6:.4f} MPa, {overall['mode']}, "
                   f"{overall['zone']} ({overall['x']:.3f}, {overall['y']:.3f})")
    return {
        "case": case.case,
        **{k: overall[k] for k in ("pressure", "zone", "x", "y", "mode", "psi_deg")},
        "fails_at_zero": bool(at_zero.any()),
        "failed_points_at_zero": int(at_zero.sum()),
        "message": message,
        "zones": zones,
        "method": {
            "points": "DG2 stress nodes of every lining cell (vertices + edge mid-nodes), plus "
                      f"{RAY_POINTS} points across the lining on each zone-boundary ray "
                      "(counted in both zones)",
            "n_points": int(len(p)),
            "p_max": p_max, "scan_intervals": n_scan, "bisection_tol_Pa": tol,
            "criterion": "tension cut-off sigma1 >= sigma_t first, then Mohr-Coulomb on the "
                         "3x3 principal stresses (szz included)",
            "zone_centre": [0.0, y_s],
        },
        "strength": {"cohesion": st.cohesion, "friction_angle_deg": st.friction_angle_deg,
                     "tensile_strength": st.tensile_strength, "ucs": st.ucs},
        "fem": {**meta, "time_s": t_fe},
        "time_s": time.perf_counter() - t0,
        "no_failure_points": int(np.count_nonzero(mode == NONE)),
    }
