//! `iksph verify`: the SPH solution of a built-in case against the FEniCSx
//! reference (`fenics_ref`) on common probes.
//!
//! For each case:
//! 1. the case JSON is written from the scene ([`crate::io::case_json`]) and the FEM is
//!    run on it (`<venv>/bin/python -m fenics_ref solve`), at the probes of
//!    `reference/probes/<case>.csv` ([`crate::verify::probes`]) and at a dense map grid;
//! 2. the SPH scene runs to equilibrium (every stage relaxed to `solver.tolerance`);
//! 3. SPH values at a probe come from [`interp::mls_linear`] (moving least squares,
//!    linear basis: exact for any field linear in x and y, tested in `interp` and
//!    here) over **solid particles of the probe's region** (rock, lining, block)
//!    **that see the probe**: a particle whose segment to the probe crosses a
//!    crack is left out. So the fit never mixes lining and rock across their
//!    interface (the stress jumps there) nor the two faces of the crack (the
//!    displacement jumps there). Void particles (excavated core, water, hole) carry
//!    a stress but are never used. Particle coordinates are the reference
//!    (birth) positions, like the FEM's undeformed mesh; the MLS radius is
//!    2.5 dx ([`MLS_RADIUS`]), widened to 3.5 dx where fewer than 3 non-collinear
//!    particles are found (counted in `sph_support` of probes.csv);
//! 4. the metrics per probe set: relative L2 over the regular probes (per
//!    component and of the in-plane tensor), max abs error, errors at the named
//!    points, the crack opening; probes within the exclusion radius of a crack tip
//!    are reported separately;
//! 5. `DIR/<case>/probes.csv`, `DIR/<case>/metrics.json`, the plots, and over all
//!    cases `DIR/metrics.json`, `DIR/report.md`, `DIR/index.html`.
//!
//! Stress conventions agree between the two (case-json.md): lined-tunnel rock
//! stresses are total (σ0 + increments), lining stresses incremental (born
//! stress-free). Displacements are compared only where both solvers use the same
//! gauge: the lined tunnel (rock since the in-situ state, lining since birth, both
//! with the same rollers) and the crack opening (a difference, gauge-free). The
//! kirsch and lined-circular SPH models carry exact tractions on every edge and
//! have a free rigid motion, and the kirsch SPH starts from the far-field state,
//! so their displacements are not compared.

pub mod converge;
pub mod mls;
pub mod probes;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

use serde::Serialize;
use serde_json::Value;

use mls::mls_linear;
use probes::{Probe, ProbeKind};

use crate::config::builtin;
use crate::config::{CaseSpec, CrackSpec, Scene};
use crate::geometry::segments_cross;
use crate::io::case_json;
use crate::model::Model;
use crate::protocol::{self, Silent, StageSummary};
use crate::report::plot::{self, ColourMap, MapOptions, Series};
use crate::sph::Simulation;
use crate::sph::neighbours::ProbeGrid;
use crate::sph::particles::Phase;
use crate::sph::stress::Stress;

/// The cases `iksph verify` runs without arguments: the two that the project must cross-check.
pub const DEFAULT_CASES: &[&str] = &["crack-block", "lined-tunnel"];
/// Every case with a FEM reference (`all`).
pub const ALL_CASES: &[&str] = &["crack-block", "lined-tunnel", "lined-circular", "kirsch"];
/// MLS radius in particle spacings.
pub const MLS_RADIUS: f64 = 2.5;
/// MLS radius (in spacings) of the second try where the first finds too few particles.
pub const MLS_RADIUS_WIDE: f64 = 3.5;

/// Exit code for bad input (unknown case, missing venv, bad override).
const BAD_INPUT: u8 = 2;
/// Exit code when a solver (SPH or FEM) failed.
const SOLVER_FAILED: u8 = 3;

/// What a verification run needs besides the case.
#[derive(Debug, Clone, Default)]
pub struct VerifyOptions {
    /// Particle spacing override (`domain.dx`).
    pub dx: Option<f64>,
    /// Kernel override (`solver.kernel`).
    pub kernel: Option<String>,
    /// Further scene overrides `key=value` (as `iksph run --set`).
    pub overrides: Vec<String>,
    /// No progress output.
    pub quiet: bool,
    /// Write the figures.
    pub plots: bool,
}

impl VerifyOptions {
    /// The scene overrides these options stand for.
    pub fn scene_overrides(&self) -> Vec<String> {
        let mut o = Vec::new();
        if let Some(dx) = self.dx {
            o.push(format!("domain.dx={dx:?}"));
        }
        if let Some(k) = &self.kernel {
            o.push(format!("solver.kernel=\"{k}\""));
        }
        o.extend(self.overrides.iter().cloned());
        o
    }
}

/// Why a case could not be verified.
#[derive(Debug, Clone, PartialEq)]
pub enum VerifyError {
    /// Bad input: unknown case, bad override, missing probes.
    Input(String),
    /// The Python venv of the FEM reference is missing.
    NoVenv(String),
    /// The FEM reference failed.
    Fem(String),
    /// The SPH run stopped (blow-up, step limit).
    Sph(String),
    /// Writing the output failed.
    Io(String),
}

impl std::fmt::Display for VerifyError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            VerifyError::Input(m) | VerifyError::NoVenv(m) => write!(f, "{m}"),
            VerifyError::Fem(m) => write!(f, "FEM reference: {m}"),
            VerifyError::Sph(m) => write!(f, "SPH: {m}"),
            VerifyError::Io(m) => write!(f, "output: {m}"),
        }
    }
}

impl std::error::Error for VerifyError {}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> VerifyError + '_ {
    move |e| VerifyError::Io(format!("{}: {e}", path.display()))
}

/// The repository root (where `reference/`, `fenics_ref/` and `.venv/` are).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Python interpreter of the FEM reference: `$IKSPH_PYTHON_VENV/bin/python`
/// (or `$IKSPH_PYTHON_VENV` itself when it names a file), else `<repo>/.venv/bin/python`.
pub fn python() -> Result<PathBuf, VerifyError> {
    let (candidate, from) = match std::env::var_os("IKSPH_PYTHON_VENV") {
        Some(v) => {
            let p = PathBuf::from(v);
            (if p.is_file() { p } else { p.join("bin").join("python") }, "IKSPH_PYTHON_VENV")
        }
        None => (repo_root().join(".venv").join("bin").join("python"), "the repository"),
    };
    if candidate.exists() {
        Ok(candidate)
    } else {
        Err(VerifyError::NoVenv(format!(
            "the FEniCSx reference needs its Python venv, and {} (from {from}) does not exist; \
             run scripts/setup-python.sh (creates {}/.venv), or point IKSPH_PYTHON_VENV at a venv",
            candidate.display(),
            repo_root().display()
        )))
    }
}

/// The scene of a built-in case with the options' overrides.
pub fn case_scene(case: &str, opts: &VerifyOptions) -> Result<Scene, VerifyError> {
    if !ALL_CASES.contains(&case) {
        return Err(VerifyError::Input(format!(
            "\"{case}\" is not a case with a FEM reference; known: {} (or all)",
            ALL_CASES.join(", ")
        )));
    }
    let text = builtin::scene_text(case).expect("every case is a built-in scene");
    Scene::from_toml(text, &opts.scene_overrides()).map_err(|e| VerifyError::Input(e.to_string()))
}

// ---------------------------------------------------------------------------
// FEM
// ---------------------------------------------------------------------------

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
    fn from_stress(s: Stress, u: [f64; 2]) -> Self {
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

    fn finite(&self) -> bool {
        [self.sxx, self.syy, self.sxy, self.s1, self.s3].iter().all(|v| v.is_finite())
    }
}

/// The FEM solution at a list of points.
#[derive(Debug, Clone)]
pub struct FemSolution {
    /// Region and values by probe id (`None`: outside the FEM solid).
    pub values: HashMap<String, (String, Option<FieldValues>)>,
    /// fenics_ref's OUT.json.
    pub meta: Value,
    /// Wall time of the `python -m fenics_ref solve` process (s).
    pub wall_s: f64,
}

/// Reads fenics_ref's `id,x,y,region,ux,uy,sxx,syy,sxy,szz,s1,s3` CSV.
pub fn read_fem_csv(path: &Path) -> Result<HashMap<String, (String, Option<FieldValues>)>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let header: Vec<String> = r.headers().map_err(|e| e.to_string())?.iter().map(String::from).collect();
    let want = ["id", "x", "y", "region", "ux", "uy", "sxx", "syy", "sxy", "szz", "s1", "s3"];
    if header != want {
        return Err(format!("{}: unexpected header {}", path.display(), header.join(",")));
    }
    let mut out = HashMap::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        let n = |i: usize| rec[i].trim().parse::<f64>().unwrap_or(f64::NAN);
        let v = FieldValues { ux: n(4), uy: n(5), sxx: n(6), syy: n(7), sxy: n(8), szz: n(9), s1: n(10), s3: n(11) };
        let region = rec[3].to_string();
        let v = if region == "outside" || !v.finite() { None } else { Some(v) };
        out.insert(rec[0].to_string(), (region, v));
    }
    Ok(out)
}

/// Runs the FEM reference of `scene` at `points` (id, position) in `dir`
/// (writes `case.json`, `fem_probes.csv`, `fem.csv`, `fem.json`, `fem.vtu`).
pub fn solve_fem(scene: &Scene, points: &[(String, [f64; 2])], dir: &Path) -> Result<FemSolution, VerifyError> {
    let py = python()?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let case_path = dir.join("case.json");
    case_json::write_case_json(scene, None, &case_path).map_err(VerifyError::Input)?;
    let probe_path = dir.join("fem_probes.csv");
    let mut text = String::from("id,x,y\n");
    for (id, p) in points {
        let _ = writeln!(text, "{id},{:?},{:?}", p[0], p[1]);
    }
    std::fs::write(&probe_path, text).map_err(io_err(&probe_path))?;
    let out = dir.join("fem.csv");
    let started = Instant::now();
    let result = Command::new(&py)
        .args(["-m", "fenics_ref", "solve", "--case"])
        .arg(&case_path)
        .arg("--probes")
        .arg(&probe_path)
        .arg("--out")
        .arg(&out)
        .current_dir(repo_root())
        .output()
        .map_err(|e| VerifyError::Fem(format!("cannot start {}: {e}", py.display())))?;
    let wall_s = started.elapsed().as_secs_f64();
    if !result.status.success() {
        return Err(VerifyError::Fem(format!(
            "{} -m fenics_ref solve failed ({}): {}",
            py.display(),
            result.status,
            String::from_utf8_lossy(&result.stderr).trim()
        )));
    }
    let values = read_fem_csv(&out).map_err(VerifyError::Fem)?;
    let meta_path = out.with_extension("json");
    let meta: Value =
        std::fs::read_to_string(&meta_path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    Ok(FemSolution { values, meta, wall_s })
}

// ---------------------------------------------------------------------------
// SPH
// ---------------------------------------------------------------------------

/// The final SPH particle state the comparison needs.
#[derive(Debug, Clone)]
pub struct SphState {
    /// The scene as run.
    pub scene: Scene,
    /// Reference (birth) positions.
    pub reference: Vec<[f64; 2]>,
    /// Displacement since birth (m).
    pub displacement: Vec<[f64; 2]>,
    /// Stress (Pa).
    pub stress: Vec<Stress>,
    /// Solid (true) or void.
    pub solid: Vec<bool>,
    /// Region index.
    pub region: Vec<u16>,
    /// Region names by index.
    pub region_names: Vec<String>,
    /// Cracks (no fit across them).
    pub cracks: Vec<CrackSpec>,
    /// Particle spacing (m).
    pub dx: f64,
    /// Stage summaries.
    pub stages: Vec<StageSummary>,
    /// Total steps.
    pub steps: u64,
    /// Wall time of the run (s), model building included.
    pub wall_s: f64,
    /// Particles (all) and solid particles at the end.
    pub particles: usize,
    /// Solid particles at the end.
    pub solid_particles: usize,
    /// Worker threads.
    pub threads: usize,
}

/// Progress on stderr: each stage's end, and the residual every ~20 s.
struct Progress {
    last: Instant,
    stage: String,
}

impl crate::protocol::Observer for Progress {
    fn stage_started(&mut self, sim: &Simulation, stage: usize) {
        self.stage = sim.model.stages[stage].name.clone();
    }
    fn step_done(&mut self, _sim: &Simulation, r: &crate::protocol::StepReport) {
        if self.last.elapsed().as_secs_f64() > 20.0 {
            eprintln!("  SPH stage {}: step {}, residual {:.2e}", self.stage, r.step, r.residual);
            self.last = Instant::now();
        }
    }
    fn stage_finished(&mut self, _sim: &Simulation, s: &StageSummary) {
        eprintln!("  SPH stage {}: {} steps, residual {:.2e}, {:.1} s", s.name, s.steps, s.residual, s.wall_time_s);
    }
}

/// Runs the SPH scene to equilibrium (all stages); `progress` prints on stderr.
pub fn run_sph(scene: &Scene, progress: bool) -> Result<SphState, VerifyError> {
    let started = Instant::now();
    let model = Model::build(scene).map_err(VerifyError::Input)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(scene.solver.threads)
        .build()
        .map_err(|e| VerifyError::Input(format!("solver.threads = {}: {e}", scene.solver.threads)))?;
    pool.install(|| {
        let mut sim = Simulation::new(model);
        let outcome = if progress {
            protocol::run(&mut sim, &mut Progress { last: Instant::now(), stage: String::new() })
        } else {
            protocol::run(&mut sim, &mut Silent)
        };
        let stages = outcome.stages.map_err(|e| VerifyError::Sph(e.to_string()))?;
        let p = &sim.model.particles;
        let n = p.len();
        Ok(SphState {
            scene: sim.model.scene.clone(),
            reference: p.reference.clone(),
            displacement: (0..n).map(|i| p.displacement(i)).collect(),
            stress: p.stress.clone(),
            solid: p.phase.iter().map(|&ph| ph == Phase::Solid).collect(),
            region: p.region.clone(),
            region_names: sim.model.regions.iter().map(|r| r.name.clone()).collect(),
            cracks: sim.model.cracks.clone(),
            dx: sim.model.lattice.dx,
            stages,
            steps: sim.step,
            wall_s: started.elapsed().as_secs_f64(),
            particles: n,
            solid_particles: p.phase.iter().filter(|&&ph| ph == Phase::Solid).count(),
            threads: rayon::current_num_threads(),
        })
    })
}

/// The solid particles of one region: their indices, reference positions and search grid.
type RegionCloud = (Vec<usize>, Vec<[f64; 2]>, ProbeGrid);

/// SPH values at probes: linear MLS over the visible solid particles of the probe's region.
pub struct SphInterpolator<'a> {
    state: &'a SphState,
    by_region: HashMap<String, RegionCloud>,
    fields: Vec<Vec<f64>>,
}

impl<'a> SphInterpolator<'a> {
    /// Prepares the per-region search grids.
    pub fn new(state: &'a SphState) -> Self {
        let radius = MLS_RADIUS_WIDE * state.dx;
        let mut by_region = HashMap::new();
        for (r, name) in state.region_names.iter().enumerate() {
            let idx: Vec<usize> =
                (0..state.solid.len()).filter(|&i| state.solid[i] && state.region[i] as usize == r).collect();
            if idx.is_empty() {
                continue;
            }
            let pts: Vec<[f64; 2]> = idx.iter().map(|&i| state.reference[i]).collect();
            let grid = ProbeGrid::new(&pts, radius);
            by_region.insert(name.clone(), (idx, pts, grid));
        }
        let n = state.solid.len();
        let mut fields: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(n)).collect();
        for i in 0..n {
            let s = state.stress[i];
            let u = state.displacement[i];
            for (k, v) in [s.xx, s.yy, s.xy, s.zz, u[0], u[1]].into_iter().enumerate() {
                fields[k].push(v);
            }
        }
        SphInterpolator { state, by_region, fields }
    }

    /// The nearest solid particle of `region` that sees `p`: its distance and values
    /// (a diagnostic beside the MLS value: no interpolation at all).
    pub fn nearest(&self, region: &str, p: [f64; 2]) -> Option<(f64, FieldValues)> {
        let (idx, pts, grid) = self.by_region.get(region)?;
        let k = grid
            .near(p)
            .into_iter()
            .filter(|&k| !self.state.cracks.iter().any(|c| segments_cross(p, pts[k as usize], c.a, c.b)))
            .min_by(|&a, &b| {
                let da = (pts[a as usize][0] - p[0]).hypot(pts[a as usize][1] - p[1]);
                let db = (pts[b as usize][0] - p[0]).hypot(pts[b as usize][1] - p[1]);
                da.total_cmp(&db)
            })?;
        let i = idx[k as usize];
        let q = pts[k as usize];
        Some((
            (q[0] - p[0]).hypot(q[1] - p[1]),
            FieldValues::from_stress(self.state.stress[i], self.state.displacement[i]),
        ))
    }

    /// Values at `p` from region `region` and the number of particles in the fit
    /// (`None` where the region has no particles or too few see the probe).
    pub fn at(&self, region: &str, p: [f64; 2]) -> Option<(FieldValues, usize)> {
        let (idx, pts, grid) = self.by_region.get(region)?;
        let visible: Vec<u32> = grid
            .near(p)
            .into_iter()
            .filter(|&k| !self.state.cracks.iter().any(|c| segments_cross(p, pts[k as usize], c.a, c.b)))
            .collect();
        let local: Vec<Vec<f64>> =
            self.fields.iter().map(|f| visible.iter().map(|&k| f[idx[k as usize]]).collect()).collect();
        let local_pts: Vec<[f64; 2]> = visible.iter().map(|&k| pts[k as usize]).collect();
        let cand: Vec<u32> = (0..visible.len() as u32).collect();
        let refs: Vec<&[f64]> = local.iter().map(|v| v.as_slice()).collect();
        for factor in [MLS_RADIUS, MLS_RADIUS_WIDE] {
            let radius = factor * self.state.dx;
            if let Some(v) = mls_linear(&local_pts, &cand, &refs, p, radius) {
                let used = local_pts.iter().filter(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < radius).count();
                let s = Stress::new(v[0], v[1], v[2], v[3]);
                return Some((FieldValues::from_stress(s, [v[4], v[5]]), used));
            }
        }
        None
    }
}

// ---------------------------------------------------------------------------
// Metrics
// ---------------------------------------------------------------------------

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
    /// SPH: mean u_y of the particles of the row just above minus just below, |x| < dx (m);
    /// biased by about ε_yy dx against the face value.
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
    let dx = state.dx;
    let mean = |above: bool| {
        let v: Vec<f64> = (0..state.solid.len())
            .filter(|&i| {
                let q = state.reference[i];
                state.solid[i] && q[0].abs() < dx && (if above { q[1] > 0.0 } else { q[1] < 0.0 }) && q[1].abs() < dx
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
    }
}

// ---------------------------------------------------------------------------
// One case end to end
// ---------------------------------------------------------------------------

/// The result of verifying one case.
pub struct CaseResult {
    /// The metrics.
    pub metrics: CaseMetrics,
    /// The compared values.
    pub comparison: Comparison,
    /// The SPH state.
    pub sph: SphState,
    /// The FEM solution.
    pub fem: FemSolution,
    /// Figures written (relative to the case directory).
    pub figures: Vec<String>,
}

/// Half-size of the window shown in the maps.
fn map_window(scene: &Scene) -> f64 {
    let half = 0.5 * scene.domain.width.min(scene.domain.height);
    match scene.case {
        Some(CaseSpec::LinedTunnel { span, height, .. }) => (1.6 * span.max(height)).min(half),
        Some(CaseSpec::LinedCircular { excavation_radius: r, .. }) | Some(CaseSpec::Kirsch { radius: r, .. }) => {
            (3.0 * r).min(half)
        }
        _ => half,
    }
}

/// A dense grid of points (id "map-k") for the FEM field map (not part of the metrics).
fn map_points(scene: &Scene) -> (Vec<(String, [f64; 2])>, f64) {
    let w = map_window(scene);
    let n = 90;
    let step = 2.0 * w / n as f64;
    let mut pts = Vec::new();
    for j in 0..n {
        for i in 0..n {
            let p = [-w + (i as f64 + 0.5) * step, -w + (j as f64 + 0.5) * step];
            if probes::region_of(scene, p) != "outside" {
                pts.push((format!("map-{}", j * n + i), p));
            }
        }
    }
    (pts, step)
}

/// Verifies one case: FEM, SPH, comparison, files in `dir` (the case's directory).
pub fn run_case(case: &str, opts: &VerifyOptions, dir: &Path) -> Result<CaseResult, VerifyError> {
    let scene = case_scene(case, opts)?;
    let probe_file = probes::reference_path(case);
    let probe_list = probes::read_csv(&probe_file).map_err(VerifyError::Input)?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let (map, map_step) = map_points(&scene);
    let mut points: Vec<(String, [f64; 2])> = probe_list.iter().map(|p| (p.id.clone(), [p.x, p.y])).collect();
    points.extend(map.iter().cloned());
    let say = |m: &str| {
        if !opts.quiet {
            eprintln!("verify {case}: {m}");
        }
    };
    say("FEM reference ...");
    let fem = solve_fem(&scene, &points, dir)?;
    say(&format!("FEM done in {:.1} s; SPH dx = {} ({}) ...", fem.wall_s, scene.domain.dx, scene.solver.kernel));
    let sph = run_sph(&scene, !opts.quiet)?;
    say(&format!("SPH done: {} steps in {:.1} s", sph.steps, sph.wall_s));
    let comparison = compare(&sph, &fem, &probe_list);
    let metrics = case_metrics(case, &sph, &fem, &comparison);
    write_probe_values(&dir.join("probes.csv"), &comparison)?;
    let text = serde_json::to_string_pretty(&metrics).expect("metrics serialise");
    let mpath = dir.join("metrics.json");
    std::fs::write(&mpath, text + "\n").map_err(io_err(&mpath))?;
    let figures = if opts.plots { write_figures(dir, &sph, &fem, &comparison, &map, map_step)? } else { Vec::new() };
    Ok(CaseResult { metrics, comparison, sph, fem, figures })
}

fn fmt_opt(v: Option<f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{v:?}"),
        _ => "NaN".into(),
    }
}

/// Writes `probes.csv`: id, x, y, set, kind, region, s, fem_region, sph_support, SPH and FEM values, errors.
pub fn write_probe_values(path: &Path, cmp: &Comparison) -> Result<(), VerifyError> {
    let comps = ["sxx", "syy", "sxy", "szz", "s1", "s3", "ux", "uy"];
    let mut s = String::from("id,x,y,set,kind,region,s,fem_region,sph_support");
    for pre in ["sph", "fem"] {
        for c in comps {
            let _ = write!(s, ",{pre}_{c}");
        }
    }
    s.push_str(",err_s1,err_s3,err_sxx,err_syy,err_sxy,nearest_dist,nearest_s1,nearest_s3\n");
    for (((p, sph), fem), near) in cmp.probes.iter().zip(&cmp.sph).zip(&cmp.fem).zip(&cmp.nearest) {
        let _ = write!(
            s,
            "{},{:?},{:?},{},{},{},{:?},{},{}",
            p.id,
            p.x,
            p.y,
            p.set,
            p.kind.name(),
            p.region,
            p.s,
            fem.0,
            sph.map_or(0, |v| v.1)
        );
        for v in [sph.map(|v| v.0), fem.1] {
            for c in comps {
                let _ = write!(s, ",{}", fmt_opt(v.map(|v| v.get(c))));
            }
        }
        for c in ["s1", "s3", "sxx", "syy", "sxy"] {
            let e = match (sph, fem.1) {
                (Some(a), Some(b)) => Some(a.0.get(c) - b.get(c)),
                _ => None,
            };
            let _ = write!(s, ",{}", fmt_opt(e));
        }
        let _ = write!(
            s,
            ",{},{},{}",
            fmt_opt(near.map(|n| n.0)),
            fmt_opt(near.map(|n| n.1.s1)),
            fmt_opt(near.map(|n| n.1.s3))
        );
        s.push('\n');
    }
    std::fs::write(path, s).map_err(io_err(path))
}

fn plot_err(e: plot::PlotError) -> VerifyError {
    VerifyError::Io(e.to_string())
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Figures: per probe line σ1, σ3 of both with the error underneath; σ1 maps of the
/// SPH particles and the FEM field; SPH − FEM σ1 at the probes.
fn write_figures(
    dir: &Path,
    sph: &SphState,
    fem: &FemSolution,
    cmp: &Comparison,
    map: &[(String, [f64; 2])],
    map_step: f64,
) -> Result<Vec<String>, VerifyError> {
    let mut figs = Vec::new();
    let case = sph.scene.case.as_ref().map_or("?", |c| c.kind_name());
    let mpa = 1e-6;
    for set in probes::set_names(&cmp.probes) {
        if set == "grid" || set == "named" {
            continue;
        }
        let mut rows: Vec<usize> = (0..cmp.probes.len()).filter(|&i| cmp.probes[i].set == set).collect();
        rows.sort_by(|&a, &b| cmp.probes[a].s.total_cmp(&cmp.probes[b].s));
        let s: Vec<f64> = rows.iter().map(|&i| cmp.probes[i].s).collect();
        let get = |i: usize, sph_side: bool, c: &str| -> f64 {
            let v = if sph_side { cmp.sph[i].map(|v| v.0) } else { cmp.fem[i].1 };
            v.map_or(f64::NAN, |v| v.get(c) * mpa)
        };
        let col = |sph_side: bool, c: &str| -> Vec<f64> { rows.iter().map(|&i| get(i, sph_side, c)).collect() };
        let (a1, b1, a3, b3) = (col(true, "s1"), col(false, "s1"), col(true, "s3"), col(false, "s3"));
        let e1: Vec<f64> = a1.iter().zip(&b1).map(|(a, b)| a - b).collect();
        let e3: Vec<f64> = a3.iter().zip(&b3).map(|(a, b)| a - b).collect();
        let label = cmp.probes[rows[0]].s_label.clone();
        let singular = rows.iter().any(|&i| cmp.probes[i].kind == ProbeKind::Singular);
        let title =
            format!("{case}: {set} (dx = {} m){}", sph.dx, if singular { ", incl. singular probes" } else { "" });
        let name = format!("line-{set}.png");
        plot::line_with_error(
            &dir.join(&name),
            &title,
            &label,
            "stress (MPa, tension +)",
            &[
                Series::line_points("SPH σ1", &s, &a1),
                Series::line("FEM σ1", &s, &b1),
                Series::line_points("SPH σ3", &s, &a3),
                Series::line("FEM σ3", &s, &b3),
            ],
            "SPH − FEM (MPa)",
            &[Series::line_points("σ1 error", &s, &e1), Series::line_points("σ3 error", &s, &e3)],
        )
        .map_err(plot_err)?;
        figs.push(name);
    }
    let w = map_window(&sph.scene);
    let inside = |p: [f64; 2]| p[0].abs() <= w && p[1].abs() <= w;
    let fem_pts: Vec<[f64; 2]> = map.iter().map(|m| m.1).collect();
    let fem_s1: Vec<f64> =
        map.iter().map(|m| fem.values.get(&m.0).and_then(|v| v.1).map_or(f64::NAN, |v| v.s1 * mpa)).collect();
    let range = (percentile(fem_s1.clone(), 0.01), percentile(fem_s1.clone(), 0.99));
    let range = (range.0.is_finite() && range.1 > range.0).then_some(range);
    let (mut sp, mut sv) = (Vec::new(), Vec::new());
    for i in 0..sph.solid.len() {
        if sph.solid[i] && inside(sph.reference[i]) {
            sp.push(sph.reference[i]);
            sv.push(sph.stress[i].principal_in_plane().0 * mpa);
        }
    }
    let unit = "x (m)";
    let opts =
        MapOptions { x_label: unit, y_label: "y (m)", colour_map: ColourMap::Viridis, range, marker_size: sph.dx };
    plot::scatter_map(
        &dir.join("map-sph-s1.png"),
        &format!("{case}: SPH σ1 at the particles (dx = {} m)", sph.dx),
        &sp,
        &sv,
        "σ1 (MPa)",
        &opts,
    )
    .map_err(plot_err)?;
    figs.push("map-sph-s1.png".into());
    let opts_f = MapOptions { marker_size: map_step, ..opts };
    plot::scatter_map(
        &dir.join("map-fem-s1.png"),
        &format!("{case}: FEM σ1 (P2, at a {}×{} grid)", 90, 90),
        &fem_pts,
        &fem_s1,
        "σ1 (MPa)",
        &opts_f,
    )
    .map_err(plot_err)?;
    figs.push("map-fem-s1.png".into());
    let (mut ep, mut ev) = (Vec::new(), Vec::new());
    for (i, p) in cmp.probes.iter().enumerate() {
        if let (Some(a), Some(b)) = (cmp.sph[i], cmp.fem[i].1)
            && inside([p.x, p.y])
        {
            ep.push([p.x, p.y]);
            ev.push((a.0.s1 - b.s1) * mpa);
        }
    }
    let e_max = percentile(ev.iter().map(|v| v.abs()).collect(), 0.98);
    let opts_e = MapOptions {
        colour_map: ColourMap::Diverging,
        range: (e_max.is_finite() && e_max > 0.0).then_some((-e_max, e_max)),
        marker_size: 0.012 * 2.0 * w,
        ..opts
    };
    plot::scatter_map(
        &dir.join("map-error-s1.png"),
        &format!("{case}: SPH − FEM σ1 at the probes (colour range ±98th percentile)"),
        &ep,
        &ev,
        "σ1 error (MPa)",
        &opts_e,
    )
    .map_err(plot_err)?;
    figs.push("map-error-s1.png".into());
    Ok(figs)
}

// ---------------------------------------------------------------------------
// Report
// ---------------------------------------------------------------------------

fn pct(v: f64) -> String {
    if v.is_finite() { format!("{:.2} %", 100.0 * v) } else { "–".into() }
}

fn mpa(v: Option<&f64>) -> String {
    match v {
        Some(v) if v.is_finite() => format!("{:.4}", v * 1e-6),
        _ => "–".into(),
    }
}

fn group_row(name: &str, g: &GroupMetrics) -> String {
    format!(
        "| {name} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
        g.n,
        pct(g.tensor_rel_l2),
        g.tensor_rel_l2_change.map_or("–".into(), pct),
        pct(*g.rel_l2.get("s1").unwrap_or(&f64::NAN)),
        pct(*g.rel_l2.get("s3").unwrap_or(&f64::NAN)),
        mpa(g.max_abs.get("s1")),
        mpa(g.max_abs.get("s3")),
        g.max_abs_at.get("s1").map_or("–", |s| s.as_str()),
    )
}

const GROUP_HEAD: &str = "| probes | n | tensor rel. L2 | rel. L2 of the change | σ1 rel. L2 | σ3 rel. L2 | max abs Δσ1 (MPa) | max abs Δσ3 (MPa) | worst σ1 at |\n|---|---|---|---|---|---|---|---|---|\n";

/// The Markdown section of one case.
pub fn case_markdown(r: &CaseResult, link_prefix: &str) -> String {
    let m = &r.metrics;
    let mut s = String::new();
    let _ = writeln!(s, "## {}\n", m.case);
    let _ = writeln!(s, "| parameter | value |\n|---|---|");
    let fem_cells = r.fem.meta.pointer("/mesh/cells").map_or("?".into(), |v| v.to_string());
    let fem_dofs = r.fem.meta.get("dofs").map_or("?".into(), |v| v.to_string());
    for (k, v) in [
        ("dx (m)", format!("{}", m.dx)),
        ("particles (solid at the end)", format!("{} ({})", m.particles, m.solid_particles)),
        ("kernel, κ = h/dx", format!("{}, {}", m.kernel, m.kappa)),
        ("kernel-gradient correction", format!("{}", m.correction)),
        ("CFL, tolerance", format!("{}, {:e}", m.cfl, m.tolerance)),
        ("SPH steps, wall time", format!("{}, {:.1} s on {} threads", m.steps, m.sph_wall_s, m.threads)),
        ("FEM cells, dofs, wall time", format!("{fem_cells}, {fem_dofs}, {:.1} s", m.fem_wall_s)),
        ("MLS radius", format!("{:.4} m (2.5 dx; 3.5 dx where too few particles see the probe)", m.mls_radius)),
    ] {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    let _ = writeln!(
        s,
        "\nStages: {}\n",
        m.stages
            .iter()
            .map(|st| format!("{} ({} steps, residual {:.1e})", st.name, st.steps, st.residual))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let _ = write!(s, "### Regular probes\n\n{GROUP_HEAD}");
    let mut keys: Vec<&String> = m.regular.keys().collect();
    keys.sort_by_key(|k| (k.as_str() != "all", k.to_string()));
    for k in keys {
        s.push_str(&group_row(&format!("all sets, {k}"), &m.regular[k]));
    }
    for (name, g) in &m.sets {
        s.push_str(&group_row(name, g));
    }
    s.push_str(&group_row("diagnostic: nearest particle, no MLS", &m.regular_nearest_particle));
    if let (Some(g), Some(r)) = (&m.singular, m.exclusion_radius) {
        let _ = write!(
            s,
            "\n### Singular probes (within {r} m = 0.5 a of a crack tip)\n\nNot in the rows above. The FEM has no quarter-point elements; neither solver resolves the tip field here.\n\n{GROUP_HEAD}"
        );
        s.push_str(&group_row("singular", g));
    }
    if let Some(c) = &m.crack_opening {
        let _ = writeln!(
            s,
            "\n### Crack opening at x = 0\n\n| SPH (MLS to the faces) | SPH (rows ±dx/2) | FEM 2 u_y(0, 0+) | infinite plane | SPH error | SPH rows error |\n|---|---|---|---|---|---|\n| {:.4e} m | {:.4e} m | {:.4e} m | {:.4e} m | {} | {} |",
            c.sph,
            c.sph_rows,
            c.fem,
            c.infinite_plane,
            pct(c.rel_error),
            pct(c.rel_error_rows)
        );
    }
    if let Some(d) = m.displacement_rel_l2 {
        let _ = writeln!(s, "\nDisplacement rel. L2 over the regular probes (same gauge in both): {}", pct(d));
    }
    let _ = writeln!(
        s,
        "\n### Named points\n\n| point | region | SPH σ1 | FEM σ1 | SPH σ3 | FEM σ3 | Δσ1 | Δσ3 | rel. tensor error |\n|---|---|---|---|---|---|---|---|---|"
    );
    for n in &m.named {
        let g = |v: &Option<FieldValues>, c: &str| mpa(v.as_ref().map(|v| v.get(c)).as_ref());
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            n.id,
            n.region,
            g(&n.sph, "s1"),
            g(&n.fem, "s1"),
            g(&n.sph, "s3"),
            g(&n.fem, "s3"),
            mpa(n.error.get("s1")),
            mpa(n.error.get("s3")),
            pct(n.tensor_rel)
        );
    }
    let _ = writeln!(s, "\n(stresses in MPa, tension positive)\n");
    if !m.region_mismatches.is_empty() {
        let _ = writeln!(s, "Region mismatches (probe file vs FEM): {}\n", m.region_mismatches.join("; "));
    }
    if !r.figures.is_empty() {
        let _ = writeln!(s, "### Figures\n");
        for f in &r.figures {
            let _ = writeln!(s, "![{f}]({link_prefix}{f})\n");
        }
    }
    s
}

fn markdown_to_html(md: &str) -> String {
    // A minimal converter for the subset written by case_markdown: headings, tables, images, paragraphs.
    let esc = |t: &str| t.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;");
    let mut html = String::new();
    let mut in_table = false;
    for line in md.lines() {
        let l = line.trim();
        if l.starts_with('|') {
            if l.starts_with("|---") {
                continue;
            }
            let cells: Vec<&str> = l.trim_matches('|').split('|').map(str::trim).collect();
            if !in_table {
                html.push_str("<table>\n<tr>");
                for c in &cells {
                    let _ = write!(html, "<th>{}</th>", esc(c));
                }
                html.push_str("</tr>\n");
                in_table = true;
            } else {
                html.push_str("<tr>");
                for c in &cells {
                    let _ = write!(html, "<td>{}</td>", esc(c));
                }
                html.push_str("</tr>\n");
            }
            continue;
        }
        if in_table {
            html.push_str("</table>\n");
            in_table = false;
        }
        if let Some(h) = l.strip_prefix("### ") {
            let _ = writeln!(html, "<h3>{}</h3>", esc(h));
        } else if let Some(h) = l.strip_prefix("## ") {
            let _ = writeln!(html, "<h2>{}</h2>", esc(h));
        } else if let Some(h) = l.strip_prefix("# ") {
            let _ = writeln!(html, "<h1>{}</h1>", esc(h));
        } else if let Some(rest) = l.strip_prefix("![") {
            if let Some((alt, src)) = rest.split_once("](") {
                let src = src.trim_end_matches(')');
                let _ =
                    writeln!(html, "<p><img src=\"{}\" alt=\"{}\" style=\"max-width:100%\"></p>", esc(src), esc(alt));
            }
        } else if !l.is_empty() {
            let _ = writeln!(html, "<p>{}</p>", esc(l));
        }
    }
    if in_table {
        html.push_str("</table>\n");
    }
    format!(
        "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>iksph verify</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:auto}}table{{border-collapse:collapse;margin:8px 0}}td,th{{border:1px solid #bbb;padding:3px 7px;font-size:90%}}</style></head><body>\n{html}</body></html>\n"
    )
}

const METHOD_NOTE: &str = "SPH values at a probe: linear moving least squares (exact for linear fields) over the solid particles of the probe's region that see the probe (no fit across the rock–lining interface or the crack), at the particles' reference positions, radius 2.5 dx. Errors: relative L2 = √Σ|σ_SPH − σ_FEM|² / √Σ|σ_FEM|² over the regular probes (in-plane tensor, Frobenius); for the lined tunnel the rock stresses are total (σ0 + increments) and the lining stresses incremental in both solvers, and the \"change\" norm divides by √Σ|σ_FEM − σ0|² (rock) instead. Probe sets: reference/probes/<case>.csv.";

/// Writes `DIR/metrics.json`, `DIR/report.md` and `DIR/index.html` over the cases run.
pub fn write_report(out: &Path, results: &[CaseResult], failures: &[(String, String)]) -> Result<(), VerifyError> {
    let mut md = String::from("# iksph verify: SPH against the FEniCSx reference\n\n");
    let _ = writeln!(md, "{METHOD_NOTE}\n");
    let _ = writeln!(
        md,
        "| case | dx (m) | particles | SPH wall (s) | FEM wall (s) | tensor rel. L2 (regular) | crack opening error |\n|---|---|---|---|---|---|---|"
    );
    for r in results {
        let m = &r.metrics;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.1} | {:.1} | {} | {} |",
            m.case,
            m.dx,
            m.particles,
            m.sph_wall_s,
            m.fem_wall_s,
            pct(m.regular["all"].tensor_rel_l2),
            m.crack_opening.as_ref().map_or("–".into(), |c| pct(c.rel_error))
        );
    }
    for (c, e) in failures {
        let _ = writeln!(md, "\nFAILED {c}: {e}");
    }
    md.push('\n');
    for r in results {
        md.push_str(&case_markdown(r, &format!("{}/", r.metrics.case)));
    }
    let p = out.join("report.md");
    std::fs::write(&p, &md).map_err(io_err(&p))?;
    let p = out.join("index.html");
    std::fs::write(&p, markdown_to_html(&md)).map_err(io_err(&p))?;
    let all: serde_json::Map<String, Value> = results
        .iter()
        .map(|r| (r.metrics.case.clone(), serde_json::to_value(&r.metrics).expect("metrics serialise")))
        .collect();
    let v = serde_json::json!({"cases": all, "failures": failures});
    let p = out.join("metrics.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).expect("json") + "\n").map_err(io_err(&p))?;
    Ok(())
}

/// `iksph verify [CASE...] [--dx DX] [--kernel K] [--set KEY=VALUE ...] [--out DIR]`.
///
/// `cases` empty: crack-block and lined-tunnel; `all`: every case with a FEM reference.
/// Exit status 0 when every case ran (the error bounds are the tests' business),
/// 2 on bad input or a missing venv, 3 when a solver failed.
pub fn verify_command(
    cases: &[String],
    dx: Option<f64>,
    kernel: Option<String>,
    overrides: &[String],
    out: &Path,
    quiet: bool,
) -> ExitCode {
    let names: Vec<String> = if cases.is_empty() {
        DEFAULT_CASES.iter().map(|s| s.to_string()).collect()
    } else if cases.iter().any(|c| c == "all") {
        ALL_CASES.iter().map(|s| s.to_string()).collect()
    } else {
        cases.to_vec()
    };
    for c in &names {
        if !ALL_CASES.contains(&c.as_str()) {
            eprintln!("error: \"{c}\" is not a case with a FEM reference; known: {} (or all)", ALL_CASES.join(", "));
            return ExitCode::from(BAD_INPUT);
        }
    }
    if let Err(e) = python() {
        eprintln!("error: {e}");
        return ExitCode::from(BAD_INPUT);
    }
    let opts = VerifyOptions { dx, kernel, overrides: overrides.to_vec(), quiet, plots: true };
    if let Err(e) = std::fs::create_dir_all(out) {
        eprintln!("error: cannot create {}: {e}", out.display());
        return ExitCode::FAILURE;
    }
    let mut results = Vec::new();
    let mut failures = Vec::new();
    let mut code = 0u8;
    for c in &names {
        match run_case(c, &opts, &out.join(c)) {
            Ok(r) => {
                if !quiet {
                    let m = &r.metrics;
                    eprintln!(
                        "verify {c}: tensor rel. L2 {} over {} regular probes{}",
                        pct(m.regular["all"].tensor_rel_l2),
                        m.regular["all"].n,
                        m.crack_opening
                            .as_ref()
                            .map_or(String::new(), |o| format!(", crack opening error {}", pct(o.rel_error)))
                    );
                }
                results.push(r);
            }
            Err(e) => {
                eprintln!("error: verify {c}: {e}");
                code = code.max(match e {
                    VerifyError::Input(_) | VerifyError::NoVenv(_) => BAD_INPUT,
                    VerifyError::Fem(_) | VerifyError::Sph(_) => SOLVER_FAILED,
                    VerifyError::Io(_) => 1,
                });
                failures.push((c.clone(), e.to_string()));
            }
        }
    }
    if let Err(e) = write_report(out, &results, &failures) {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    if !quiet {
        eprintln!("report: {}", out.join("index.html").display());
    }
    ExitCode::from(code)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state_with(scene: &str, overrides: &[&str]) -> SphState {
        let s = Scene::from_toml(
            builtin::scene_text(scene).unwrap(),
            &overrides.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        )
        .unwrap();
        let model = Model::build(&s).unwrap();
        let p = &model.particles;
        let n = p.len();
        SphState {
            scene: s.clone(),
            reference: p.reference.clone(),
            displacement: vec![[0.0; 2]; n],
            stress: p.stress.clone(),
            solid: p.phase.iter().map(|&ph| ph == Phase::Solid).collect(),
            region: p.region.clone(),
            region_names: model.regions.iter().map(|r| r.name.clone()).collect(),
            cracks: model.cracks.clone(),
            dx: model.lattice.dx,
            stages: vec![],
            steps: 0,
            wall_s: 0.0,
            particles: n,
            solid_particles: 0,
            threads: 1,
        }
    }

    fn linear(p: [f64; 2]) -> Stress {
        Stress::new(1e6 + 3e6 * p[0] - 2e6 * p[1], -2e6 + 5e5 * p[0], 7e5 * p[1] - 1e5, 0.25e6 * p[0])
    }

    /// The interpolation is exact for a linear stress and displacement field on the
    /// real particle clouds: the cut cells at the hole, a lining band of 3 particles, both
    /// sides of the crack (and a crack is not fitted across).
    #[test]
    fn interpolation_is_exact_for_linear_fields_on_the_case_clouds() {
        for (scene, ov) in [
            ("kirsch", vec!["domain.dx=0.25"]),
            ("lined-circular", vec!["domain.dx=0.2"]),
            ("crack-block", vec!["domain.dx=0.02"]),
            ("lined-tunnel", vec!["domain.dx=0.5"]),
        ] {
            let mut st = state_with(scene, &ov);
            // lined tunnel: make the lining solid (as after stage 3) for the test
            for i in 0..st.solid.len() {
                let name = &st.region_names[st.region[i] as usize];
                st.solid[i] = name != "hole" && name != "water" && name != "core";
                let q = st.reference[i];
                st.stress[i] = linear(q);
                st.displacement[i] = [1e-3 * q[0] - 2e-4 * q[1], 3e-4 * q[1] + 1e-5];
            }
            let probes = probes::read_csv(&probes::reference_path(scene)).unwrap();
            let interp = SphInterpolator::new(&st);
            let mut checked = 0;
            for p in &probes {
                let q = [p.x, p.y];
                let Some((v, n)) = interp.at(&p.region, q) else { continue };
                assert!(n >= 3);
                let e = linear(q);
                for (got, want) in [(v.sxx, e.xx), (v.syy, e.yy), (v.sxy, e.xy), (v.szz, e.zz)] {
                    assert!((got - want).abs() < 1e-6, "{scene} {}: {got} vs {want}", p.id);
                }
                let (s1, _) = e.principal_in_plane();
                assert!((v.s1 - s1).abs() < 1e-6);
                assert!((v.ux - (1e-3 * q[0] - 2e-4 * q[1])).abs() < 1e-15, "{scene} {}", p.id);
                checked += 1;
            }
            assert!(
                checked as f64 > 0.97 * probes.len() as f64,
                "{scene}: only {checked} of {} probes have a value",
                probes.len()
            );
        }
    }

    #[test]
    fn no_fit_across_the_crack() {
        let mut st = state_with("crack-block", &["domain.dx=0.02"]);
        // a displacement jump across the crack: +1 above, −1 below
        for i in 0..st.solid.len() {
            let q = st.reference[i];
            st.displacement[i] = [0.0, if q[1] > 0.0 { 1.0 } else { -1.0 }];
        }
        let interp = SphInterpolator::new(&st);
        let up = interp.at("block", [0.0, 1e-9]).unwrap().0.uy;
        let down = interp.at("block", [0.0, -1e-9]).unwrap().0.uy;
        assert!((up - 1.0).abs() < 1e-12 && (down + 1.0).abs() < 1e-12, "{up} {down}");
        // beyond the tip the two sides mix (no crack there)
        let ahead = interp.at("block", [0.2, 1e-9]).unwrap().0.uy;
        assert!(ahead.abs() < 0.9, "{ahead}");
    }

    #[test]
    fn no_fit_across_the_lining_interface() {
        let mut st = state_with("lined-circular", &["domain.dx=0.1"]);
        for i in 0..st.solid.len() {
            let name = &st.region_names[st.region[i] as usize];
            st.stress[i] =
                if name == "lining" { Stress::new(5.0, 0.0, 0.0, 0.0) } else { Stress::new(-3.0, 0.0, 0.0, 0.0) };
        }
        let interp = SphInterpolator::new(&st);
        assert!((interp.at("lining", [3.05 - 1e-4, 0.0]).unwrap().0.sxx - 5.0).abs() < 1e-12);
        assert!((interp.at("rock", [3.05 + 1e-3, 0.0]).unwrap().0.sxx + 3.0).abs() < 1e-12);
        assert!(interp.at("water", [0.0, 0.0]).is_none(), "voids are never interpolated");
    }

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

    #[test]
    fn unknown_case_is_bad_input() {
        assert!(matches!(case_scene("nope", &VerifyOptions::default()), Err(VerifyError::Input(_))));
        let o = VerifyOptions { dx: Some(0.05), kernel: Some("wendland-c2".into()), ..Default::default() };
        let s = case_scene("crack-block", &o).unwrap();
        assert_eq!(s.domain.dx, 0.05);
        assert_eq!(s.solver.kernel, "wendland-c2");
    }

    #[test]
    fn html_has_tables_and_images() {
        let h = markdown_to_html("# T\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n![f](x/f.png)\n");
        assert!(h.contains("<th>a</th>") && h.contains("<td>2</td>") && h.contains("<img src=\"x/f.png\""));
    }
}
