//! The study report: critical-pressure curves (paper Figs. 11, 13, 15), failure-mode maps per
//! series (Figs. 10, 12, 14), a table per condition, the paper's findings checked against ours,
//! the sensitivity to β and λ, and the time per job; as Markdown, HTML, PNG, JSON and CSV.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use super::StudyError;
use super::conditions::{BASE, Series};
use super::jobs::{BASE_SCENE, JobKind, StudySpec};
use super::merge::{ConditionResult, JobState, Outcome, RunResult, Stats, StrengthOnly};
use crate::config::CrackGrowth;
use crate::io::run::FAILURE_MODE_NAMES;
use crate::report::html::markdown_to_html;
use crate::report::plot::{self, CategoryPanel, MapOptions, Series as Line, SeriesStyle};

/// Whether our results show a finding of the paper.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Ours show it.
    Agrees,
    /// Ours do not.
    Differs,
    /// The jobs it needs have not finished.
    NotChecked,
}

/// One of the paper's qualitative findings, checked against our numbers and the FEM's.
#[derive(Debug, Clone, Serialize)]
pub struct Finding {
    /// The paper's claim.
    pub claim: &'static str,
    /// What ours show.
    pub verdict: Verdict,
    /// Our numbers, in words.
    pub ours: String,
    /// What the FEM first crack says.
    pub fem: String,
}

/// A job's line of the time table.
#[derive(Debug, Clone, Serialize)]
pub struct JobLine {
    /// Job name.
    pub name: String,
    /// "finished" or why not.
    pub status: String,
    /// Wall time (s).
    pub wall_time_s: Option<f64>,
    /// Threads of a fracturing run.
    pub threads: Option<usize>,
}

/// `study.json`.
#[derive(Debug, Serialize)]
pub struct StudyReport {
    /// The spec.
    pub spec: StudySpec,
    /// The scene every job starts from.
    pub base_scene: &'static str,
    /// What grows the cracks of its fracturing runs (`fracture.growth`; the strength-only runs
    /// beside them excepted).
    pub crack_growth: CrackGrowth,
    /// Jobs finished.
    pub jobs_finished: usize,
    /// Jobs in the spec.
    pub jobs: usize,
    /// Every condition's numbers.
    pub conditions: Vec<ConditionResult>,
    /// The paper's findings.
    pub findings: Vec<Finding>,
    /// Every job with its time.
    pub job_times: Vec<JobLine>,
    /// Sum of the finished jobs' wall times (s).
    pub job_time_total_s: f64,
    /// The last `iksph study run` (wall time, jobs run in parallel), if recorded.
    pub last_run: Option<serde_json::Value>,
}

/// The file where `iksph study run` records its last run.
pub const RUN_RECORD: &str = "study-run.json";

/// Builds the report of the study directory `dir` from the jobs found there; returns it.
pub fn write(
    dir: &Path,
    spec: &StudySpec,
    states: &[JobState],
    conditions: Vec<ConditionResult>,
) -> Result<StudyReport, StudyError> {
    let job_times: Vec<JobLine> = states
        .iter()
        .map(|s| {
            let (wall_time_s, threads) = match &s.outcome {
                Some(Outcome::Run(r)) => (Some(r.wall_time_s), Some(r.threads)),
                Some(Outcome::Fem(f)) => (Some(f.wall_time_s), None),
                None => (None, None),
            };
            let status = s.missing.clone().unwrap_or_else(|| "finished".into());
            JobLine { name: s.job.name.clone(), status, wall_time_s, threads }
        })
        .collect();
    let last_run = std::fs::read_to_string(dir.join(RUN_RECORD)).ok().and_then(|t| serde_json::from_str(&t).ok());
    let report = StudyReport {
        spec: spec.clone(),
        base_scene: BASE_SCENE,
        crack_growth: states
            .iter()
            .find(|s| s.job.kind == JobKind::Homogeneous)
            .and_then(|s| Some(s.job.scene.fracture.as_ref()?.growth))
            .unwrap_or_default(),
        jobs_finished: states.iter().filter(|s| s.outcome.is_some()).count(),
        jobs: states.len(),
        findings: findings(&conditions),
        job_time_total_s: job_times.iter().filter_map(|j| j.wall_time_s).filter(|t| t.is_finite()).sum(),
        job_times,
        conditions,
        last_run,
    };
    let figures = figures(dir, &report)?;
    let md = markdown(&report, &figures);
    let json = serde_json::to_string_pretty(&report).expect("the study report serialises");
    write_atomically(&dir.join("study.json"), &json)?;
    write_atomically(&dir.join("study.csv"), &csv(&report))?;
    write_atomically(&dir.join("study.md"), &md)?;
    write_atomically(&dir.join("index.html"), &markdown_to_html("iksph study", &md))?;
    Ok(report)
}

fn write_atomically(path: &Path, text: &str) -> Result<(), StudyError> {
    crate::io::run::write_atomically(path, text).map_err(|e| StudyError::Io(e.to_string()))
}

fn mpa(p: f64) -> String {
    format!("{:.3}", p / 1e6)
}

fn opt_mpa(p: Option<f64>) -> String {
    p.map_or("–".into(), mpa)
}

fn stats_mpa(s: &Option<Stats>) -> String {
    match s {
        Some(s) if s.n > 1 => format!("{} ± {} [{}, {}]", mpa(s.mean), mpa(s.sd), mpa(s.min), mpa(s.max)),
        Some(s) => mpa(s.mean),
        None => "–".into(),
    }
}

/// The conditions of a series in axis order: (x, the condition's result if in the study).
fn members(series: Series, conditions: &[ConditionResult]) -> Vec<(f64, &'static str, Option<&ConditionResult>)> {
    series.members().iter().map(|&(x, id)| (x, id, conditions.iter().find(|c| c.id == id))).collect()
}

/// The paper's findings (cases.md 'The Guzeng study'), each checked against ours.
fn findings(conditions: &[ConditionResult]) -> Vec<Finding> {
    let mut out = Vec::new();
    // damage mainly at the vault and the arch foot
    let mut per_zone: BTreeMap<&str, usize> = BTreeMap::new();
    for c in conditions.iter().filter(|c| c.id != "S1" && c.id != "S2") {
        for (zone, modes) in &c.counts {
            *per_zone.entry(zone.as_str()).or_insert(0) += modes.values().sum::<usize>();
        }
    }
    let total: usize = per_zone.values().sum();
    let fem_zones: Vec<String> =
        conditions.iter().filter_map(|c| Some(format!("{} {}", c.id, c.fem.as_ref()?.zone.as_ref()?))).collect();
    let fem = if fem_zones.is_empty() {
        "no FEM first crack yet".into()
    } else {
        format!("first crack at: {}", fem_zones.join(", "))
    };
    out.push(if total == 0 {
        Finding {
            claim: "damage mainly at the vault and the arch foot",
            verdict: Verdict::NotChecked,
            ours: "no failed particles yet".into(),
            fem,
        }
    } else {
        let share = |z: &str| per_zone.get(z).copied().unwrap_or(0) as f64 / total as f64;
        let main = share("vault") + share("arch-foot");
        let shares: Vec<String> =
            per_zone.iter().map(|(z, n)| format!("{z} {:.0} %", 100.0 * *n as f64 / total as f64)).collect();
        Finding {
            claim: "damage mainly at the vault and the arch foot",
            verdict: if main > 0.5 { Verdict::Agrees } else { Verdict::Differs },
            ours: format!(
                "vault and arch foot hold {:.0} % of the {total} failed particles of all seeds and conditions ({})",
                100.0 * main,
                shares.join(", ")
            ),
            fem,
        }
    });
    for (series, claim) in [
        (Series::Depth, "both pressures increase with depth"),
        (Series::Thickness, "both pressures increase with lining thickness"),
    ] {
        out.push(trend(series, claim, conditions, |v| v.windows(2).all(|w| w[1] > w[0])));
    }
    out.push(trend(
        Series::Rock,
        "both pressures rise and then fall with worsening rock, highest for class IV",
        conditions,
        |v| {
            let top = (0..v.len()).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap_or(0);
            top == 2 && v[..=top].windows(2).all(|w| w[1] > w[0]) && v[top..].windows(2).all(|w| w[1] < w[0])
        },
    ));
    out
}

/// A finding about the trend of the mean initiation and failure pressures along a series.
fn trend(
    series: Series,
    claim: &'static str,
    conditions: &[ConditionResult],
    holds: impl Fn(&[f64]) -> bool,
) -> Finding {
    let m = members(series, conditions);
    let values = |f: &dyn Fn(&ConditionResult) -> Option<f64>| -> Option<Vec<f64>> {
        m.iter().map(|(_, _, c)| f((*c)?)).collect()
    };
    let initiation = values(&|c| c.initiation.map(|s| s.mean));
    let failure = values(&|c| c.failure.map(|s| s.mean));
    let fem = values(&|c| c.fem.as_ref()?.pressure);
    let list = |v: &[f64]| v.iter().map(|p| mpa(*p)).collect::<Vec<_>>().join(" → ");
    let fem = match fem {
        Some(v) => format!("first crack {} MPa: {}", list(&v), if holds(&v) { "shows it" } else { "does not show it" }),
        None => "FEM first crack not finished for every condition of the series".into(),
    };
    match (initiation, failure) {
        (Some(i), Some(f)) => Finding {
            claim,
            verdict: if holds(&i) && holds(&f) { Verdict::Agrees } else { Verdict::Differs },
            ours: format!(
                "mean initiation {} MPa ({}), mean failure {} MPa ({})",
                list(&i),
                if holds(&i) { "shows it" } else { "does not show it" },
                list(&f),
                if holds(&f) { "shows it" } else { "does not show it" }
            ),
            fem,
        },
        _ => Finding {
            claim,
            verdict: Verdict::NotChecked,
            ours: format!("series {} has conditions without finished seeds", series.letter()),
            fem,
        },
    }
}

/// Writes the figures; returns (file, caption) of each written, and notes on those that could not be.
fn figures(dir: &Path, report: &StudyReport) -> Result<Vec<(String, String)>, StudyError> {
    let mut out = Vec::new();
    let conditions = &report.conditions;
    let assumptions = |c: &ConditionResult| {
        format!(
            "β = {}, λ = {:.3}, m = {}",
            c.parameters.stress_release_ratio, c.parameters.lateral_ratio, c.parameters.weibull_shape
        )
    };
    let plot_err = |e: plot::PlotError| StudyError::Io(e.to_string());
    for series in Series::ALL {
        let m = members(series, conditions);
        let Some(base) = m.iter().find_map(|(_, _, c)| *c) else { continue };
        let x: Vec<f64> = m.iter().map(|(x, _, _)| *x).collect();
        let cs: Vec<Option<&ConditionResult>> = m.iter().map(|(_, _, c)| *c).collect();
        let get = |f: &dyn Fn(&ConditionResult) -> Option<f64>| column(&cs, f);
        let columns = [
            get(&|c| c.initiation.map(|s| s.mean)),
            get(&|c| c.initiation.map(|s| s.min)),
            get(&|c| c.initiation.map(|s| s.max)),
            get(&|c| c.failure.map(|s| s.mean)),
            get(&|c| c.failure.map(|s| s.min)),
            get(&|c| c.failure.map(|s| s.max)),
            get(&|c| c.homogeneous.as_ref()?.initiation),
            get(&|c| c.fem.as_ref()?.pressure),
            get(&|c| c.strength_only.as_ref()?.failure.map(|s| s.mean)),
        ];
        let labels = [
            ("initiation, Weibull mean", SeriesStyle::LinePoints),
            ("", SeriesStyle::Dashed),
            ("initiation min / max", SeriesStyle::Dashed),
            ("failure, Weibull mean", SeriesStyle::LinePoints),
            ("", SeriesStyle::Dashed),
            ("failure min / max", SeriesStyle::Dashed),
            ("initiation, homogeneous", SeriesStyle::LinePoints),
            ("FEM first crack (homogeneous)", SeriesStyle::LinePoints),
            ("failure, Weibull mean, strength criterion alone", SeriesStyle::LinePoints),
        ];
        let lines: Vec<Line> = labels.iter().zip(&columns).map(|((l, s), y)| Line::new(l, &x, y, *s)).collect();
        let file = format!("critical-{}.png", series.letter());
        let title = format!("critical pressures against {} ({})", series.name(), assumptions(base));
        if columns.iter().flatten().any(|v| v.is_finite()) {
            plot::xy_lines(&dir.join(&file), &title, series.axis(), "internal water pressure p (MPa)", &lines)
                .map_err(plot_err)?;
            out.push((file, format!("Series {}: {title}", series.letter())));
        }
        // failure-mode maps of seed 1
        let mut maps = Vec::new();
        for (_, id, c) in &m {
            let Some(c) = c else { continue };
            let Some(seed_one) = c.runs.iter().find(|r| r.seed == 1) else { continue };
            let path = dir.join("jobs").join(&seed_one.job).join("failure-modes.csv");
            let (points, classes, spacing) = read_failure_modes(&path)?;
            let title = format!("{id}: {}, failure {} MPa", c.label, opt_mpa(seed_one.result.failure));
            maps.push((title, points, classes, spacing));
        }
        if !maps.is_empty() {
            let spacing = maps.iter().map(|m| m.3).fold(f64::INFINITY, f64::min);
            let panels: Vec<CategoryPanel> =
                maps.iter().map(|(t, p, c, _)| CategoryPanel { title: t, points: p, classes: c }).collect();
            let opts = MapOptions { x_label: "x (m)", y_label: "y (m)", marker_size: spacing, ..Default::default() };
            let file = format!("failure-modes-{}.png", series.letter());
            let title = format!(
                "failure modes of the lining at failure, seed 1, series {} ({})",
                series.letter(),
                assumptions(base)
            );
            plot::category_maps(&dir.join(&file), &title, &panels, &FAILURE_MODE_NAMES, &opts).map_err(plot_err)?;
            out.push((file, format!("Series {}: failure modes (seed 1)", series.letter())));
        }
    }
    // the sensitivity: the base condition under the assumptions of cases.md and the alternatives
    let sensitivity: Vec<(f64, &ConditionResult)> = [BASE, "S1", "S2"]
        .iter()
        .enumerate()
        .filter_map(|(k, id)| Some((k as f64 + 1.0, conditions.iter().find(|c| c.id == *id)?)))
        .collect();
    if sensitivity.len() > 1 {
        let x: Vec<f64> = sensitivity.iter().map(|s| s.0).collect();
        let cs: Vec<Option<&ConditionResult>> = sensitivity.iter().map(|(_, c)| Some(*c)).collect();
        let get = |f: &dyn Fn(&ConditionResult) -> Option<f64>| column(&cs, f);
        let columns = [
            get(&|c| c.initiation.map(|s| s.mean)),
            get(&|c| c.failure.map(|s| s.mean)),
            get(&|c| c.homogeneous.as_ref()?.initiation),
            get(&|c| c.fem.as_ref()?.pressure),
        ];
        let labels =
            ["initiation, Weibull mean", "failure, Weibull mean", "initiation, homogeneous", "FEM first crack"];
        let lines: Vec<Line> = labels.iter().zip(&columns).map(|(l, y)| Line::points(l, &x, y)).collect();
        if columns.iter().flatten().any(|v| v.is_finite()) {
            let file = "sensitivity.png".to_string();
            let title = "the base condition: 1 = β 0.9, λ 1 (cases.md); 2 = β 0.7; 3 = λ = ν/(1 − ν) = 0.370";
            plot::xy_lines(&dir.join(&file), title, "assumption", "internal water pressure p (MPa)", &lines)
                .map_err(plot_err)?;
            out.push((file, "Sensitivity of the base condition to β and λ".into()));
        }
    }
    Ok(out)
}

/// "1 seed", "n seeds".
fn seeds(n: usize) -> String {
    if n == 1 { "1 seed".into() } else { format!("{n} seeds") }
}

/// A pressure of each condition in MPa (NaN where the condition or the value is missing).
fn column(conditions: &[Option<&ConditionResult>], f: &dyn Fn(&ConditionResult) -> Option<f64>) -> Vec<f64> {
    conditions.iter().map(|c| c.and_then(f).map_or(f64::NAN, |p| p / 1e6)).collect()
}

/// A run's failure-mode map: the points, their mode codes, the smallest spacing.
type FailureModes = (Vec<[f64; 2]>, Vec<u8>, f64);

/// Reads `failure-modes.csv` of a run.
fn read_failure_modes(path: &Path) -> Result<FailureModes, StudyError> {
    let bad = |what: String| StudyError::Input(format!("{}: corrupt job output: {what}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
    let mut lines = text.lines();
    if lines.next() != Some("x,y,spacing,mode") {
        return Err(bad("the header is not x,y,spacing,mode".into()));
    }
    let (mut points, mut classes, mut spacing) = (Vec::new(), Vec::new(), f64::INFINITY);
    for (k, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let number = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok());
        match (number(0), number(1), number(2), f.get(3).and_then(|v| v.parse::<u8>().ok())) {
            (Some(x), Some(y), Some(h), Some(c)) if (c as usize) < FAILURE_MODE_NAMES.len() => {
                points.push([x, y]);
                classes.push(c);
                spacing = spacing.min(h);
            }
            _ => return Err(bad(format!("line {} \"{line}\" is not x,y,spacing,mode", k + 2))),
        }
    }
    Ok((points, classes, spacing))
}

fn zone_counts(counts: &BTreeMap<String, BTreeMap<String, usize>>) -> String {
    if counts.is_empty() {
        return "none".into();
    }
    counts
        .iter()
        .map(|(zone, m)| {
            let get = |k: &str| m.get(k).copied().unwrap_or(0);
            format!("{zone} {}/{}/{}", get("tensile"), get("shear"), get("detached"))
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn markdown(report: &StudyReport, figures: &[(String, String)]) -> String {
    let mut md = String::new();
    let spec = &report.spec;
    let base = report.conditions.first();
    let _ = writeln!(md, "# The Guzeng study\n");
    let _ = writeln!(
        md,
        "Hydraulic fracturing of the lined pressure tunnel (cases.md 'The Guzeng study', the paper's Table 1): \
         scene `{}`, {} Weibull seeds per condition and the homogeneous lining, overrides of every job: {}. \
         Jobs finished: **{} of {}**.\n",
        report.base_scene,
        spec.seeds,
        if spec.overrides.is_empty() {
            "none (the scene's default resolution)".to_string()
        } else {
            format!("`{}`", spec.overrides.join("` `"))
        },
        report.jobs_finished,
        report.jobs
    );
    if let Some(b) = base {
        let _ = writeln!(
            md,
            "Assumptions of cases.md in every condition but S1 and S2: **β = {}, λ = {:.3}**, Weibull m = {} — they change \
             the answer more than any study parameter (see the sensitivity section).\n",
            b.parameters.stress_release_ratio, b.parameters.lateral_ratio, b.parameters.weibull_shape
        );
    }
    let _ = writeln!(
        md,
        "Initiation pressure: the first lining particle failing during pressurization; failure pressure: failed particles \
         first link the inner and the outer lining boundary. Pressures found by events (exact for the discretisation). \
         The FEM first crack is the homogeneous lining's (fenics_ref first-crack).\n"
    );
    let by_strength_too = report.conditions.iter().any(|c| c.strength_only.is_some());
    let _ = writeln!(
        md,
        "Crack growth: {}.\n",
        match (report.crack_growth, by_strength_too) {
            (CrackGrowth::Energy, true) => {
                "by fracture energy at crack fronts (coupled criterion, strength alone elsewhere); every fracturing run \
                 is repeated with the paper's strength criterion alone, beside it in the curves and in 'Crack growth'"
            }
            (CrackGrowth::Energy, false) => {
                "by fracture energy at crack fronts (coupled criterion, strength alone elsewhere); the runs with the \
                 strength criterion alone were left out (`--no-strength-only`)"
            }
            (CrackGrowth::Strength, _) => "by the paper's strength criterion alone (`fracture.growth = \"strength\"`)",
        }
    );
    let _ = writeln!(md, "## Critical pressures\n");
    for (file, caption) in figures.iter().filter(|f| f.0.starts_with("critical")) {
        let _ = writeln!(md, "![{caption}]({file})\n");
    }
    let _ = writeln!(md, "## Failure modes (seed 1)\n");
    for (file, caption) in figures.iter().filter(|f| f.0.starts_with("failure-modes")) {
        let _ = writeln!(md, "![{caption}]({file})\n");
    }
    let _ = writeln!(md, "## Conditions\n");
    let _ = writeln!(
        md,
        "Pressures in MPa, Weibull values as mean ± s.d. [min, max] over the finished seeds. Failed zones: \
         tensile/shear/detached particles summed over the seeds. The failure pressure is that of the first \
         through-crack, or of a loss of equilibrium where the failed lining could no longer carry the pressure \
         before a crack ran through (a collapse: the direct solve stalled with an increment of 2 % of a \
         particle spacing or more); a lining that lost its equilibrium before any water was crushed.\n"
    );
    let _ = writeln!(
        md,
        "| condition | seeds | initiation | failure | gap | damage starts (seeds) | failed zones | before pressurization | homogeneous initiation / failure | FEM first crack | SPH − FEM |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    for c in &report.conditions {
        let starts: Vec<String> = c.initiation_zones.iter().map(|(z, n)| format!("{z} {n}")).collect();
        let before = match &c.failed_before_pressurization {
            Some(s) => format!(
                "{:.1} particles (max {}){}{}",
                s.mean,
                s.max,
                if c.failed_through_before_pressurization > 0 {
                    format!("; {} failed through", seeds(c.failed_through_before_pressurization))
                } else {
                    String::new()
                },
                if c.crushed_before_pressurization > 0 {
                    format!("; {} crushed (no equilibrium)", seeds(c.crushed_before_pressurization))
                } else {
                    String::new()
                }
            ),
            None => "–".into(),
        };
        let homogeneous = c.homogeneous.as_ref().map_or("–".into(), |h| {
            format!(
                "{} / {}{}{}",
                opt_mpa(h.initiation),
                opt_mpa(h.failure),
                match h.lost_equilibrium {
                    Some(0.0) => " (crushed before any water)",
                    Some(_) => " (by a loss of equilibrium)",
                    None => "",
                },
                h.initiation_zone.as_ref().map_or(String::new(), |z| format!(" ({z})"))
            )
        });
        let fem = c.fem.as_ref().map_or("–".into(), |f| {
            if f.fails_at_zero {
                "fails at p = 0".to_string()
            } else {
                format!(
                    "{}{}",
                    opt_mpa(f.pressure),
                    f.zone
                        .as_ref()
                        .map_or(String::new(), |z| format!(" ({z}, {})", f.mode.clone().unwrap_or_default()))
                )
            }
        });
        let _ = writeln!(
            md,
            "| {} {} | {}/{} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            c.id,
            c.label,
            c.seeds_finished,
            c.seeds,
            stats_mpa(&c.initiation),
            match c.collapsed {
                0 => stats_mpa(&c.failure),
                n => format!("{} ({n} by a loss of equilibrium)", stats_mpa(&c.failure)),
            },
            stats_mpa(&c.gap),
            if starts.is_empty() { "–".into() } else { starts.join(", ") },
            zone_counts(&c.counts),
            before,
            homogeneous,
            fem,
            c.homogeneous_vs_fem.map_or("–".into(), |d| format!("{:+.1} %", 100.0 * d))
        );
    }
    let _ = writeln!(md, "\nFEM first crack per zone (MPa):\n");
    let zones = ["vault", "haunch", "arch-foot", "wall", "invert"];
    let _ = writeln!(md, "| condition | {} |", zones.join(" | "));
    let _ = writeln!(md, "|---|{}", "---|".repeat(zones.len()));
    for c in report.conditions.iter().filter(|c| c.fem.is_some()) {
        let f = c.fem.as_ref().expect("filtered");
        let row: Vec<String> = zones.iter().map(|z| opt_mpa(f.zones.get(*z).copied().flatten())).collect();
        let _ = writeln!(md, "| {} | {} |", c.id, row.join(" | "));
    }
    if by_strength_too {
        strength_only_section(&mut md, &report.conditions);
    }
    let _ = writeln!(md, "\n## The paper's findings, checked\n");
    let _ = writeln!(md, "Compared, not tuned to: where ours differ, they say so.\n");
    let _ = writeln!(md, "| the paper | ours | what ours show | the FEM |");
    let _ = writeln!(md, "|---|---|---|---|");
    for f in &report.findings {
        let verdict = match f.verdict {
            Verdict::Agrees => "agrees",
            Verdict::Differs => "**differs**",
            Verdict::NotChecked => "not checked",
        };
        let _ = writeln!(md, "| {} | {verdict} | {} | {} |", f.claim, f.ours, f.fem);
    }
    let _ = writeln!(md, "\n## Sensitivity to β and λ\n");
    let _ = writeln!(
        md,
        "The base condition with the support release β = 0.7 (S1; cases.md: the lining is then crushed before any water \
         at 620 m and deeper and in rock IV and V) and with the lateral pressure ratio of a laterally confined elastic rock \
         mass, λ = ν/(1 − ν) (S2).\n"
    );
    for (file, caption) in figures.iter().filter(|f| f.0 == "sensitivity.png") {
        let _ = writeln!(md, "![{caption}]({file})\n");
    }
    let _ = writeln!(
        md,
        "| condition | initiation | failure | failure, strength alone | homogeneous initiation | FEM first crack |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for c in report.conditions.iter().filter(|c| [BASE, "S1", "S2"].contains(&c.id.as_str())) {
        let _ = writeln!(
            md,
            "| {} {} | {} | {} | {} | {} | {} |",
            c.id,
            c.label,
            stats_mpa(&c.initiation),
            stats_mpa(&c.failure),
            c.strength_only.as_ref().map_or("–".into(), |s| stats_mpa(&s.failure)),
            opt_mpa(c.homogeneous.as_ref().and_then(|h| h.initiation)),
            opt_mpa(c.fem.as_ref().and_then(|f| f.pressure))
        );
    }
    let _ = writeln!(md, "\n## Jobs\n");
    let finished: Vec<f64> = report.job_times.iter().filter_map(|j| j.wall_time_s).collect();
    let _ = write!(
        md,
        "{} of {} jobs finished; the finished jobs took {:.0} s together (mean {:.1} s per job).",
        report.jobs_finished,
        report.jobs,
        report.job_time_total_s,
        if finished.is_empty() { f64::NAN } else { report.job_time_total_s / finished.len() as f64 }
    );
    if let Some(run) = &report.last_run {
        let _ = write!(
            md,
            " The last `iksph study run` took {:.0} s of wall time for {} jobs ({} skipped as finished), {} at a time with {} threads each.",
            run["wall_time_s"].as_f64().unwrap_or(f64::NAN),
            run["jobs_run"],
            run["jobs_skipped"],
            run["parallel_jobs"],
            run["threads_per_job"]
        );
    }
    let _ = writeln!(md, "\n\n| job | status | wall time (s) | threads |");
    let _ = writeln!(md, "|---|---|---|---|");
    for j in &report.job_times {
        let _ = writeln!(
            md,
            "| `{}` | {} | {} | {} |",
            j.name,
            j.status,
            j.wall_time_s.map_or("–".into(), |t| format!("{t:.1}")),
            j.threads.map_or("–".into(), |t| t.to_string())
        );
    }
    md
}

/// The failure pressures by fracture energy beside those by the strength criterion alone.
fn strength_only_section(md: &mut String, conditions: &[ConditionResult]) {
    let _ = writeln!(md, "\n## Crack growth: fracture energy against the strength criterion alone\n");
    let _ = writeln!(
        md,
        "The same jobs run both ways. Initiation from a smooth field is decided by strength in both, so the two \
         initiations differ only where the lining stage left damage for the first failure to grow from; the failure \
         pressure shows what the fracture energy changes in the growth. Pressures in MPa, mean ± s.d. [min, max] over \
         the finished seeds; the change is per seed, energy − strength alone.\n"
    );
    let _ = writeln!(
        md,
        "| condition | seeds (energy / strength) | initiation, energy | initiation, strength alone | failure, energy | \
         failure, strength alone | failure change | failures governed by the energy | homogeneous failure, \
         energy / strength alone |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for c in conditions {
        let Some(s) = &c.strength_only else { continue };
        let failure = |h: &Option<RunResult>| opt_mpa(h.as_ref().and_then(|h| h.failure));
        let by = |criterion: &str| c.runs.iter().map(|r| r.result.criteria.get(criterion).copied().unwrap_or(0)).sum();
        let all: usize = c.runs.iter().map(|r| r.result.criteria.values().sum::<usize>()).sum();
        let energy: usize = by("energy");
        let _ = writeln!(
            md,
            "| {} {} | {} / {} | {} | {} | {} | {} | {} | {energy} of {all} | {} / {} |",
            c.id,
            c.label,
            c.seeds_finished,
            s.seeds_finished,
            stats_mpa(&c.initiation),
            stats_mpa(&s.initiation),
            stats_mpa(&c.failure),
            stats_mpa(&s.failure),
            s.failure_change.map_or("–".into(), |d| if d.n > 1 {
                format!("{:+.3} ± {:.3}", d.mean / 1e6, d.sd / 1e6)
            } else {
                format!("{:+.3}", d.mean / 1e6)
            }),
            failure(&c.homogeneous),
            failure(&s.homogeneous)
        );
    }
}

/// `study.csv`: one row per condition.
fn csv(report: &StudyReport) -> String {
    let mut out = String::from(
        "condition,label,depth_m,lining_thickness_m,rock_E_Pa,beta,lambda,weibull_shape,seeds_finished,\
         initiation_mean_Pa,initiation_sd_Pa,initiation_min_Pa,initiation_max_Pa,\
         failure_mean_Pa,failure_sd_Pa,failure_min_Pa,failure_max_Pa,gap_mean_Pa,\
         failed_before_pressurization_mean,collapsed_seeds,crushed_seeds,homogeneous_initiation_Pa,homogeneous_failure_Pa,\
         fem_first_crack_Pa,fem_zone,fem_mode,homogeneous_vs_fem,\
         strength_only_seeds_finished,strength_only_initiation_mean_Pa,strength_only_failure_mean_Pa,\
         strength_only_failure_sd_Pa,strength_only_failure_min_Pa,strength_only_failure_max_Pa,\
         failure_change_mean_Pa,strength_only_homogeneous_failure_Pa\n",
    );
    let num = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:?}"));
    for c in &report.conditions {
        let p = &c.parameters;
        let s = |s: &Option<Stats>, f: fn(&Stats) -> f64| num(s.as_ref().map(f));
        let strength = |f: &dyn Fn(&StrengthOnly) -> Option<f64>| num(c.strength_only.as_ref().and_then(f));
        let fields = [
            c.id.clone(),
            format!("\"{}\"", c.label.replace('"', "\"\"")),
            num(Some(p.depth)),
            num(Some(p.lining_thickness)),
            num(Some(p.rock_e)),
            num(Some(p.stress_release_ratio)),
            num(Some(p.lateral_ratio)),
            num(Some(p.weibull_shape)),
            c.seeds_finished.to_string(),
            s(&c.initiation, |s| s.mean),
            s(&c.initiation, |s| s.sd),
            s(&c.initiation, |s| s.min),
            s(&c.initiation, |s| s.max),
            s(&c.failure, |s| s.mean),
            s(&c.failure, |s| s.sd),
            s(&c.failure, |s| s.min),
            s(&c.failure, |s| s.max),
            s(&c.gap, |s| s.mean),
            s(&c.failed_before_pressurization, |s| s.mean),
            c.collapsed.to_string(),
            c.crushed_before_pressurization.to_string(),
            num(c.homogeneous.as_ref().and_then(|h| h.initiation)),
            num(c.homogeneous.as_ref().and_then(|h| h.failure)),
            num(c.fem.as_ref().and_then(|f| f.pressure)),
            c.fem.as_ref().and_then(|f| f.zone.clone()).unwrap_or_default(),
            c.fem.as_ref().and_then(|f| f.mode.clone()).unwrap_or_default(),
            num(c.homogeneous_vs_fem),
            c.strength_only.as_ref().map_or(String::new(), |t| t.seeds_finished.to_string()),
            strength(&|t| t.initiation.map(|s| s.mean)),
            strength(&|t| t.failure.map(|s| s.mean)),
            strength(&|t| t.failure.map(|s| s.sd)),
            strength(&|t| t.failure.map(|s| s.min)),
            strength(&|t| t.failure.map(|s| s.max)),
            strength(&|t| t.failure_change.map(|s| s.mean)),
            strength(&|t| t.homogeneous.as_ref()?.failure),
        ];
        out.push_str(&fields.join(","));
        out.push('\n');
    }
    out
}
