//! Signed-distance shapes for the particle domain search (paper §4.1) and the
//! three-centred horseshoe of cases.md 'Case `lined-tunnel`'.
//!
//! Conventions: points are `[x, y]` in metres; a signed distance is negative
//! inside a shape and positive outside; every distance here is the exact
//! Euclidean distance to the shape's boundary (a `Segment`'s is the unsigned
//! distance to the segment).

mod horseshoe;
mod segment;
mod shape;
mod zones;

pub use horseshoe::HorseshoeGeometry;
pub use segment::{distance_to_segment, segments_cross};
pub use shape::Shape;
pub use zones::LiningZone;

/// Euclidean distance between two points.
fn distance(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

/// `v` scaled to unit length.
fn normalised(v: [f64; 2]) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    [v[0] / n, v[1] / n]
}

/// Shared fixtures of the geometry tests.
#[cfg(test)]
mod testing {
    use super::Shape;
    pub use crate::test_support::Rng;

    pub const B: f64 = 6.1;
    pub const H: f64 = 7.8;

    pub fn horseshoe(inset: f64) -> Shape {
        Shape::Horseshoe { centre: [0.0, 0.0], span: B, height: H, inset }
    }

    pub fn all_shapes() -> Vec<Shape> {
        vec![
            Shape::Rectangle { centre: [0.5, -0.25], width: 2.0, height: 1.0 },
            Shape::Circle { centre: [1.0, 2.0], radius: 3.05 },
            Shape::Annulus { centre: [0.0, 0.0], inner_radius: 2.45, outer_radius: 3.05 },
            horseshoe(0.0),
            horseshoe(0.6),
            Shape::Horseshoe { centre: [1.5, -2.0], span: 5.0, height: 7.0, inset: 0.3 },
            Shape::HorseshoeLining { centre: [0.0, 0.0], span: B, height: H, thickness: 0.6 },
            Shape::Segment { a: [-0.1, 0.0], b: [0.1, 0.0] },
        ]
    }
}
