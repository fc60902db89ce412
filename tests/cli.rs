//! The `iksph` command line: listing and showing scenes, running one, and bad
//! input (a clear message naming the key and the value, exit code 2, no output).

use std::process::Command;

fn iksph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_iksph"))
}

#[test]
fn scenes_are_listed_and_shown() {
    let out = iksph().arg("scenes").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for name in ["lined-circular", "kirsch", "crack-block", "lined-tunnel", "patch-test"] {
        assert!(text.contains(name), "{name} missing from `iksph scenes`");
    }
    let out = iksph().args(["scene", "show", "kirsch"]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8(out.stdout).unwrap().contains("kind = \"kirsch\""));
}

#[test]
fn a_run_writes_snapshots_history_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let status = iksph()
        .args(["run", "patch-test", "--quiet", "--set", "domain.dx=0.1", "--out"])
        .arg(&out_dir)
        .status()
        .unwrap();
    assert!(status.success());
    for f in ["history.csv", "summary.json", "patch-test.pvd", "patch-test_000_initial.vtu", "patch-test_001_load.vtu"]
    {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["particles"], 100);
    assert!(summary["residual"].as_f64().unwrap() <= 1e-6);
    assert!(summary["modules_active"].as_array().unwrap().iter().any(|m| m == "kernel-gradient correction"));
    let history = std::fs::read_to_string(out_dir.join("history.csv")).unwrap();
    assert!(history.starts_with("step,time,stage,kinetic_energy,residual,load"));
}

fn bad(args: &[&str], expected: &[&str]) {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("never");
    let out = iksph().args(args).arg("--out").arg(&out_dir).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8(out.stderr).unwrap();
    for e in expected {
        assert!(err.contains(e), "{args:?}: message {err:?} lacks {e:?}");
    }
    assert_eq!(err.lines().filter(|l| l.starts_with("error")).count(), 1, "one message: {err}");
    assert!(!out_dir.exists(), "no output directory after bad input");
}

#[test]
fn bad_input_is_refused_with_exit_code_2() {
    bad(&["run", "patch-test", "--set", "materials.block.nu=0.5"], &["materials.block.nu = 0.5"]);
    bad(&["run", "patch-test", "--set", "domain.dx=-1"], &["domain.dx = -1"]);
    bad(&["run", "patch-test", "--set", "materials.block.E=0"], &["materials.block.E = 0"]);
    bad(&["run", "patch-test", "--set", "solver.kapa=1"], &["kapa"]);
    bad(&["run", "lined-circular", "--set", "case.lining_thickness=4"], &["case.lining_thickness = 4"]);
    bad(&["run", "lined-tunnel", "--set", "case.lining_thickness=3.5"], &["case.lining_thickness = 3.5"]);
    bad(&["run", "kirsch", "--set", "case.radius=7"], &["case.radius = 7"]);
    bad(&["run", "no-such-scene"], &["no-such-scene"]);
    bad(&["run", "patch-test", "--threads", "0"], &["--threads = 0"]);
    bad(&["first-crack", "kirsch"], &["case.kind = \"kirsch\""]);
}

/// `--skip-finished` (a study's job run again): a finished run of the same scene is left as
/// it is; a run of another scene into the same directory is refused.
#[test]
fn a_finished_run_of_the_same_scene_is_skipped() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let run = |extra: &[&str]| {
        iksph()
            .args(["run", "patch-test", "--quiet", "--skip-finished", "--set", "domain.dx=0.1", "--out"])
            .arg(&out_dir)
            .args(extra)
            .output()
            .unwrap()
    };
    assert!(run(&[]).status.success());
    let stamp = || std::fs::metadata(out_dir.join("summary.json")).unwrap().modified().unwrap();
    let first = stamp();
    let again = run(&[]);
    assert!(again.status.success());
    assert!(String::from_utf8(again.stdout).unwrap().contains("finished earlier: skipped"));
    assert_eq!(stamp(), first);
    let other = run(&["--set", "materials.block.nu=0.3"]);
    assert_eq!(other.status.code(), Some(2));
    assert!(String::from_utf8(other.stderr).unwrap().contains("is not empty"));
    assert_eq!(stamp(), first);
}

#[test]
fn a_step_limit_stops_the_run_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = iksph()
        .args([
            "run",
            "patch-test",
            "--quiet",
            "--set",
            "solver.method=\"relaxation\"",
            "--set",
            "solver.max_steps=5",
            "--out",
        ])
        .arg(dir.path().join("r"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains("solver.max_steps = 5"), "{err}");
    // a stopped run stays in its own incomplete directory, with its last good state
    assert!(!dir.path().join("r").exists(), "a stopped run must not take the output directory's name");
    let summary = std::fs::read_to_string(dir.path().join("r.incomplete/summary.json")).unwrap();
    assert!(summary.contains("step limit") && summary.contains("\"status\": \"failed\""), "{summary}");
    assert!(dir.path().join("r.incomplete/last-good.vtu").exists());
}

#[test]
fn a_bad_probe_file_is_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("gauges.csv");
    for (text, expected) in [
        ("id,x,y\ng1,1.0,5.0\ng2,1.0,abc\n", "line 3: y = 'abc' is not a number"),
        ("id,x,y\ng1,1.0,5.0\ng1,2.0,5.0\n", "line 3: id 'g1' is already used on line 2"),
        ("id,x,y\ng1,0.0,0.0\n", "line 2: (0, 0) lies in a void"),
        ("id,x,y\ng1,7.0,0.0\n", "line 2: (7, 0) is outside the model"),
        ("id,x\ng1,1.0\n", "line 1: the header lacks the column(s) y"),
    ] {
        std::fs::write(&file, text).unwrap();
        let path = file.display().to_string();
        bad(&["verify", "kirsch", "--dx", "0.25", "--probes", &path], &[&path, expected]);
    }
    std::fs::write(&file, "id,x,y\ng1,4.0,0.0\n").unwrap();
    let path = file.display().to_string();
    bad(&["verify", "kirsch", "lined-circular", "--probes", &path], &["--probes", "exactly one case"]);
}

#[test]
fn user_probes_are_reported_beside_the_built_in_sets() {
    if iksph::verify::python().is_err() {
        eprintln!("SKIPPED user_probes_are_reported_beside_the_built_in_sets: no FEM venv");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("gauges.csv");
    std::fs::write(&file, "id,x,y,region\ng1,4.0,0.0,\ng2,0.0,-3.5,rock\n").unwrap();
    let out_dir = dir.path().join("out");
    let out = iksph()
        .args(["verify", "kirsch", "--dx", "0.25", "--quiet", "--probes"])
        .arg(&file)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let probes = std::fs::read_to_string(out_dir.join("kirsch/probes.csv")).unwrap();
    let rows: Vec<&str> = probes.lines().filter(|l| l.contains(",user:gauges,user,")).collect();
    assert_eq!(rows.len(), 2, "{probes}");
    assert!(rows[0].starts_with("g1,4.0,0.0,user:gauges,user,rock,"), "{}", rows[0]);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("kirsch/metrics.json")).unwrap()).unwrap();
    let u = &m["user_probes"][0];
    assert_eq!(u["set"], "user:gauges");
    assert_eq!(u["in_gates"], false);
    assert_eq!(u["metrics"]["n"], 2);
    assert!(u["metrics"]["tensor_rel_l2"].as_f64().unwrap() < 0.2, "{u}");
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(report.contains("### User probes user:gauges"), "{report}");
    assert!(report.contains("| g2 | 0 | -3.5 | rock |"), "{report}");
}

/// Runs `iksph run patch-test` at dx 0.1 with `sets`: exit code 3, and the one error line.
fn stopped(sets: &[&str]) -> String {
    let dir = tempfile::tempdir().unwrap();
    let mut cmd = iksph();
    cmd.args(["run", "patch-test", "--quiet", "--set", "domain.dx=0.1"]);
    for s in sets {
        cmd.args(["--set", s]);
    }
    let out = cmd.arg("--out").arg(dir.path().join("r")).output().unwrap();
    assert_eq!(out.status.code(), Some(3), "{sets:?}: {}", String::from_utf8_lossy(&out.stderr));
    assert!(
        dir.path().join("r.incomplete/last-good.vtu").is_file(),
        "{sets:?}: a stopped run keeps its last good state"
    );
    let err = String::from_utf8(out.stderr).unwrap();
    err.lines()
        .find(|l| l.starts_with("error"))
        .unwrap_or_else(|| panic!("{sets:?}: no error line in {err}"))
        .to_string()
}

#[test]
fn a_blow_up_names_the_setting_that_caused_it() {
    let relaxation = "solver.method=\"relaxation\"";
    for (sets, cause, not) in [
        // issue 13: this named solver.cfl
        (
            [relaxation, "solver.artificial_stress=1e6"],
            "likely cause: solver.artificial_stress = 1e6 is above 1",
            "solver.cfl",
        ),
        // issue 13: this blamed the time step and near-incompressibility
        ([relaxation, "materials.block.rho=1e-300"], "likely cause: materials.block.rho = 1e-300 kg/m³", "solver.cfl"),
        (
            [relaxation, "materials.block.E=1e-300"],
            "likely cause: materials.block.E = 1e-300 Pa is too soft",
            "solver.cfl",
        ),
        ([relaxation, "solver.cfl=2"], "likely cause: energy growth: solver.cfl = 2 too large", "materials."),
        // the direct solve: a non-finite solve and stalled Newton iterations name the setting too
        (
            ["solver.method=\"direct\"", "materials.block.E=1e-300"],
            "non-finite displacement; likely cause: materials.block.E = 1e-300",
            "solver.max_steps",
        ),
        // issue 13: E = 1e300 'converged' in 0 iterations on a NaN force
        (
            ["solver.method=\"direct\"", "materials.block.E=1e300"],
            "non-finite force at the start of stage \"load\"; likely cause: materials.block.E = 1e300 Pa is too stiff",
            "solver.cfl",
        ),
        (
            [relaxation, "materials.block.E=1e300"],
            "non-finite force at the start of stage \"load\"; likely cause: materials.block.E = 1e300 Pa is too stiff",
            "solver.cfl",
        ),
        (
            ["solver.method=\"direct\"", "materials.block.nu=0.4999999999"],
            "likely cause: materials.block.nu = 0.4999999999 is near the incompressible limit",
            "solver.max_steps",
        ),
    ] {
        let line = stopped(&sets);
        assert!(line.contains(cause), "{sets:?}: {line:?} lacks {cause:?}");
        assert!(!line.contains(not), "{sets:?}: {line:?} names {not:?}");
    }
    // E = 1e20 (a strain of 1e-14) once stalled the direct solve in the round-off of the
    // positions; the stage displacement is accumulated from the increments now, and it solves
    let dir = tempfile::tempdir().unwrap();
    let out = iksph()
        .args(["run", "patch-test", "--quiet", "--set", "domain.dx=0.1", "--set", "materials.block.E=1e20"])
        .arg("--out")
        .arg(dir.path().join("r"))
        .output()
        .unwrap();
    assert!(out.status.success(), "E = 1e20: {}", String::from_utf8_lossy(&out.stderr));
}
