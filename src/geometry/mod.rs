//! Signed-distance shapes for the particle domain search (paper §4.1) and the
//! three-centred horseshoe of cases.md 'Case `lined-tunnel`'.
//!
//! Conventions: points are `[x, y]` in metres; a signed distance is negative
//! inside a shape and positive outside; every distance here is the exact
//! Euclidean distance to the shape's boundary (a `Segment`'s is the unsigned
//! distance to the segment).

use std::f64::consts::PI;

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

/// Whether segment p→q crosses segment a→b (proper crossing or touching, collinear overlap included); used to cut SPH interactions across a crack.
pub fn segments_cross(p: [f64; 2], q: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    let d1 = orientation(a, b, p);
    let d2 = orientation(a, b, q);
    let d3 = orientation(p, q, a);
    let d4 = orientation(p, q, b);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && within_box(p, a, b))
        || (d2 == 0.0 && within_box(q, a, b))
        || (d3 == 0.0 && within_box(a, p, q))
        || (d4 == 0.0 && within_box(b, p, q))
}

/// Lining zone of cases.md 'Case `lined-tunnel`' by the angle ψ about the springline centre (0, y_s), measured from straight up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LiningZone {
    /// 拱顶, |ψ| < 30°.
    Vault,
    /// 30° ≤ |ψ| < 70°.
    Haunch,
    /// 拱脚, where the crown meets the walls, 70° ≤ |ψ| < 110°.
    ArchFoot,
    /// 110° ≤ |ψ| < 150°.
    Wall,
    /// |ψ| ≥ 150°.
    Invert,
}

impl LiningZone {
    /// All zones from crown to invert; cases.md 'Case `lined-tunnel`'.
    pub const ALL: [LiningZone; 5] =
        [LiningZone::Vault, LiningZone::Haunch, LiningZone::ArchFoot, LiningZone::Wall, LiningZone::Invert];

    /// Kebab-case name, the same as the serialised form: "vault", "haunch", "arch-foot", "wall", "invert".
    pub fn name(self) -> &'static str {
        match self {
            LiningZone::Vault => "vault",
            LiningZone::Haunch => "haunch",
            LiningZone::ArchFoot => "arch-foot",
            LiningZone::Wall => "wall",
            LiningZone::Invert => "invert",
        }
    }

    /// Zone of point `p` by |ψ| = angle of p − springline from straight up (intervals closed below, open above; `p` = springline gives `Vault`); cases.md.
    pub fn of_point(p: [f64; 2], springline: [f64; 2]) -> Self {
        let psi = (p[0] - springline[0]).atan2(p[1] - springline[1]).abs().to_degrees();
        if psi < 30.0 {
            LiningZone::Vault
        } else if psi < 70.0 {
            LiningZone::Haunch
        } else if psi < 110.0 {
            LiningZone::ArchFoot
        } else if psi < 150.0 {
            LiningZone::Wall
        } else {
            LiningZone::Invert
        }
    }
}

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

fn check_horseshoe_section(span: f64, height: f64) -> Result<(), String> {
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

fn check_below_invert_radius(field: &str, value: f64, span: f64, height: f64) -> Result<(), String> {
    let invert = nominal_invert_radius(span, height);
    if value >= invert {
        return Err(format!(
            "{field} = {value} must be less than the opening's smallest radius of curvature, the invert radius R_i = {invert:.4} (span = {span}, height = {height})"
        ));
    }
    Ok(())
}

fn check_positive(field: &str, value: f64) -> Result<(), String> {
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

fn distance(p: [f64; 2], q: [f64; 2]) -> f64 {
    (p[0] - q[0]).hypot(p[1] - q[1])
}

fn normalised(v: [f64; 2]) -> [f64; 2] {
    let n = v[0].hypot(v[1]);
    [v[0] / n, v[1] / n]
}

fn radial_direction(p: [f64; 2], centre: [f64; 2]) -> [f64; 2] {
    let rho = distance(p, centre);
    if rho > 0.0 { [(p[0] - centre[0]) / rho, (p[1] - centre[1]) / rho] } else { [1.0, 0.0] }
}

/// Distance from p to segment a→b and the unit gradient of that distance (the left normal of a→b for a point on the segment).
fn segment_distance_and_normal(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> (f64, [f64; 2]) {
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

/// For c collinear with a→b: whether c lies on the closed segment.
fn within_box(c: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    c[0] >= a[0].min(b[0]) && c[0] <= a[0].max(b[0]) && c[1] >= a[1].min(b[1]) && c[1] <= a[1].max(b[1])
}

/// Euclidean distance from p to the segment a–b.
pub fn distance_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 { ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0) } else { 0.0 };
    ((ap[0] - t * ab[0]).powi(2) + (ap[1] - t * ab[1]).powi(2)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const B: f64 = 6.1;
    const H: f64 = 7.8;

    /// Small deterministic generator (SplitMix64) for reproducible random points.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
        fn point_in(&mut self, lo: [f64; 2], hi: [f64; 2]) -> [f64; 2] {
            [lo[0] + (hi[0] - lo[0]) * self.uniform(), lo[1] + (hi[1] - lo[1]) * self.uniform()]
        }
    }

    fn horseshoe(inset: f64) -> Shape {
        Shape::Horseshoe { centre: [0.0, 0.0], span: B, height: H, inset }
    }

    fn all_shapes() -> Vec<Shape> {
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
    fn zones_by_angle() {
        let s = [0.0, 0.85];
        let at = |deg: f64| {
            let a = deg.to_radians();
            [s[0] + 3.0 * a.sin(), s[1] + 3.0 * a.cos()]
        };
        let expected = [
            (0.0, LiningZone::Vault),
            (45.0, LiningZone::Haunch),
            (90.0, LiningZone::ArchFoot),
            (130.0, LiningZone::Wall),
            (180.0, LiningZone::Invert),
        ];
        for (deg, zone) in expected {
            assert_eq!(LiningZone::of_point(at(deg), s), zone, "{deg}");
            assert_eq!(LiningZone::of_point(at(-deg), s), zone, "-{deg}");
        }
        assert_eq!(LiningZone::of_point(at(29.9), s), LiningZone::Vault);
        assert_eq!(LiningZone::of_point(at(30.1), s), LiningZone::Haunch);
        assert_eq!(LiningZone::of_point(at(150.1), s), LiningZone::Invert);
        let names: Vec<_> = LiningZone::ALL.iter().map(|z| z.name()).collect();
        assert_eq!(names, ["vault", "haunch", "arch-foot", "wall", "invert"]);
        for z in LiningZone::ALL {
            let v = toml::Value::try_from(z).expect("serialise zone");
            assert_eq!(v.as_str(), Some(z.name()));
        }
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
