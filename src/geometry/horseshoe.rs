//! The three-centred horseshoe outline of cases.md 'Case `lined-tunnel`' ([`HorseshoeGeometry`]) and its four arcs.

use std::f64::consts::PI;

use super::distance;
use super::shape::check_positive;

/// Derived dimensions of the three-centred horseshoe of cases.md 'Case `lined-tunnel`' for one outline (the excavation for `inset = 0`, the lining's inner outline for `inset = t`). The centres do not depend on the inset; the three radii are the nominal ones less `inset`. Valid for span B > 0, B ≤ H < B(1+√5)/2 and 0 ≤ inset < R_i (see `Shape::validate`); outside that the fields are meaningless.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HorseshoeGeometry {
    /// Section centre (crown top at centre.y + H/2, invert bottom at centre.y − H/2 for inset 0).
    pub centre: [f64; 2],
    /// Span B of the excavation (m).
    pub span: f64,
    /// Height H of the excavation (m).
    pub height: f64,
    /// Inset t of this outline from the excavation outline (m).
    pub inset: f64,
    /// Crown radius of this outline, r − t with r = B/2.
    pub crown_radius: f64,
    /// Side-wall radius of this outline, R_s − t with R_s = 3r.
    pub side_radius: f64,
    /// Invert radius of this outline, R_i − t with R_i = ((R_s − r)² + D² − R_s²)/(2(D − R_s)), D = H − r.
    pub invert_radius: f64,
    /// Springline height y_s = centre.y + H/2 − r.
    pub springline_y: f64,
    /// Crown centre (centre.x, y_s).
    pub crown_centre: [f64; 2],
    /// Centre of the right side-wall arc, (centre.x − (R_s − r), y_s).
    pub right_side_centre: [f64; 2],
    /// Centre of the left side-wall arc, (centre.x + (R_s − r), y_s).
    pub left_side_centre: [f64; 2],
    /// Invert centre (centre.x, y_s − D + R_i).
    pub invert_centre: [f64; 2],
    /// Where the right side-wall arc meets the invert (on the line from the right side centre through the invert centre).
    pub right_junction: [f64; 2],
    /// Where the left side-wall arc meets the invert.
    pub left_junction: [f64; 2],
}

impl HorseshoeGeometry {
    /// Derives the outline of span `span`, height `height` centred at `centre`, inset by `inset`; cases.md 'Case `lined-tunnel`'.
    pub fn new(centre: [f64; 2], span: f64, height: f64, inset: f64) -> Self {
        let r = 0.5 * span;
        let side = 3.0 * r;
        let d = height - r;
        let invert = nominal_invert_radius(span, height);
        let springline_y = centre[1] + 0.5 * height - r;
        let crown_centre = [centre[0], springline_y];
        let right_side_centre = [centre[0] - (side - r), springline_y];
        let left_side_centre = [centre[0] + (side - r), springline_y];
        let invert_centre = [centre[0], springline_y - d + invert];
        let ux = (side - r) / (side - invert);
        let uy = (invert - d) / (side - invert);
        let side_radius = side - inset;
        let right_junction = [right_side_centre[0] + side_radius * ux, right_side_centre[1] + side_radius * uy];
        let left_junction = [left_side_centre[0] - side_radius * ux, left_side_centre[1] + side_radius * uy];
        HorseshoeGeometry {
            centre,
            span,
            height,
            inset,
            crown_radius: r - inset,
            side_radius,
            invert_radius: invert - inset,
            springline_y,
            crown_centre,
            right_side_centre,
            left_side_centre,
            invert_centre,
            right_junction,
            left_junction,
        }
    }

    /// The springline centre (centre.x, y_s), the origin of the zone angle ψ; cases.md.
    pub fn springline(&self) -> [f64; 2] {
        self.crown_centre
    }

    /// Exact signed distance to this outline (negative inside): distance to the nearest of the four arcs, sign from an exact inside test.
    pub fn signed_distance(&self, p: [f64; 2]) -> f64 {
        let d = self.arcs().iter().map(|arc| arc.distance(p)).fold(f64::INFINITY, f64::min);
        if self.contains(p) { -d } else { d }
    }

    /// Whether `p` is strictly inside the outline: crown half-disc above the springline, the two side discs' intersection down to the junctions, the invert disc below them.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        if p[1] >= self.springline_y {
            distance(p, self.crown_centre) < self.crown_radius
        } else if p[1] >= self.right_junction[1] {
            distance(p, self.right_side_centre) < self.side_radius
                && distance(p, self.left_side_centre) < self.side_radius
        } else {
            distance(p, self.invert_centre) < self.invert_radius
        }
    }

    /// Unit gradient of `signed_distance` (analytic; the outward normal of the nearest arc at its nearest point).
    pub fn outward_normal(&self, p: [f64; 2]) -> [f64; 2] {
        let arcs = self.arcs();
        let nearest = arcs.iter().min_by(|a, b| a.distance(p).total_cmp(&b.distance(p))).expect("four arcs");
        match nearest.nearest_endpoint(p) {
            None => {
                let rho = distance(p, nearest.centre);
                if rho > 0.0 {
                    [(p[0] - nearest.centre[0]) / rho, (p[1] - nearest.centre[1]) / rho]
                } else {
                    nearest.normal_at(nearest.start)
                }
            }
            Some(angle) => {
                let q = nearest.point_at(angle);
                let d = distance(p, q);
                if d == 0.0 {
                    nearest.normal_at(angle)
                } else {
                    let s = if self.contains(p) { -1.0 } else { 1.0 };
                    [s * (p[0] - q[0]) / d, s * (p[1] - q[1]) / d]
                }
            }
        }
    }

    /// Tight bounding box: half-width = crown radius (widest at the springline), from the invert bottom to the crown top.
    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        (
            [self.centre[0] - self.crown_radius, self.invert_centre[1] - self.invert_radius],
            [self.centre[0] + self.crown_radius, self.springline_y + self.crown_radius],
        )
    }

    /// Exact enclosed area (Green's theorem over the four arcs).
    pub fn area(&self) -> f64 {
        self.arcs().iter().map(Arc::green_area).sum()
    }

    /// Exact length of the outline (sum of radius × swept angle).
    pub fn perimeter(&self) -> f64 {
        self.arcs().iter().map(|arc| arc.radius * arc.sweep).sum()
    }

    /// The point at arc length `s` counter-clockwise from the crown top (periodic in the
    /// perimeter): points at s and perimeter − s are mirror images about the section's axis.
    pub fn point_at_length(&self, s: f64) -> [f64; 2] {
        let arcs = self.arcs();
        let mut t = (s + 0.5 * PI * self.crown_radius).rem_euclid(self.perimeter());
        for arc in &arcs {
            let length = arc.radius * arc.sweep;
            if t <= length {
                return arc.point_at(arc.start + t / arc.radius);
            }
            t -= length;
        }
        let last = arcs[3];
        last.point_at(last.start + last.sweep)
    }

    /// The four arcs, each counter-clockwise, in counter-clockwise order: crown, left wall, invert, right wall.
    fn arcs(&self) -> [Arc; 4] {
        let u =
            [self.right_junction[0] - self.right_side_centre[0], self.right_junction[1] - self.right_side_centre[1]];
        let junction_angle = u[1].atan2(u[0]);
        [
            Arc { centre: self.crown_centre, radius: self.crown_radius, start: 0.0, sweep: PI },
            Arc { centre: self.left_side_centre, radius: self.side_radius, start: PI, sweep: -junction_angle },
            Arc {
                centre: self.invert_centre,
                radius: self.invert_radius,
                start: -PI - junction_angle,
                sweep: PI + 2.0 * junction_angle,
            },
            Arc {
                centre: self.right_side_centre,
                radius: self.side_radius,
                start: junction_angle,
                sweep: -junction_angle,
            },
        ]
    }
}

/// A circular arc swept counter-clockwise from angle `start` by `sweep` ∈ [0, 2π].
#[derive(Debug, Clone, Copy)]
struct Arc {
    centre: [f64; 2],
    radius: f64,
    start: f64,
    sweep: f64,
}

impl Arc {
    fn point_at(&self, angle: f64) -> [f64; 2] {
        [self.centre[0] + self.radius * angle.cos(), self.centre[1] + self.radius * angle.sin()]
    }

    fn normal_at(&self, angle: f64) -> [f64; 2] {
        [angle.cos(), angle.sin()]
    }

    /// `None` when the direction of p from the centre lies within the arc (the nearest point is interior), else the angle of the nearer endpoint.
    fn nearest_endpoint(&self, p: [f64; 2]) -> Option<f64> {
        let angle = (p[1] - self.centre[1]).atan2(p[0] - self.centre[0]);
        if (angle - self.start).rem_euclid(2.0 * PI) <= self.sweep {
            return None;
        }
        let end = self.start + self.sweep;
        if distance(p, self.point_at(self.start)) <= distance(p, self.point_at(end)) {
            Some(self.start)
        } else {
            Some(end)
        }
    }

    fn distance(&self, p: [f64; 2]) -> f64 {
        match self.nearest_endpoint(p) {
            None => (distance(p, self.centre) - self.radius).abs(),
            Some(angle) => distance(p, self.point_at(angle)),
        }
    }

    /// ½∮(x dy − y dx) along the arc.
    fn green_area(&self) -> f64 {
        let (a0, a1) = (self.start, self.start + self.sweep);
        0.5 * (self.radius * self.radius * self.sweep + self.radius * self.centre[0] * (a1.sin() - a0.sin())
            - self.radius * self.centre[1] * (a1.cos() - a0.cos()))
    }
}

/// Nominal invert radius R_i = ((R_s − r)² + D² − R_s²)/(2(D − R_s)) with r = B/2, R_s = 3r, D = H − r; cases.md (simplifies to (D² − 5r²)/(2(D − 3r))).
fn nominal_invert_radius(span: f64, height: f64) -> f64 {
    let r = 0.5 * span;
    let side = 3.0 * r;
    let d = height - r;
    ((side - r).powi(2) + d * d - side * side) / (2.0 * (d - side))
}

pub(super) fn check_horseshoe_section(span: f64, height: f64) -> Result<(), String> {
    check_positive("span", span)?;
    check_positive("height", height)?;
    if height < span {
        return Err(format!(
            "height = {height} must be at least span = {span} (a semicircular crown of radius B/2 over tangent side walls needs H ≥ B)"
        ));
    }
    let limit = 0.5 * span * (1.0 + 5f64.sqrt());
    if height >= limit {
        return Err(format!(
            "height = {height} must be less than span·(1+√5)/2 = {limit:.4} (beyond it the invert radius is not positive)"
        ));
    }
    Ok(())
}

pub(super) fn check_below_invert_radius(field: &str, value: f64, span: f64, height: f64) -> Result<(), String> {
    let invert = nominal_invert_radius(span, height);
    if value >= invert {
        return Err(format!(
            "{field} = {value} must be less than the opening's smallest radius of curvature, the invert radius R_i = {invert:.4} (span = {span}, height = {height})"
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::normalised;
    use crate::geometry::testing::{B, H, Rng, horseshoe};
    use approx::assert_relative_eq;

    /// Unsigned distance to a densely sampled boundary curve (an upper bound on the true distance, tight to ~1e-9 m).
    fn sampled_distance(g: &HorseshoeGeometry, p: [f64; 2]) -> f64 {
        let mut best = f64::INFINITY;
        for arc in g.arcs() {
            let n = 20_000;
            for k in 0..=n {
                let q = arc.point_at(arc.start + arc.sweep * k as f64 / n as f64);
                best = best.min(distance(p, q));
            }
        }
        best
    }

    #[test]
    fn points_at_arc_length_start_at_the_crown_top_and_are_mirror_symmetric() {
        for inset in [-0.9, 0.0, 0.6] {
            let g = HorseshoeGeometry::new([0.0, 0.0], B, H, inset);
            let top = g.point_at_length(0.0);
            assert_relative_eq!(top[0], 0.0, epsilon = 1e-12);
            assert_relative_eq!(top[1], 0.5 * H - inset, epsilon = 1e-12);
            let perimeter = g.perimeter();
            for k in 1..50 {
                let s = perimeter * k as f64 / 50.0;
                let (p, q) = (g.point_at_length(s), g.point_at_length(perimeter - s));
                assert!(g.signed_distance(p).abs() < 1e-9, "inset {inset}, s {s}: off the outline");
                assert_relative_eq!(p[0], -q[0], epsilon = 1e-9);
                assert_relative_eq!(p[1], q[1], epsilon = 1e-9);
            }
        }
    }

    #[test]
    fn invert_radius_and_dimensions_match_cases_md() {
        let g = HorseshoeGeometry::new([0.0, 0.0], B, H, 0.0);
        assert_relative_eq!(g.invert_radius, 2.7216, epsilon = 5e-5);
        assert_relative_eq!(g.crown_radius, 3.05);
        assert_relative_eq!(g.side_radius, 9.15);
        assert_relative_eq!(g.springline_y, 0.85);
        assert_relative_eq!(g.springline()[1], 0.85, epsilon = 1e-15);
        assert_relative_eq!(g.right_side_centre[0], -6.1);
        assert_relative_eq!(g.left_side_centre[0], 6.1);
        assert_relative_eq!(g.invert_centre[1] - g.invert_radius, -3.9, epsilon = 1e-12);
        let (lo, hi) = g.bounding_box();
        for (got, want) in [(lo[0], -3.05), (lo[1], -3.9), (hi[0], 3.05), (hi[1], 3.9)] {
            assert_relative_eq!(got, want, epsilon = 1e-12);
        }
        let inset = HorseshoeGeometry::new([0.0, 0.0], B, H, 0.6);
        let (lo, hi) = inset.bounding_box();
        assert_relative_eq!(lo[0], -2.45, epsilon = 1e-12);
        assert_relative_eq!(lo[1], -3.3, epsilon = 1e-12);
        assert_relative_eq!(hi[0], 2.45, epsilon = 1e-12);
        assert_relative_eq!(hi[1], 3.3, epsilon = 1e-12);
        assert_eq!(inset.invert_centre, g.invert_centre);
        assert_eq!(inset.right_side_centre, g.right_side_centre);
    }

    #[test]
    fn junctions_lie_on_both_arcs_and_are_tangent() {
        for inset in [0.0, 0.6, 1.0] {
            let g = HorseshoeGeometry::new([0.3, -0.7], B, H, inset);
            for (j, c) in [(g.right_junction, g.right_side_centre), (g.left_junction, g.left_side_centre)] {
                assert_relative_eq!(distance(j, c), g.side_radius, epsilon = 1e-12);
                assert_relative_eq!(distance(j, g.invert_centre), g.invert_radius, epsilon = 1e-12);
                let n_side = normalised([j[0] - c[0], j[1] - c[1]]);
                let n_inv = normalised([j[0] - g.invert_centre[0], j[1] - g.invert_centre[1]]);
                assert_relative_eq!(n_side[0], n_inv[0], epsilon = 1e-12);
                assert_relative_eq!(n_side[1], n_inv[1], epsilon = 1e-12);
                assert!(j[1] < g.springline_y);
            }
            assert_relative_eq!(g.right_junction[1], g.left_junction[1], epsilon = 1e-12);
            assert_relative_eq!(g.right_junction[0] - g.centre[0], g.centre[0] - g.left_junction[0], epsilon = 1e-12);
        }
    }

    #[test]
    fn known_boundary_points_have_zero_distance() {
        let s = horseshoe(0.0);
        let g = HorseshoeGeometry::new([0.0, 0.0], B, H, 0.0);
        for p in [[0.0, 3.9], [0.0, -3.9], [3.05, 0.85], [-3.05, 0.85], g.right_junction, g.left_junction] {
            assert!(s.signed_distance(p).abs() < 1e-12, "{p:?}: {}", s.signed_distance(p));
        }
        assert_relative_eq!(s.signed_distance([0.0, 0.85]), -3.05, epsilon = 1e-12);
        assert_relative_eq!(s.signed_distance([0.0, 5.0]), 1.1, epsilon = 1e-12);
        assert_relative_eq!(s.signed_distance([0.0, -4.0]), 0.1, epsilon = 1e-12);
        assert_relative_eq!(s.signed_distance([4.0, 0.85]), 0.95, epsilon = 1e-12);
        assert!(s.contains([0.0, 0.0]));
        assert!(!s.contains([3.1, 0.0]));
        let n = s.outward_normal([0.0, 3.9]);
        assert_relative_eq!(n[0], 0.0, epsilon = 1e-12);
        assert_relative_eq!(n[1], 1.0, epsilon = 1e-12);
        let n = s.outward_normal([0.0, -3.9]);
        assert_relative_eq!(n[1], -1.0, epsilon = 1e-12);
        let n = s.outward_normal([3.05, 0.85]);
        assert_relative_eq!(n[0], 1.0, epsilon = 1e-12);
    }

    #[test]
    fn horseshoe_distance_is_exact_against_a_sampled_boundary() {
        let mut rng = Rng(7);
        for inset in [0.0, 0.6] {
            let g = HorseshoeGeometry::new([0.0, 0.0], B, H, inset);
            for _ in 0..200 {
                let p = rng.point_in([-6.0, -7.0], [6.0, 7.0]);
                let exact = g.signed_distance(p).abs();
                let sampled = sampled_distance(&g, p);
                assert!(exact <= sampled + 1e-12, "{p:?}: {exact} > {sampled}");
                assert!(sampled * sampled - exact * exact < 1e-6, "{p:?}: {exact} vs {sampled}");
            }
        }
    }

    #[test]
    fn sdf_and_normal_are_continuous_across_the_junctions() {
        for inset in [0.0, 0.6] {
            let g = HorseshoeGeometry::new([0.0, 0.0], B, H, inset);
            let s = horseshoe(inset);
            let arcs = g.arcs();
            // Every arc end meets the next arc's start with the same point and normal.
            for k in 0..4 {
                let a = arcs[k];
                let b = arcs[(k + 1) % 4];
                let pa = a.point_at(a.start + a.sweep);
                let pb = b.point_at(b.start);
                assert!(distance(pa, pb) < 1e-12, "arc {k}: {pa:?} vs {pb:?}");
                let na = a.normal_at(a.start + a.sweep);
                let nb = b.normal_at(b.start);
                assert!(distance(na, nb) < 1e-12, "arc {k}: normals {na:?} vs {nb:?}");
            }
            // Across each junction, along lines offset inside and outside, SDF and normal vary continuously.
            for j in [g.right_junction, g.left_junction, [g.crown_radius, 0.85], [-g.crown_radius, 0.85]] {
                let n = s.outward_normal(j);
                let t = [-n[1], n[0]];
                for offset in [-0.3, -0.01, 0.0, 0.01, 0.3] {
                    let base = [j[0] + offset * n[0], j[1] + offset * n[1]];
                    let at = |e: f64| [base[0] + e * t[0], base[1] + e * t[1]];
                    let eps = 1e-7;
                    let (d_minus, d_plus) = (s.signed_distance(at(-eps)), s.signed_distance(at(eps)));
                    assert!((d_minus - d_plus).abs() < 3e-7, "jump at {j:?} offset {offset}");
                    assert_relative_eq!(s.signed_distance(base), offset, epsilon = 1e-12);
                    let (n_minus, n_plus) = (s.outward_normal(at(-eps)), s.outward_normal(at(eps)));
                    assert!(distance(n_minus, n_plus) < 1e-6, "normal jump at {j:?} offset {offset}");
                    assert!(distance(n_minus, n) < 1e-6);
                }
            }
        }
    }

    #[test]
    fn points_just_off_the_outline_are_classified_by_side() {
        for inset in [0.0, 0.6] {
            let g = HorseshoeGeometry::new([0.0, 0.0], B, H, inset);
            for arc in g.arcs() {
                for k in 0..=400 {
                    let angle = arc.start + arc.sweep * k as f64 / 400.0;
                    let q = arc.point_at(angle);
                    let n = arc.normal_at(angle);
                    let off = 1e-9;
                    assert!(g.contains([q[0] - off * n[0], q[1] - off * n[1]]), "inside at {q:?}");
                    assert!(!g.contains([q[0] + off * n[0], q[1] + off * n[1]]), "outside at {q:?}");
                    assert!(g.signed_distance(q).abs() < 1e-12);
                }
            }
        }
    }

    #[test]
    fn inset_outline_lies_exactly_t_inside() {
        let outer = horseshoe(0.0);
        for t in [0.4, 0.6, 0.8, 1.0] {
            let g = HorseshoeGeometry::new([0.0, 0.0], B, H, t);
            for arc in g.arcs() {
                for k in 0..=50 {
                    let q = arc.point_at(arc.start + arc.sweep * k as f64 / 50.0);
                    assert_relative_eq!(outer.signed_distance(q), -t, epsilon = 1e-12);
                }
            }
        }
    }

    #[test]
    fn area_by_lattice_counting_matches_the_exact_area() {
        let g = HorseshoeGeometry::new([0.0, 0.0], B, H, 0.0);
        let exact = g.area();
        let h = 0.005;
        let (lo, hi) = g.bounding_box();
        let nx = ((hi[0] - lo[0]) / h).ceil() as usize + 2;
        let ny = ((hi[1] - lo[1]) / h).ceil() as usize + 2;
        let mut count = 0usize;
        for i in 0..nx {
            for j in 0..ny {
                let p = [lo[0] - h + (i as f64 + 0.5) * h, lo[1] - h + (j as f64 + 0.5) * h];
                if g.contains(p) {
                    count += 1;
                }
            }
        }
        let counted = count as f64 * h * h;
        assert_relative_eq!(counted, exact, max_relative = 1e-4);
        // Half-disc above the springline plus the part below it: a sanity bound.
        assert!(exact > 0.5 * PI * 3.05 * 3.05 + 2.0 * 2.5 * 4.75 * 0.9);
        assert!(exact < B * H);
    }

    #[test]
    fn area_formula_reduces_to_a_circle_and_obeys_steiner() {
        let circle = HorseshoeGeometry::new([0.4, -1.0], 4.0, 4.0, 0.0);
        assert_relative_eq!(circle.area(), PI * 4.0, max_relative = 1e-12);
        assert_relative_eq!(circle.perimeter(), 2.0 * PI * 2.0, max_relative = 1e-12);
        let outer = HorseshoeGeometry::new([0.0, 0.0], B, H, 0.0);
        for t in [0.4, 0.6, 1.0] {
            let inner = HorseshoeGeometry::new([0.0, 0.0], B, H, t);
            assert_relative_eq!(outer.area() - inner.area(), outer.perimeter() * t - PI * t * t, max_relative = 1e-12);
        }
    }
}
