//! The two-line result at the end of `iksph run`: where the output is, and the headline
//! (per-stage residuals, or the stage and reason of a solver stop).

use std::path::Path;
use std::process::{Command, Output};

fn run_patch_test(out_dir: &Path, extra: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_iksph"))
        .args(["run", "patch-test", "--set", "domain.dx=0.1"])
        .args(extra)
        .arg("--out")
        .arg(out_dir)
        .output()
        .unwrap()
}

/// The last two lines of stdout.
fn result_lines(out: &Output) -> (String, String) {
    let text = String::from_utf8(out.stdout.clone()).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines.len() >= 2, "two result lines expected, stdout {text:?}");
    (lines[lines.len() - 2].to_string(), lines[lines.len() - 1].to_string())
}

#[test]
fn an_elastic_run_ends_with_the_output_and_the_residual_per_stage() {
    let dir = tempfile::tempdir().unwrap();
    for quiet in [true, false] {
        let out_dir = dir.path().join(format!("run-{quiet}"));
        let out = run_patch_test(&out_dir, if quiet { &["--quiet"] } else { &[] });
        assert!(out.status.success());
        let (where_, result) = result_lines(&out);
        let pvd = out_dir.join("patch-test.pvd");
        assert_eq!(where_, format!("output: {} (open {} in ParaView)", out_dir.display(), pvd.display()));
        assert!(pvd.is_file());
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
        let stage = &summary["stages"][0];
        let head = format!("result: converged — load direct, {} iterations ", stage["steps"]);
        assert!(result.starts_with(&head), "{result:?} does not start with {head:?}");
        let residual: f64 = result[head.len()..].parse().unwrap();
        assert!(residual <= 1e-6, "{result}");
        assert!((residual - stage["residual"].as_f64().unwrap()).abs() <= 0.051 * residual, "{result}");
    }
}

#[test]
fn a_solver_stop_names_the_stage_and_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("stopped");
    let out =
        run_patch_test(&out_dir, &["--quiet", "--set", "solver.method=\"relaxation\"", "--set", "solver.max_steps=20"]);
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8(out.stderr.clone()).unwrap();
    assert_eq!(err.lines().filter(|l| l.starts_with("error: ")).count(), 1, "{err}");
    let (where_, result) = result_lines(&out);
    assert!(where_.starts_with("output: ") && where_.contains("patch-test.pvd"), "{where_}");
    assert!(result.starts_with("result: stopped in stage load: step limit 20, residual "), "{result}");
    assert!(result.contains("no last-good.vtu") || result.contains("last-good.vtu"), "{result}");
}
