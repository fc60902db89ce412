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
//!   (each besides the base value).
//!
//! Output in DIR: `converge.csv` (dx, particles, kernel, correction, κ, CFL,
//! tolerance, steps, wall time, peak memory, errors), `converge.json`,
//! `converge.md` + `index.html`, `error-vs-dx.png` (log–log, fitted order),
//! `error-vs-time.png` (the resolution series), `pareto.png` (every run, error
//! against wall time), and the fastest setting that reaches 1 %, 2 % and 5 %.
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
use crate::verify::{self, VerifyError, VerifyOptions, pct};

/// Error targets for "the fastest setting that reaches".
pub const TARGETS: &[f64] = &[0.01, 0.02, 0.05];

/// Default dx levels of a case (each divides the model; the crack block's keep rows off the crack).
pub fn default_levels(case: &str) -> Vec<f64> {
    match case {
        "crack-block" => vec![0.05, 0.025, 0.0125, 0.01, 0.005],
        "lined-tunnel" => vec![1.0, 0.75, 0.5, 0.4],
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
}

impl Setting {
    fn overrides(&self) -> Vec<String> {
        vec![
            format!("domain.dx={:?}", self.dx),
            format!("solver.kernel=\"{}\"", self.kernel),
            format!("solver.correction={}", self.correction),
            format!("solver.kappa={:?}", self.kappa),
            format!("solver.cfl={:?}", self.cfl),
            format!("solver.tolerance={:?}", self.tolerance),
        ]
    }

    /// Short description.
    pub fn label(&self) -> String {
        format!(
            "dx {} {} corr {} κ {} CFL {} tol {:e}",
            self.dx,
            self.kernel,
            if self.correction { "on" } else { "off" },
            self.kappa,
            self.cfl,
            self.tolerance
        )
    }
}

/// The settings of the sweep around a base.
pub fn sweep_settings(levels: &[f64], base: &Setting) -> Vec<Setting> {
    let mut out = Vec::new();
    let mut push = |s: Setting| {
        if !out.iter().any(|o: &Setting| {
            o.dx == s.dx
                && o.kernel == s.kernel
                && o.correction == s.correction
                && o.kappa == s.kappa
                && o.cfl == s.cfl
                && o.tolerance == s.tolerance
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
    /// SPH wall time (s).
    pub wall_s: f64,
    /// Peak resident memory of the process during the run (MiB; Linux only, else NaN).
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

/// The fastest row (least wall time) whose error is at most `target`.
pub fn fastest_reaching(rows: &[SweepRow], target: f64) -> Option<&SweepRow> {
    rows.iter()
        .filter(|r| r.failure.is_none() && r.tensor_rel_l2 <= target)
        .min_by(|a, b| a.wall_s.total_cmp(&b.wall_s))
}

/// Rows on the Pareto front of (wall time, error): no other row is both faster and more accurate.
pub fn pareto_front(rows: &[SweepRow]) -> Vec<usize> {
    let ok: Vec<usize> =
        (0..rows.len()).filter(|&i| rows[i].failure.is_none() && rows[i].tensor_rel_l2.is_finite()).collect();
    ok.iter()
        .copied()
        .filter(|&i| {
            !ok.iter().any(|&j| {
                j != i
                    && rows[j].wall_s <= rows[i].wall_s
                    && rows[j].tensor_rel_l2 <= rows[i].tensor_rel_l2
                    && (rows[j].wall_s < rows[i].wall_s || rows[j].tensor_rel_l2 < rows[i].tensor_rel_l2)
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
    ])?;
    for r in rows {
        let st = &r.setting;
        w.write_record([
            st.sweep.clone(),
            st.dx.to_string(),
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
        ])?;
    }
    w.flush()?;
    Ok(())
}

/// Runs the sweep and writes the table, plots and report; returns the rows.
pub fn run_sweep(
    case: &str,
    levels: &[f64],
    overrides: &[String],
    out: &Path,
    quiet: bool,
) -> Result<Vec<SweepRow>, VerifyError> {
    if levels.len() < 4 {
        return Err(VerifyError::Input(format!("converge needs at least 4 dx levels, got {}", levels.len())));
    }
    let base_opts = VerifyOptions { overrides: overrides.to_vec(), quiet, ..Default::default() };
    let scene = verify::case_scene(case, &base_opts)?;
    Model::build(&scene)?;
    let probe_list = probes::read_csv(&probes::reference_path(case)).map_err(VerifyError::Input)?;
    let points: Vec<(String, [f64; 2])> = probe_list.iter().map(|p| (p.id.clone(), [p.x, p.y])).collect();
    std::fs::create_dir_all(out).map_err(io_err(out))?;
    if !quiet {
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
    };
    let settings = sweep_settings(&sorted, &base);
    let mut rows = Vec::new();
    for (k, st) in settings.iter().enumerate() {
        let mut ov = overrides.to_vec();
        ov.extend(st.overrides());
        let opts = VerifyOptions { overrides: ov, quiet, ..Default::default() };
        let sc = verify::case_scene(case, &opts)?;
        if !quiet {
            eprintln!("converge {case}: run {}/{}: {}", k + 1, settings.len(), st.label());
        }
        reset_peak_memory();
        let particles = ((sc.domain.width / sc.domain.dx).round() * (sc.domain.height / sc.domain.dx).round()) as usize;
        let row = match Model::build(&sc).map_err(VerifyError::from).and_then(|m| verify::run_sph(m, !quiet)) {
            Ok(state) => {
                let cmp = verify::compare(&state, &fem, &probe_list);
                let m = verify::case_metrics(case, &state, &fem, &cmp);
                let all = &m.regular["all"];
                SweepRow {
                    setting: st.clone(),
                    particles: m.particles,
                    steps: m.steps,
                    wall_s: m.sph_wall_s,
                    peak_mib: peak_memory_mib(),
                    tensor_rel_l2: all.tensor_rel_l2,
                    s1_rel_l2: all.rel_l2["s1"],
                    s3_rel_l2: all.rel_l2["s3"],
                    crack_opening_rel_error: m.crack_opening.map(|c| c.rel_error),
                    failure: None,
                }
            }
            Err(e) => SweepRow {
                setting: st.clone(),
                particles,
                steps: 0,
                wall_s: f64::NAN,
                peak_mib: peak_memory_mib(),
                tensor_rel_l2: f64::NAN,
                s1_rel_l2: f64::NAN,
                s3_rel_l2: f64::NAN,
                crack_opening_rel_error: None,
                failure: Some(e.to_string()),
            },
        };
        if !quiet {
            eprintln!("  -> error {} in {:.1} s", pct(row.tensor_rel_l2), row.wall_s);
        }
        rows.push(row);
        // keep partial results on disk
        let _ = write_csv_table(&out.join("converge.csv"), &rows);
    }
    write_outputs(case, out, &rows, fem.wall_s)?;
    Ok(rows)
}

fn write_outputs(case: &str, out: &Path, rows: &[SweepRow], fem_wall_s: f64) -> Result<(), VerifyError> {
    let p = out.join("converge.csv");
    write_csv_table(&p, rows).map_err(csv_err(&p))?;
    let res: Vec<&SweepRow> = rows.iter().filter(|r| r.setting.sweep == "resolution" && r.failure.is_none()).collect();
    let dxs: Vec<f64> = res.iter().map(|r| r.setting.dx).collect();
    let e_t: Vec<f64> = res.iter().map(|r| r.tensor_rel_l2).collect();
    let e_1: Vec<f64> = res.iter().map(|r| r.s1_rel_l2).collect();
    let e_3: Vec<f64> = res.iter().map(|r| r.s3_rel_l2).collect();
    let t: Vec<f64> = res.iter().map(|r| r.wall_s).collect();
    let order = plot::fitted_order(&dxs, &e_t);
    let mut figs = Vec::new();
    if res.len() >= 2 {
        plot::loglog(
            &out.join("error-vs-dx.png"),
            &format!("{case}: SPH error against the FEM vs particle spacing"),
            "dx (m)",
            "relative L2 error (regular probes)",
            &[Series::points("tensor", &dxs, &e_t), Series::points("σ1", &dxs, &e_1), Series::points("σ3", &dxs, &e_3)],
            true,
        )?;
        figs.push("error-vs-dx.png");
        plot::loglog(
            &out.join("error-vs-time.png"),
            &format!("{case}: error vs SPH wall time (resolution series)"),
            "SPH wall time (s)",
            "tensor relative L2 error",
            &[Series::line_points("resolution series", &t, &e_t)],
            false,
        )?;
        figs.push("error-vs-time.png");
    }
    let sweeps = ["resolution", "kernel", "correction", "kappa", "cfl", "tolerance"];
    let data: Vec<(String, Vec<f64>, Vec<f64>)> = sweeps
        .iter()
        .map(|s| {
            let r: Vec<&SweepRow> = rows.iter().filter(|r| r.setting.sweep == *s && r.failure.is_none()).collect();
            (s.to_string(), r.iter().map(|r| r.wall_s).collect(), r.iter().map(|r| r.tensor_rel_l2).collect())
        })
        .collect();
    let front = pareto_front(rows);
    let fx: Vec<f64> = front.iter().map(|&i| rows[i].wall_s).collect();
    let fy: Vec<f64> = front.iter().map(|&i| rows[i].tensor_rel_l2).collect();
    let mut fr: Vec<(f64, f64)> = fx.iter().copied().zip(fy.iter().copied()).collect();
    fr.sort_by(|a, b| a.0.total_cmp(&b.0));
    let (fx, fy): (Vec<f64>, Vec<f64>) = fr.into_iter().unzip();
    let mut series: Vec<Series> =
        data.iter().filter(|d| !d.1.is_empty()).map(|d| Series::points(&d.0, &d.1, &d.2)).collect();
    series.push(Series::line("Pareto front", &fx, &fy));
    if rows.iter().any(|r| r.failure.is_none()) {
        plot::loglog(
            &out.join("pareto.png"),
            &format!("{case}: error vs SPH wall time, every run"),
            "SPH wall time (s)",
            "tensor relative L2 error",
            &series,
            false,
        )?;
        figs.push("pareto.png");
    }
    let mut md = format!(
        "# iksph converge {case}\n\nFEM reference solved once ({fem_wall_s:.1} s). Error: tensor relative L2 of SPH against FEM over the regular probes of reference/probes/{case}.csv.\n\n"
    );
    if let Some(o) = order {
        let _ = writeln!(md, "Fitted order of the resolution series (tensor error against dx): {o:.2}\n");
    }
    let _ = writeln!(md, "| target | fastest setting | error | wall time |\n|---|---|---|---|");
    for &tgt in TARGETS {
        match fastest_reaching(rows, tgt) {
            Some(r) => {
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {:.1} s |",
                    pct(tgt),
                    r.setting.label(),
                    pct(r.tensor_rel_l2),
                    r.wall_s
                );
            }
            None => {
                let _ = writeln!(md, "| {} | none of the runs | – | – |", pct(tgt));
            }
        }
    }
    let _ = writeln!(
        md,
        "\n| sweep | dx | particles | kernel | correction | κ | CFL | tolerance | steps | wall (s) | peak (MiB) | tensor | σ1 | σ3 | opening | note |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in rows {
        let s = &r.setting;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {:e} | {} | {:.1} | {:.0} | {} | {} | {} | {} | {} |",
            s.sweep,
            s.dx,
            r.particles,
            s.kernel,
            s.correction,
            s.kappa,
            s.cfl,
            s.tolerance,
            r.steps,
            r.wall_s,
            r.peak_mib,
            pct(r.tensor_rel_l2),
            pct(r.s1_rel_l2),
            pct(r.s3_rel_l2),
            r.crack_opening_rel_error.map_or("–".into(), pct),
            r.failure.clone().unwrap_or_default()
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
    let v = serde_json::json!({"case": case, "fem_wall_s": fem_wall_s, "fitted_order": order, "runs": rows, "fastest": fastest, "pareto_front": front});
    let p = out.join("converge.json");
    std::fs::write(&p, serde_json::to_string_pretty(&v).expect("json") + "\n").map_err(io_err(&p))?;
    Ok(())
}

/// `iksph converge CASE [--dx DX ...] [--set KEY=VALUE ...] [--out DIR]`
/// (`dxs` empty: [`default_levels`]): the rows of the sweep (failed runs are rows of the
/// table), or why the sweep could not run (bad input, missing venv, the FEM failed).
pub fn converge_command(
    case: &str,
    dxs: &[f64],
    overrides: &[String],
    out: &Path,
    quiet: bool,
) -> Result<Vec<SweepRow>, VerifyError> {
    let levels = if dxs.is_empty() { default_levels(case) } else { dxs.to_vec() };
    let rows = run_sweep(case, &levels, overrides, out, quiet)?;
    if !quiet {
        for &t in TARGETS {
            match fastest_reaching(&rows, t) {
                Some(r) => eprintln!(
                    "fastest to {}: {} ({} in {:.1} s)",
                    pct(t),
                    r.setting.label(),
                    pct(r.tensor_rel_l2),
                    r.wall_s
                ),
                None => eprintln!("fastest to {}: none of the runs", pct(t)),
            }
        }
        eprintln!("report: {}", out.join("index.html").display());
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
        }
    }

    #[test]
    fn every_registered_kernel_is_swept() {
        let s = sweep_settings(&[0.1, 0.05, 0.025, 0.02], &base());
        for k in KERNELS {
            assert!(s.iter().any(|x| x.kernel == k.name()), "kernel {} missing from the sweep", k.name());
        }
        assert_eq!(s.iter().filter(|x| x.sweep == "resolution").count(), 4);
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

    fn row(wall: f64, err: f64) -> SweepRow {
        SweepRow {
            setting: base(),
            particles: 1,
            steps: 1,
            wall_s: wall,
            peak_mib: 1.0,
            tensor_rel_l2: err,
            s1_rel_l2: err,
            s3_rel_l2: err,
            crack_opening_rel_error: None,
            failure: None,
        }
    }

    #[test]
    fn fastest_and_pareto() {
        let rows = vec![row(10.0, 0.008), row(2.0, 0.03), row(5.0, 0.015), row(6.0, 0.04), row(1.0, 0.2)];
        assert_eq!(fastest_reaching(&rows, 0.01).unwrap().wall_s, 10.0);
        assert_eq!(fastest_reaching(&rows, 0.02).unwrap().wall_s, 5.0);
        assert_eq!(fastest_reaching(&rows, 0.05).unwrap().wall_s, 2.0);
        assert!(fastest_reaching(&rows, 0.001).is_none());
        let mut f = pareto_front(&rows);
        f.sort();
        assert_eq!(f, vec![0, 1, 2, 4]);
    }
}
