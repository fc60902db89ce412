//! Probe points of the built-in cases ([`Probe`], [`ProbeKind`]) and the [`ProbeBuilder`] the per-case probe sets are made with.

use crate::config::CaseSpec;

/// Distance (m) by which a probe "on" a face is moved into its solid; for the crack block
/// the along-crack probes sit 0.01 a above the face instead.
pub const FACE_OFFSET: f64 = 1e-4;

/// How a probe enters the metrics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProbeKind {
    /// In the error norms of its set.
    Regular,
    /// Within the exclusion radius of a singular point: reported separately.
    Singular,
    /// A named point, reported on its own.
    Named,
}

impl ProbeKind {
    /// The CSV spelling.
    pub fn name(self) -> &'static str {
        match self {
            ProbeKind::Regular => "regular",
            ProbeKind::Singular => "singular",
            ProbeKind::Named => "named",
        }
    }

    /// The kind of a CSV spelling, `None` if it is none of `regular`, `singular`, `named`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "regular" => Some(ProbeKind::Regular),
            "singular" => Some(ProbeKind::Singular),
            "named" => Some(ProbeKind::Named),
            _ => None,
        }
    }
}

/// One probe point.
#[derive(Debug, Clone, PartialEq)]
pub struct Probe {
    /// Unique id (the name for named probes).
    pub id: String,
    /// Position (m).
    pub x: f64,
    /// Position (m).
    pub y: f64,
    /// The set (line, arc, grid) it belongs to.
    pub set: String,
    /// Regular, singular or named.
    pub kind: ProbeKind,
    /// Region by the exact geometry: rock, lining or block.
    pub region: String,
    /// Coordinate along the set (plot abscissa).
    pub s: f64,
    /// Meaning and unit of `s`.
    pub s_label: String,
}

/// The singular points of a case (crack tips) and the exclusion radius around them.
pub fn singular_points(case: &CaseSpec) -> Option<(Vec<[f64; 2]>, f64)> {
    match *case {
        CaseSpec::CrackBlock { crack_half_length, .. } => Some(super::crack_block::singular_points(crack_half_length)),
        _ => None,
    }
}

/// Collects the probes of a case: drops points outside the solid, labels each with its region and flags regular
/// probes near a singular point as singular.
pub struct ProbeBuilder<'a> {
    region: &'a dyn Fn([f64; 2]) -> &'static str,
    singular: Option<(Vec<[f64; 2]>, f64)>,
    probes: Vec<Probe>,
}

impl<'a> ProbeBuilder<'a> {
    /// A builder classifying points with `region` ("outside" drops a point) and flagging the `singular` points' surroundings.
    pub fn new(region: &'a dyn Fn([f64; 2]) -> &'static str, singular: Option<(Vec<[f64; 2]>, f64)>) -> Self {
        ProbeBuilder { region, singular, probes: Vec::new() }
    }

    fn push(&mut self, id: String, p: [f64; 2], set: &str, kind: ProbeKind, s: f64, s_label: &str) {
        let region = (self.region)(p);
        if region == "outside" {
            return;
        }
        let kind = match (&self.singular, kind) {
            (Some((pts, r)), ProbeKind::Regular) if pts.iter().any(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < *r) => {
                ProbeKind::Singular
            }
            _ => kind,
        };
        self.probes.push(Probe {
            id,
            x: p[0],
            y: p[1],
            set: set.into(),
            kind,
            region: region.into(),
            s,
            s_label: s_label.into(),
        });
    }

    /// A line or arc `set` of regular probes `(s, point)`, ids `<set>-000`, `<set>-001`, ….
    pub fn line(&mut self, set: &str, s_label: &str, points: impl IntoIterator<Item = (f64, [f64; 2])>) {
        for (k, (s, p)) in points.into_iter().enumerate() {
            self.push(format!("{set}-{k:03}"), p, set, ProbeKind::Regular, s, s_label);
        }
    }

    /// A named probe (set `named`).
    pub fn named(&mut self, name: &str, p: [f64; 2]) {
        self.push(name.into(), p, "named", ProbeKind::Named, 0.0, "-");
    }

    /// The square grid of spacing `step` over [−half, half]², ids `grid-0000`, … row by row from the bottom.
    pub fn grid(&mut self, half: f64, step: f64) {
        let n = (2.0 * half / step).round() as i64;
        let mut k = 0;
        for j in 0..=n {
            for i in 0..=n {
                let p = [-half + i as f64 * step, -half + j as f64 * step];
                self.push(format!("grid-{k:04}"), p, "grid", ProbeKind::Regular, k as f64, "grid index");
                k += 1;
            }
        }
    }

    /// The probes in the order they were added; an error names a duplicate id.
    pub fn finish(self) -> Result<Vec<Probe>, String> {
        let mut seen = std::collections::HashSet::new();
        for p in &self.probes {
            if !seen.insert(p.id.clone()) {
                return Err(format!("duplicate probe id {}", p.id));
            }
        }
        Ok(self.probes)
    }
}

/// The point at radius `r` and angle `theta_deg` (degrees, counter-clockwise from +x) about the origin.
pub fn polar(r: f64, theta_deg: f64) -> [f64; 2] {
    let t = theta_deg.to_radians();
    [r * t.cos(), r * t.sin()]
}
