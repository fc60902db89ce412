//! The fitted particle layout (`domain.layout = "fitted"`): particles laid in layers that
//! follow the curved outlines of the scene's regions — circles, annuli, the horseshoe
//! excavation and the lining's inner outline — and the scene's crack lines, blending into the
//! regular lattice a few layers away from them, so that every such outline lies midway
//! between two particle layers instead of on a lattice staircase.
//!
//! Outlines that are parallel curves of one another (concentric circles; horseshoes of one
//! section with different insets) form a [`Family`], parametrised by the signed offset c from
//! its base curve (a circle's radius; minus a horseshoe's inset; a crack line's distance, whose
//! parallel curves are stadiums: the faces' lines closed by half circles about the tips, so
//! the particles around a tip lie on rings as in a crack-tip FEM mesh). Between two outlines of a
//! family lie `domain.lining_layers` layers (by default the gap over `domain.near_dx`, rounded,
//! at least one); beyond the outermost and the innermost outline layers graded from near_dx by
//! `domain.growth` per layer up to dx, then `domain.fitted_layers` layers of thickness dx. Each
//! layer is the parallel curve at its mid offset, sampled at equal arc length (spacing the
//! layer's thickness, at most dx) from the top of the section, so the layout is
//! mirror-symmetric about the section's vertical axis (circles also about the horizontal one);
//! a layer particle's volume is its exact share of the strip between the layer's edges and its
//! smoothing length κ times its spacing. Lattice points inside a band are left out, and the volumes of the
//! particles next to a band edge are normalised by their Shepard sum so that the overlaps
//! and gaps between the band's curved edge and the lattice cells do not bias the
//! integration (SPHinXsys-style body-fitted particles without the relaxation step).

use std::f64::consts::PI;

use super::BuildError;
use crate::config::{CrackSpec, RegionSpec};
use crate::geometry::{HorseshoeGeometry, Shape, distance_to_segment};
use crate::sph::boundary::Lattice;
use crate::sph::kernel::Kernel;
use crate::sph::neighbours::cell_list;

/// Outlines that are parallel curves of one another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Family {
    /// Circles about `centre`; offset = radius.
    Circles {
        /// Common centre.
        centre: [f64; 2],
    },
    /// Horseshoes of one section (cases.md); offset = −inset (outward positive).
    Horseshoes {
        /// Section centre.
        centre: [f64; 2],
        /// Span B (m).
        span: f64,
        /// Height H (m).
        height: f64,
    },
    /// Stadiums about a crack line from `a` to `b`; offset = distance from the line.
    Segment {
        /// One end (tip).
        a: [f64; 2],
        /// The other end (tip).
        b: [f64; 2],
    },
}

impl Family {
    /// The offset of the family's curve through `p` (signed distance from the base curve;
    /// exact for the parallel curves of a convex outline).
    pub fn offset_of(&self, p: [f64; 2]) -> f64 {
        match *self {
            Family::Circles { centre } => (p[0] - centre[0]).hypot(p[1] - centre[1]),
            Family::Horseshoes { centre, span, height } => {
                HorseshoeGeometry::new(centre, span, height, 0.0).signed_distance(p)
            }
            Family::Segment { a, b } => distance_to_segment(p, a, b),
        }
    }

    /// The smallest offset at which the family's curve still exists (a point for circles; the
    /// invert radius, the smallest radius of curvature, for horseshoes).
    fn smallest_offset(&self) -> f64 {
        match *self {
            Family::Circles { .. } | Family::Segment { .. } => 0.0,
            Family::Horseshoes { centre, span, height } => {
                -HorseshoeGeometry::new(centre, span, height, 0.0).invert_radius
            }
        }
    }

    /// Length of the curve at offset `c`.
    fn length(&self, c: f64) -> f64 {
        match *self {
            Family::Circles { .. } => 2.0 * PI * c,
            Family::Horseshoes { centre, span, height } => HorseshoeGeometry::new(centre, span, height, -c).perimeter(),
            Family::Segment { a, b } => 2.0 * (b[0] - a[0]).hypot(b[1] - a[1]) + 2.0 * PI * c,
        }
    }

    /// Point at arc length `s` counter-clockwise from the top of the curve at offset `c`.
    fn point(&self, c: f64, s: f64) -> [f64; 2] {
        match *self {
            Family::Circles { centre } => {
                let angle = 0.5 * PI + s / c;
                [centre[0] + c * angle.cos(), centre[1] + c * angle.sin()]
            }
            Family::Horseshoes { centre, span, height } => {
                HorseshoeGeometry::new(centre, span, height, -c).point_at_length(s)
            }
            Family::Segment { a, b } => stadium_point(a, b, c, s),
        }
    }

    /// Point counts per layer are multiples of this: 4 for circles and stadiums (symmetric
    /// about both axes), 2 for horseshoes (about the vertical axis, with points at crown and
    /// invert).
    fn symmetry(&self) -> usize {
        match self {
            Family::Circles { .. } | Family::Segment { .. } => 4,
            Family::Horseshoes { .. } => 2,
        }
    }
}

/// Point at arc length `s` counter-clockwise round the stadium at distance `c` from the line
/// a→b, from the middle of its left face (the top, for a crack from left to right): along the
/// left face to a, the half circle about a, the right face to b, the half circle about b.
fn stadium_point(a: [f64; 2], b: [f64; 2], c: f64, s: f64) -> [f64; 2] {
    let length = (b[0] - a[0]).hypot(b[1] - a[1]);
    let t = [(b[0] - a[0]) / length, (b[1] - a[1]) / length];
    let n = [-t[1], t[0]];
    let at = |origin: [f64; 2], along: f64, across: f64| {
        [origin[0] + along * t[0] + across * n[0], origin[1] + along * t[1] + across * n[1]]
    };
    let arc = |tip: [f64; 2], start: f64, angle: f64| {
        let (sin, cos) = (start + angle).sin_cos();
        at(tip, c * cos, c * sin)
    };
    let half_circle = PI * c;
    let mut s = s.rem_euclid(2.0 * length + 2.0 * half_circle);
    if s < 0.5 * length {
        return at(a, 0.5 * length - s, c);
    }
    s -= 0.5 * length;
    if s < half_circle {
        return arc(a, 0.5 * PI, s / c);
    }
    s -= half_circle;
    if s < length {
        return at(a, s, -c);
    }
    s -= length;
    if s < half_circle {
        return arc(b, -0.5 * PI, s / c);
    }
    at(b, -(s - half_circle), c)
}

/// The outlines of the regions' shapes, grouped into families, with their offsets sorted
/// and deduplicated, then the crack lines (offset 0 each); rectangles and segment regions are
/// not fitted (the lattice follows them).
pub fn families(regions: &[RegionSpec], cracks: &[CrackSpec]) -> Vec<(Family, Vec<f64>)> {
    let mut out: Vec<(Family, Vec<f64>)> = Vec::new();
    let mut add = |family: Family, offset: f64| match out.iter_mut().find(|(f, _)| *f == family) {
        Some((_, offsets)) => offsets.push(offset),
        None => out.push((family, vec![offset])),
    };
    for shape in regions.iter().filter_map(|r| r.shape.as_ref()) {
        match *shape {
            Shape::Circle { centre, radius } => add(Family::Circles { centre }, radius),
            Shape::Annulus { centre, inner_radius, outer_radius } => {
                add(Family::Circles { centre }, inner_radius);
                add(Family::Circles { centre }, outer_radius);
            }
            Shape::Horseshoe { centre, span, height, inset } => {
                add(Family::Horseshoes { centre, span, height }, -inset)
            }
            Shape::HorseshoeLining { centre, span, height, thickness } => {
                add(Family::Horseshoes { centre, span, height }, 0.0);
                add(Family::Horseshoes { centre, span, height }, -thickness);
            }
            Shape::Rectangle { .. } | Shape::Segment { .. } => {}
        }
    }
    for crack in cracks {
        add(Family::Segment { a: crack.a, b: crack.b }, 0.0);
    }
    for (_, offsets) in &mut out {
        offsets.sort_by(f64::total_cmp);
        offsets.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    }
    out
}

/// How the layers are laid: the lattice spacing, the spacing at the outlines and its growth,
/// the layers of thickness dx beyond the graded ones, and the layers across each gap between
/// two outlines (0: automatic).
#[derive(Debug, Clone, Copy)]
pub struct FittedLayers {
    /// Lattice (far-field) spacing dx (m).
    pub dx: f64,
    /// Spacing at the fitted outlines (m), at most dx.
    pub near: f64,
    /// Ratio of the thicknesses of successive graded layers (> 1).
    pub growth: f64,
    /// Layers of thickness dx beyond the graded ones, outside the outermost and inside the
    /// innermost outline.
    pub band: usize,
    /// Layers across each gap between two outlines of a family; 0 for the gap over the near
    /// spacing, rounded (at least one).
    pub between: usize,
}

impl FittedLayers {
    /// Thicknesses of the layers beyond an outline, from the outline outward: near·growth^k
    /// while below dx, then `band` layers of dx.
    fn band_thicknesses(&self) -> Vec<f64> {
        let mut out = Vec::new();
        let mut t = self.near;
        while t < self.dx * (1.0 - 1e-9) {
            out.push(t);
            t *= self.growth;
        }
        out.extend(std::iter::repeat_n(self.dx, self.band));
        out
    }
}

/// One layer: its mid offset, thickness and the nominal particle spacing along it.
#[derive(Debug, Clone, Copy)]
struct Layer {
    offset: f64,
    thickness: f64,
    spacing: f64,
}

/// The layers of one family: inner band, the gaps between its outlines, outer band.
fn layers(family: &Family, offsets: &[f64], spec: &FittedLayers) -> Vec<Layer> {
    let dx = spec.dx;
    // a layer as thick as the lattice has the lattice's spacing exactly (its smoothing length)
    let layer = |offset: f64, thickness: f64| {
        let spacing = if thickness > dx * (1.0 - 1e-9) { dx } else { thickness };
        Layer { offset, thickness, spacing }
    };
    let band = spec.band_thicknesses();
    let mut inner = Vec::new();
    let mut edge = offsets[0];
    for &t in &band {
        // the curve must exist across the whole layer, with room for the lattice inside
        if edge - t - 0.5 * dx <= family.smallest_offset() {
            break;
        }
        inner.push(layer(edge - 0.5 * t, t));
        edge -= t;
    }
    inner.reverse();
    let mut out = inner;
    for w in offsets.windows(2) {
        let gap = w[1] - w[0];
        let n = if spec.between > 0 { spec.between } else { ((gap / spec.near).round() as usize).max(1) };
        let thickness = gap / n as f64;
        out.extend((0..n).map(|k| layer(w[0] + (k as f64 + 0.5) * thickness, thickness)));
    }
    let mut edge = offsets[offsets.len() - 1];
    for &t in &band {
        out.push(layer(edge + 0.5 * t, t));
        edge += t;
    }
    out
}

/// A particle of the layout: region, position, volume, and its lattice cell (none for layer
/// particles).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LayoutPoint {
    /// Index of its region.
    pub region: usize,
    /// Position (m).
    pub position: [f64; 2],
    /// Volume (area per unit thickness, m²).
    pub volume: f64,
    /// Nominal particle spacing (m): dx on the lattice, the layer's on a layer; the smoothing
    /// length is κ times it.
    pub spacing: f64,
    /// Index of the lattice cell the particle comes from, if any.
    pub cell: Option<usize>,
}

/// The fitted layout: the lattice cells outside every band (in lattice order), then the
/// layers of every family (inner to outer, each from the top counter-clockwise).
/// `cell_particle` makes the particle of a lattice cell from its centre (it may move or shrink
/// a cell cut by a surface that is not fitted), `region_at` gives a layer particle's region.
/// Errors name what does not fit.
#[allow(clippy::too_many_arguments)]
pub fn fitted_points(
    lattice: &Lattice,
    regions: &[RegionSpec],
    cracks: &[CrackSpec],
    spec: &FittedLayers,
    kernel: &dyn Kernel,
    h: f64,
    region_at: &dyn Fn([f64; 2]) -> Option<usize>,
    mut cell_particle: impl FnMut([f64; 2]) -> Result<LayoutPoint, BuildError>,
) -> Result<Vec<LayoutPoint>, BuildError> {
    let families = families(regions, cracks);
    let mut bands = Vec::new();
    for (family, offsets) in &families {
        let layers = layers(family, offsets, spec);
        let (first, last) = (layers[0], layers[layers.len() - 1]);
        bands.push((*family, layers, first.offset - 0.5 * first.thickness, last.offset + 0.5 * last.thickness));
    }
    let in_band = |p: [f64; 2]| bands.iter().any(|(f, _, lo, hi)| (*lo..=*hi).contains(&f.offset_of(p)));
    let mut points = Vec::new();
    for j in 0..lattice.ny {
        for i in 0..lattice.nx {
            let centre = lattice.centre(i as i64, j as i64);
            if in_band(centre) {
                continue;
            }
            points.push(LayoutPoint { cell: Some(lattice.index(i, j)), ..cell_particle(centre)? });
        }
    }
    let half = [0.5 * lattice.nx as f64 * lattice.dx, 0.5 * lattice.ny as f64 * lattice.dx];
    let centre = [lattice.origin[0] + half[0], lattice.origin[1] + half[1]];
    for (family, layers, _, _) in &bands {
        for layer in layers {
            let length = family.length(layer.offset);
            let sym = family.symmetry();
            let count = (((length / layer.spacing) / sym as f64).round() as usize).max(1) * sym;
            let ds = length / count as f64;
            for k in 0..count {
                let position = family.point(layer.offset, k as f64 * ds);
                let margin = [half[0] - (position[0] - centre[0]).abs(), half[1] - (position[1] - centre[1]).abs()];
                if margin[0].min(margin[1]) < kernel.support() * h {
                    return Err(BuildError::Layout(format!(
                        "the fitted layers around the outline at offset {:.4} m reach within a kernel support ({:.4} m) of the model edge at ({:.4}, {:.4}); enlarge the domain, lower domain.fitted_layers or use domain.layout = \"lattice\"",
                        layer.offset,
                        kernel.support() * h,
                        position[0],
                        position[1]
                    )));
                }
                let region = region_at(position).ok_or(BuildError::NoRegion { point: position })?;
                let volume = ds * layer.thickness;
                points.push(LayoutPoint { region, position, volume, spacing: layer.spacing, cell: None });
            }
        }
    }
    if bands.len() > 1 {
        for (a, (fa, _, loa, hia)) in bands.iter().enumerate() {
            for (fb, lb, _, _) in bands.iter().skip(a + 1) {
                if lb.iter().any(|l| (*loa..=*hia).contains(&fa.offset_of(fb.point(l.offset, 0.0)))) {
                    return Err(BuildError::Layout(format!(
                        "the fitted layers of two outline families overlap ({fa:?} and {fb:?}); use domain.layout = \"lattice\""
                    )));
                }
            }
        }
    }
    // a band's inner edge borders the lattice unless the band reaches down to its family's
    // smallest offset (a crack line: the layers close round it, no lattice inside)
    let edges: Vec<(Family, Option<f64>, f64)> = bands
        .iter()
        .map(|(f, _, lo, hi)| (*f, (*lo > f.smallest_offset() + 1e-12 * spec.dx).then_some(*lo), *hi))
        .collect();
    normalise_blend_volumes(&mut points, &edges, spec.dx, kernel, h);
    Ok(points)
}

/// Scales the volume of every particle within 1.5 dx of a band edge that borders the lattice
/// (an inner edge is `None` where none does) by S_lattice / S_i, with
/// S_i = Σ_j V_j W(r_ij, h_ij) its Shepard sum over all particles (h_ij the mean of the two
/// smoothing lengths, `h` the lattice's) and S_lattice the same sum on a complete regular
/// lattice; particles farther away keep their volume (one Jacobi sweep).
fn normalise_blend_volumes(
    points: &mut [LayoutPoint],
    edges: &[(Family, Option<f64>, f64)],
    dx: f64,
    kernel: &dyn Kernel,
    h: f64,
) {
    let radius = kernel.support() * h;
    let kappa = h / dx;
    let reach = (radius / dx).ceil() as i64;
    let mut lattice_sum = 0.0;
    for a in -reach..=reach {
        for b in -reach..=reach {
            lattice_sum += dx * dx * kernel.value(dx * (a as f64).hypot(b as f64), h);
        }
    }
    let near_edge = |p: [f64; 2]| {
        edges.iter().any(|(f, lo, hi)| {
            let c = f.offset_of(p);
            // a particle 1.5 dx away within rounding is out, so that mirror images agree
            let within = |edge: f64| (c - edge).abs() < (1.5 - 1e-9) * dx;
            lo.is_some_and(within) || within(*hi)
        })
    };
    let positions: Vec<[f64; 2]> = points.iter().map(|p| p.position).collect();
    let neighbours = cell_list(&positions, positions.len(), radius);
    let scale: Vec<f64> = (0..points.len())
        .map(|i| {
            if !near_edge(positions[i]) {
                return 1.0;
            }
            let own = points[i].volume * kernel.value(0.0, kappa * points[i].spacing);
            let sum: f64 = neighbours
                .of(i)
                .iter()
                .map(|&j| {
                    let (p, q) = (positions[i], positions[j as usize]);
                    let h_ij = 0.5 * kappa * (points[i].spacing + points[j as usize].spacing);
                    points[j as usize].volume * kernel.value((p[0] - q[0]).hypot(p[1] - q[1]), h_ij)
                })
                .sum::<f64>()
                + own;
            lattice_sum / sum
        })
        .collect();
    for (p, s) in points.iter_mut().zip(scale) {
        p.volume *= s;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn region(shape: Shape) -> RegionSpec {
        RegionSpec { name: "r".into(), shape: Some(shape), material: None, pressure: 0.0 }
    }

    const SECTION: Family = Family::Horseshoes { centre: [0.0, 0.0], span: 6.1, height: 7.8 };

    #[test]
    fn a_stadium_is_walked_counter_clockwise_from_the_middle_of_its_left_face() {
        let (a, b, c) = ([-0.1, 0.0], [0.1, 0.0], 0.01);
        let family = Family::Segment { a, b };
        let length = family.length(c);
        let at = |s: f64| family.point(c, s);
        let close = |p: [f64; 2], q: [f64; 2]| (p[0] - q[0]).hypot(p[1] - q[1]) < 1e-12;
        assert!(close(at(0.0), [0.0, c]));
        assert!(close(at(0.25 * length), [-0.1 - c, 0.0]), "the left tip's ring at a quarter");
        assert!(close(at(0.5 * length), [0.0, -c]));
        assert!(close(at(0.75 * length), [0.1 + c, 0.0]));
        assert!(close(at(length), [0.0, c]));
        // equal arc length: a small step moves the point by the step
        for k in 0..400 {
            let s = length * k as f64 / 400.0;
            let (p, q) = (at(s), at(s + 1e-7));
            assert!(((p[0] - q[0]).hypot(p[1] - q[1]) - 1e-7).abs() < 1e-12, "s = {s}");
        }
        let cracks = [CrackSpec { a, b, pressure: 0.0 }];
        assert_eq!(families(&[], &cracks), vec![(family, vec![0.0])]);
    }

    #[test]
    fn a_lining_and_its_core_make_one_family_of_two_outlines() {
        let (centre, span, height) = ([0.0, 0.0], 6.1, 7.8);
        let regions = [
            region(Shape::HorseshoeLining { centre, span, height, thickness: 0.6 }),
            region(Shape::Horseshoe { centre, span, height, inset: 0.6 }),
            region(Shape::Rectangle { centre, width: 1.0, height: 1.0 }),
        ];
        assert_eq!(families(&regions, &[]), vec![(SECTION, vec![-0.6, 0.0])]);
    }

    #[test]
    fn band_layers_grow_from_the_near_spacing_to_dx() {
        let spec = FittedLayers { dx: 0.3, near: 0.1, growth: 1.25, band: 2, between: 0 };
        let t = spec.band_thicknesses();
        let expected = [0.1, 0.125, 0.15625, 0.1953125, 0.244140625, 0.3, 0.3];
        assert_eq!(t.len(), expected.len());
        for (a, b) in t.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12, "{t:?}");
        }
        let ungraded = FittedLayers { near: 0.3, ..spec };
        assert_eq!(ungraded.band_thicknesses(), vec![0.3, 0.3]);
    }

    #[test]
    fn layers_tile_the_gap_and_the_bands_without_overlap() {
        let spec = FittedLayers { dx: 0.3, near: 0.06, growth: 1.25, band: 3, between: 0 };
        let l = layers(&SECTION, &[-0.6, 0.0], &spec);
        // consecutive layers touch: each one's outer edge is the next one's inner edge
        for w in l.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert!((a.offset + 0.5 * a.thickness - (b.offset - 0.5 * b.thickness)).abs() < 1e-12);
        }
        let across: Vec<&Layer> = l.iter().filter(|x| x.offset > -0.6 && x.offset < 0.0).collect();
        assert_eq!(across.len(), 10, "0.6 m over 0.06 m");
        assert!(across.iter().all(|x| (x.thickness - 0.06).abs() < 1e-12 && (x.spacing - 0.06).abs() < 1e-12));
        // the inner band stops before the section's smallest radius of curvature
        let innermost = l[0];
        assert!(innermost.offset - 0.5 * innermost.thickness - 0.5 * spec.dx > SECTION.smallest_offset());
        let last = l[l.len() - 1];
        assert_eq!((last.thickness, last.spacing), (0.3, 0.3));
    }

    #[test]
    fn layer_points_lie_on_their_offset_curve() {
        let crack = Family::Segment { a: [0.3, -0.1], b: [-0.2, 0.4] };
        for (family, c) in [
            (SECTION, 0.45),
            (SECTION, -0.3),
            (Family::Circles { centre: [1.0, -2.0] }, 3.2),
            (crack, 0.07),
            (crack, 0.001),
        ] {
            let length = family.length(c);
            for k in 0..40 {
                let p = family.point(c, length * k as f64 / 40.0);
                assert!((family.offset_of(p) - c).abs() < 1e-9, "{family:?} offset {c}: {}", family.offset_of(p));
            }
        }
    }
}
