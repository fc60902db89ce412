"""lined-tunnel: staging (signs, sub-domains), convergence, first crack."""

import numpy as np
import pytest
import ufl

from fenics_ref import exact
from fenics_ref.cases import lined_tunnel as lt
from fenics_ref.geometry import ZONES, Circle, lining_zone
from fenics_ref.failure import shear_margin, tensile_margin

from .conftest import case_at, record, relative_change, ring, solved, stress_error

TOL_CHANGE = 5e-3  # issue 3: relative change between two levels below 0.5 %
# staged circle vs the exact infinite-plane stages: the 60 m model with rollers
# differs by the finite-model effect (cases.md: ~1 %); measured the
# same at L0 and L1 (0.81 %, 0.80 %), so it is not discretisation error;
# margin 0.2 %.
TOL_STAGED_CIRCLE = 1.0e-2


def _probes(case):
    """Lining (inner face, mid, outer face) at 12 angles, rock near and far."""
    exc, inner = lt.outlines(case)
    ys = exc.y_s
    pts = []
    for deg in range(0, 360, 30):
        t = np.radians(deg + 7)
        d = np.array([np.sin(t), np.cos(t)])
        # walk out from (0, y_s) to the inner outline, the interface and beyond
        s = np.linspace(0.5, 12.0, 23001)
        X = d[0] * s
        Y = ys + d[1] * s
        s_in = s[np.argmax(~inner.contains(X, Y))]
        s_ex = s[np.argmax(~exc.contains(X, Y))]
        for si in (s_in + 1e-3, 0.5 * (s_in + s_ex), s_ex - 1e-3, s_ex + 1e-3, s_ex + 1.0, 2 * s_ex):
            pts.append((d[0] * si, ys + d[1] * si))
    pts += [(10.0, 10.0), (-20.0, 5.0), (0.0, -25.0)]
    P = np.array(pts)
    return P[:, 0], P[:, 1]


def test_lined_tunnel_default_solves_fast_and_regions():
    case, sol, wall = solved("lined-tunnel")
    record("lined-tunnel solve time s (L0)", round(sol.meta["time_s"]["total"], 2))
    assert wall < 30.0
    x = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 31.0])
    y = np.array([0.85, 3.6, 3.95, -3.6, -3.95, 0.0, 0.0])
    r = sol.evaluate(x, y)
    assert list(r["region"]) == ["outside", "lining", "rock", "lining", "rock", "rock", "outside"]
    assert np.isnan(r["sxx"][0]) and np.isnan(r["ux"][-1])
    # far from the tunnel: the in-situ stress (top/right tractions, rollers)
    sh, sv, szz0 = lt.in_situ_stress(case)
    far = sol.evaluate(np.array([25.0, 0.0]), np.array([0.0, 29.0]))
    assert far["sxx"][0] == pytest.approx(sh, rel=1e-2) and far["syy"][1] == pytest.approx(sv, rel=1e-2)


def test_staging_vs_exact_circular_section():
    """The lined-tunnel stages on a circular section vs the exact stages."""
    errs = {}
    for level in (0, 1):
        case = case_at("lined-tunnel", level)
        sol = lt.solve(case, section=Circle(3.05))
        b, t = 3.05, case.geometry["lining_thickness"]
        a = b - t
        x, y = ring([a, 0.5 * (a + b), b, b * (1 + 1e-6), 1.5 * b, 3 * b], [10, 40, 80, 130, 200, 300])
        res = sol.evaluate(x, y)
        rock, lin = case.materials["rock"], case.materials["lining"]
        P = -lt.in_situ_stress(case)[1]
        r = np.hypot(x, y)
        sr, st = exact.staged_circular_polar(np.where(res["region"] == "lining", np.minimum(r, b), r),
                                             a, b, P, case.loads["stress_release_ratio"],
                                             case.loads["internal_pressure"], lin.E, lin.nu, rock.E, rock.nu)
        th = np.arctan2(y, x)
        ex = exact.polar_to_cartesian(sr, st, 0 * sr, np.cos(2 * th), np.sin(2 * th))
        errs[level] = stress_error(res, ex).max()
    record("lined-tunnel circular-section stages vs exact, max rel (L0, L1)",
           (float(errs[0]), float(errs[1])))
    assert errs[0] < TOL_STAGED_CIRCLE and errs[1] < TOL_STAGED_CIRCLE


def test_stage2_is_the_rock_only_problem():
    """Stage 2 (lining cells removed from the form) equals a solve on the
    rock-only mesh: the rock cells extracted with create_submesh (same cells,
    excavation boundary now exterior), so the two must agree to round-off."""
    from dolfinx import mesh as dmesh

    from fenics_ref import elasticity as el
    from fenics_ref import meshing
    from fenics_ref.probes import Part, Solution
    case = case_at("lined-tunnel")
    st = lt.solve_stages(case)
    exc, inner = lt.outlines(case)
    parent = st.info.mesh
    rock_cells = st.info.cell_tags.find(meshing.ROCK)
    sub = dmesh.create_submesh(parent, 2, rock_cells)[0]
    sub.topology.create_connectivity(1, 2)
    W, H = case.width, case.height
    on = {meshing.LEFT: lambda x: np.isclose(x[0], -W / 2),
          meshing.BOTTOM: lambda x: np.isclose(x[1], -H / 2),
          meshing.OPENING: lambda x: (np.abs(x[0]) < 0.45 * W) & (np.abs(x[1]) < 0.45 * H)}
    facets, tags = [], []
    for tag, f in on.items():
        ents = dmesh.locate_entities_boundary(sub, 1, f)
        facets.append(ents)
        tags.append(np.full(len(ents), tag, dtype=np.int32))
    order = np.argsort(np.concatenate(facets))
    ftags = dmesh.meshtags(sub, 1, np.concatenate(facets)[order], np.concatenate(tags)[order])
    ncell = sub.topology.index_map(2).size_local
    ctags = dmesh.meshtags(sub, 2, np.arange(ncell, dtype=np.int32), np.full(ncell, meshing.ROCK, np.int32))
    info = meshing.MeshInfo(sub, ctags, ftags, {})
    assert len(ftags.find(meshing.OPENING)) == len(st.info.facet_tags.find(meshing.OPENING))
    V = el.displacement_space(sub)
    rock = case.materials["rock"]
    lam, mu = el.lame(el.cellwise(sub, ctags, {meshing.ROCK: rock.E}),
                      el.cellwise(sub, ctags, {meshing.ROCK: rock.nu}))
    sh, sv, _ = lt.in_situ_stress(case)
    sig0 = ufl.as_matrix([[sh, 0.0], [0.0, sv]])
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    n = ufl.FacetNormal(sub)
    ds = ufl.Measure("ds", domain=sub, subdomain_data=ftags)
    beta = case.loads["stress_release_ratio"]
    L = ufl.dot(-beta * ufl.dot(sig0, n), v) * ds(meshing.OPENING)
    bcs = [el.roller(V, ftags, meshing.LEFT, 0), el.roller(V, ftags, meshing.BOTTOM, 1)]
    solver = el.LinearElasticSolver(el.stiffness(u, v, lam, mu, ufl.dx(domain=sub)), V, bcs, prefix="rockonly")
    u2 = solver.solve(L)
    s2 = el.interpolate_stress(u2, lam, mu)
    solver.destroy()
    region = lambda x, y: np.where(exc.contains(x, y), 0, meshing.ROCK)
    ref = Solution(info, region, [Part(u2)], [Part(s2)]).evaluate
    staged = Solution(st.info, region, [Part(st.u2)], [Part(st.sigma2)]).evaluate
    rng = np.random.default_rng(5)
    P = rng.uniform(-12, 12, (600, 2))
    P = P[~exc.contains(P[:, 0], P[:, 1])]
    ra, rb = ref(P[:, 0], P[:, 1]), staged(P[:, 0], P[:, 1])
    du = max(np.max(np.abs(ra[k] - rb[k])) / np.max(np.abs(ra[k])) for k in ("ux", "uy"))
    ds_ = max(np.max(np.abs(ra[k] - rb[k])) for k in ("sxx", "syy", "sxy")) / \
        max(np.max(np.abs(ra[k])) for k in ("sxx", "syy", "sxy"))
    record("lined-tunnel stage 2 vs rock-only submesh: max rel diff (u, stress)", (float(du), float(ds_)))
    assert du < 1e-9 and ds_ < 1e-9


def test_lined_tunnel_mesh_convergence():
    case0, sol0, _ = solved("lined-tunnel")
    _, sol1, _ = solved("lined-tunnel", 1)
    x, y = _probes(case0)
    r0, r1 = sol0.evaluate(x, y), sol1.evaluate(x, y)
    assert (r0["region"] == r1["region"]).all()
    change = relative_change(r0, r1)
    lin = r1["region"] == "lining"
    record("lined-tunnel max rel change L0->L1 (lining probes)", float(change[lin].max()))
    record("lined-tunnel max rel change L0->L1 (rock probes)", float(change[~lin].max()))
    du = np.max(np.hypot(r0["ux"] - r1["ux"], r0["uy"] - r1["uy"]) / np.hypot(r1["ux"], r1["uy"]))
    record("lined-tunnel max rel displacement change L0->L1", float(du))
    assert change.max() < TOL_CHANGE and du < TOL_CHANGE


@pytest.fixture(scope="module")
def first_crack_reports():
    from fenics_ref.firstcrack import first_crack
    return {lev: first_crack(case_at("lined-tunnel", lev)) for lev in (0, 1)}


def test_first_crack_base_condition(first_crack_reports):
    r0, r1 = first_crack_reports[0], first_crack_reports[1]
    record("lined-tunnel base first crack (L0)",
           {k: r0[k] for k in ("pressure", "zone", "x", "y", "mode")})
    record("lined-tunnel base first crack (L1)",
           {k: r1[k] for k in ("pressure", "zone", "x", "y", "mode")})
    record("lined-tunnel base first crack per zone MPa (L0)",
           {z: round(r0["zones"][z]["pressure"] / 1e6, 4) for z in ZONES})
    assert not r0["fails_at_zero"]
    change = abs(r0["pressure"] / r1["pressure"] - 1)
    record("lined-tunnel first-crack pressure rel change L0->L1", change)
    assert change < TOL_CHANGE
    assert r0["zone"] == r1["zone"] and r0["mode"] == r1["mode"]
    assert r0["pressure"] == min(z["pressure"] for z in r0["zones"].values())
    assert lining_zone(r0["x"], r0["y"], 0.85) == r0["zone"]
    for z in ZONES:
        zc = abs(r0["zones"][z]["pressure"] / r1["zones"][z]["pressure"] - 1)
        record(f"lined-tunnel first-crack {z} rel change L0->L1", zc)
        assert zc < TOL_CHANGE, z


def test_first_crack_against_dense_scan(first_crack_reports):
    """Independent check: stress from point evaluation at p = 0 and p = 1 MPa,
    criterion scanned on a 1 kPa grid, at the reported point and at random
    lining points (none may fail earlier than the reported pressure)."""
    rep = first_crack_reports[0]
    case = case_at("lined-tunnel")
    from fenics_ref.case import strength_of
    st_ = strength_of(case)
    stages = lt.solve_stages(case)
    exc, inner = lt.outlines(case)
    rng = np.random.default_rng(11)
    P = rng.uniform(-4, 4, (4000, 2))
    keep = exc.contains(P[:, 0], P[:, 1]) & ~inner.contains(P[:, 0], P[:, 1])
    P = np.vstack([[rep["x"], rep["y"]], P[keep][:300]])
    region = lt.region_of(case)
    s0 = lt.solution_at(stages, 0.0, region).evaluate(P[:, 0], P[:, 1])
    s1 = lt.solution_at(stages, 1e6, region).evaluate(P[:, 0], P[:, 1])
    A = np.column_stack([s0[k] for k in ("sxx", "syy", "sxy", "szz")])
    B = (np.column_stack([s1[k] for k in ("sxx", "syy", "sxy", "szz")]) - A) / 1e6
    grid = np.arange(0.0, 20e6 + 1, 1e3)
    first = []
    for k in range(len(P)):
        S = A[k] + grid[:, None] * B[k]
        fail = (tensile_margin(S, st_) >= 0) | (shear_margin(S, st_) >= 0)
        first.append(grid[np.argmax(fail)] if fail.any() else np.inf)
    first = np.array(first)
    record("lined-tunnel first crack: dense scan at the reported point MPa", first[0] / 1e6)
    assert abs(first[0] - rep["pressure"]) <= 1e3 + 1e-6 * rep["pressure"]
    # random interior points of the lining cannot crack before the reported minimum
    record("lined-tunnel first crack: min over 300 random lining points (dense) MPa", first[1:].min() / 1e6)
    assert first[1:].min() >= rep["pressure"] - 1e3


def test_lining_failing_before_pressure():
    """cases.md: with beta = 0.7 the lining is crushed before any pressure at 760 m."""
    from fenics_ref.firstcrack import first_crack
    rep = first_crack(case_at("lined-tunnel", **{"loads.depth": 760.0, "loads.stress_release_ratio": 0.7}))
    record("lined-tunnel 760 m beta 0.7: fails at p = 0, message", (rep["fails_at_zero"], rep["message"]))
    assert rep["fails_at_zero"] and rep["pressure"] == 0.0
    assert rep["mode"] == "shear"
    assert "already fails at p = 0" in rep["message"]
