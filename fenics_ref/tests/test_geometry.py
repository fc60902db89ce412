"""The three-centred horseshoe of cases.md, its lining and its zones."""

import numpy as np
import pytest

from fenics_ref.geometry import (ZONES, Circle, Horseshoe, lining_zone, point_in_polygon,
                                 polygon, zone_angle_deg)


def test_cases_md_numbers():
    h = Horseshoe(6.1, 7.8)
    assert h.r == pytest.approx(3.05) and h.Rs == pytest.approx(9.15)
    assert h.y_s == pytest.approx(0.85)
    assert h.Ri == pytest.approx(2.7216, abs=5e-5)
    ys = [a.start[1] for a in h.arcs()] + [a.end[1] for a in h.arcs()]
    assert max(ys) == pytest.approx(3.9) and min(ys) == pytest.approx(-3.9)


@pytest.mark.parametrize("t", [0.0, 0.4, 0.6, 1.0])
def test_outline_closed_and_tangent_continuous(t):
    h = Horseshoe(6.1, 7.8).offset(t) if t else Horseshoe(6.1, 7.8)
    arcs = h.arcs()
    for a, b in zip(arcs, arcs[1:] + arcs[:1]):
        assert np.allclose(a.end, b.start, atol=1e-12)
        for arc, p in ((a, a.end), (b, b.start)):
            assert np.hypot(p[0] - arc.centre[0], p[1] - arc.centre[1]) == pytest.approx(arc.radius)
        # tangents (perpendicular to the radii) are parallel at the joint
        ra = np.subtract(a.end, a.centre)
        rb = np.subtract(b.start, b.centre)
        assert abs(ra[0] * rb[1] - ra[1] * rb[0]) / (np.linalg.norm(ra) * np.linalg.norm(rb)) < 1e-12
        assert ra @ rb > 0  # same side: both centres inside
        span = np.subtract(*a.angles()[::-1])
        assert 0 < span < np.pi


@pytest.mark.parametrize("t", [0.4, 0.6, 1.0])
def test_lining_uniform_thickness(t):
    exc = Horseshoe(6.1, 7.8)
    inner = exc.offset(t)
    P = polygon(exc, 4000)
    Q = polygon(inner, 200)
    d = np.min(np.hypot(Q[:, None, 0] - P[None, :, 0], Q[:, None, 1] - P[None, :, 1]), axis=1)
    assert np.allclose(d, t, atol=2e-5)


@pytest.mark.parametrize("outline", [Horseshoe(6.1, 7.8), Horseshoe(6.1, 7.8).offset(0.6), Circle(3.05)])
def test_contains_matches_polygon(outline):
    rng = np.random.default_rng(0)
    pts = rng.uniform(-5, 5, (20000, 2))
    poly = polygon(outline, 400)
    a = outline.contains(pts[:, 0], pts[:, 1])
    b = point_in_polygon(pts[:, 0], pts[:, 1], poly)
    # polygon chords are inside the arcs: only points in those slivers may differ
    bad = np.nonzero(a != b)[0]
    sag = max(arc.radius for arc in outline.arcs()) * (1 - np.cos(np.pi / 400 / 2 * 2))
    for i in bad:
        assert np.min(np.hypot(poly[:, 0] - pts[i, 0], poly[:, 1] - pts[i, 1])) < 10 * sag + 1e-3


def test_zones():
    ys = 0.85
    assert lining_zone(0.0, 5.0, ys) == "vault"
    for deg, z in ((29.99, "vault"), (30.01, "haunch"), (69.99, "haunch"), (70.01, "arch_foot"),
                   (109.99, "arch_foot"), (110.01, "wall"), (149.99, "wall"), (150.01, "invert"),
                   (180.0, "invert")):
        for s in (1, -1):
            t = np.radians(s * deg)
            assert lining_zone(3 * np.sin(t), ys + 3 * np.cos(t), ys) == z, (deg, s)
    assert zone_angle_deg(1.0, ys, ys) == pytest.approx(90.0)
    assert ZONES[0] == "vault" and ZONES[-1] == "invert"
