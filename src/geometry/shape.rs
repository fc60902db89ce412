//! The scene-file [`Shape`]s: exact signed distances, outward normals, bounding boxes and parameter checks.

use super::horseshoe::{HorseshoeGeometry, check_below_invert_radius, check_horseshoe_section};
use super::segment::segment_distance_and_normal;
use super::{distance, normalised};

/// A 2D region (or a crack segment) described by its signed distance; scene-file shapes, cases.md.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(tag = "shape", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Shape {
    /// Axis-aligned rectangle of `width` × `height` centred at `centre`.
    Rectangle { centre: [f64; 2], width: f64, height: f64 },
    /// Disc of `radius` centred at `centre`.
    Circle { centre: [f64; 2], radius: f64 },
    /// Ring `inner_radius < |p − centre| < outer_radius`.
    Annulus { centre: [f64; 2], inner_radius: f64, outer_radius: f64 },
    /// The three-centred horseshoe excavation outline of cases.md (span B, height H), section centred at `centre` (crown top at centre.y + H/2), optionally inset by `inset` (every radius reduced by inset: the lining's inner outline).
    Horseshoe {
        centre: [f64; 2],
        span: f64,
        height: f64,
        #[serde(default)]
        inset: f64,
    },
    /// Band between the horseshoe outline and its inset by `thickness` (the lining).
    HorseshoeLining { centre: [f64; 2], span: f64, height: f64, thickness: f64 },
    /// Line segment (a crack): contains no area; used for visibility.
    Segment { a: [f64; 2], b: [f64; 2] },
}

impl Shape {
    /// Signed distance to the boundary, negative inside; exact for every variant (a `Segment` gives its unsigned distance, never negative).
    pub fn signed_distance(&self, p: [f64; 2]) -> f64 {
        match *self {
            Shape::Rectangle { centre, width, height } => {
                let qx = (p[0] - centre[0]).abs() - 0.5 * width;
                let qy = (p[1] - centre[1]).abs() - 0.5 * height;
                qx.max(0.0).hypot(qy.max(0.0)) + qx.max(qy).min(0.0)
            }
            Shape::Circle { centre, radius } => distance(p, centre) - radius,
            Shape::Annulus { centre, inner_radius, outer_radius } => {
                let rho = distance(p, centre);
                (rho - outer_radius).max(inner_radius - rho)
            }
            Shape::Horseshoe { centre, span, height, inset } => {
                HorseshoeGeometry::new(centre, span, height, inset).signed_distance(p)
            }
            Shape::HorseshoeLining { centre, span, height, thickness } => {
                let outer = HorseshoeGeometry::new(centre, span, height, 0.0);
                let inner = HorseshoeGeometry::new(centre, span, height, thickness);
                outer.signed_distance(p).max(-inner.signed_distance(p))
            }
            Shape::Segment { a, b } => segment_distance_and_normal(p, a, b).0,
        }
    }

    /// Whether `p` is strictly inside (`signed_distance < 0`); always false for a `Segment`.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        match self {
            Shape::Segment { .. } => false,
            _ => self.signed_distance(p) < 0.0,
        }
    }

    /// Unit gradient of the signed distance (analytic): the outward normal on the boundary. Where the gradient is undefined (a disc's centre, a point on a segment, the medial axis) one of the one-sided gradients is returned: `[1, 0]` at a disc's or ring's centre, the left normal of a→b on a segment.
    pub fn outward_normal(&self, p: [f64; 2]) -> [f64; 2] {
        match *self {
            Shape::Rectangle { centre, width, height } => {
                let dx = p[0] - centre[0];
                let dy = p[1] - centre[1];
                let qx = dx.abs() - 0.5 * width;
                let qy = dy.abs() - 0.5 * height;
                let sx = if dx < 0.0 { -1.0 } else { 1.0 };
                let sy = if dy < 0.0 { -1.0 } else { 1.0 };
                if qx > 0.0 || qy > 0.0 {
                    normalised([sx * qx.max(0.0), sy * qy.max(0.0)])
                } else if qx > qy {
                    [sx, 0.0]
                } else {
                    [0.0, sy]
                }
            }
            Shape::Circle { centre, .. } => radial_direction(p, centre),
            Shape::Annulus { centre, inner_radius, outer_radius } => {
                let e_r = radial_direction(p, centre);
                if distance(p, centre) >= 0.5 * (inner_radius + outer_radius) { e_r } else { [-e_r[0], -e_r[1]] }
            }
            Shape::Horseshoe { centre, span, height, inset } => {
                HorseshoeGeometry::new(centre, span, height, inset).outward_normal(p)
            }
            Shape::HorseshoeLining { centre, span, height, thickness } => {
                let outer = HorseshoeGeometry::new(centre, span, height, 0.0);
                let inner = HorseshoeGeometry::new(centre, span, height, thickness);
                if outer.signed_distance(p) >= -inner.signed_distance(p) {
                    outer.outward_normal(p)
                } else {
                    let n = inner.outward_normal(p);
                    [-n[0], -n[1]]
                }
            }
            Shape::Segment { a, b } => segment_distance_and_normal(p, a, b).1,
        }
    }

    /// Tight axis-aligned bounding box `(min, max)` of the shape.
    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        match *self {
            Shape::Rectangle { centre, width, height } => (
                [centre[0] - 0.5 * width, centre[1] - 0.5 * height],
                [centre[0] + 0.5 * width, centre[1] + 0.5 * height],
            ),
            Shape::Circle { centre, radius: r } | Shape::Annulus { centre, outer_radius: r, .. } => {
                ([centre[0] - r, centre[1] - r], [centre[0] + r, centre[1] + r])
            }
            Shape::Horseshoe { centre, span, height, inset } => {
                HorseshoeGeometry::new(centre, span, height, inset).bounding_box()
            }
            Shape::HorseshoeLining { centre, span, height, .. } => {
                HorseshoeGeometry::new(centre, span, height, 0.0).bounding_box()
            }
            Shape::Segment { a, b } => ([a[0].min(b[0]), a[1].min(b[1])], [a[0].max(b[0]), a[1].max(b[1])]),
        }
    }

    /// Checks the parameters; the error message names the offending field and its value.
    pub fn validate(&self) -> Result<(), String> {
        match *self {
            Shape::Rectangle { centre, width, height } => {
                check_point("centre", centre)?;
                check_positive("width", width)?;
                check_positive("height", height)
            }
            Shape::Circle { centre, radius } => {
                check_point("centre", centre)?;
                check_positive("radius", radius)
            }
            Shape::Annulus { centre, inner_radius, outer_radius } => {
                check_point("centre", centre)?;
                check_positive("inner_radius", inner_radius)?;
                check_positive("outer_radius", outer_radius)?;
                if inner_radius >= outer_radius {
                    return Err(format!(
                        "inner_radius = {inner_radius} must be less than outer_radius = {outer_radius}"
                    ));
                }
                Ok(())
            }
            Shape::Horseshoe { centre, span, height, inset } => {
                check_point("centre", centre)?;
                check_horseshoe_section(span, height)?;
                if inset.is_nan() || inset < 0.0 {
                    return Err(format!("inset = {inset} must be zero or positive"));
                }
                check_below_invert_radius("inset", inset, span, height)
            }
            Shape::HorseshoeLining { centre, span, height, thickness } => {
                check_point("centre", centre)?;
                check_horseshoe_section(span, height)?;
                check_positive("thickness", thickness)?;
                check_below_invert_radius("thickness", thickness, span, height)
            }
            Shape::Segment { a, b } => {
                check_point("a", a)?;
                check_point("b", b)?;
                if a == b {
                    return Err(format!("b = [{}, {}] must differ from a (a zero-length segment)", b[0], b[1]));
                }
                Ok(())
            }
        }
    }
}

pub(super) fn check_positive(field: &str, value: f64) -> Result<(), String> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(format!("{field} = {value} must be positive and finite"))
    }
}

fn check_point(field: &str, p: [f64; 2]) -> Result<(), String> {
    if p[0].is_finite() && p[1].is_finite() {
        Ok(())
    } else {
        Err(format!("{field} = [{}, {}] must be finite", p[0], p[1]))
    }
}

fn radial_direction(p: [f64; 2], centre: [f64; 2]) -> [f64; 2] {
    let rho = distance(p, centre);
    if rho > 0.0 { [(p[0] - centre[0]) / rho, (p[1] - centre[1]) / rho] } else { [1.0, 0.0] }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::testing::{B, H, Rng, all_shapes, horseshoe};
    use approx::assert_relative_eq;

    #[test]
    fn lining_is_the_band_between_the_outlines() {
        let lining = Shape::HorseshoeLining { centre: [0.0, 0.0], span: B, height: H, thickness: 0.6 };
        assert_relative_eq!(lining.signed_distance([0.0, 3.6]), -0.3, epsilon = 1e-12);
        assert_relative_eq!(lining.signed_distance([0.0, 0.85]), 2.45, epsilon = 1e-12);
        assert_relative_eq!(lining.signed_distance([0.0, 4.0]), 0.1, epsilon = 1e-12);
        assert!(lining.contains([2.75, 0.85]));
        assert!(!lining.contains([2.0, 0.85]));
        let n = lining.outward_normal([0.0, 3.35]);
        assert_relative_eq!(n[1], -1.0, epsilon = 1e-12);
        let n = lining.outward_normal([0.0, 3.85]);
        assert_relative_eq!(n[1], 1.0, epsilon = 1e-12);
    }

    #[test]
    fn every_sdf_is_lipschitz_one_and_normals_are_unit_gradients() {
        let mut rng = Rng(42);
        for shape in all_shapes() {
            let (lo, hi) = shape.bounding_box();
            let lo = [lo[0] - 1.0, lo[1] - 1.0];
            let hi = [hi[0] + 1.0, hi[1] + 1.0];
            for _ in 0..2000 {
                let p = rng.point_in(lo, hi);
                let q = rng.point_in(lo, hi);
                let (dp, dq) = (shape.signed_distance(p), shape.signed_distance(q));
                assert!((dp - dq).abs() <= distance(p, q) * (1.0 + 1e-12) + 1e-14, "{shape:?} {p:?} {q:?}");
                let n = shape.outward_normal(p);
                assert_relative_eq!(n[0].hypot(n[1]), 1.0, epsilon = 1e-12);
                let h = 1e-6;
                let g = [
                    (shape.signed_distance([p[0] + h, p[1]]) - shape.signed_distance([p[0] - h, p[1]])) / (2.0 * h),
                    (shape.signed_distance([p[0], p[1] + h]) - shape.signed_distance([p[0], p[1] - h])) / (2.0 * h),
                ];
                // Away from kinks of the distance (medial axis, segment), the central difference is the normal.
                if (g[0].hypot(g[1]) - 1.0).abs() < 1e-6 {
                    assert!(distance(g, n) < 1e-5, "{shape:?} at {p:?}: fd {g:?} vs {n:?}");
                }
                assert_eq!(shape.contains(p), dp < 0.0 && !matches!(shape, Shape::Segment { .. }));
            }
        }
    }

    #[test]
    fn bounding_boxes_enclose_and_touch() {
        let mut rng = Rng(3);
        for shape in all_shapes() {
            let (lo, hi) = shape.bounding_box();
            for _ in 0..2000 {
                let p = rng.point_in([lo[0] - 2.0, lo[1] - 2.0], [hi[0] + 2.0, hi[1] + 2.0]);
                if shape.contains(p) {
                    assert!(p[0] >= lo[0] && p[0] <= hi[0] && p[1] >= lo[1] && p[1] <= hi[1]);
                }
            }
        }
        for shape in [horseshoe(0.0), horseshoe(0.6)] {
            let (lo, hi) = shape.bounding_box();
            let g = match shape {
                Shape::Horseshoe { inset, .. } => HorseshoeGeometry::new([0.0, 0.0], B, H, inset),
                _ => unreachable!(),
            };
            for p in [[lo[0], g.springline_y], [hi[0], g.springline_y], [0.0, lo[1]], [0.0, hi[1]]] {
                assert!(shape.signed_distance(p).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn simple_shapes_have_exact_distances() {
        let rect = Shape::Rectangle { centre: [0.0, 0.0], width: 2.0, height: 1.0 };
        assert_relative_eq!(rect.signed_distance([0.0, 0.0]), -0.5);
        assert_relative_eq!(rect.signed_distance([2.0, 0.0]), 1.0);
        assert_relative_eq!(rect.signed_distance([4.0, 4.5]), 5.0);
        assert_eq!(rect.outward_normal([0.9, 0.1]), [1.0, 0.0]);
        assert_eq!(rect.outward_normal([0.1, -0.4]), [0.0, -1.0]);
        let ring = Shape::Annulus { centre: [0.0, 0.0], inner_radius: 2.0, outer_radius: 3.0 };
        assert_relative_eq!(ring.signed_distance([2.5, 0.0]), -0.5);
        assert_relative_eq!(ring.signed_distance([0.0, 0.5]), 1.5);
        assert_relative_eq!(ring.signed_distance([0.0, -4.0]), 1.0);
        assert_eq!(ring.outward_normal([2.2, 0.0]), [-1.0, 0.0]);
        assert_eq!(ring.outward_normal([0.0, 2.8]), [0.0, 1.0]);
        let seg = Shape::Segment { a: [-0.1, 0.0], b: [0.1, 0.0] };
        assert_relative_eq!(seg.signed_distance([0.0, 0.3]), 0.3);
        assert_relative_eq!(seg.signed_distance([0.4, 0.4]), 0.5);
        assert_eq!(seg.signed_distance([0.05, 0.0]), 0.0);
        assert!(!seg.contains([0.05, 0.0]));
        assert_eq!(seg.outward_normal([0.05, 0.0]), [0.0, 1.0]);
        assert_eq!(seg.outward_normal([0.05, -0.2]), [0.0, -1.0]);
    }

    #[test]
    fn toml_round_trip_of_every_variant() {
        for shape in all_shapes() {
            let text = toml::to_string(&shape).expect("serialise");
            let back: Shape = toml::from_str(&text).expect("parse back");
            assert_eq!(back, shape, "{text}");
        }
        let parsed: Shape = toml::from_str(
            "shape = \"horseshoe-lining\"\ncentre = [0.0, 0.0]\nspan = 6.1\nheight = 7.8\nthickness = 0.6\n",
        )
        .expect("parse lining");
        assert_eq!(parsed, Shape::HorseshoeLining { centre: [0.0, 0.0], span: 6.1, height: 7.8, thickness: 0.6 });
        let defaulted: Shape =
            toml::from_str("shape = \"horseshoe\"\ncentre = [0.0, 0.0]\nspan = 6.1\nheight = 7.8\n").expect("parse");
        assert_eq!(defaulted, horseshoe(0.0));
        let unknown = toml::from_str::<Shape>("shape = \"circle\"\ncentre = [0.0, 0.0]\nradius = 1.0\nradiu = 2.0\n");
        assert!(unknown.is_err());
        assert!(toml::from_str::<Shape>("shape = \"ellipse\"\ncentre = [0.0, 0.0]\n").is_err());
    }

    #[test]
    fn validation_names_the_field_and_value() {
        for shape in all_shapes() {
            assert_eq!(shape.validate(), Ok(()), "{shape:?}");
        }
        let err = |s: Shape| s.validate().expect_err("must be rejected");
        assert_eq!(err(Shape::Circle { centre: [0.0, 0.0], radius: -1.0 }), "radius = -1 must be positive and finite");
        assert!(err(Shape::Rectangle { centre: [0.0, 0.0], width: 0.0, height: 1.0 }).starts_with("width = 0 "));
        assert!(
            err(Shape::Rectangle { centre: [f64::NAN, 0.0], width: 1.0, height: 1.0 })
                .starts_with("centre = [NaN, 0] ")
        );
        assert_eq!(
            err(Shape::Annulus { centre: [0.0, 0.0], inner_radius: 3.0, outer_radius: 2.0 }),
            "inner_radius = 3 must be less than outer_radius = 2"
        );
        let thick = err(Shape::HorseshoeLining { centre: [0.0, 0.0], span: B, height: H, thickness: 4.0 });
        assert!(thick.starts_with("thickness = 4 must be less than the opening's smallest"), "{thick}");
        assert!(thick.contains("2.7216"), "{thick}");
        assert!(
            err(Shape::HorseshoeLining { centre: [0.0, 0.0], span: B, height: H, thickness: 0.0 })
                .starts_with("thickness = 0 ")
        );
        assert!(
            err(Shape::Horseshoe { centre: [0.0, 0.0], span: B, height: H, inset: -0.1 }).starts_with("inset = -0.1 ")
        );
        assert!(err(Shape::Horseshoe { centre: [0.0, 0.0], span: B, height: H, inset: 3.0 }).starts_with("inset = 3 "));
        assert!(
            err(Shape::Horseshoe { centre: [0.0, 0.0], span: B, height: 5.0, inset: 0.0 }).starts_with("height = 5 ")
        );
        assert!(
            err(Shape::Horseshoe { centre: [0.0, 0.0], span: B, height: 10.0, inset: 0.0 }).starts_with("height = 10 ")
        );
        assert!(
            err(Shape::Horseshoe { centre: [0.0, 0.0], span: -6.1, height: H, inset: 0.0 }).starts_with("span = -6.1 ")
        );
        assert!(err(Shape::Segment { a: [1.0, 1.0], b: [1.0, 1.0] }).starts_with("b = [1, 1] "));
    }
}
