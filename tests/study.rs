//! The Guzeng study's machinery on a reduced study (two conditions, two seeds, a coarse 30 m
//! model, each run by fracture energy and by strength alone): jobs → merge against the jobs' own
//! summaries, a stopped study resumed without redoing anything, the Slurm script's body, and bad
//! input (exit 2, nothing finished overwritten).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn iksph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_iksph"))
}

/// The reduced study: base and A1, two seeds, 30 m model at dx 0.6 m, layers graded to 0.15 m
/// (about 2.5 s per fracturing job).
const SPEC: [&str; 12] = [
    "--seeds",
    "2",
    "--conditions",
    "base,A1",
    "--set",
    "domain.width=30.0",
    "--set",
    "domain.height=30.0",
    "--set",
    "domain.dx=0.6",
    "--set",
    "domain.near_dx=0.15",
];

/// Whether the FEM venv is there; in CI it must be.
fn have_fem() -> bool {
    let in_ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v.to_lowercase() != "false");
    match iksph::verify::python() {
        Ok(_) => true,
        Err(e) if in_ci => panic!("CI is set and the FEM venv is missing: {e}"),
        Err(e) => {
            eprintln!("SKIPPED the FEM jobs: {e} (set CI=true to make this a failure)");
            false
        }
    }
}

/// `iksph study jobs --out dir SPEC`: the job commands.
fn job_commands(dir: &Path) -> Vec<String> {
    let out = iksph().args(["study", "jobs", "--out"]).arg(dir).args(SPEC).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap().lines().map(String::from).collect()
}

/// Runs one printed command in a shell.
fn run_command(command: &str) {
    let out = Command::new("sh").args(["-c", command]).output().unwrap();
    assert!(out.status.success(), "{command}: {}", String::from_utf8_lossy(&out.stderr));
}

fn read_json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))).unwrap()
}

/// The `--out` of a job command.
fn output_of(command: &str) -> PathBuf {
    PathBuf::from(command.split(" --out ").nth(1).unwrap().split(' ').next().unwrap())
}

/// The value without the keys that depend on where and how fast a job ran.
fn without_timing(v: &Value) -> Value {
    match v {
        Value::Object(m) => Value::Object(
            m.iter()
                .filter(|(k, _)| !["wall_time_s", "threads"].contains(&k.as_str()))
                .map(|(k, v)| (k.clone(), without_timing(v)))
                .collect(),
        ),
        Value::Array(a) => Value::Array(a.iter().map(without_timing).collect()),
        v => v.clone(),
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// The reduced study through `study jobs` (each command run as printed) and `study merge`: the
/// report's numbers are the jobs' own; then the same study stopped half-way and resumed by
/// `study run` (other threads per job): nothing finished is redone and the numbers are the same.
#[test]
fn a_reduced_study_through_jobs_merge_and_a_resumed_run() {
    let fem = have_fem();
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("study");
    let commands = job_commands(&dir);
    // 2 conditions × (FEM, homogeneous, 2 seeds, and homogeneous and 2 seeds by strength alone)
    assert_eq!(commands.len(), 14);
    assert_eq!(commands.iter().filter(|c| c.contains("fracture.growth=\"strength\"")).count(), 6);
    for c in commands.iter().filter(|c| fem || !c.contains(" first-crack ")) {
        run_command(c);
    }
    let out = iksph().args(["study", "merge"]).arg(&dir).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(stdout.contains("missing:"), !fem, "{stdout}");
    for f in ["index.html", "study.md", "study.json", "study.csv", "critical-A.png", "failure-modes-A.png"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let study = read_json(&dir.join("study.json"));
    for (k, condition) in ["base", "A1"].iter().enumerate() {
        let c = &study["conditions"][k];
        assert_eq!(c["id"], *condition);
        let summary = |tag: &str| {
            let command = commands.iter().find(|c| c.contains(&format!("/{condition}-{tag}-"))).unwrap();
            read_json(&output_of(command).join("summary.json"))
        };
        // the strength-only twins, and the per-seed change of the failure pressure
        let twins: Vec<Value> = ["seed1-strength", "seed2-strength"].iter().map(|t| summary(t)).collect();
        for (twin, seed) in twins.iter().zip(["seed1", "seed2"]) {
            assert_eq!(twin["fracture"]["growth"], "strength");
            assert_eq!(summary(seed)["fracture"]["growth"], "energy");
        }
        let strength = &c["strength_only"];
        let twin_failure: Vec<f64> =
            twins.iter().map(|s| s["fracture"]["failure_pressure"].as_f64().unwrap()).collect();
        assert_eq!(strength["seeds_finished"], 2);
        assert_eq!(strength["failure"]["mean"].as_f64().unwrap(), mean(&twin_failure));
        assert_eq!(strength["homogeneous"]["failure"], summary("homogeneous-strength")["fracture"]["failure_pressure"]);
        let seeds: Vec<Value> = ["seed1", "seed2"].iter().map(|t| summary(t)).collect();
        let pressure = |s: &Value, key: &str| s["fracture"][key].as_f64().unwrap();
        let initiation: Vec<f64> = seeds.iter().map(|s| pressure(s, "initiation_pressure")).collect();
        let failure: Vec<f64> = seeds.iter().map(|s| pressure(s, "failure_pressure")).collect();
        assert_eq!(c["initiation"]["mean"].as_f64().unwrap(), mean(&initiation));
        assert_eq!(c["initiation"]["min"].as_f64().unwrap(), initiation.iter().copied().fold(f64::INFINITY, f64::min));
        assert_eq!(c["failure"]["mean"].as_f64().unwrap(), mean(&failure));
        assert_eq!(c["failure"]["max"].as_f64().unwrap(), failure.iter().copied().fold(0.0, f64::max));
        let change: Vec<f64> = failure.iter().zip(&twin_failure).map(|(e, s)| e - s).collect();
        assert_eq!(strength["failure_change"]["mean"].as_f64().unwrap(), mean(&change));
        assert_eq!(c["homogeneous"]["initiation"], summary("homogeneous")["fracture"]["initiation_pressure"]);
        let counted: u64 = seeds
            .iter()
            .flat_map(|s| s["fracture"]["counts"].as_object().unwrap().values())
            .map(|m| m["tensile"].as_u64().unwrap() + m["shear"].as_u64().unwrap() + m["detached"].as_u64().unwrap())
            .sum();
        let reported: u64 = c["counts"]
            .as_object()
            .unwrap()
            .values()
            .flat_map(|m| m.as_object().unwrap().values())
            .map(|n| n.as_u64().unwrap())
            .sum();
        assert_eq!(reported, counted);
        // which criterion governed each failure, as the runs recorded it
        for (seed, run) in seeds.iter().zip(c["runs"].as_array().unwrap()) {
            let failures = seed["fracture"]["failures"].as_array().unwrap();
            for criterion in ["strength", "energy"] {
                let n = failures.iter().filter(|f| f["criterion"] == criterion).count() as u64;
                assert_eq!(run["result"]["criteria"][criterion].as_u64().unwrap_or(0), n, "{criterion}");
            }
        }
        if fem {
            let command = commands.iter().find(|c| c.contains(&format!("/{condition}-fem-"))).unwrap();
            let first_crack = read_json(&output_of(command));
            assert_eq!(c["fem"]["pressure"], first_crack["first_crack"]["pressure"]);
            let (p, q) = (c["homogeneous"]["initiation"].as_f64().unwrap(), c["fem"]["pressure"].as_f64().unwrap());
            assert_eq!(c["homogeneous_vs_fem"].as_f64().unwrap(), (p - q) / q);
        }
    }
    let csv = std::fs::read_to_string(dir.join("study.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(csv.lines().nth(1).unwrap().starts_with("base,"));

    // the same study stopped after half its jobs, then resumed with one thread per job
    let resumed = root.path().join("resumed");
    let half = job_commands(&resumed);
    let ran_first: Vec<&String> =
        half.iter().take(half.len() / 2).filter(|c| fem || !c.contains(" first-crack ")).collect();
    for c in &ran_first {
        run_command(c);
    }
    let stamp = |c: &String| {
        let out = output_of(c);
        let file = if out.extension().is_some() { out } else { out.join("summary.json") };
        std::fs::metadata(file).unwrap().modified().unwrap()
    };
    let before: Vec<_> = ran_first.iter().map(|c| stamp(c)).collect();
    let mut run = iksph();
    run.args(["study", "run", "--out"]).arg(&resumed).args(SPEC).args(["--jobs", "2", "--threads", "1", "--quiet"]);
    if !fem {
        // without the venv the FEM jobs stop: the run says so (exit 3) and merges the rest
        run.env("IKSPH_PYTHON_VENV", root.path().join("no-venv"));
    }
    let out = run.output().unwrap();
    assert_eq!(out.status.code(), Some(if fem { 0 } else { 3 }), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(stdout.contains(&format!("({} skipped as finished", ran_first.len())), "{stdout}");
    let after: Vec<_> = ran_first.iter().map(|c| stamp(c)).collect();
    assert_eq!(before, after, "a finished job was redone");
    let again = read_json(&resumed.join("study.json"));
    assert_eq!(without_timing(&again["conditions"]), without_timing(&study["conditions"]));
    assert_eq!(again["findings"], study["findings"]);
    assert_eq!(again["last_run"]["threads_per_job"], 1);
}

/// `scripts/study-slurm.sh` runs the job of its array index, as `study jobs` lists them; an
/// index beyond the study is refused.
#[test]
fn the_slurm_script_runs_the_job_of_its_array_index() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("study");
    let commands = job_commands(&dir);
    let script = iksph::verify::repo_root().join("scripts/study-slurm.sh");
    let task = |index: usize| {
        Command::new("bash")
            .arg(&script)
            .env("SLURM_ARRAY_TASK_ID", index.to_string())
            .env("IKSPH", env!("CARGO_BIN_EXE_iksph"))
            .env("STUDY_DIR", &dir)
            .env("STUDY_ARGS", SPEC.join(" "))
            .output()
            .unwrap()
    };
    // indices 1 and 2: the base condition's homogeneous lining and its first seed
    for index in [1, 2] {
        let out = task(index);
        assert!(out.status.success(), "task {index}: {}", String::from_utf8_lossy(&out.stderr));
        let summary = read_json(&output_of(&commands[index]).join("summary.json"));
        assert_eq!(summary["status"], "complete");
    }
    assert!(!output_of(&commands[0]).exists() && !output_of(&commands[3]).exists(), "only the two tasks' jobs ran");
    let out = task(commands.len());
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("the study has 14 jobs"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn refused(out: std::process::Output, expected: &str) {
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let err = String::from_utf8(out.stderr).unwrap();
    assert!(err.contains(expected), "message {err:?} lacks {expected:?}");
}

/// Bad input: an unknown condition or series, no seeds, a directory of another study, a merge
/// of corrupt or mismatched outputs; each exit 2 with a message naming it, nothing overwritten.
#[test]
fn bad_study_input_is_refused_and_overwrites_nothing() {
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("study");
    let study = |args: &[&str]| iksph().arg("study").args(args).output().unwrap();
    let never = root.path().join("never").display().to_string();
    refused(study(&["jobs", "--out", &never, "--conditions", "A1,D2"]), "\"D2\"");
    refused(study(&["run", "--out", &never, "--conditions", "Z"]), "\"Z\"");
    refused(study(&["jobs", "--out", &never, "--seeds", "0"]), "--seeds = 0");
    refused(study(&["jobs", "--out", &never, "--set", "case.depth=-5"]), "case.depth");
    refused(study(&["merge", &never]), "study.toml");
    assert!(!Path::new(&never).exists(), "bad input wrote something");

    let commands = job_commands(&dir);
    let d = dir.display().to_string();
    refused(study(&["jobs", "--out", &d, "--seeds", "3"]), "holds another study");
    // a merge before any job finished: the report says every job is missing
    let out = study(&["merge", &d]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8(out.stdout).unwrap().matches("missing:").count(), 14);
    let report = std::fs::read_to_string(dir.join("study.json")).unwrap();

    // a corrupt summary
    let job = output_of(&commands[1]);
    std::fs::create_dir_all(&job).unwrap();
    std::fs::write(job.join("summary.json"), "{\"status\": \"complete\", \"scene_toml\": ").unwrap();
    refused(study(&["merge", &d]), &format!("{}: corrupt job output", job.join("summary.json").display()));
    assert_eq!(std::fs::read_to_string(dir.join("study.json")).unwrap(), report, "the report was overwritten");
    // a summary of another scene
    let other = iksph().args(["scene", "show", "lined-tunnel-fracture"]).output().unwrap().stdout;
    let summary = serde_json::json!({"status": "complete", "scene_toml": String::from_utf8(other).unwrap()});
    std::fs::write(job.join("summary.json"), summary.to_string()).unwrap();
    refused(study(&["merge", &d]), "mismatched job output");
    assert_eq!(std::fs::read_to_string(dir.join("study.json")).unwrap(), report, "the report was overwritten");
}
