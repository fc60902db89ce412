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

/// β = 0.7 in rock V crushes the homogeneous lining before any water pressure (cases.md,
/// 'Stages'); on the 30 m model with coarse layers (dx 0.5 m, near_dx 0.15 m, 4 822 particles)
/// the lining stage's failures leave a structure the direct solve finds no equilibrium for
/// (measured: round 16, 32 failures, an increment of 0.065 spacings). The run ends there as a
/// result, not a solver stop: exit 0, the output directory finished, the loss of equilibrium in
/// `summary.json` with the last equilibrium state beside it.
#[test]
fn a_crushed_lining_ends_the_run_with_its_loss_of_equilibrium() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("crushed");
    let out = Command::new(env!("CARGO_BIN_EXE_iksph"))
        .args(["run", "lined-tunnel-fracture", "--quiet"])
        .args(["--set", "domain.width=30.0", "--set", "domain.height=30.0"])
        .args(["--set", "domain.dx=0.5", "--set", "domain.near_dx=0.15"])
        .args(["--set", "case.stress_release_ratio=0.7", "--set", "materials.lining.weibull_shape=inf"])
        .args([
            "--set",
            "materials.rock.E=1.0e9",
            "--set",
            "materials.rock.nu=0.38",
            "--set",
            "materials.rock.rho=2150.0",
        ])
        .args(["--set", "output.stage_snapshots=false", "--out"])
        .arg(&out_dir)
        .output()
        .unwrap();
    let (_, result) = result_lines(&out);
    assert!(out.status.success(), "{result}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(
        result.starts_with("result: crushed before any water pressure: no equilibrium in stage lining round "),
        "{result}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "complete");
    let f = &summary["fracture"];
    let lost = &f["lost_equilibrium"];
    assert_eq!(lost["pressure"], 0.0);
    assert!(lost["stage"].as_str().unwrap().starts_with("lining round "), "{lost}");
    let failed = lost["failed"].as_u64().unwrap();
    assert!(failed > 0 && failed == f["failed_before_pressurization"].as_u64().unwrap(), "{f}");
    assert!(f["initiation_pressure"].is_null() && f["failure_pressure"].is_null(), "{f}");
    assert!(lost["reason"].as_str().unwrap().contains("a collapse"), "{lost}");
    assert!(out_dir.join("last-good.vtu").is_file());
}
