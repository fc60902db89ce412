//! Output safety of `iksph run` (run with `cargo test --release --test run_output`): no file
//! lands outside `--out`, a finished result is never mixed with or lost to another run, a
//! stopped or interrupted run keeps what it finished in its own `<out>.incomplete`.

use std::path::Path;
use std::process::{Command, Output};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

fn iksph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_iksph"))
}

fn run(args: &[&str], out: &Path) -> Output {
    iksph().arg("run").args(args).arg("--quiet").arg("--out").arg(out).output().unwrap()
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Every file below `dir`, relative to it, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push(p.strip_prefix(dir).unwrap().display().to_string());
            }
        }
    }
    out.sort();
    out
}

#[test]
fn a_scene_name_cannot_write_outside_the_output_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run(&["patch-test", "--set", "name=\"../../x\""], &tmp.path().join("a/b"));
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("plain file name"));
    assert!(files(tmp.path()).is_empty(), "written: {:?}", files(tmp.path()));
}

#[test]
fn a_finished_result_is_neither_mixed_nor_lost() {
    let tmp = tempfile::tempdir().unwrap();
    let target = tmp.path().join("r");
    // the first run writes periodic snapshots too
    let first = run(
        &[
            "patch-test",
            "--set",
            "domain.dx=0.1",
            "--set",
            "output.snapshot_every=100",
            "--set",
            "solver.method=\"relaxation\"",
        ],
        &target,
    );
    assert_eq!(first.status.code(), Some(0));
    let before = files(&target);
    assert!(before.iter().any(|f| f.contains("step100")), "{before:?}");
    let first_summary = std::fs::read_to_string(target.join("summary.json")).unwrap();
    // a second run into it is refused and leaves it as it was
    let second = run(&["patch-test", "--set", "domain.dx=0.1"], &target);
    assert_eq!(second.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&second.stderr).contains("--force"));
    assert_eq!(files(&target), before);
    assert_eq!(std::fs::read_to_string(target.join("summary.json")).unwrap(), first_summary);
    // a stopped run with --force does not touch it either
    let stopped = iksph()
        .args([
            "run",
            "patch-test",
            "--quiet",
            "--force",
            "--set",
            "domain.dx=0.1",
            "--set",
            "solver.max_steps=5",
            "--set",
            "solver.method=\"relaxation\"",
        ])
        .arg("--out")
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(stopped.status.code(), Some(3));
    assert_eq!(files(&target), before);
    assert_eq!(summary(&tmp.path().join("r.incomplete"))["status"], "failed");
    // a finished run with --force replaces it whole: nothing of the first run is left
    let forced = iksph()
        .args(["run", "patch-test", "--quiet", "--force", "--set", "domain.dx=0.1"])
        .arg("--out")
        .arg(&target)
        .output()
        .unwrap();
    assert_eq!(forced.status.code(), Some(0));
    let after = files(&target);
    assert!(!after.iter().any(|f| f.contains("step100")), "{after:?}");
    assert_eq!(summary(&target)["status"], "complete");
    assert!(!tmp.path().join("r.incomplete").exists(), "the finished run's work directory was renamed");
}

#[test]
fn a_failed_run_lists_its_finished_stages_and_the_failing_one() {
    let tmp = tempfile::tempdir().unwrap();
    let target = tmp.path().join("t");
    let overrides = [
        "lined-tunnel",
        "--set",
        "domain.width=30.0",
        "--set",
        "domain.height=30.0",
        "--set",
        "domain.dx=0.5",
        "--set",
        "solver.max_steps=300",
        "--set",
        "solver.method=\"relaxation\"",
    ];
    let out = run(&overrides, &target);
    assert_eq!(out.status.code(), Some(3));
    assert!(!target.exists());
    let dir = tmp.path().join("t.incomplete");
    let s = summary(&dir);
    assert_eq!(s["status"], "failed");
    let stages: Vec<&str> = s["stages"].as_array().unwrap().iter().map(|x| x["name"].as_str().unwrap()).collect();
    assert_eq!(stages, ["in-situ"], "the in-situ stage finished before the excavation hit the step limit");
    assert!(s["residual"].is_number(), "the residual of the last finished stage");
    assert_eq!(s["stopped_in"]["name"], "excavation");
    assert!(s["stopped_in"]["reason"].as_str().unwrap().contains("solver.max_steps = 300"));
    assert!(dir.join("last-good.vtu").exists());
}

#[test]
fn a_blow_up_before_the_first_checkpoint_keeps_a_last_good_state() {
    let tmp = tempfile::tempdir().unwrap();
    let out = run(
        &["patch-test", "--set", "domain.dx=0.1", "--set", "solver.cfl=2", "--set", "solver.method=\"relaxation\""],
        &tmp.path().join("b"),
    );
    assert_eq!(out.status.code(), Some(3));
    let dir = tmp.path().join("b.incomplete");
    let s = summary(&dir);
    assert!(s["error"].as_str().unwrap().contains("blow-up"));
    assert!(s["steps"].as_u64().unwrap() < 200, "before the first periodic checkpoint");
    assert!(dir.join("last-good.vtu").exists());
}

#[test]
fn sigint_stops_the_run_and_leaves_an_incomplete_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let target = tmp.path().join("k");
    let mut child = iksph()
        .args(["run", "kirsch", "--quiet", "--set", "domain.dx=0.05", "--set", "solver.method=\"relaxation\""])
        .arg("--out")
        .arg(&target)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // a random moment in the first 1.5 s (the clock's nanoseconds)
    let nanos = SystemTime::now().duration_since(UNIX_EPOCH).unwrap().subsec_nanos() as u64;
    std::thread::sleep(Duration::from_millis(300 + nanos % 1200));
    // SAFETY: kill(2) on our own child's pid with a valid signal number
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let started = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(started.elapsed() < Duration::from_secs(60), "the run did not stop after SIGINT");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert_eq!(status.code(), Some(130));
    assert!(!target.exists(), "an interrupted run must not look finished");
    let dir = tmp.path().join("k.incomplete");
    let s = summary(&dir);
    assert_eq!(s["status"], "interrupted");
    assert!(s["stopped_in"]["reason"].as_str().unwrap().contains("interrupted"));
    let history = std::fs::read_to_string(dir.join("history.csv")).unwrap();
    assert!(history.starts_with("step,time,stage"), "history flushed: {history:?}");
    assert!(dir.join("last-good.vtu").exists());
}

#[test]
fn verify_with_bad_input_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    for args in [&["kirsch", "--dx", "0"][..], &["kirsch", "--set", "solver.kapa=1"][..]] {
        let out = iksph().arg("verify").args(args).args(["--quiet", "--out", "rel/x"]).current_dir(tmp.path()).output();
        assert_eq!(out.unwrap().status.code(), Some(2), "{args:?}");
    }
    assert!(files(tmp.path()).is_empty(), "written: {:?}", files(tmp.path()));
}

#[test]
fn verify_runs_from_any_directory_with_a_relative_out() {
    if iksph::verify::python().is_err() {
        eprintln!("SKIPPED verify_runs_from_any_directory_with_a_relative_out: no FEM venv");
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let out = iksph()
        .args(["verify", "kirsch", "--dx", "0.25", "--quiet", "--out", "rel/x"])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(tmp.path().join("rel/x/kirsch/metrics.json").exists());
    assert!(tmp.path().join("rel/x/index.html").exists());
}

/// A summary to write (the fields do not matter to the file system).
fn some_summary() -> iksph::io::run::RunSummary {
    iksph::io::run::RunSummary {
        scene: "patch-test".into(),
        scene_toml: String::new(),
        particles: 0,
        solid_particles: 0,
        ghost_particles: 0,
        neighbour_pairs: 0,
        threads: 1,
        modules_active: Vec::new(),
        in_situ: "none".into(),
        stages: Vec::new(),
        steps: 0,
        residual: 0.0,
        wall_time_s: 0.0,
        status: "complete",
        stopped_in: None,
        error: None,
        fracture: None,
        warnings: Vec::new(),
    }
}

/// Issue 13: I/O errors named the directory instead of the file and left `summary.json.tmp`.
#[test]
fn io_errors_name_the_file_and_leave_no_temporary_file() {
    use iksph::config::Scene;
    use iksph::config::builtin::scene_text;
    use iksph::io::run::{RunWriter, write_summary};
    use iksph::model::Model;
    use iksph::sph::Simulation;

    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("w");
    let scene = Scene::from_toml(scene_text("patch-test").unwrap(), &["domain.dx=0.1".into()]).unwrap();
    let sim = Simulation::new(Model::build(&scene).unwrap());
    let mut writer = RunWriter::create(&dir, &sim, true).unwrap();
    // a snapshot whose name a directory has taken
    let snapshot = dir.join("patch-test_000_initial.vtu");
    std::fs::create_dir(&snapshot).unwrap();
    writer.initial(&sim);
    let e = writer.finish().expect_err("the snapshot cannot be written").to_string();
    assert!(e.contains(&format!("cannot write {}", snapshot.display())), "{e}");
    // summary.json taken by a non-empty directory: the rename fails
    std::fs::create_dir_all(dir.join("summary.json/x")).unwrap();
    let e = write_summary(&dir, &some_summary()).expect_err("summary.json is a directory").to_string();
    assert!(e.contains(&format!("cannot write {}", dir.join("summary.json").display())), "{e}");
    assert!(!dir.join("summary.json.tmp").exists(), "summary.json.tmp left behind");
    // a directory that is gone: the error names summary.json, not the directory
    let gone = tmp.path().join("gone");
    let e = write_summary(&gone, &some_summary()).expect_err("no directory").to_string();
    assert!(e.contains(&format!("cannot write {}", gone.join("summary.json").display())), "{e}");
    // and the history
    let h = tmp.path().join("h");
    std::fs::create_dir_all(h.join("history.csv")).unwrap();
    let e = RunWriter::create(&h, &sim, true).err().expect("history.csv is a directory").to_string();
    assert!(e.contains(&format!("cannot write {}", h.join("history.csv").display())), "{e}");
}
