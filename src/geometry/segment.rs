//! Segment maths: crossing tests (cutting SPH interactions across a crack) and point-to-segment distances.

use super::distance;

/// Whether segment p→q crosses segment a→b (proper crossing or touching, collinear overlap included); used to cut SPH interactions across a crack.
/// Touching is decided to 1e-12 of the segments' lengths, not by the sign of rounding: a pair whose segment runs through
/// a crack's tip is cut whichever side of the model it is on, so mirror-image pairs are treated alike.
pub fn segments_cross(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    let scale = distance(p, q) + distance(a, b);
    let tolerance = 1e-12 * scale;
    let side = |u: [f64; 2], v: [f64; 2], c: [f64; 2]| {
        let o = orientation(u, v, c);
        if o.abs() <= tolerance * scale { 0.0 } else { o }
    };
    let (d1, d2, d3, d4) = (side(a, b, p), side(a, b, q), side(p, q, a), side(p, q, b));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && within_box(p, a, b, tolerance))
        || (d2 == 0.0 && within_box(q, a, b, tolerance))
        || (d3 == 0.0 && within_box(a, p, q, tolerance))
        || (d4 == 0.0 && within_box(b, p, q, tolerance))
}

/// Euclidean distance from p to the segment a–b.
pub fn distance_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 { ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0) } else { 0.0 };
    ((ap[0] - t * ab[0]).powi(2) + (ap[1] - t * ab[1]).powi(2)).sqrt()
}

/// Distance from p to segment a→b and the unit gradient of that distance (the left normal of a→b for a point on the segment).
///
/// Not built on [`distance_to_segment`]: the two round differently (|cross|/len and `hypot` against the clamped
/// projection), so sharing one would move `Shape::Segment` distances or the model's and water's results by an ulp.
pub(super) fn segment_distance_and_normal(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let along = ap[0] * ab[0] + ap[1] * ab[1];
    if len2 > 0.0 && along >= 0.0 && along <= len2 {
        let len = len2.sqrt();
        let side = (ab[0] * ap[1] - ab[1] * ap[0]) / len;
        let left = [-ab[1] / len, ab[0] / len];
        let sign = if side < 0.0 { -1.0 } else { 1.0 };
        return (side.abs(), [sign * left[0], sign * left[1]]);
    }
    let end = if len2 > 0.0 && along > len2 { b } else { a };
    let d = distance(p, end);
    if d > 0.0 { (d, [(p[0] - end[0]) / d, (p[1] - end[1]) / d]) } else { (0.0, [1.0, 0.0]) }
}

/// Twice the signed area of triangle (a, b, c): positive when c is left of a→b.
fn orientation(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// For c collinear with a→b: whether c lies on the closed segment (to `tolerance`).
fn within_box(c: [f64; 2], a: [f64; 2], b: [f64; 2], tolerance: f64) -> bool {
    (0..2).all(|k| c[k] >= a[k].min(b[k]) - tolerance && c[k] <= a[k].max(b[k]) + tolerance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::testing::Rng;

    #[test]
    fn segments_cross_cases() {
        let (a, b) = ([-0.1, 0.0], [0.1, 0.0]);
        assert!(segments_cross([0.0, -1.0], [0.0, 1.0], a, b));
        assert!(segments_cross([0.05, 1.0], [0.0, -1.0], a, b));
        assert!(!segments_cross([0.2, -1.0], [0.2, 1.0], a, b));
        assert!(!segments_cross([0.0, 0.1], [0.0, 1.0], a, b));
        assert!(!segments_cross([-1.0, 0.1], [1.0, 0.1], a, b));
        // Touching: an end on the crack, the crack tip on the segment, collinear overlap.
        assert!(segments_cross([0.0, 0.0], [0.0, 1.0], a, b));
        assert!(segments_cross([0.1, -1.0], [0.1, 1.0], a, b));
        assert!(segments_cross([0.05, 0.0], [0.5, 0.0], a, b));
        assert!(!segments_cross([0.15, 0.0], [0.5, 0.0], a, b));
        // Symmetric in its two segments and in their directions.
        let mut rng = Rng(9);
        for _ in 0..1000 {
            let pts: Vec<_> = (0..4).map(|_| rng.point_in([-1.0, -1.0], [1.0, 1.0])).collect();
            let x = segments_cross(pts[0], pts[1], pts[2], pts[3]);
            assert_eq!(x, segments_cross(pts[2], pts[3], pts[0], pts[1]));
            assert_eq!(x, segments_cross(pts[1], pts[0], pts[3], pts[2]));
        }
    }

    #[test]
    fn a_pair_through_a_crack_tip_is_cut_on_both_sides() {
        // the crack block's tips at dx = 0.005 m: the lattice coordinates of the two sides round
        // differently, and the sign of the rounding decided which diagonal pair was cut
        let (a, b) = ([-0.1, 0.0], [0.1, 0.0]);
        let (up, down) = (0.0025000000000000577, -0.0025000000000000022);
        assert!(segments_cross([0.09750000000000003, up], [0.10250000000000004, down], a, b));
        assert!(segments_cross([-0.09749999999999998, up], [-0.10249999999999998, down], a, b));
        assert!(segments_cross([0.09750000000000003, down], [0.10250000000000004, up], a, b));
        // a pair beside the tip is not
        assert!(!segments_cross([0.1025, up], [0.1075, down], a, b));
    }

    #[test]
    fn both_segment_distances_agree_to_rounding() {
        let mut rng = Rng(17);
        for _ in 0..1000 {
            let pts: Vec<_> = (0..3).map(|_| rng.point_in([-1.0, -1.0], [1.0, 1.0])).collect();
            let (d, n) = segment_distance_and_normal(pts[0], pts[1], pts[2]);
            assert!((d - distance_to_segment(pts[0], pts[1], pts[2])).abs() <= 1e-14, "{pts:?}");
            assert!((n[0].hypot(n[1]) - 1.0).abs() < 1e-12);
        }
    }
}
