//! `iksph converge CASE`: a sweep of the SPH settings against one FEM reference.
//!
//! The FEM runs once per case (at the probes of `reference/probes/<case>.csv`);
//! the SPH runs once per setting, one change at a time from a base setting (the
//! scene's solver settings at the base spacing):
//! - resolution: every dx of the levels (≥ 4; default per case, [`default_levels`]);
//! - kernel: every kernel of [`crate::sph::kernel::KERNELS`] (a kernel added to the
//!   registry shows up here without further code);
//! - kernel-gradient correction off;
//! - κ = h/dx ∈ {1.0, 1.3, 1.6}, CFL ∈ {0.15, 0.3, 0.5}, tolerance ∈ {1e-2, 1e-3, 1e-4}
//!   (each besides the base value);
//! - every run above on the regular lattice; then the layout: every dx of the levels again
//!   with particles fitted to the outlines and the crack lines and graded to dx/g at them
//!   (`domain.layout = "fitted"`, g = [`layout_grading`]), so the speed–accuracy trade of the
//!   lattice against fitted layers is in the report. A level whose layers do not fit the
//!   model is a failed row that says so.
//!
//! Every SPH run is repeated `repeat` times (default [`DEFAULT_REPEAT`]); its timing is
//! the least process CPU time (user + system, every thread) of the repeats, with the
//! median and maximum and the wall times beside it: one wall-clock measurement on a
//! shared machine is noise. The repeats must give bit-identical errors (the run is
//! deterministic); a row where they do not says so. Steps are the machine-independent cost.
//!
//! Output in DIR: `converge.csv` (dx, particles, kernel, correction, κ, CFL,
//! tolerance, steps, wall time, peak memory, errors, CPU and wall min/median/max,
//! repeats, threads, deterministic), `converge.json` (also the machine and load),
//! `converge.md` + `index.html`, `error-vs-dx.png` (log–log, fitted order),
//! `error-vs-time.png` (the resolution series against CPU time), `pareto.png` (every
//! run, error against CPU time with min–max whiskers), `error-vs-steps.png`, and the
//! fastest setting (least CPU time) that reaches 1 %, 2 % and 5 %.
//! The error is the tensor relative L2 over the regular probes (see [`crate::verify`]).

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::model::Model;
use crate::report::html::markdown_to_html;
use crate::report::plot::{self, Series};
use crate::sph::kernel::KERNELS;
use crate::verify::error::{csv_err, io_err};
use crate::verify::probes;
use crate::verify::timing::{self, Machine, Spread};
use crate::verify::{self, VerifyError, VerifyOptions, pct};

/// Error targets for "the fastest setting that reaches".
pub const TARGETS: &[f64] = &[0.01, 0.02, 0.05];

/// The layout sweep's fitted runs lay their near spacing dx / g at the outlines: g = 8 for the
/// crack block (its scene's near_dx = dx/8: the opening converges with the spacing at the
/// tips), 3 elsewhere.
pub fn layout_grading(case: &str) -> f64 {
    if case == "crack-block" { 8.0 } else { 3.0 }
}

/// Timed runs per setting unless `--repeat` says otherwise.
pub const DEFAULT_REPEAT: usize = 3;

/// Default dx levels of a case (each divides the model; the crack block's keep rows off the crack).
pub fn default_levels(case: &str) -> Vec<f64> {
    match case {
        "crack-block" => vec![0.05, 0.025, 0.0125, 0.01, 0.005],
        // from one particle layer across the 0.6 m lining (coarser is refused) to two
        "lined-tunnel" => vec![0.6, 0.5, 0.4, 0.3],
        _ => vec![0.4, 0.3, 0.2, 0.1],
    }
}

/// One SPH setting of the sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Setting {
    /// Which sweep it belongs to (resolution, kernel, correction, kappa, cfl, tolerance).
    pub sweep: String,
    /// Particle spacing (m).
    pub dx: f64,
    /// Kernel name.
    pub kernel: String,
    /// Kernel-gradient correction.
    pub correction: bool,
    /// κ = h/dx.
    pub kappa: f64,
    /// CFL number.
    pub cfl: f64,
    /// Relaxation tolerance.
    pub tolerance: f64,
    /// Spacing at the fitted outlines of a fitted, graded layout; `None` for the lattice.
    pub fitted_near_dx: Option<f64>,
}

impl Setting {
    fn overrides(&self) -> Vec<String> {
        let mut o = vec![
            format!("domain.dx={:?}", self.dx),
            format!("solver.kernel=\"{}\"", self.kernel),
            format!("solver.correction={}", self.correction),
            format!("solver.kappa={:?}", self.kappa),
            format!("solver.cfl={:?}", self.cfl),
            format!("solver.tolerance={:?}", self.tolerance),
        ];
        match self.fitted_near_dx {
            Some(near) => o.extend(["domain.layout=\"fitted\"".to_string(), format!("domain.near_dx={near:?}")]),
            None => o.push("domain.layout=\"lattice\"".to_string()),
        }
        o
    }

    /// Short description.
    pub fn label(&self) -> String {
        let layout = self.fitted_near_dx.map_or("lattice".to_string(), |n| format!("fitted, near dx {n:.4}"));
        format!(
            "dx {} {layout} {} corr {} κ {} CFL {} tol {:e}",
            self.dx,
            self.kernel,
            if self.correction { "on" } else { "off" },
            self.kappa,
            self.cfl,
            self.tolerance
        )
    }
}

/// The settings of the sweep around a base; the layout sweep grades to dx / `grading`.
pub fn sweep_settings(levels: &[f64], base: &Setting, grading: f64) -> Vec<Setting> {
    let mut out = Vec::new();
    let mut push = |s: Setting| {
        if !out.iter().any(|o: &Setting| {
            o.dx == s.dx
                && o.kernel == s.kernel
                && o.correction == s.correction
                && o.kappa == s.kappa
                && o.cfl == s.cfl
                && o.tolerance == s.tolerance
                && o.fitted_near_dx == s.fitted_near_dx
        }) {
            out.push(s);
        }
    };
    for &dx in levels {
        push(Setting { sweep: "resolution".into(), dx, ..base.clone() });
    }
    for k in KERNELS {
        push(Setting { sweep: "kernel".into(), kernel: k.name().into(), ..base.clone() });
    }
    push(Setting { sweep: "correction".into(), correction: !base.correction, ..base.clone() });
    for kappa in [1.0, 1.3, 1.6] {
        push(Setting { sweep: "kappa".into(), kappa, ..base.clone() });
    }
    for cfl in [0.15, 0.3, 0.5] {
        push(Setting { sweep: "cfl".into(), cfl, ..base.clone() });
    }
    for tolerance in [1e-2, 1e-3, 1e-4] {
        push(Setting { sweep: "tolerance".into(), tolerance, ..base.clone() });
    }
    for &dx in levels {
        push(Setting { sweep: "layout".into(), dx, fitted_near_dx: Some(dx / grading), ..base.clone() });
    }
    out
}

/// The result of one SPH run of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct SweepRow {
    /// The setting.
    #[serde(flatten)]
    pub setting: Setting,
    /// Particles.
    pub particles: usize,
    /// Steps.
    pub steps: u64,
    /// SPH wall time, least of the repeats (s).
    pub wall_s: f64,
    /// Peak resident memory of the process during the run (MiB, largest of the repeats; Linux only, else NaN).
    pub peak_mib: f64,
    /// Tensor relative L2 over the regular probes.
    pub tensor_rel_l2: f64,
    /// σ1 relative L2.
    pub s1_rel_l2: f64,
    /// σ3 relative L2.
    pub s3_rel_l2: f64,
    /// Crack opening relative error (crack-block).
    pub crack_opening_rel_error: Option<f64>,
    /// Why the run has no errors (blow-up, step limit).
    pub failure: Option<String>,
    /// Process CPU time (user + system, all threads) of the SPH run, least of the repeats (s).
    pub cpu_s: f64,
    /// Median CPU time of the repeats (s).
    pub cpu_median_s: f64,
    /// Largest CPU time of the repeats (s).
    pub cpu_max_s: f64,
    /// Median wall time of the repeats (s).
    pub wall_median_s: f64,
    /// Largest wall time of the repeats (s).
    pub wall_max_s: f64,
    /// Timed runs of the setting (1 for a run that failed at the first try).
    pub repeats: usize,
    /// Rayon threads of the SPH run (0 where it failed).
    pub threads: usize,
    /// Whether every repeat gave bit-identical steps and errors.
    pub deterministic: bool,
}

impl SweepRow {
    /// The CPU-time spread of the repeats.
    pub fn cpu(&self) -> Spread {
        Spread { min: self.cpu_s, median: self.cpu_median_s, max: self.cpu_max_s }
    }

    /// The wall-time spread of the repeats.
    pub fn wall(&self) -> Spread {
        Spread { min: self.wall_s, median: self.wall_median_s, max: self.wall_max_s }
    }

    fn set_timing(&mut self, cpu: Spread, wall: Spread) {
        (self.cpu_s, self.cpu_median_s, self.cpu_max_s) = (cpu.min, cpu.median, cpu.max);
        (self.wall_s, self.wall_median_s, self.wall_max_s) = (wall.min, wall.median, wall.max);
    }
}

fn reset_peak_memory() {
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn peak_memory_mib() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()))
        })
        .map_or(f64::NAN, |kib| kib / 1024.0)
}

/// The fastest row (least CPU time, min of the repeats) whose error is at most `target`.
pub fn fastest_reaching(rows: &[SweepRow], target: f64) -> Option<&SweepRow> {
    rows.iter()
        .filter(|r| r.failure.is_none() && r.tensor_rel_l2 <= target && r.cpu_s.is_finite())
        .min_by(|a, b| a.cpu_s.total_cmp(&b.cpu_s))
}

/// Rows on the Pareto front of (CPU time, min of the repeats; error): no other row is
/// both cheaper and more accurate.
pub fn pareto_front(rows: &[SweepRow]) -> Vec<usize> {
    let ok: Vec<usize> = (0..rows.len())
        .filter(|&i| rows[i].failure.is_none() && rows[i].tensor_rel_l2.is_finite() && rows[i].cpu_s.is_finite())
        .collect();
    ok.iter()
        .copied()
        .filter(|&i| {
            !ok.iter().any(|&j| {
                j != i
                    && rows[j].cpu_s <= rows[i].cpu_s
                    && rows[j].tensor_rel_l2 <= rows[i].tensor_rel_l2
                    && (rows[j].cpu_s < rows[i].cpu_s || rows[j].tensor_rel_l2 < rows[i].tensor_rel_l2)
            })
        })
        .collect()
}

/// Writes `converge.csv`, one row per run.
fn write_csv_table(path: &Path, rows: &[SweepRow]) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record([
        "sweep",
        "dx",
        "fitted_near_dx",
        "particles",
        "kernel",
        "correction",
        "kappa",
        "cfl",
        "tolerance",
        "steps",
        "wall_s",
        "peak_mib",
        "tensor_rel_l2",
        "s1_rel_l2",
        "s3_rel_l2",
        "crack_opening_rel_error",
        "failure",
        "cpu_s",
        "cpu_median_s",
        "cpu_max_s",
        "wall_median_s",
        "wall_max_s",
        "repeats",
        "threads",
        "deterministic",
    ])?;
    for r in rows {
        let st = &r.setting;
        w.write_record([
            st.sweep.clone(),
            st.dx.to_string(),
            st.fitted_near_dx.map_or(String::new(), |v| v.to_string()),
            r.particles.to_string(),
            st.kernel.clone(),
            st.correction.to_string(),
            st.kappa.to_string(),
            st.cfl.to_string(),
            format!("{:e}", st.tolerance),
            r.steps.to_string(),
            format!("{:.3}", r.wall_s),
            format!("{:.1}", r.peak_mib),
            r.tensor_rel_l2.to_string(),
            r.s1_rel_l2.to_string(),
            r.s3_rel_l2.to_string(),
            r.crack_opening_rel_error.map_or(String::new(), |v| v.to_string()),
            r.failure.clone().unwrap_or_default(),
            format!("{:.3}", r.cpu_s),
            format!("{:.3}", r.cpu_median_s),
            format!("{:.3}", r.cpu_max_s),
            format!("{:.3}", r.wall_median_s),
            format!("{:.3}", r.wall_max_s),
            r.repeats.to_string(),
            r.threads.to_string(),
            r.deterministic.to_string(),
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// A row without results: the setting and why (NaN errors and timings).
fn failed_row(st: &Setting, particles: usize, failure: String) -> SweepRow {
    SweepRow {
        setting: st.clone(),
        particles,
        steps: 0,
        wall_s: f64::NAN,
        peak_mib: peak_memory_mib(),
        tensor_rel_l2: f64::NAN,
        s1_rel_l2: f64::NAN,
        s3_rel_l2: f64::NAN,
        crack_opening_rel_error: None,
        failure: Some(failure),
        cpu_s: f64::NAN,
        cpu_median_s: f64::NAN,
        cpu_max_s: f64::NAN,
        wall_median_s: f64::NAN,
        wall_max_s: f64::NAN,
        repeats: 1,
        threads: 0,
        deterministic: true,
    }
}

/// The values the repeats of a deterministic run must share bit for bit.
fn fingerprint(r: &SweepRow) -> Vec<f64> {
    vec![r.steps as f64, r.tensor_rel_l2, r.s1_rel_l2, r.s3_rel_l2, r.crack_opening_rel_error.unwrap_or(f64::NAN)]
}

/// Runs one setting `repeat` times, timing the SPH run (CPU and wall) around
/// [`verify::run_sph`]; the row has the first repeat's errors and the spread of the
/// timings. A setting that fails at the first try is not repeated.
fn run_setting(
    case: &str,
    sc: &crate::config::Scene,
    st: &Setting,
    fem: &verify::FemSolution,
    probe_list: &[probes::Probe],
    repeat: usize,
    quiet: bool,
) -> SweepRow {
    let particles = ((sc.domain.width / sc.domain.dx).round() * (sc.domain.height / sc.domain.dx).round()) as usize;
    let mut row: Option<SweepRow> = None;
    let (mut cpu, mut wall, mut prints, mut peak) = (Vec::new(), Vec::new(), Vec::new(), 0.0f64);
    for k in 0..repeat {
        let model = match Model::build(sc) {
            Ok(m) => m,
            Err(e) => return failed_row(st, particles, VerifyError::from(e).to_string()),
        };
        reset_peak_memory();
        let (res, t) = timing::measure(|| verify::run_sph(model, !quiet && k == 0));
        peak = peak.max(peak_memory_mib());
        let r = match res {
            Ok(state) => {
                let cmp = verify::compare(&state, fem, probe_list);
                let m = verify::case_metrics(case, &state, fem, &cmp);
                let all = &m.regular["all"];
                SweepRow {
                    setting: st.clone(),
                    particles: m.particles,
                    steps: m.steps,
                    wall_s: t.wall_s,
                    peak_mib: peak,
                    tensor_rel_l2: all.tensor_rel_l2,
                    s1_rel_l2: all.rel_l2["s1"],
                    s3_rel_l2: all.rel_l2["s3"],
                    crack_opening_rel_error: m.crack_opening.map(|c| c.rel_error),
                    failure: None,
                    cpu_s: t.cpu_s,
                    cpu_median_s: t.cpu_s,
                    cpu_max_s: t.cpu_s,
                    wall_median_s: t.wall_s,
                    wall_max_s: t.wall_s,
                    repeats: 1,
                    threads: m.threads,
                    deterministic: true,
                }
            }
            Err(e) if k == 0 => return failed_row(st, particles, e.to_string()),
            Err(e) => failed_row(st, particles, e.to_string()),
        };
        if !quiet && repeat > 1 {
            eprintln!("  repeat {}/{repeat}: CPU {:.2} s, wall {:.2} s", k + 1, t.cpu_s, t.wall_s);
        }
        cpu.push(t.cpu_s);
        wall.push(t.wall_s);
        prints.push(fingerprint(&r));
        row.get_or_insert(r);
    }
    let mut row = row.expect("repeat >= 1");
    row.set_timing(Spread::of(&cpu).unwrap_or_else(Spread::none), Spread::of(&wall).unwrap_or_else(Spread::none));
    row.repeats = repeat;
    row.peak_mib = peak;
    row.deterministic = timing::identical(&prints);
    if !row.deterministic {
        eprintln!(
            "warning: converge {case}: {}: the {repeat} repeats differ (steps, tensor, σ1, σ3, opening): {prints:?}",
            st.label()
        );
    }
    row
}

/// Runs the sweep (each setting `repeat` times) and writes the table, plots and
/// report; returns the rows.
pub fn run_sweep(
    case: &str,
    levels: &[f64],
    overrides: &[String],
    out: &Path,
    repeat: usize,
    quiet: bool,
) -> Result<Vec<SweepRow>, VerifyError> {
    if levels.len() < 4 {
        return Err(VerifyError::Input(format!("converge needs at least 4 dx levels, got {}", levels.len())));
    }
    if repeat == 0 {
        return Err(VerifyError::Input("converge --repeat must be at least 1".into()));
    }
    let mut machine = Machine::now();
    let base_opts = VerifyOptions { overrides: overrides.to_vec(), quiet, ..Default::default() };
    let scene = verify::case_scene(case, &base_opts)?;
    Model::build(&scene)?;
    let probe_list = probes::read_csv(&probes::reference_path(case)).map_err(VerifyError::Input)?;
    let points: Vec<(String, [f64; 2])> = probe_list.iter().map(|p| (p.id.clone(), [p.x, p.y])).collect();
    // the FEM subprocess runs in the repository root: hand it absolute paths
    let out = &std::path::absolute(out).map_err(io_err(out))?;
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    if !quiet {
        eprintln!("converge {case}: on {}", machine.describe());
        eprintln!("converge {case}: FEM reference (once) ...");
    }
    let fem = verify::solve_fem(&scene, &points, &out.join("fem"))?;
    let mut sorted = levels.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let base_dx = sorted[sorted.len() - 2];
    let s = &scene.solver;
    let base = Setting {
        sweep: "base".into(),
        dx: base_dx,
        kernel: s.kernel.clone(),
        correction: s.correction,
        kappa: s.kappa,
        cfl: s.cfl,
        tolerance: s.tolerance,
        fitted_near_dx: None,
    };
    let settings = sweep_settings(&sorted, &base, layout_grading(case));
    let mut rows = Vec::new();
    for (k, st) in settings.iter().enumerate() {
        let mut ov = overrides.to_vec();
        ov.extend(st.overrides());
        let opts = VerifyOptions { overrides: ov, quiet, ..Default::default() };
        let sc = verify::case_scene(case, &opts)?;
        if !quiet {
            eprintln!("converge {case}: run {}/{}: {}", k + 1, settings.len(), st.label());
        }
        let row = run_setting(case, &sc, st, &fem, &probe_list, repeat, quiet);
        if !quiet {
            eprintln!(
                "  -> error {}, {} steps, CPU {:.2} s (median {:.2}, max {:.2}), wall {:.2} s",
                pct(row.tensor_rel_l2),
                row.steps,
                row.cpu_s,
                row.cpu_median_s,
                row.cpu_max_s,
                row.wall_s
            );
        }
        rows.push(row);
        // keep partial results on disk
        let _ = write_csv_table(&out.join("converge.csv"), &rows);
    }
    machine.finish();
    write_outputs(case, out, &rows, fem.wall_s, &machine)?;
    Ok(rows)
}

/// Min–max whiskers of the CPU time at each row's error, one series broken by NaN
/// between rows (x, y).
fn whiskers(rows: &[&SweepRow]) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for r in rows {
        x.extend([r.cpu_s, r.cpu_max_s, f64::NAN]);
        y.extend([r.tensor_rel_l2, r.tensor_rel_l2, f64::NAN]);
    }
    (x, y)
}

fn write_outputs(
    case: &str,
    out: &Path,
    rows: &[SweepRow],
    fem_wall_s: f64,
    machine: &Machine,
) -> Result<(), VerifyError> {
    let p = out.join("converge.csv");
    write_csv_table(&p, rows).map_err(csv_err(&p))?;
    let res: Vec<&SweepRow> = rows.iter().filter(|r| r.setting.sweep == "resolution" && r.failure.is_none()).collect();
    let dxs: Vec<f64> = res.iter().map(|r| r.setting.dx).collect();
    let e_t: Vec<f64> = res.iter().map(|r| r.tensor_rel_l2).collect();
    let e_1: Vec<f64> = res.iter().map(|r| r.s1_rel_l2).collect();
    let e_3: Vec<f64> = res.iter().map(|r| r.s3_rel_l2).collect();
    let t: Vec<f64> = res.iter().map(|r| r.cpu_s).collect();
    let (res_wx, res_wy) = whiskers(&res);
    let order = plot::fitted_order(&dxs, &e_t);
    let fitted: Vec<&SweepRow> = rows.iter().filter(|r| r.setting.sweep == "layout" && r.failure.is_none()).collect();
    let f_dx: Vec<f64> = fitted.iter().map(|r| r.setting.dx).collect();
    let f_t: Vec<f64> = fitted.iter().map(|r| r.tensor_rel_l2).collect();
    let f_cpu: Vec<f64> = fitted.iter().map(|r| r.cpu_s).collect();
    let fitted_order = plot::fitted_order(&f_dx, &f_t);
    let grading = layout_grading(case);
    let fitted_label = format!("tensor, fitted layers graded to dx/{grading}");
    let fitted_series = format!("resolution series, fitted graded to dx/{grading}");
    let mut figs = Vec::new();
    if res.len() >= 2 {
        let mut by_dx = vec![
            Series::points("tensor", &dxs, &e_t),
            Series::points("σ1", &dxs, &e_1),
            Series::points("σ3", &dxs, &e_3),
        ];
        if !fitted.is_empty() {
            by_dx.push(Series::points(&fitted_label, &f_dx, &f_t));
        }
        plot::loglog(
            &out.join("error-vs-dx.png"),
            &format!("{case}: SPH error against the FEM vs far-field particle spacing"),
            "dx (m)",
            "relative L2 error (regular probes)",
            &by_dx,
            true,
        )?;
        figs.push("error-vs-dx.png");
        let mut by_time = vec![
            Series::line_points("resolution series, lattice", &t, &e_t),
            Series::line("CPU time min–max of the repeats", &res_wx, &res_wy),
        ];
        if !fitted.is_empty() {
            by_time.push(Series::line_points(&fitted_series, &f_cpu, &f_t));
        }
        plot::loglog(
            &out.join("error-vs-time.png"),
            &format!("{case}: error vs SPH CPU time (resolution series)"),
            "SPH process CPU time, least of the repeats (s)",
            "tensor relative L2 error",
            &by_time,
            false,
        )?;
        figs.push("error-vs-time.png");
    }
    let sweeps = ["resolution", "kernel", "correction", "kappa", "cfl", "tolerance", "layout"];
    let data: Vec<(String, Vec<f64>, Vec<f64>)> = sweeps
        .iter()
        .map(|s| {
            let r: Vec<&SweepRow> = rows.iter().filter(|r| r.setting.sweep == *s && r.failure.is_none()).collect();
            (s.to_string(), r.iter().map(|r| r.cpu_s).collect(), r.iter().map(|r| r.tensor_rel_l2).collect())
        })
        .collect();
    let front = pareto_front(rows);
    let fx: Vec<f64> = front.iter().map(|&i| rows[i].cpu_s).collect();
    let fy: Vec<f64> = front.iter().map(|&i| rows[i].tensor_rel_l2).collect();
    let mut fr: Vec<(f64, f64)> = fx.iter().copied().zip(fy.iter().copied()).collect();
    fr.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (fx, fy): (Vec<f64>, Vec<f64>) = fr.into_iter().unzip();
    let mut series: Vec<Series> =
        data.iter().filter(|d| !d.1.is_empty()).map(|d| Series::points(&d.0, &d.1, &d.2)).collect();
    series.push(Series::line("Pareto front", &fx, &fy));
    let ok: Vec<&SweepRow> = rows.iter().filter(|r| r.failure.is_none()).collect();
    let (wx, wy) = whiskers(&ok);
    series.push(Series::line("CPU time min–max of the repeats", &wx, &wy));
    let steps_data: Vec<(String, Vec<f64>, Vec<f64>)> = sweeps
        .iter()
        .map(|s| {
            let r: Vec<&&SweepRow> = ok.iter().filter(|r| r.setting.sweep == *s).collect();
            (s.to_string(), r.iter().map(|r| r.steps as f64).collect(), r.iter().map(|r| r.tensor_rel_l2).collect())
        })
        .collect();
    let steps_series: Vec<Series> =
        steps_data.iter().filter(|d| !d.1.is_empty()).map(|d| Series::points(&d.0, &d.1, &d.2)).collect();
    if !ok.is_empty() {
        plot::loglog(
            &out.join("pareto.png"),
            &format!("{case}: error vs SPH CPU time, every run"),
            "SPH process CPU time, least of the repeats (s)",
            "tensor relative L2 error",
            &series,
            false,
        )?;
        figs.push("pareto.png");
        plot::loglog(
            &out.join("error-vs-steps.png"),
            &format!("{case}: error vs SPH steps (machine-independent cost), every run"),
            "SPH steps (all stages)",
            "tensor relative L2 error",
            &steps_series,
            false,
        )?;
        figs.push("error-vs-steps.png");
    }
    let repeats = rows.iter().map(|r| r.repeats).max().unwrap_or(0);
    let mut threads: Vec<usize> = rows.iter().map(|r| r.threads).filter(|&t| t > 0).collect();
    threads.sort_unstable();
    threads.dedup();
    let threads = threads.iter().map(|t| t.to_string()).collect::<Vec<_>>().join(", ");
    let mut md = format!(
        "# iksph converge {case}\n\nFEM reference solved once ({fem_wall_s:.1} s). Error: tensor relative L2 of SPH against FEM over the regular probes of reference/probes/{case}.csv.\n\n\
         Timing: every SPH run {repeats} times; the time is the least process CPU time (user + system of all threads) of the repeats, \
         with median and max beside it (the whiskers of the plots span min–max). Steps are the machine-independent cost.\n\n\
         Measured on {}; rayon threads {threads}.\n\n",
        machine.describe()
    );
    let nondet: Vec<&SweepRow> = rows.iter().filter(|r| !r.deterministic).collect();
    if !nondet.is_empty() {
        let _ = writeln!(
            md,
            "**Not deterministic:** the repeats of these settings gave different errors or steps (the table shows the first repeat):\n"
        );
        for r in &nondet {
            let _ = writeln!(md, "- {}", r.setting.label());
        }
        md.push('\n');
    }
    if let Some(o) = fitted_order {
        let _ = writeln!(
            md,
            "Fitted order of the layout series (fitted layers graded to dx/{}, tensor error against dx): {o:.2}\n",
            layout_grading(case)
        );
    }
    if let Some(o) = order {
        let _ = writeln!(md, "Fitted order of the resolution series (tensor error against dx): {o:.2}\n");
    }
    let _ = writeln!(
        md,
        "| target | fastest setting (CPU time) | error | steps | CPU min (median, max) | wall min |\n|---|---|---|---|---|---|"
    );
    for &tgt in TARGETS {
        match fastest_reaching(rows, tgt) {
            Some(r) => {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {:.2} s ({:.2}, {:.2}) | {:.2} s |",
                    pct(tgt),
                    r.setting.label(),
                    pct(r.tensor_rel_l2),
                    r.steps,
                    r.cpu_s,
                    r.cpu_median_s,
                    r.cpu_max_s,
                    r.wall_s
                );
            }
            None => {
                let _ = writeln!(md, "| {} | none of the runs | – | – | – | – |", pct(tgt));
            }
        }
    }
    let _ = writeln!(
        md,
        "\n| sweep | dx | particles | kernel | correction | κ | CFL | tolerance | steps | CPU min (s) | CPU median | CPU max | wall min (s) | wall max | peak (MiB) | tensor | σ1 | σ3 | opening | note |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let s = &r.setting;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:e} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.0} | {} | {} | {} | {} | {} |",
            s.sweep,
            s.dx,
            r.particles,
            s.kernel,
            s.correction,
            s.kappa,
            s.cfl,
            s.tolerance,
            r.steps,
            r.cpu_s,
            r.cpu_median_s,
            r.cpu_max_s,
            r.wall_s,
            r.wall_max_s,
            r.peak_mib,
            pct(r.tensor_rel_l2),
            pct(r.s1_rel_l2),
            pct(r.s3_rel_l2),
            r.crack_opening_rel_error.map_or("–".into(), pct),
            match (&r.failure, r.deterministic) {
                (Some(f), _) => f.clone(),
                (None, false) => "repeats differ".into(),
                (None, true) => String::new(),
            }
        );
    }
    md.push('\n');
    for f in &figs {
        let _ = writeln!(md, "![{f}]({f})\n");
    }
    let p = out.join("converge.md");
    std::fs::write(&p, &md).map_err(io_err(&p))?;
    let p = out.join("index.html");
    std::fs::write(&p, markdown_to_html(&format!("iksph converge {case}"), &md)).map_err(io_err(&p))?;
    let fastest: Vec<serde_json::Value> =
        TARGETS.iter().map(|&t| serde_json::json!({"target": t, "fastest": fastest_reaching(rows, t)})).collect();
    let v = serde_json::json!({"case": case, "fem_wall_s": fem_wall_s, "fitted_order": order, "fitted_layout_order": fitted_order, "timing": "least process CPU time (user + system) of the repeats", "repeat": repeats, "machine": machine, "runs": rows, "fastest": fastest, "pareto_front": front});
    let p = out.join("converge.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).expect("json") + "\n").map_err(io_err(&p))?;
    Ok(())
}

/// `iksph converge CASE [--dx DX ...] [--set KEY=VALUE ...] [--out DIR] [--repeat N]`
/// (`dxs` empty: [`default_levels`]): the rows of the sweep (failed runs are rows of the
/// table), or why the sweep could not run (bad input, missing venv, the FEM failed).
pub fn converge_command(
    case: &str,
    dxs: &[f64],
    overrides: &[String],
    out: &Path,
    repeat: usize,
    quiet: bool,
) -> Result<Vec<SweepRow>, VerifyError> {
    let levels = if dxs.is_empty() { default_levels(case) } else { dxs.to_vec() };
    let rows = run_sweep(case, &levels, overrides, out, repeat, quiet)?;
    if !quiet {
        for &t in TARGETS {
            match fastest_reaching(&rows, t) {
                Some(r) => eprintln!(
                    "fastest to {}: {} ({}, {} steps, CPU {:.2} s, max of the repeats {:.2} s)",
                    pct(t),
                    r.setting.label(),
                    pct(r.tensor_rel_l2),
                    r.steps,
                    r.cpu_s,
                    r.cpu_max_s
                ),
                None => eprintln!("fastest to {}: none of the runs", pct(t)),
            }
        }
        eprintln!("report: {}", out.join("index.html").display());
    }
    let nondet = rows.iter().filter(|r| !r.deterministic).count();
    if nondet > 0 {
        eprintln!(
            "warning: converge {case}: {nondet} setting(s) gave different errors across repeats (see converge.md)"
        );
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn base() -> Setting {
        Setting {
            sweep: "base".into(),
            dx: 0.02,
            kernel: "cubic-spline".into(),
            correction: true,
            kappa: 1.3,
            cfl: 0.3,
            tolerance: 1e-3,
            fitted_near_dx: None,
        }
    }

    #[test]
    fn every_registered_kernel_is_swept() {
        let s = sweep_settings(&[0.1, 0.05, 0.025, 0.02], &base(), 3.0);
        for k in KERNELS {
            assert!(s.iter().any(|x| x.kernel == k.name()), "kernel {} missing from the sweep", k.name());
        }
        assert_eq!(s.iter().filter(|x| x.sweep == "resolution").count(), 4);
        assert_eq!(s.iter().filter(|x| x.sweep == "layout" && x.fitted_near_dx.is_some()).count(), 4);
        let crack = sweep_settings(&[0.1, 0.05], &base(), layout_grading("crack-block"));
        assert!(crack.iter().filter_map(|x| x.fitted_near_dx.map(|n| n * 8.0 / x.dx)).all(|r| (r - 1.0).abs() < 1e-12));
        assert!(s.iter().any(|x| !x.correction));
        for (k, v) in [("kappa", 1.0), ("kappa", 1.6)] {
            assert!(s.iter().any(|x| x.sweep == k && x.kappa == v));
        }
        assert!(s.iter().any(|x| x.cfl == 0.15) && s.iter().any(|x| x.cfl == 0.5));
        assert!(s.iter().any(|x| x.tolerance == 1e-2) && s.iter().any(|x| x.tolerance == 1e-4));
        // no duplicate runs (the base appears once)
        for (i, a) in s.iter().enumerate() {
            for b in &s[i + 1..] {
                assert!(a.overrides() != b.overrides(), "duplicate {}", a.label());
            }
        }
        // every default level set has at least 4 levels and they make valid scenes
        for case in verify::ALL_CASES {
            let levels = default_levels(case);
            assert!(levels.len() >= 4);
            for dx in levels {
                let o = VerifyOptions { dx: Some(dx), ..Default::default() };
                verify::case_scene(case, &o).unwrap_or_else(|e| panic!("{case} dx {dx}: {e}"));
            }
        }
    }

    /// A row with CPU time `cpu` (min; median and max above it) and the wall time
    /// ordered the other way, so a test that passes uses the CPU time.
    fn row(cpu: f64, err: f64) -> SweepRow {
        let mut r = failed_row(&base(), 1, String::new());
        r.failure = None;
        r.steps = 1;
        r.peak_mib = 1.0;
        (r.tensor_rel_l2, r.s1_rel_l2, r.s3_rel_l2) = (err, err, err);
        r.set_timing(
            Spread { min: cpu, median: 1.1 * cpu, max: 1.5 * cpu },
            Spread { min: 100.0 / cpu, median: 100.0 / cpu, max: 100.0 / cpu },
        );
        r.repeats = 3;
        r
    }

    #[test]
    fn fastest_and_pareto_on_cpu_time() {
        let rows = vec![row(10.0, 0.008), row(2.0, 0.03), row(5.0, 0.015), row(6.0, 0.04), row(1.0, 0.2)];
        assert_eq!(fastest_reaching(&rows, 0.01).unwrap().cpu_s, 10.0);
        assert_eq!(fastest_reaching(&rows, 0.02).unwrap().cpu_s, 5.0);
        assert_eq!(fastest_reaching(&rows, 0.05).unwrap().cpu_s, 2.0);
        assert!(fastest_reaching(&rows, 0.001).is_none());
        let mut f = pareto_front(&rows);
        f.sort();
        assert_eq!(f, vec![0, 1, 2, 4]);
        // a failed run and one without a CPU time are on neither
        let mut more = rows.clone();
        more.push(failed_row(&base(), 1, "blow-up".into()));
        let mut no_cpu = row(0.5, 0.001);
        no_cpu.cpu_s = f64::NAN;
        more.push(no_cpu);
        assert_eq!(fastest_reaching(&more, 0.01).unwrap().cpu_s, 10.0);
        let mut f = pareto_front(&more);
        f.sort();
        assert_eq!(f, vec![0, 1, 2, 4]);
    }

    #[test]
    fn whiskers_span_min_to_max_per_row() {
        let (a, b) = (row(2.0, 0.03), row(4.0, 0.01));
        let (x, y) = whiskers(&[&a, &b]);
        assert_eq!(x.len(), 6);
        assert_eq!((x[0], x[1], y[0], y[1]), (2.0, 3.0, 0.03, 0.03));
        assert_eq!((x[3], x[4], y[4]), (4.0, 6.0, 0.01));
        assert!(x[2].is_nan() && y[5].is_nan());
        assert_eq!(a.cpu(), Spread { min: 2.0, median: 2.2, max: 3.0 });
        assert_eq!(a.wall().min, 50.0);
    }

    #[test]
    fn fingerprints_of_repeats() {
        let a = row(2.0, 0.03);
        let mut b = row(3.0, 0.03);
        assert!(timing::identical(&[fingerprint(&a), fingerprint(&b)]), "timings do not count");
        b.s1_rel_l2 = 0.030_000_000_000_001;
        assert!(!timing::identical(&[fingerprint(&a), fingerprint(&b)]));
        b.s1_rel_l2 = a.s1_rel_l2;
        b.steps = 2;
        assert!(!timing::identical(&[fingerprint(&a), fingerprint(&b)]));
    }
}
