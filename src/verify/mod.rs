//! `iksph verify`: the SPH solution of a built-in case against the FEniCSx
//! reference (`fenics_ref`) on common probes.
//!
//! For each case:
//! 1. the case JSON is written from the scene ([`crate::io::case_json`]) and the FEM is
//!    run on it (`<venv>/bin/python -m fenics_ref solve`), at the probes of
//!    `reference/probes/<case>.csv` ([`crate::verify::probes`]) and at a dense map grid;
//! 2. the SPH scene runs to equilibrium (every stage relaxed to `solver.tolerance`);
//! 3. SPH values at a probe come from [`mls::mls_linear`] (moving least squares,
//!    linear basis: exact for any field linear in x and y, tested in `mls` and
//!    in `sph_state`) over **solid particles of the probe's region** (rock, lining, block)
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
//!    user probe files (`--probes FILE.csv`, [`probes::read_user_probes`]) add points that both
//!    solvers evaluate the same way and that the report lists as the sets `user:<file stem>`,
//!    outside every built-in metric and gate;
//! 5. `DIR/<case>/probes.csv`, `DIR/<case>/metrics.json`, the plots, and over all
//!    cases `DIR/metrics.json`, `DIR/report.md`, `DIR/index.html`; the report leads with the
//!    verdict over the gates of `reference/crosscheck.toml` that the run covers ([`verdict`]).
//!
//! Stress conventions agree between the two (case-json.md): lined-tunnel rock
//! stresses are total (σ0 + increments), lining stresses incremental (born
//! stress-free). Displacements are compared only where both solvers use the same
//! gauge: the lined tunnel (rock since the in-situ state, lining since birth, both
//! with the same rollers) and the crack opening (a difference, gauge-free). The
//! kirsch and lined-circular SPH models carry exact tractions on every edge and
//! have a free rigid motion, and the kirsch SPH starts from the far-field state,
//! so their displacements are not compared.

pub mod case_report;
pub mod converge;
pub mod error;
pub mod fem;
pub mod metrics;
pub mod mls;
pub mod probes;
pub mod sph_state;
pub mod timing;
pub mod verdict;

use std::path::{Path, PathBuf};

pub use case_report::{case_markdown, pct, write_probe_values, write_report};
pub use error::VerifyError;
pub use fem::{FemSolution, python, read_fem_csv, repo_root, solve_fem};
pub use metrics::{
    COMPONENTS, CaseMetrics, Comparison, CrackOpening, FieldValues, GroupMetrics, NamedPoint, UserComparison,
    UserSetMetrics, case_metrics, compare, compare_user, gated_values, group_metrics,
};
pub use sph_state::{SphInterpolator, SphState, run_sph};

use crate::config::builtin;
use crate::config::{CaseSpec, Layout, Scene};
use crate::model::Model;
use error::io_err;

/// The cases `iksph verify` runs without arguments: the two that the project must cross-check.
pub const DEFAULT_CASES: &[&str] = &["crack-block", "lined-tunnel"];
/// Every case with a FEM reference (`all`).
pub const ALL_CASES: &[&str] = &["crack-block", "lined-tunnel", "lined-circular", "kirsch"];
/// MLS radius in particle spacings.
pub const MLS_RADIUS: f64 = 2.5;
/// MLS radius (in spacings) of the second try where the first finds too few particles.
pub const MLS_RADIUS_WIDE: f64 = 3.5;

/// What a verification run needs besides the case.
#[derive(Debug, Clone, Default)]
pub struct VerifyOptions {
    /// Particle spacing override (`domain.dx`); a fitted layout's `domain.near_dx` scales with
    /// it (the scene's grading kept) unless the overrides set it.
    pub dx: Option<f64>,
    /// Kernel override (`solver.kernel`).
    pub kernel: Option<String>,
    /// Further scene overrides `key=value` (as `iksph run --set`).
    pub overrides: Vec<String>,
    /// No progress output.
    pub quiet: bool,
    /// Write the figures.
    pub plots: bool,
    /// User probe sets, read and checked against the case's scene ([`probes::read_user_probes`]).
    pub user_probes: Vec<probes::UserProbeSet>,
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

/// The scene of a built-in case with the options' overrides.
pub fn case_scene(case: &str, opts: &VerifyOptions) -> Result<Scene, VerifyError> {
    if !ALL_CASES.contains(&case) {
        return Err(VerifyError::Input(format!(
            "\"{case}\" is not a case with a FEM reference; known: {} (or all)",
            ALL_CASES.join(", ")
        )));
    }
    let text = builtin::scene_text(case).expect("every case is a built-in scene");
    let mut overrides = opts.scene_overrides();
    let sets_near = opts.overrides.iter().any(|o| o.split('=').next().is_some_and(|k| k.trim() == "domain.near_dx"));
    if let Some(dx) = opts.dx
        && !sets_near
    {
        let scene = Scene::from_toml(text, &VerifyOptions { dx: None, ..opts.clone() }.scene_overrides())?;
        if let (Layout::Fitted, Some(near)) = (scene.domain.layout, scene.domain.near_dx) {
            overrides.push(format!("domain.near_dx={:?}", near * dx / scene.domain.dx));
        }
    }
    Ok(Scene::from_toml(text, &overrides)?)
}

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
    /// The user probe sets' values.
    pub user: Vec<UserComparison>,
}

/// Half-size of the window shown in the maps.
pub(crate) fn map_window(scene: &Scene) -> f64 {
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
    for set in &opts.user_probes {
        points.extend(set.probes.iter().map(|p| (set.fem_id(p), [p.x, p.y])));
    }
    let say = |m: &str| {
        if !opts.quiet {
            eprintln!("verify {case}: {m}");
        }
    };
    // the SPH model first: a scene that does not build is bad input before any FEM time is spent
    let model = Model::build(&scene)?;
    say("FEM reference ...");
    let fem = solve_fem(&scene, &points, dir)?;
    say(&format!("FEM done in {:.1} s; SPH dx = {} ({}) ...", fem.wall_s, scene.domain.dx, scene.solver.kernel));
    let sph = run_sph(model, !opts.quiet)?;
    say(&format!("SPH done: {} steps in {:.1} s", sph.steps, sph.wall_s));
    let comparison = compare(&sph, &fem, &probe_list);
    let mut metrics = case_metrics(case, &sph, &fem, &comparison);
    let user: Vec<UserComparison> = opts.user_probes.iter().map(|set| compare_user(&sph, &fem, set)).collect();
    metrics.user_probes = user.iter().map(|u| u.metrics(&scene)).collect();
    write_probe_values(&dir.join("probes.csv"), &comparison, &user)?;
    let text = serde_json::to_string_pretty(&metrics).expect("metrics serialise");
    let mpath = dir.join("metrics.json");
    std::fs::write(&mpath, text + "\n").map_err(io_err(&mpath))?;
    let figures =
        if opts.plots { case_report::write_figures(dir, &sph, &fem, &comparison, &map, map_step)? } else { Vec::new() };
    Ok(CaseResult { metrics, comparison, sph, fem, figures, user })
}

/// The outcome of `iksph verify` over its cases.
pub struct VerifyRun {
    /// The cases verified.
    pub results: Vec<CaseResult>,
    /// The cases that could not be verified, with why (also listed in the report).
    pub failures: Vec<(String, VerifyError)>,
}

/// The user probe sets of `--probes` for the one case they belong to, read and checked before any
/// work (a bad file is [`VerifyError::Input`] naming the file and the line).
pub fn user_probe_sets(
    cases: &[String],
    files: &[PathBuf],
    opts: &VerifyOptions,
) -> Result<Vec<probes::UserProbeSet>, VerifyError> {
    if files.is_empty() {
        return Ok(Vec::new());
    }
    let [case] = cases else {
        return Err(VerifyError::Input(format!(
            "--probes gives points of one case's model; name exactly one case (got {})",
            cases.join(", ")
        )));
    };
    let scene = case_scene(case, opts)?;
    let mut sets: Vec<probes::UserProbeSet> = Vec::new();
    for f in files {
        let set = probes::read_user_probes(f, &scene).map_err(VerifyError::Input)?;
        if let Some(other) = sets.iter().find(|s| s.name == set.name) {
            return Err(VerifyError::Input(format!(
                "{}: the set {} is already given by {} (the file stem names the set)",
                f.display(),
                set.name,
                other.file.display()
            )));
        }
        sets.push(set);
    }
    Ok(sets)
}

/// `iksph verify [CASE...] [--dx DX] [--kernel K] [--set KEY=VALUE ...] [--probes FILE.csv ...] [--out DIR]`.
///
/// `cases` empty: crack-block and lined-tunnel; `all`: every case with a FEM reference.
/// `probe_files` (one case only): user probe sets, checked before anything runs or is written.
/// An error before any case runs (unknown case, bad probe file, missing venv, output directory) or in
/// writing the report is `Err`; a case that fails is a failure of the run (the other
/// cases still run). The error bounds are the tests' business.
pub fn verify_command(
    cases: &[String],
    dx: Option<f64>,
    kernel: Option<String>,
    overrides: &[String],
    probe_files: &[PathBuf],
    out: &Path,
    quiet: bool,
) -> Result<VerifyRun, VerifyError> {
    let names: Vec<String> = if cases.is_empty() {
        DEFAULT_CASES.iter().map(|s| s.to_string()).collect()
    } else if cases.iter().any(|c| c == "all") {
        ALL_CASES.iter().map(|s| s.to_string()).collect()
    } else {
        cases.to_vec()
    };
    for c in &names {
        if !ALL_CASES.contains(&c.as_str()) {
            return Err(VerifyError::Input(format!(
                "\"{c}\" is not a case with a FEM reference; known: {} (or all)",
                ALL_CASES.join(", ")
            )));
        }
    }
    let mut opts =
        VerifyOptions { dx, kernel, overrides: overrides.to_vec(), quiet, plots: true, ..Default::default() };
    opts.user_probes = user_probe_sets(&names, probe_files, &opts)?;
    // every case's scene and model first: bad input is refused before anything is written
    for c in &names {
        Model::build(&case_scene(c, &opts)?)?;
    }
    python()?;
    // the FEM subprocess runs in the repository root: hand it absolute paths
    let out = &std::path::absolute(out).map_err(io_err(out))?;
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    let mut results = Vec::new();
    let mut failures = Vec::new();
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
            Err(e) => failures.push((c.clone(), e)),
        }
    }
    let listed: Vec<(String, String)> = failures.iter().map(|(c, e)| (c.clone(), e.to_string())).collect();
    write_report(out, &results, &listed)?;
    if !quiet {
        eprintln!("report: {}", out.join("index.html").display());
    }
    Ok(VerifyRun { results, failures })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_case_is_bad_input() {
        assert!(matches!(case_scene("nope", &VerifyOptions::default()), Err(VerifyError::Input(_))));
        let o = VerifyOptions { dx: Some(0.05), kernel: Some("wendland-c2".into()), ..Default::default() };
        let s = case_scene("crack-block", &o).unwrap();
        assert_eq!(s.domain.dx, 0.05);
        assert_eq!(s.solver.kernel, "wendland-c2");
        // the fitted layout's grading goes with --dx (the scene: 0.00125 m at dx 0.01 m)
        assert!((s.domain.near_dx.unwrap() - 0.00625).abs() < 1e-15, "{:?}", s.domain.near_dx);
        let o = VerifyOptions { overrides: vec!["domain.near_dx = 0.01".into()], ..o };
        assert_eq!(case_scene("crack-block", &o).unwrap().domain.near_dx, Some(0.01));
    }
}
