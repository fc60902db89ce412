//! The verdict of a run: the gates of `reference/crosscheck.toml` it covers (measured value, bound, pass/fail) and those it does not.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::fem::repo_root;
use super::metrics::{CaseMetrics, gated_values};
use crate::config::Scene;
use crate::config::builtin;

/// One gated metric of `reference/crosscheck.toml`.
#[derive(Debug, Clone, Deserialize)]
pub struct Gate {
    /// The value recorded when the gate was set.
    pub measured: f64,
    /// The room left for small solver changes.
    pub margin: f64,
    /// measured + margin: the largest value that passes.
    pub bound: f64,
}

/// The gates of one case: the scene overrides of the gated configuration and the gates by metric name.
#[derive(Debug, Clone, Deserialize)]
pub struct CaseGates {
    /// Scene overrides of the gated run (dx, tolerance, ...).
    pub overrides: Vec<String>,
    /// Metric name → gate.
    pub gates: BTreeMap<String, Gate>,
}

/// `reference/crosscheck.toml`.
pub fn crosscheck_path() -> PathBuf {
    repo_root().join("reference").join("crosscheck.toml")
}

/// `reference/analytic.toml`.
pub fn analytic_path() -> PathBuf {
    repo_root().join("reference").join("analytic.toml")
}

/// Reads the cross-check gates by case.
pub fn read_crosscheck(path: &Path) -> Result<BTreeMap<String, CaseGates>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Reads `reference/analytic.toml` as a table.
pub fn read_analytic(path: &Path) -> Result<toml::Table, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// A gate measured by this run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoveredGate {
    /// The case.
    pub case: String,
    /// The metric name.
    pub gate: String,
    /// The value of this run (NaN where the run has no such metric).
    pub value: f64,
    /// The bound.
    pub bound: f64,
    /// The value recorded in crosscheck.toml.
    pub recorded: f64,
    /// value ≤ bound (a NaN fails).
    pub pass: bool,
}

/// Gates this run does not measure.
#[derive(Debug, Clone, PartialEq)]
pub struct UncoveredGates {
    /// Where the gates are: `crosscheck.toml [case]` or `analytic.toml [section]`.
    pub source: String,
    /// The gates, with their bounds.
    pub gates: Vec<String>,
    /// Why not, and what would cover them.
    pub why: String,
}

/// The verdict over the cases of a run.
#[derive(Debug, Clone, Default)]
pub struct Verdict {
    /// The gates measured, in case order.
    pub covered: Vec<CoveredGate>,
    /// The gates not measured.
    pub uncovered: Vec<UncoveredGates>,
    /// Gate files that could not be read.
    pub problems: Vec<String>,
}

/// The scene as dotted keys → values (`domain.dx` → 0.005), for comparing two scenes value by value.
fn flatten(scene: &Scene) -> BTreeMap<String, toml::Value> {
    fn walk(prefix: &str, v: &toml::Value, out: &mut BTreeMap<String, toml::Value>) {
        match v {
            toml::Value::Table(t) => {
                for (k, v) in t {
                    let key = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
                    walk(&key, v, out);
                }
            }
            v => {
                out.insert(prefix.to_string(), v.clone());
            }
        }
    }
    let mut out = BTreeMap::new();
    let table: toml::Table = toml::from_str(&scene.to_toml()).expect("a scene's TOML reads back");
    walk("", &toml::Value::Table(table), &mut out);
    out
}

/// The scene values where `run` differs from `gate` ("key = run value here, gate value for the gate").
pub fn scene_differences(run: &Scene, gate: &Scene) -> Vec<String> {
    let (a, b) = (flatten(run), flatten(gate));
    let mut keys: Vec<&String> = a.keys().chain(b.keys()).collect();
    keys.sort();
    keys.dedup();
    let show = |v: Option<&toml::Value>| v.map_or("(none)".to_string(), |v| v.to_string());
    keys.into_iter()
        .filter(|k| a.get(*k) != b.get(*k))
        .map(|k| format!("{k} = {} here, {} for the gate", show(a.get(k)), show(b.get(k))))
        .collect()
}

/// The gates of crosscheck.toml that `runs` (scene and metrics per case) cover, and the rest.
///
/// A case's gates are covered when a run of that case has the scene of the gate's configuration: the
/// built-in scene with the gate's overrides, compared value by value (every key, so a run with the
/// gate's dx but another kernel does not cover it). analytic.toml's bounds are on quantities that
/// tests/analytic.rs measures on other runs; they are listed as not covered.
pub fn verdict(
    runs: &[(&Scene, &CaseMetrics)],
    crosscheck: &BTreeMap<String, CaseGates>,
    analytic: &toml::Table,
) -> Verdict {
    let mut v = Verdict::default();
    for (case, g) in crosscheck {
        let names = g.gates.iter().map(|(n, gate)| format!("{n} ≤ {}", gate.bound)).collect();
        let configuration =
            format!("`iksph verify {case}{}`", g.overrides.iter().map(|o| format!(" --set {o}")).collect::<String>());
        let gate_scene = builtin::scene_text(case)
            .ok_or_else(|| format!("crosscheck.toml: [{case}] is not a built-in case"))
            .and_then(|t| Scene::from_toml(t, &g.overrides).map_err(|e| format!("crosscheck.toml [{case}]: {e}")));
        let gate_scene = match gate_scene {
            Ok(s) => s,
            Err(e) => {
                v.problems.push(e);
                continue;
            }
        };
        let of_case: Vec<&(&Scene, &CaseMetrics)> = runs.iter().filter(|r| r.1.case == *case).collect();
        let Some((_, m)) = of_case.iter().find(|r| scene_differences(r.0, &gate_scene).is_empty()) else {
            let why = match of_case.first() {
                None => format!("case not run; covered by {configuration}"),
                Some((s, _)) => format!(
                    "another configuration ({}); covered by {configuration}",
                    scene_differences(s, &gate_scene).join("; ")
                ),
            };
            v.uncovered.push(UncoveredGates { source: format!("crosscheck.toml [{case}]"), gates: names, why });
            continue;
        };
        let values = gated_values(m);
        for (name, gate) in &g.gates {
            let value = values.iter().find(|(n, _)| n == name).map_or(f64::NAN, |x| x.1);
            v.covered.push(CoveredGate {
                case: case.clone(),
                gate: name.clone(),
                value,
                bound: gate.bound,
                recorded: gate.measured,
                pass: value <= gate.bound,
            });
        }
    }
    for (section, t) in analytic {
        let Some(t) = t.as_table() else { continue };
        let mut gates = Vec::new();
        for (k, bound) in t {
            let (name, op) = if let Some(n) = k.strip_suffix("_lower_bound") {
                (n, "≥")
            } else if let Some(n) = k.strip_suffix("_bound") {
                (n, "≤")
            } else {
                continue;
            };
            gates.push(format!("{name} {op} {bound}"));
        }
        if !gates.is_empty() {
            v.uncovered.push(UncoveredGates {
                source: format!("analytic.toml [{section}]"),
                gates,
                why: "not covered by verify (tests/analytic.rs measures them against exact solutions)".into(),
            });
        }
    }
    v
}

/// The verdict of the gate files in `reference/` over `runs` (a file that cannot be read is listed as a problem).
pub fn verdict_of_reference(runs: &[(&Scene, &CaseMetrics)]) -> Verdict {
    let mut problems = Vec::new();
    let crosscheck = read_crosscheck(&crosscheck_path()).unwrap_or_else(|e| {
        problems.push(e);
        BTreeMap::new()
    });
    let analytic = read_analytic(&analytic_path()).unwrap_or_else(|e| {
        problems.push(e);
        toml::Table::new()
    });
    let mut v = verdict(runs, &crosscheck, &analytic);
    v.problems.extend(problems);
    v
}

/// The verdict as Markdown: the table of the covered gates, then the short table of the others.
pub fn verdict_markdown(v: &Verdict) -> String {
    let mut s = String::from("## Verdict\n\n");
    if v.covered.is_empty() {
        s.push_str("No gate of `reference/crosscheck.toml` is covered by this run (see the table below for the configurations that would cover them).\n\n");
    } else {
        let failed = v.covered.iter().filter(|g| !g.pass).count();
        let _ = writeln!(
            s,
            "{} of {} gates of `reference/crosscheck.toml` covered by this run pass.\n",
            v.covered.len() - failed,
            v.covered.len()
        );
        s.push_str("| case | gate | this run | bound | recorded | verdict |\n|---|---|---|---|---|---|\n");
        for g in &v.covered {
            let _ = writeln!(
                s,
                "| {} | {} | {:.6} | {} | {} | {} |",
                g.case,
                g.gate,
                g.value,
                g.bound,
                g.recorded,
                if g.pass { "pass" } else { "**FAIL**" }
            );
        }
        s.push('\n');
    }
    if !v.uncovered.is_empty() {
        s.push_str(
            "### Gates this run does not cover\n\n| gates | bounds | why, and what covers them |\n|---|---|---|\n",
        );
        for u in &v.uncovered {
            let _ = writeln!(s, "| {} | {} | {} |", u.source, u.gates.join(", "), u.why);
        }
        s.push('\n');
    }
    for p in &v.problems {
        let _ = writeln!(s, "Gates not read: {p}\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use std::collections::HashMap;

    use super::*;
    use crate::verify::metrics::{CrackOpening, GroupMetrics};

    fn group(tensor: f64, s1: f64, s3: f64, max_s1: f64, scale: f64) -> GroupMetrics {
        GroupMetrics {
            n: 10,
            tensor_rel_l2: tensor,
            rel_l2: HashMap::from([("s1".into(), s1), ("s3".into(), s3)]),
            max_abs: HashMap::from([("s1".into(), max_s1)]),
            fem_scale: scale,
            ..Default::default()
        }
    }

    fn crack_metrics(scene: &Scene, tensor: f64, opening_error: f64) -> CaseMetrics {
        CaseMetrics {
            case: "crack-block".into(),
            dx: scene.domain.dx,
            kernel: scene.solver.kernel.clone(),
            kappa: scene.solver.kappa,
            correction: scene.solver.correction,
            cfl: scene.solver.cfl,
            tolerance: scene.solver.tolerance,
            particles: 40_000,
            solid_particles: 40_000,
            steps: 1,
            sph_wall_s: 1.0,
            fem_wall_s: 1.0,
            threads: 1,
            mls_radius: 2.5 * scene.domain.dx,
            regular: HashMap::from([("all".to_string(), group(tensor, 0.008, 0.004, 0.005e6, 1e6))]),
            sets: Vec::new(),
            regular_nearest_particle: GroupMetrics::default(),
            singular: None,
            exclusion_radius: None,
            named: Vec::new(),
            crack_opening: Some(CrackOpening {
                sph: 1.0 + opening_error,
                sph_rows: 1.0,
                fem: 1.0,
                infinite_plane: 1.0,
                rel_error: -opening_error,
                rel_error_rows: 0.0,
            }),
            displacement_rel_l2: None,
            region_mismatches: Vec::new(),
            stages: Vec::new(),
            user_probes: Vec::new(),
        }
    }

    fn scene(overrides: &[&str]) -> Scene {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        Scene::from_toml(builtin::scene_text("crack-block").unwrap(), &o).unwrap()
    }

    #[test]
    fn a_run_at_the_gate_configuration_is_judged_against_the_bounds() {
        let gates = read_crosscheck(&crosscheck_path()).unwrap();
        let analytic = read_analytic(&analytic_path()).unwrap();
        // the gate's values written differently (0.001 for 1e-3), or set to the scene's own
        // value, are the same scene
        let s = scene(&["domain.near_dx=1.25e-3", "solver.tolerance=0.001"]);
        let good = crack_metrics(&s, 0.004, 0.012);
        let v = verdict(&[(&s, &good)], &gates, &analytic);
        let names: Vec<&str> = v.covered.iter().map(|g| g.gate.as_str()).collect();
        assert_eq!(names.len(), gates["crack-block"].gates.len(), "{names:?}");
        assert!(v.covered.iter().all(|g| g.pass), "{:?}", v.covered);
        let opening = v.covered.iter().find(|g| g.gate == "crack_opening_abs_rel_error").unwrap();
        assert!((opening.value - 0.012).abs() < 1e-15);
        let max = v.covered.iter().find(|g| g.gate == "max_abs_s1_over_scale").unwrap();
        assert!((max.value - 0.005).abs() < 1e-15);
        // the lined tunnel was not run; analytic.toml is never covered
        assert!(v.uncovered.iter().any(|u| u.source == "crosscheck.toml [lined-tunnel]" && u.why.contains("not run")));
        assert!(v.uncovered.iter().any(|u| u.source == "analytic.toml [patch]"));
        let md = verdict_markdown(&v);
        assert!(md.contains("5 of 5 gates") && !md.contains("FAIL"), "{md}");
        // one metric over its bound fails, the others still pass
        let bad = crack_metrics(&s, 0.02, 0.012);
        let v = verdict(&[(&s, &bad)], &gates, &analytic);
        let failed: Vec<&str> = v.covered.iter().filter(|g| !g.pass).map(|g| g.gate.as_str()).collect();
        assert_eq!(failed, ["tensor_rel_l2"]);
        let gate = &gates["crack-block"].gates["tensor_rel_l2"];
        let row =
            format!("| crack-block | tensor_rel_l2 | 0.020000 | {:.6} | {:.6} | **FAIL** |", gate.bound, gate.measured);
        assert!(verdict_markdown(&v).contains(&row), "{row}");
        // a NaN fails
        let nan = crack_metrics(&s, f64::NAN, 0.012);
        assert!(
            !verdict(&[(&s, &nan)], &gates, &analytic).covered.iter().find(|g| g.gate == "tensor_rel_l2").unwrap().pass
        );
    }

    #[test]
    fn another_configuration_does_not_cover_the_gate() {
        let gates = read_crosscheck(&crosscheck_path()).unwrap();
        let analytic = toml::Table::new();
        for o in [
            &["domain.dx=0.005", "solver.tolerance=1e-3"][..],
            &[],
            &["solver.tolerance=1e-3", "solver.kernel=\"wendland-c2\""],
        ] {
            let s = scene(o);
            let m = crack_metrics(&s, 0.004, 0.012);
            let v = verdict(&[(&s, &m)], &gates, &analytic);
            assert!(v.covered.is_empty(), "{o:?}");
            let u = v.uncovered.iter().find(|u| u.source == "crosscheck.toml [crack-block]").unwrap();
            assert!(u.why.contains("iksph verify crack-block --set solver.tolerance=1e-3"), "{}", u.why);
            assert!(u.why.contains("for the gate"), "{}", u.why);
        }
        let s = scene(&["domain.dx=0.005"]);
        let d = scene_differences(&s, &scene(&["solver.tolerance=1e-3"]));
        assert_eq!(d.len(), 2, "{d:?}");
        assert!(d[0].starts_with("domain.dx = 0.005 here, 0.01 for the gate"), "{d:?}");
    }
}
