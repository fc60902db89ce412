"""Plane geometry of the openings of cases.md (pure numpy, no FEniCSx).

An opening outline is a closed chain of circular arcs, counter-clockwise.
Each arc is ``Arc(centre, radius, start, end)`` with ``start``/``end`` points
on the circle; every arc spans less than pi so that gmsh's built-in kernel
can draw it with ``addCircleArc``.

* :class:`Circle` -- the circular opening of ``kirsch`` / ``lined-circular``.
* :class:`Horseshoe` -- the three-centred Guzeng section of ``lined-tunnel``;
  ``Horseshoe.offset(t)`` is the inner outline of a lining of thickness ``t``
  (same three centres, every radius reduced by ``t``).

Lining zones (cases.md) are given by the angle psi of a point about
(0, y_s), measured from straight up: vault |psi| < 30 deg, haunch 30-70,
arch foot 70-110, wall 110-150, invert > 150 (intervals closed below).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ZONES = ("vault", "haunch", "arch_foot", "wall", "invert")
ZONE_LIMITS_DEG = (30.0, 70.0, 110.0, 150.0)


@dataclass(frozen=True)
class Arc:
    centre: tuple[float, float]
    radius: float
    start: tuple[float, float]
    end: tuple[float, float]

    def angles(self) -> tuple[float, float]:
        """Start and end angle about the centre, end > start (CCW)."""
        cx, cy = self.centre
        a0 = math.atan2(self.start[1] - cy, self.start[0] - cx)
        a1 = math.atan2(self.end[1] - cy, self.end[0] - cx)
        while a1 <= a0:
            a1 += 2.0 * math.pi
        return a0, a1

    def sample(self, n: int) -> np.ndarray:
        """n points from start (included) to end (excluded)."""
        a0, a1 = self.angles()
        t = a0 + (a1 - a0) * np.arange(n) / n
        cx, cy = self.centre
        return np.column_stack([cx + self.radius * np.cos(t), cy + self.radius * np.sin(t)])


def _unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


@dataclass(frozen=True)
class Circle:
    """Circular outline of radius ``radius`` centred at ``centre``."""

    radius: float
    centre: tuple[float, float] = (0.0, 0.0)

    @property
    def y_s(self) -> float:
        """Zone reference height (the centre)."""
        return self.centre[1]

    def offset(self, t: float) -> "Circle":
        if not 0.0 < t < self.radius:
            raise ValueError(f"lining thickness {t} must lie in (0, {self.radius})")
        return Circle(self.radius - t, self.centre)

    def arcs(self) -> list[Arc]:
        cx, cy = self.centre
        r = self.radius
        pts = [(cx + r, cy), (cx, cy + r), (cx - r, cy), (cx, cy - r)]
        return [Arc(self.centre, r, pts[i], pts[(i + 1) % 4]) for i in range(4)]

    def contains(self, x, y, tol: float = 0.0):
        """True where (x, y) lies inside or on the outline (within tol)."""
        cx, cy = self.centre
        return np.hypot(np.asarray(x) - cx, np.asarray(y) - cy) <= self.radius + tol

    def outward_normal(self, x, y):
        """Unit normal of the circle pointing away from the centre."""
        cx, cy = self.centre
        dx, dy = np.asarray(x) - cx, np.asarray(y) - cy
        rr = np.hypot(dx, dy)
        return dx / rr, dy / rr


@dataclass(frozen=True)
class Horseshoe:
    """Three-centred horseshoe of cases.md, centred on the origin.

    ``span`` B, ``height`` H. Crown: radius r = B/2 about (0, y_s),
    y_s = H/2 - r. Side walls: radius R_s = 3 r (a different factor may be
    given as ``side_factor``), the right wall centred at (-(R_s - r), y_s).
    Invert: radius R_i about (0, y_s - D + R_i), D = H - r, tangent to both
    walls.  ``shrink`` is the lining thickness already removed from every
    radius (0 for the excavation outline).
    """

    span: float
    height: float
    shrink: float = 0.0
    side_factor: float = 3.0

    def __post_init__(self):
        r, D, Rs = self.r0, self.D, self.Rs0
        if not (self.span > 0 and self.height > 0):
            raise ValueError("span and height must be positive")
        if not (r <= D < Rs) or not self.Ri0 > 0:
            raise ValueError(
                f"no three-centred horseshoe for span {self.span:g} and height {self.height:g}: "
                f"need span/2 <= height - span/2 < R_s and a positive invert radius "
                f"(got r={r:g}, D={D:g}, R_s={Rs:g})")
        if not 0.0 <= self.shrink < min(r, self.Ri0):
            raise ValueError(
                f"lining thickness {self.shrink:g} must be below the crown radius {r:g} "
                f"and the invert radius {self.Ri0:g}")

    # --- the excavation (unshrunk) dimensions -------------------------------
    @property
    def r0(self) -> float:
        return 0.5 * self.span

    @property
    def Rs0(self) -> float:
        return self.side_factor * self.r0

    @property
    def D(self) -> float:
        return self.height - self.r0

    @property
    def Ri0(self) -> float:
        r, D, Rs = self.r0, self.D, self.Rs0
        return ((Rs - r) ** 2 + D**2 - Rs**2) / (2.0 * (D - Rs))

    @property
    def y_s(self) -> float:
        return 0.5 * self.height - self.r0

    # --- centres (common to excavation and inner outline) ------------------
    @property
    def crown_centre(self) -> tuple[float, float]:
        return (0.0, self.y_s)

    @property
    def right_wall_centre(self) -> tuple[float, float]:
        return (-(self.Rs0 - self.r0), self.y_s)

    @property
    def left_wall_centre(self) -> tuple[float, float]:
        return (self.Rs0 - self.r0, self.y_s)

    @property
    def invert_centre(self) -> tuple[float, float]:
        return (0.0, self.y_s - self.D + self.Ri0)

    # --- radii of this outline ----------------------------------------------
    @property
    def r(self) -> float:
        return self.r0 - self.shrink

    @property
    def Rs(self) -> float:
        return self.Rs0 - self.shrink

    @property
    def Ri(self) -> float:
        return self.Ri0 - self.shrink

    def offset(self, t: float) -> "Horseshoe":
        """Inner outline of a lining of thickness t."""
        return Horseshoe(self.span, self.height, self.shrink + t, self.side_factor)

    # --- key points ----------------------------------------------------------
    def tangent_points(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """(right, left) wall/invert tangent points."""
        ci = np.array(self.invert_centre)
        cr = np.array(self.right_wall_centre)
        cl = np.array(self.left_wall_centre)
        tr = cr + self.Rs * _unit(ci - cr)
        tl = cl + self.Rs * _unit(ci - cl)
        return (float(tr[0]), float(tr[1])), (float(tl[0]), float(tl[1]))

    def arcs(self) -> list[Arc]:
        """CCW chain: right wall, crown (2 quarters), left wall, invert (2 halves)."""
        ys, r = self.y_s, self.r
        tr, tl = self.tangent_points()
        spr, top, spl = (r, ys), (0.0, ys + r), (-r, ys)
        ci = self.invert_centre
        bottom = (0.0, ci[1] - self.Ri)
        return [
            Arc(self.right_wall_centre, self.Rs, tr, spr),
            Arc(self.crown_centre, r, spr, top),
            Arc(self.crown_centre, r, top, spl),
            Arc(self.left_wall_centre, self.Rs, spl, tl),
            Arc(ci, self.Ri, tl, bottom),
            Arc(ci, self.Ri, bottom, tr),
        ]

    def contains(self, x, y, tol: float = 0.0):
        """True where (x, y) lies inside or on the outline (within tol).

        Above the springline: the crown disc. Below it: inside both wall
        circles, except in the sector below the two rays from the invert
        centre through the tangent points, where the invert disc decides.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        ys = self.y_s
        cc, cr, cl, ci = (np.array(c) for c in (self.crown_centre, self.right_wall_centre,
                                                 self.left_wall_centre, self.invert_centre))
        in_crown = np.hypot(x - cc[0], y - cc[1]) <= self.r + tol
        in_walls = ((np.hypot(x - cr[0], y - cr[1]) <= self.Rs + tol)
                    & (np.hypot(x - cl[0], y - cl[1]) <= self.Rs + tol))
        in_invert = np.hypot(x - ci[0], y - ci[1]) <= self.Ri + tol
        # sector test: below both rays ci -> tangent points
        dr = _unit(ci - cr)  # direction of the ray towards the right tangent point
        dl = _unit(ci - cl)
        px, py = x - ci[0], y - ci[1]
        # below the right ray: p clockwise of dr; below the left ray: p anticlockwise of dl
        below_r = dr[0] * py - dr[1] * px <= 0.0
        below_l = dl[0] * py - dl[1] * px >= 0.0
        in_sector = below_r & below_l
        lower = np.where(in_sector, in_invert, in_walls)
        return np.where(y >= ys, in_crown, lower)


def polygon(outline, n_per_arc: int = 200) -> np.ndarray:
    """Dense CCW polygon through the outline (for tests and plotting)."""
    return np.vstack([a.sample(n_per_arc) for a in outline.arcs()])


def point_in_polygon(x, y, poly: np.ndarray):
    """Even-odd ray casting test (independent check of ``contains``)."""
    x = np.asarray(x, dtype=float)[..., None]
    y = np.asarray(y, dtype=float)[..., None]
    x0, y0 = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    crosses = ((y0 > y) != (y1 > y)) & (x < (x1 - x0) * (y - y0) / (y1 - y0 + 1e-300) + x0)
    return np.count_nonzero(crosses, axis=-1) % 2 == 1


def zone_angle_deg(x, y, y_s: float):
    """psi in degrees about (0, y_s), 0 straight up, positive towards +x."""
    return np.degrees(np.arctan2(np.asarray(x, dtype=float), np.asarray(y, dtype=float) - y_s))


def lining_zone_index(x, y, y_s: float):
    """Index into ZONES of the lining zone of each point."""
    a = np.abs(zone_angle_deg(x, y, y_s))
    return np.searchsorted(np.array(ZONE_LIMITS_DEG), a, side="right")


def lining_zone(x, y, y_s: float):
    """Zone name(s) of point(s), see module docstring."""
    idx = lining_zone_index(x, y, y_s)
    names = np.array(ZONES, dtype=object)[idx]
    return names if np.ndim(idx) else str(names)
