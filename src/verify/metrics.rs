//! What is compared: the field values at a point, the pairing of SPH and FEM at the probes
//! ([`compare`]) and the error measures over probe groups, named points and the crack opening
//! ([`case_metrics`]).

use std::collections::HashMap;

use serde::Serialize;
use serde_json::Value;

use super::MLS_RADIUS;
use super::fem::FemSolution;
use super::probes::{self, Probe, ProbeKind, UserProbeSet};
use super::sph_state::{SphInterpolator, SphState};
use crate::config::{CaseSpec, Scene};
use crate::protocol::StageSummary;
use crate::sph::stress::Stress;

/// FEM values at one point (fenics_ref's output columns).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct FieldValues {
    /// σxx (Pa).
    pub sxx: f64,
    /// σyy (Pa).
    pub syy: f64,
    /// σxy (Pa).
    pub sxy: f64,
    /// σzz (Pa).
    pub szz: f64,
    /// In-plane σ1 (Pa).
    pub s1: f64,
    /// In-plane σ3 (Pa).
    pub s3: f64,
    /// u_x (m).
    pub ux: f64,
    /// u_y (m).
    pub uy: f64,
}

impl FieldValues {
    /// The values of a stress and a displacement.
    pub fn from_stress(s: Stress, u: [f64; 2]) -> Self {
        let (s1, s3) = s.principal_in_plane();
        FieldValues { sxx: s.xx, syy: s.yy, sxy: s.xy, szz: s.zz, s1, s3, ux: u[0], uy: u[1] }
    }

    /// The component called `name` (sxx, syy, sxy, szz, s1, s3, ux, uy).
    pub fn get(&self, name: &str) -> f64 {
        match name {
            "sxx" => self.sxx,
            "syy" => self.syy,
            "sxy" => self.sxy,
            "szz" => self.szz,
            "s1" => self.s1,
            "s3" => self.s3,
            "ux" => self.ux,
            "uy" => self.uy,
            _ => f64::NAN,
        }
    }

    /// True where every stress component is finite.
    pub fn finite(&self) -> bool {
        [self.sxx, self.syy, self.sxy, self.s1, self.s3].iter().all(|v| v.is_finite())
    }
}

/// Stress components compared.
pub const COMPONENTS: &[&str] = &["s1", "s3", "sxx", "syy", "sxy"];

/// Error measures over a group of probes.
#[derive(Debug, Clone, Serialize, Default)]
pub struct GroupMetrics {
    /// Probes with both values.
    pub n: usize,
    /// Probes where one solver has no value.
    pub missing: usize,
    /// ‖σ_SPH − σ_FEM‖ / ‖σ_FEM‖ of the in-plane tensor (Frobenius, summed over the probes).
    pub tensor_rel_l2: f64,
    /// The same with the denominator ‖σ_FEM − σ_background‖ (lined tunnel: σ0 in the rock),
    /// the error relative to what the excavation and the loads change.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tensor_rel_l2_change: Option<f64>,
    /// Per component: √Σ(Δc)² / √Σ c_FEM².
    pub rel_l2: HashMap<String, f64>,
    /// Per component: max |Δc| (Pa).
    pub max_abs: HashMap<String, f64>,
    /// Per component: the probe of the max |Δc|.
    pub max_abs_at: HashMap<String, String>,
    /// Max |σ_FEM| of the tensor over the group (Pa), the scale of the max abs errors.
    pub fem_scale: f64,
}

/// A named point.
#[derive(Debug, Clone, Serialize)]
pub struct NamedPoint {
    /// Name.
    pub id: String,
    /// Position (m).
    pub x: f64,
    /// Position (m).
    pub y: f64,
    /// Region.
    pub region: String,
    /// SPH values.
    pub sph: Option<FieldValues>,
    /// FEM values.
    pub fem: Option<FieldValues>,
    /// SPH − FEM per component (Pa).
    pub error: HashMap<String, f64>,
    /// |Δσ|_F / |σ_FEM|_F.
    pub tensor_rel: f64,
}

/// Crack opening at x = 0.
#[derive(Debug, Clone, Serialize)]
pub struct CrackOpening {
    /// SPH: u_y(0, 0+) − u_y(0, 0−) by MLS over the particles on each side (m).
    pub sph: f64,
    /// SPH: mean u_y of the particles of the row just above minus just below, |x| and |y|
    /// within each particle's own spacing s (m); biased by about ε_yy s against the face value.
    pub sph_rows: f64,
    /// FEM: 2 u_y(0, 0+) (fenics_ref metadata) (m).
    pub fem: f64,
    /// Infinite-plane value 4(1 − ν²) p a / E (m).
    pub infinite_plane: f64,
    /// (SPH − FEM)/FEM.
    pub rel_error: f64,
    /// (SPH rows − FEM)/FEM.
    pub rel_error_rows: f64,
}

/// Everything measured for one case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseMetrics {
    /// Case name.
    pub case: String,
    /// Particle spacing (m).
    pub dx: f64,
    /// Kernel.
    pub kernel: String,
    /// κ = h/dx.
    pub kappa: f64,
    /// Kernel-gradient correction.
    pub correction: bool,
    /// CFL number.
    pub cfl: f64,
    /// Relaxation tolerance.
    pub tolerance: f64,
    /// Particles.
    pub particles: usize,
    /// Solid particles at the end.
    pub solid_particles: usize,
    /// SPH steps.
    pub steps: u64,
    /// SPH wall time (s).
    pub sph_wall_s: f64,
    /// FEM wall time (s, the whole python process).
    pub fem_wall_s: f64,
    /// Threads of the SPH run.
    pub threads: usize,
    /// MLS radius (m).
    pub mls_radius: f64,
    /// All regular probes of all sets, and split by region.
    pub regular: HashMap<String, GroupMetrics>,
    /// Regular probes per set.
    pub sets: Vec<(String, GroupMetrics)>,
    /// Diagnostic: all regular probes with the SPH value of the nearest particle instead of
    /// the MLS value (no interpolation; includes the offset of up to ~dx/√2 to the probe).
    pub regular_nearest_particle: GroupMetrics,
    /// Probes within the exclusion radius of a singular point.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub singular: Option<GroupMetrics>,
    /// Exclusion radius (m) around the singular points.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exclusion_radius: Option<f64>,
    /// Named points.
    pub named: Vec<NamedPoint>,
    /// Crack opening (crack-block).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crack_opening: Option<CrackOpening>,
    /// Displacement: √Σ|Δu|² / √Σ|u_FEM|² over the regular probes (where the gauges match).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub displacement_rel_l2: Option<f64>,
    /// Probes where the FEM and the probe file disagree on the region.
    pub region_mismatches: Vec<String>,
    /// SPH stage summaries.
    pub stages: Vec<StageSummary>,
    /// The user probe sets (`--probes`): reported beside the built-in sets, in no metric above and in no gate.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub user_probes: Vec<UserSetMetrics>,
}

/// The error measures of one user probe set (`iksph verify --probes FILE.csv`).
#[derive(Debug, Clone, Serialize)]
pub struct UserSetMetrics {
    /// `user:<file stem>`.
    pub set: String,
    /// The probe file.
    pub file: String,
    /// Always false: the user sets enter neither the built-in metrics nor the gates.
    pub in_gates: bool,
    /// The error measures over the set's points.
    pub metrics: GroupMetrics,
}

/// The SPH and FEM values at the points of a user probe set.
pub struct UserComparison {
    /// The set.
    pub set: UserProbeSet,
    /// SPH values and the fit size, per point.
    pub sph: Vec<Option<(FieldValues, usize)>>,
    /// FEM region and values, per point.
    pub fem: Vec<(String, Option<FieldValues>)>,
}

impl UserComparison {
    /// The points as probes of kind `named` in the set `user:<stem>` (ids as in the file).
    pub fn probes(&self) -> Vec<Probe> {
        self.set
            .probes
            .iter()
            .map(|p| Probe {
                id: p.id.clone(),
                x: p.x,
                y: p.y,
                set: self.set.name.clone(),
                kind: ProbeKind::Named,
                region: p.region.clone(),
                s: 0.0,
                s_label: "-".into(),
            })
            .collect()
    }

    /// The set's error measures (every point counts; none is a built-in metric).
    pub fn metrics(&self, scene: &Scene) -> UserSetMetrics {
        let probes = self.probes();
        let rows: Vec<(&Probe, Option<FieldValues>, Option<FieldValues>)> =
            probes.iter().zip(&self.sph).zip(&self.fem).map(|((p, s), f)| (p, s.map(|v| v.0), f.1)).collect();
        UserSetMetrics {
            set: self.set.name.clone(),
            file: self.set.file.display().to_string(),
            in_gates: false,
            metrics: group_metrics(scene, &rows),
        }
    }
}

/// Interpolates the SPH state to the points of a user set (the MLS of the point's region) and pairs
/// it with the FEM values (evaluated under [`UserProbeSet::fem_id`]).
pub fn compare_user(state: &SphState, fem: &FemSolution, set: &UserProbeSet) -> UserComparison {
    let interp = SphInterpolator::new(state);
    let sph = set.probes.iter().map(|p| interp.at(&p.region, [p.x, p.y])).collect();
    let fem = set
        .probes
        .iter()
        .map(|p| fem.values.get(&set.fem_id(p)).cloned().unwrap_or(("missing".into(), None)))
        .collect();
    UserComparison { set: set.clone(), sph, fem }
}

/// The values of a run that `reference/crosscheck.toml` gates, by gate name (the metrics a case has).
pub fn gated_values(m: &CaseMetrics) -> Vec<(String, f64)> {
    let all = &m.regular["all"];
    let get = |map: &HashMap<String, f64>, k: &str| map.get(k).copied().unwrap_or(f64::NAN);
    let mut v = vec![
        ("tensor_rel_l2".to_string(), all.tensor_rel_l2),
        ("s1_rel_l2".to_string(), get(&all.rel_l2, "s1")),
        ("s3_rel_l2".to_string(), get(&all.rel_l2, "s3")),
        ("max_abs_s1_over_scale".to_string(), get(&all.max_abs, "s1") / all.fem_scale),
    ];
    if let Some(c) = &m.crack_opening {
        v.push(("crack_opening_abs_rel_error".into(), c.rel_error.abs()));
    }
    if let Some(l) = m.regular.get("lining") {
        v.push(("lining_tensor_rel_l2".into(), l.tensor_rel_l2));
    }
    if let Some(r) = m.regular.get("rock").and_then(|r| r.tensor_rel_l2_change) {
        v.push(("rock_tensor_rel_l2_change".into(), r));
    }
    if let Some(d) = m.displacement_rel_l2 {
        v.push(("displacement_rel_l2".into(), d));
    }
    v
}

fn tensor_norm2(v: &FieldValues) -> f64 {
    v.sxx * v.sxx + v.syy * v.syy + 2.0 * v.sxy * v.sxy
}

fn diff(a: &FieldValues, b: &FieldValues) -> FieldValues {
    FieldValues {
        sxx: a.sxx - b.sxx,
        syy: a.syy - b.syy,
        sxy: a.sxy - b.sxy,
        szz: a.szz - b.szz,
        s1: a.s1 - b.s1,
        s3: a.s3 - b.s3,
        ux: a.ux - b.ux,
        uy: a.uy - b.uy,
    }
}

/// The background stress of a probe (σ0 in the lined tunnel's rock), for the "change" norm.
fn background(scene: &Scene, region: &str) -> Option<FieldValues> {
    let case = scene.case.as_ref()?;
    let s0 = case.in_situ_stress(scene)?;
    (region == "rock").then(|| FieldValues { sxx: s0[0], syy: s0[1], sxy: s0[2], ..Default::default() })
}

/// Error measures over `rows` = (probe, SPH, FEM).
pub fn group_metrics(scene: &Scene, rows: &[(&Probe, Option<FieldValues>, Option<FieldValues>)]) -> GroupMetrics {
    let mut g = GroupMetrics::default();
    let mut num: HashMap<&str, f64> = HashMap::new();
    let mut den: HashMap<&str, f64> = HashMap::new();
    let (mut tn, mut td, mut tc) = (0.0, 0.0, 0.0);
    let mut has_bg = false;
    for (p, sph, fem) in rows {
        let (Some(s), Some(f)) = (sph, fem) else {
            g.missing += 1;
            continue;
        };
        g.n += 1;
        let d = diff(s, f);
        tn += tensor_norm2(&d);
        td += tensor_norm2(f);
        g.fem_scale = g.fem_scale.max(tensor_norm2(f).sqrt());
        let bg = background(scene, &p.region);
        has_bg |= bg.is_some();
        tc += tensor_norm2(&diff(f, &bg.unwrap_or_default()));
        for &c in COMPONENTS {
            *num.entry(c).or_default() += d.get(c).powi(2);
            *den.entry(c).or_default() += f.get(c).powi(2);
            let e = d.get(c).abs();
            if e > *g.max_abs.get(c).unwrap_or(&-1.0) {
                g.max_abs.insert(c.into(), e);
                g.max_abs_at.insert(c.into(), p.id.clone());
            }
        }
    }
    g.tensor_rel_l2 = if g.n > 0 { (tn / td).sqrt() } else { f64::NAN };
    g.tensor_rel_l2_change = (has_bg && g.n > 0).then(|| (tn / tc).sqrt());
    for &c in COMPONENTS {
        let v = if g.n > 0 { (num[c] / den[c]).sqrt() } else { f64::NAN };
        g.rel_l2.insert(c.into(), v);
    }
    g
}

/// The compared values at every probe.
pub struct Comparison {
    /// The probes.
    pub probes: Vec<Probe>,
    /// SPH values and the fit size.
    pub sph: Vec<Option<(FieldValues, usize)>>,
    /// FEM region and values.
    pub fem: Vec<(String, Option<FieldValues>)>,
    /// The nearest visible particle of the probe's region: distance and values.
    pub nearest: Vec<Option<(f64, FieldValues)>>,
}

/// Interpolates the SPH state to the probes and pairs it with the FEM values.
pub fn compare(state: &SphState, fem: &FemSolution, probes: &[Probe]) -> Comparison {
    let interp = SphInterpolator::new(state);
    let sph = probes.iter().map(|p| interp.at(&p.region, [p.x, p.y])).collect();
    let nearest = probes.iter().map(|p| interp.nearest(&p.region, [p.x, p.y])).collect();
    let fem = probes.iter().map(|p| fem.values.get(&p.id).cloned().unwrap_or(("missing".into(), None))).collect();
    Comparison { probes: probes.to_vec(), sph, fem, nearest }
}

fn crack_opening(state: &SphState, fem: &FemSolution) -> Option<CrackOpening> {
    let Some(CaseSpec::CrackBlock { crack_half_length: a, crack_pressure: p, .. }) = state.scene.case else {
        return None;
    };
    let interp = SphInterpolator::new(state);
    let eps = 1e-9 * a;
    let up = interp.at("block", [0.0, eps]).map(|v| v.0.uy).unwrap_or(f64::NAN);
    let down = interp.at("block", [0.0, -eps]).map(|v| v.0.uy).unwrap_or(f64::NAN);
    // the particle rows next to the faces: within one own spacing of (0, 0±)
    let mean = |above: bool| {
        let v: Vec<f64> = (0..state.solid.len())
            .filter(|&i| {
                let (q, s) = (state.reference[i], state.spacing[i]);
                state.solid[i] && q[0].abs() < s && (if above { q[1] > 0.0 } else { q[1] < 0.0 }) && q[1].abs() < s
            })
            .map(|i| state.displacement[i][1])
            .collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let rows = mean(true) - mean(false);
    let fem_open = fem.meta.get("crack_opening_x0").and_then(Value::as_f64).unwrap_or(f64::NAN);
    let m = &state.scene.materials["block"];
    let infinite = 4.0 * (1.0 - m.nu * m.nu) * p * a / m.youngs_modulus;
    let sph = up - down;
    Some(CrackOpening {
        sph,
        sph_rows: rows,
        fem: fem_open,
        infinite_plane: infinite,
        rel_error: (sph - fem_open) / fem_open,
        rel_error_rows: (rows - fem_open) / fem_open,
    })
}

/// All metrics of a case.
pub fn case_metrics(case: &str, state: &SphState, fem: &FemSolution, cmp: &Comparison) -> CaseMetrics {
    let scene = &state.scene;
    let rows: Vec<(&Probe, Option<FieldValues>, Option<FieldValues>)> =
        cmp.probes.iter().zip(&cmp.sph).zip(&cmp.fem).map(|((p, s), f)| (p, s.map(|v| v.0), f.1)).collect();
    let pick = |f: &dyn Fn(&Probe) -> bool| -> Vec<(&Probe, Option<FieldValues>, Option<FieldValues>)> {
        rows.iter().filter(|r| f(r.0)).cloned().collect()
    };
    let mut regular = HashMap::new();
    regular.insert("all".to_string(), group_metrics(scene, &pick(&|p| p.kind == ProbeKind::Regular)));
    let mut regions: Vec<String> = cmp.probes.iter().map(|p| p.region.clone()).collect();
    regions.sort();
    regions.dedup();
    if regions.len() > 1 {
        for r in &regions {
            regular.insert(r.clone(), group_metrics(scene, &pick(&|p| p.kind == ProbeKind::Regular && &p.region == r)));
        }
    }
    let sets = probes::set_names(&cmp.probes)
        .into_iter()
        .filter(|s| s != "named")
        .map(|s| {
            let g = group_metrics(scene, &pick(&|p| p.kind == ProbeKind::Regular && p.set == s));
            (s, g)
        })
        .collect();
    let near_rows: Vec<(&Probe, Option<FieldValues>, Option<FieldValues>)> = cmp
        .probes
        .iter()
        .zip(&cmp.nearest)
        .zip(&cmp.fem)
        .filter(|((p, _), _)| p.kind == ProbeKind::Regular)
        .map(|((p, n), f)| (p, n.map(|v| v.1), f.1))
        .collect();
    let regular_nearest_particle = group_metrics(scene, &near_rows);
    let singular_pts = scene.case.as_ref().and_then(probes::singular_points);
    let singular = singular_pts.as_ref().map(|_| group_metrics(scene, &pick(&|p| p.kind == ProbeKind::Singular)));
    let named = rows
        .iter()
        .filter(|r| r.0.kind == ProbeKind::Named)
        .map(|(p, s, f)| {
            let mut error = HashMap::new();
            let mut tensor_rel = f64::NAN;
            if let (Some(s), Some(f)) = (s, f) {
                let d = diff(s, f);
                for &c in COMPONENTS {
                    error.insert(c.to_string(), d.get(c));
                }
                tensor_rel = (tensor_norm2(&d) / tensor_norm2(f)).sqrt();
            }
            NamedPoint {
                id: p.id.clone(),
                x: p.x,
                y: p.y,
                region: p.region.clone(),
                sph: *s,
                fem: *f,
                error,
                tensor_rel,
            }
        })
        .collect();
    let displacement_rel_l2 = matches!(scene.case, Some(CaseSpec::LinedTunnel { .. })).then(|| {
        let (mut n, mut d) = (0.0, 0.0);
        for (p, s, f) in &rows {
            if let (ProbeKind::Regular, Some(s), Some(f)) = (p.kind, s, f) {
                n += (s.ux - f.ux).powi(2) + (s.uy - f.uy).powi(2);
                d += f.ux.powi(2) + f.uy.powi(2);
            }
        }
        (n / d).sqrt()
    });
    let region_mismatches = cmp
        .probes
        .iter()
        .zip(&cmp.fem)
        .filter(|(p, f)| f.0 != p.region)
        .map(|(p, f)| format!("{} ({} in the probe file, {} in the FEM)", p.id, p.region, f.0))
        .collect();
    let s = &scene.solver;
    CaseMetrics {
        case: case.into(),
        dx: state.dx,
        kernel: s.kernel.clone(),
        kappa: s.kappa,
        correction: s.correction,
        cfl: s.cfl,
        tolerance: s.tolerance,
        particles: state.particles,
        solid_particles: state.solid_particles,
        steps: state.steps,
        sph_wall_s: state.wall_s,
        fem_wall_s: fem.wall_s,
        threads: state.threads,
        mls_radius: MLS_RADIUS * state.dx,
        regular,
        sets,
        regular_nearest_particle,
        singular,
        exclusion_radius: singular_pts.map(|(_, r)| r),
        named,
        crack_opening: crack_opening(state, fem),
        displacement_rel_l2,
        region_mismatches,
        stages: state.stages.clone(),
        user_probes: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::builtin;

    #[test]
    fn group_metrics_of_known_errors() {
        let s = Scene::from_toml(builtin::scene_text("lined-tunnel").unwrap(), &[]).unwrap();
        let p = |id: &str, region: &str| Probe {
            id: id.into(),
            x: 0.0,
            y: 0.0,
            set: "t".into(),
            kind: ProbeKind::Regular,
            region: region.into(),
            s: 0.0,
            s_label: "-".into(),
        };
        let (a, b) = (p("a", "lining"), p("b", "rock"));
        let f = |xx: f64, yy: f64| {
            let st = Stress::new(xx, yy, 0.0, 0.0);
            Some(FieldValues::from_stress(st, [0.0; 2]))
        };
        let s0 = s.case.as_ref().unwrap().in_situ_stress(&s).unwrap();
        let rows = vec![(&a, f(1.1e6, 0.0), f(1.0e6, 0.0)), (&b, f(s0[0] + 0.1e6, s0[1]), f(s0[0], s0[1] + 1e6))];
        let g = group_metrics(&s, &rows);
        assert_eq!(g.n, 2);
        let num = (0.1e6f64.powi(2) * 2.0 + 1e12).sqrt();
        let den = (1e12 + s0[0] * s0[0] + (s0[1] + 1e6).powi(2)).sqrt();
        assert!((g.tensor_rel_l2 - num / den).abs() < 1e-12);
        let change = (1e12 + 1e12f64).sqrt();
        assert!((g.tensor_rel_l2_change.unwrap() - num / change).abs() < 1e-12);
        assert!((g.max_abs["syy"] - 1e6).abs() < 1e-6);
        assert_eq!(g.max_abs_at["syy"], "b");
        let missing = group_metrics(&s, &[(&a, None, f(1.0, 0.0))]);
        assert_eq!((missing.n, missing.missing), (0, 1));
    }
}
