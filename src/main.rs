//! The `iksph` command line: list and show the built-in scenes, run a scene, the FEM first crack, the
//! harness (verify, converge) and the Guzeng study.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};

use iksph::config::builtin;
use iksph::config::{InSitu, Scene};
use iksph::io::run::{OutputDir, OutputDirError, RunSummary, RunWriter, StoppedStage, write_summary};
use iksph::model::Model;
use iksph::protocol::{self, FractureResult, Observer, StageSummary, StepReport};
use iksph::sph::kernel::KERNELS;
use iksph::sph::particles::Phase;
use iksph::sph::{Simulation, SolverError};
use iksph::verify::{self, VerifyError};

/// 2P-IKSPH: SPH for elastic-brittle solids with water-pressure-driven fracture.
#[derive(Parser)]
#[command(name = "iksph", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the built-in scenes.
    Scenes,
    /// Work with one scene.
    Scene {
        #[command(subcommand)]
        action: SceneAction,
    },
    /// List the SPH kernels.
    Kernels,
    /// Run a built-in scene or a scene file.
    Run {
        /// Built-in scene name or path to a TOML file.
        scene: String,
        /// Output directory (default: reports/runs/NAME).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene key, e.g. --set domain.dx=0.1 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Replace a non-empty output directory (only once the new run has finished).
        #[arg(long)]
        force: bool,
        /// Worker threads (default: `solver.threads` of the scene); not part of the scene, as
        /// the results do not depend on it.
        #[arg(long)]
        threads: Option<usize>,
        /// Exit at once, successfully, when `--out` holds the finished run of this same scene
        /// (a study's job run again).
        #[arg(long)]
        skip_finished: bool,
    },
    /// The FEM first-crack internal pressure of a lined scene's homogeneous lining (fenics_ref
    /// first-crack: the smallest p at which a lining point meets the failure criterion), as JSON.
    FirstCrack {
        /// Built-in scene name or path to a TOML file (lined-tunnel or lined-circular case).
        scene: String,
        /// Override a scene key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output file (JSON, written when the FEM has finished).
        #[arg(long)]
        out: PathBuf,
        /// Replace an existing output file.
        #[arg(long)]
        force: bool,
        /// Exit at once, successfully, when `--out` holds the first crack of this same scene.
        #[arg(long)]
        skip_finished: bool,
    },
    /// The Guzeng study (cases.md): every condition with N Weibull seeds, the homogeneous lining
    /// and the FEM first crack, as independent jobs, and its report.
    Study {
        #[command(subcommand)]
        action: StudyAction,
    },
    /// Cross-check SPH against the FEniCSx reference on common probes and write a report
    /// (default cases: crack-block and lined-tunnel; `all` adds lined-circular and kirsch).
    Verify {
        /// Cases to check.
        cases: Vec<String>,
        /// Particle spacing for every case (a fitted layout's domain.near_dx scales with it).
        #[arg(long)]
        dx: Option<f64>,
        /// Kernel for every case.
        #[arg(long)]
        kernel: Option<String>,
        /// Further scene overrides (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// User probe points `id,x,y[,region]` (CSV with header; one case; repeatable), reported as `user:<stem>`.
        #[arg(long = "probes", value_name = "FILE.csv")]
        probes: Vec<PathBuf>,
        /// Report directory.
        #[arg(long, default_value = "reports/latest")]
        out: PathBuf,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Sweep resolution, kernel, correction, κ, CFL, tolerance and the particle layout against the FEM reference.
    Converge {
        /// The case.
        case: String,
        /// Resolutions (default: the case's levels).
        #[arg(long, value_delimiter = ',')]
        dx: Vec<f64>,
        /// Further scene overrides (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Output directory.
        #[arg(long, default_value = "reports/converge")]
        out: PathBuf,
        /// Timed runs per setting: the timing is the least CPU time of the repeats.
        #[arg(long, default_value_t = verify::converge::DEFAULT_REPEAT)]
        repeat: usize,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
}

/// What selects a study's jobs (the same for `jobs` and `run`).
#[derive(clap::Args)]
struct StudyOptions {
    /// The study directory: its spec, jobs and report.
    #[arg(long, default_value = "reports/study")]
    out: PathBuf,
    /// Weibull seeds per condition (1..=N), besides the homogeneous lining.
    #[arg(long, default_value_t = 5)]
    seeds: u64,
    /// Conditions: ids (base, A1, A3, A4, B1, B3, B4, C1, C3, C4, S1, S2), series (A, B, C, S) or all.
    #[arg(long, default_value = "all")]
    conditions: String,
    /// Scene overrides of every job, e.g. --set domain.near_dx=0.1 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Do not run the fracturing jobs again with the strength criterion alone (by default a
    /// scene that grows cracks by fracture energy is run both ways, side by side in the report).
    #[arg(long)]
    no_strength_only: bool,
}

#[derive(Subcommand)]
enum StudyAction {
    /// Print one self-contained shell command per job (for GNU parallel, xargs -P or a Slurm
    /// array; scripts/study-slurm.sh) and write the study's spec to its directory.
    Jobs {
        #[command(flatten)]
        options: StudyOptions,
    },
    /// Run the unfinished jobs here, some at a time, then merge.
    Run {
        #[command(flatten)]
        options: StudyOptions,
        /// Jobs at a time (default: the cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Threads of each job (default: the cores over the jobs at a time).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
    },
    /// Build the study report from whatever jobs have finished, and say which are missing.
    Merge {
        /// The study directory.
        dir: PathBuf,
    },
}

#[derive(Subcommand)]
enum SceneAction {
    /// Print a built-in scene's TOML (a starting point for a new scene).
    Show {
        /// Scene name.
        name: String,
    },
}

/// Exit code for bad input (scene, arguments).
const BAD_INPUT: u8 = 2;
/// Exit code for a run stopped by the solver (blow-up, step limit) or a failed FEM reference.
const SOLVER_STOPPED: u8 = 3;
/// Exit code for a run stopped by SIGINT or SIGTERM (128 + SIGINT, the shell's convention).
const INTERRUPTED: u8 = 130;

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Scenes => {
            for (name, text) in builtin::SCENES {
                println!("{name:16} {}", builtin::description(text));
            }
            ExitCode::SUCCESS
        }
        Command::Scene { action: SceneAction::Show { name } } => match builtin::scene_text(&name) {
            Some(text) => {
                print!("{text}");
                ExitCode::SUCCESS
            }
            None => bad_input(&format!("scene \"{name}\" is not a built-in scene (see `iksph scenes`)")),
        },
        Command::Kernels => {
            for k in KERNELS {
                println!("{:16} support {}h", k.name(), k.support());
            }
            ExitCode::SUCCESS
        }
        Command::Run { scene, out, set, quiet, force, threads, skip_finished } => {
            run(&scene, out, &set, RunFlags { quiet, force, threads, skip_finished })
        }
        Command::FirstCrack { scene, set, out, force, skip_finished } => {
            first_crack(&scene, &set, &out, force, skip_finished)
        }
        Command::Study { action } => study(action),
        Command::Verify { cases, dx, kernel, set, probes, out, quiet } => {
            match verify::verify_command(&cases, dx, kernel, &set, &probes, &out, quiet) {
                Ok(run) => {
                    let mut code = 0;
                    for (case, e) in &run.failures {
                        eprintln!("error: verify {case}: {e}");
                        code = code.max(verify_exit_code(e));
                    }
                    ExitCode::from(code)
                }
                Err(e) => {
                    eprintln!("error: {e}");
                    ExitCode::from(verify_exit_code(&e))
                }
            }
        }
        Command::Converge { case, dx, set, out, repeat, quiet } => {
            match verify::converge::converge_command(&case, &dx, &set, &out, repeat, quiet) {
                Ok(_) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("error: converge {case}: {e}");
                    ExitCode::from(verify_exit_code(&e))
                }
            }
        }
    }
}

/// The exit code of a failed verification or sweep: bad input 2, a solver (SPH or FEM) failed 3, else 1.
fn verify_exit_code(e: &VerifyError) -> u8 {
    match e {
        VerifyError::Input(_) | VerifyError::Scene(_) | VerifyError::Build(_) | VerifyError::NoVenv(_) => BAD_INPUT,
        VerifyError::Fem(_) | VerifyError::Solver(_) => SOLVER_STOPPED,
        VerifyError::Io { .. } | VerifyError::Plot(_) => 1,
    }
}

fn bad_input(message: &str) -> ExitCode {
    eprintln!("error: {message}");
    ExitCode::from(BAD_INPUT)
}

fn load_scene(name_or_path: &str, overrides: &[String]) -> Result<Scene, String> {
    let text = match builtin::scene_text(name_or_path) {
        Some(t) => t.to_string(),
        None => std::fs::read_to_string(name_or_path).map_err(|e| {
            format!(
                "scene \"{name_or_path}\" is neither a built-in scene (see `iksph scenes`) nor a readable file: {e}"
            )
        })?,
    };
    Scene::from_toml(&text, overrides).map_err(|e| e.to_string())
}

/// The flags of `iksph run` besides the scene and the output.
struct RunFlags {
    quiet: bool,
    force: bool,
    threads: Option<usize>,
    skip_finished: bool,
}

/// Whether `summary.json` in `dir` is of a finished run of `scene`: Some(true) when it is,
/// Some(false) when it is of another scene or did not finish, None when there is none.
fn finished_run_of(dir: &std::path::Path, scene: &Scene) -> Option<bool> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(iksph::study::jobs::is_output_of(&v, scene) && v["status"] == "complete")
}

fn run(name_or_path: &str, out: Option<PathBuf>, overrides: &[String], flags: RunFlags) -> ExitCode {
    let RunFlags { quiet, force, threads, skip_finished } = flags;
    let scene = match load_scene(name_or_path, overrides) {
        Ok(s) => s,
        Err(e) => return bad_input(&e),
    };
    let target = out.unwrap_or_else(|| PathBuf::from("reports/runs").join(&scene.name));
    if skip_finished && finished_run_of(&target, &scene) == Some(true) {
        println!("output: {} (finished earlier: skipped)", target.display());
        return ExitCode::SUCCESS;
    }
    let model = match Model::build(&scene) {
        Ok(m) => m,
        Err(e) => return bad_input(&e.to_string()),
    };
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let (threads, thread_warning) = match threads {
        Some(0) => return bad_input("--threads = 0: give at least one thread"),
        Some(t) if t > cores => (cores, Some(format!("--threads = {t} exceeds the {cores} cores; using {cores}"))),
        Some(t) => (t, None),
        None => scene.solver.worker_threads(cores),
    };
    if let Some(w) = &thread_warning {
        eprintln!("warning: {w}");
    }
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => return bad_input(&format!("solver.threads = {threads}: {e}")),
    };
    let out_dir = match OutputDir::prepare(&target, force) {
        Ok(d) => d,
        Err(e @ (OutputDirError::NotEmpty(_) | OutputDirError::NoName(_))) => return bad_input(&e.to_string()),
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    // SIGINT / SIGTERM: the run stops after its current step and keeps what it has
    let _ = ctrlc::set_handler(protocol::request_stop);
    let dir = out_dir.work().to_path_buf();
    let started = Instant::now();
    pool.install(|| {
        let mut sim = Simulation::new(model);
        let mut writer = match RunWriter::create(&dir, &sim, quiet) {
            Ok(w) => w,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        };
        writer.initial(&sim);
        let mut tracker = StageTracker { inner: &mut writer, stage: String::new() };
        let outcome = protocol::run(&mut sim, &mut tracker);
        let stopped_in = tracker.stage;
        let interrupted = matches!(outcome.error, Some(SolverError::Interrupted { .. }));
        let mut last_good = None;
        // a run that ends in a loss of equilibrium keeps the last equilibrium state beside its own
        let lost = outcome.fracture.as_ref().is_some_and(|f| f.lost_equilibrium.is_some());
        if outcome.error.is_some() || lost {
            if interrupted {
                writer.checkpoint(&sim);
            }
            last_good = writer.keep_last_good().ok().flatten();
        }
        let stages = outcome.stages;
        let error = outcome.error;
        let io = writer.finish();
        let p = &sim.model.particles;
        let summary = RunSummary {
            scene: sim.model.scene.name.clone(),
            scene_toml: sim.model.scene.to_toml(),
            particles: p.len(),
            solid_particles: (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid).count(),
            ghost_particles: sim.ghost_count(),
            neighbour_pairs: sim.pair_count(),
            threads: rayon::current_num_threads(),
            modules_active: sim.modules.clone(),
            in_situ: match (sim.model.initial_stress.is_some(), sim.model.scene.solver.in_situ) {
                (false, _) => "none".into(),
                (true, InSitu::Initial) => "initial state (exact equilibrium)".into(),
                (true, InSitu::Ramp) => "ramp 1000 + hold 3000 steps".into(),
            },
            residual: stages.last().map_or(f64::NAN, |s| s.residual),
            stages: stages.clone(),
            steps: sim.step,
            wall_time_s: started.elapsed().as_secs_f64(),
            status: match (&error, interrupted) {
                (None, _) => "complete",
                (Some(_), true) => "interrupted",
                (Some(_), false) => "failed",
            },
            stopped_in: error.as_ref().map(|e| StoppedStage { name: stopped_in.clone(), reason: e.to_string() }),
            error: error.as_ref().map(|e| e.to_string()),
            fracture: outcome.fracture.clone(),
            warnings: thread_warning.iter().cloned().collect(),
        };
        let figures = match &outcome.fracture {
            Some(f) => iksph::io::run::write_fracture_figures(&dir, p, f, failing_spacing(&sim))
                .map_err(|e| std::io::Error::other(e.to_string()))
                .and_then(|_| iksph::io::run::write_failure_modes(&dir, p, &|i| sim.model.spacing(i))),
            None => Ok(()),
        };
        // the summary even when a snapshot or a figure could not be written; the first error,
        // which names its file, is reported
        let summary_written = write_summary(&dir, &summary);
        if let Err(e) = io.and(figures).and(summary_written) {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
        if !quiet {
            for s in &stages {
                eprintln!(
                    "stage {:12} steps {:7} residual {:.2e} wall {:.2} s",
                    s.name, s.steps, s.residual, s.wall_time_s
                );
            }
            eprintln!("modules: {}", sim.modules.join(", "));
        }
        if let Some(e) = &error {
            eprintln!("error: {e}");
        }
        // only a finished run takes the output directory's name; a stopped one stays incomplete
        let dir = if error.is_none() {
            match out_dir.finish() {
                Ok(d) => d,
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        } else {
            dir
        };
        let pvd = dir.join(format!("{}.pvd", sim.model.scene.name));
        println!("output: {} (open {} in ParaView)", dir.display(), pvd.display());
        let stop = error.as_ref().map(|e| (e, stopped_in.as_str(), last_good.as_deref()));
        println!("result: {}", result_line(&stages, outcome.fracture.as_ref(), stop));
        match error {
            Some(SolverError::Interrupted { .. }) => ExitCode::from(INTERRUPTED),
            Some(_) => ExitCode::from(SOLVER_STOPPED),
            None => ExitCode::SUCCESS,
        }
    })
}

/// `iksph first-crack`: the FEM first crack of the scene's homogeneous lining, written to `out`
/// as `{scene, scene_toml, wall_time_s, first_crack}` once the FEM has finished.
fn first_crack(name_or_path: &str, overrides: &[String], out: &std::path::Path, force: bool, skip: bool) -> ExitCode {
    let scene = match load_scene(name_or_path, overrides) {
        Ok(s) => s,
        Err(e) => return bad_input(&e),
    };
    match scene.case.as_ref().map(|c| c.kind_name()) {
        Some("lined-tunnel" | "lined-circular") => {}
        kind => {
            return bad_input(&format!(
                "first-crack: case.kind = {} has no lining; first-crack needs lined-tunnel or lined-circular",
                kind.map_or("(none)".into(), |k| format!("\"{k}\""))
            ));
        }
    }
    if out.exists() {
        let same = std::fs::read_to_string(out)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .is_some_and(|v| iksph::study::jobs::is_output_of(&v, &scene));
        if skip && same {
            println!("output: {} (finished earlier: skipped)", out.display());
            return ExitCode::SUCCESS;
        }
        if !force {
            return bad_input(&format!(
                "--out {} exists (an earlier result); choose another file or pass --force to replace it",
                out.display()
            ));
        }
    }
    let started = Instant::now();
    let report = match verify::fem::first_crack(&scene) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: first-crack: {e}");
            return ExitCode::from(verify_exit_code(&e));
        }
    };
    let value = serde_json::json!({
        "scene": scene.name,
        "scene_toml": scene.to_toml(),
        "wall_time_s": started.elapsed().as_secs_f64(),
        "first_crack": report,
    });
    let text = serde_json::to_string_pretty(&value).expect("a JSON value serialises");
    let written = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or(Ok(()), std::fs::create_dir_all)
        .map_err(iksph::io::run::cannot_write(out))
        .and_then(|_| iksph::io::run::write_atomically(out, &text));
    if let Err(e) = written {
        eprintln!("error: {e}");
        return ExitCode::FAILURE;
    }
    println!("output: {}", out.display());
    println!("result: {}", report["message"].as_str().unwrap_or("first crack computed"));
    ExitCode::SUCCESS
}

/// `iksph study jobs | run | merge`.
fn study(action: StudyAction) -> ExitCode {
    use iksph::study::{self, StudyError, StudySpec};
    let code = |e: &StudyError| match e {
        StudyError::Input(_) => BAD_INPUT,
        StudyError::Io(_) => 1,
    };
    let spec_of = |o: &StudyOptions| StudySpec::new(&o.conditions, o.seeds, &o.set, !o.no_strength_only);
    let merged = |dir: &std::path::Path| -> ExitCode {
        match study::merge(dir) {
            Ok(m) => {
                println!(
                    "report: {} ({} of {} jobs finished)",
                    dir.join("index.html").display(),
                    m.report.jobs_finished,
                    m.report.jobs
                );
                for (job, why) in &m.missing {
                    println!("missing: {job}: {why}");
                }
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: study merge {}: {e}", dir.display());
                ExitCode::from(code(&e))
            }
        }
    };
    let exe = match std::env::current_exe() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: cannot find the iksph binary: {e}");
            return ExitCode::FAILURE;
        }
    };
    match action {
        StudyAction::Jobs { options } => {
            let listed = spec_of(&options).and_then(|spec| {
                spec.claim(&options.out)?;
                spec.jobs()
            });
            match listed {
                Ok(jobs) => {
                    for job in jobs {
                        println!("{}", job.command(&exe, &options.out));
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("error: study jobs: {e}");
                    ExitCode::from(code(&e))
                }
            }
        }
        StudyAction::Run { options, jobs, threads, quiet } => {
            let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
            if jobs == Some(0) || threads == Some(0) {
                return bad_input("--jobs and --threads must be at least 1");
            }
            let parallel = jobs.unwrap_or(cores);
            let threads = threads.unwrap_or((cores / parallel).max(1));
            let run_options = study::runner::RunOptions { exe, parallel, threads, quiet };
            // SIGINT / SIGTERM: no new job starts; the running ones stop after their step
            let _ = ctrlc::set_handler(protocol::request_stop);
            let record = spec_of(&options).and_then(|spec| study::runner::run(&spec, &options.out, &run_options));
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: study run: {e}");
                    return ExitCode::from(code(&e));
                }
            };
            println!(
                "ran {} jobs in {:.0} s ({} skipped as finished, {} at a time, {} threads each)",
                record.jobs_run, record.wall_time_s, record.jobs_skipped, record.parallel_jobs, record.threads_per_job
            );
            for (job, status) in &record.jobs_failed {
                eprintln!(
                    "error: job {job} stopped (exit {status}; log {})",
                    options.out.join("logs").join(format!("{job}.log")).display()
                );
            }
            let merged = merged(&options.out);
            if protocol::stop_requested() {
                ExitCode::from(INTERRUPTED)
            } else if !record.jobs_failed.is_empty() {
                ExitCode::from(SOLVER_STOPPED)
            } else {
                merged
            }
        }
        StudyAction::Merge { dir } => merged(&dir),
    }
}

/// Forwards to the run writer and remembers the stage running (a blow-up does not name it).
struct StageTracker<'a> {
    inner: &'a mut RunWriter,
    stage: String,
}

impl Observer for StageTracker<'_> {
    fn stage_started(&mut self, sim: &Simulation, stage: usize) {
        self.stage = sim.model.stages[stage].name.clone();
        self.inner.stage_started(sim, stage);
    }
    fn step_done(&mut self, sim: &Simulation, report: &StepReport) {
        self.inner.step_done(sim, report);
    }
    fn stage_finished(&mut self, sim: &Simulation, summary: &StageSummary) {
        self.inner.stage_finished(sim, summary);
    }
}

/// A pressure in MPa, to the kPa.
fn mpa(p: f64) -> String {
    format!("{}", (p / 1e3).round() / 1e3)
}

/// The headline of a fracturing run: initiation pressure (p − Δp, p], where and how the
/// first particle failed, and the failure pressure.
fn fracture_line(f: &FractureResult) -> String {
    let dp = f.pressure_step;
    // the event protocol's pressures are exact; the increments' lie in (p − Δp, p]
    let pressure =
        |p: f64| if dp > 0.0 { format!("({}, {}] MPa", mpa(p - dp), mpa(p)) } else { format!("{} MPa", mpa(p)) };
    let initiation = match f.initiation_pressure {
        Some(p) if f.initiation_at_first_increment => format!("initiation ≤ {} MPa (first increment)", mpa(p)),
        Some(p) => format!("initiation {}", pressure(p)),
        None => format!("no initiation up to {} MPa", mpa(f.curve.last().map_or(0.0, |c| c.0))),
    };
    let first = f.first_failure.as_ref().map_or(String::new(), |r| {
        let zone = r.zone.map_or(String::new(), |z| format!(" in the {}", z.name()));
        format!(", first failure {}{zone} at ({:.2}, {:.2}) m", r.mode, r.position[0], r.position[1])
    });
    let failure = match (f.failure_pressure, &f.failed_through_before_pressurization, &f.lost_equilibrium) {
        (_, Some(stage), _) => format!("failed through before pressurization (stage {stage})"),
        (Some(p), None, _) => format!("failure {}", pressure(p)),
        (None, None, Some(lost)) => format!("no failure through: {} after {} failures", f.stopped_by, lost.failed),
        (None, None, None) => format!("no failure through (stopped: {})", f.stopped_by),
    };
    let protocol = if dp > 0.0 { format!("Δp {} MPa", mpa(dp)) } else { "pressure by events".to_string() };
    let by_energy = f.failures.iter().filter(|r| r.criterion == "energy").count();
    let growth = if f.growth == "energy" {
        format!("; growth by energy ({by_energy} of {} failures)", f.failures.len())
    } else {
        String::new()
    };
    if let Some(lost) = f.lost_equilibrium.as_ref().filter(|l| l.pressure == 0.0) {
        return format!(
            "crushed before any water pressure: no equilibrium in stage {} after {} failures{growth}",
            lost.stage, lost.failed
        );
    }
    format!("{initiation}{first}; {failure}; {protocol}{growth}")
}

/// The second line of `iksph run`'s result: per-stage residuals, the fracture
/// pressures, or where and why the solver stopped.
fn result_line(
    stages: &[StageSummary],
    fracture: Option<&FractureResult>,
    stop: Option<(&SolverError, &str, Option<&std::path::Path>)>,
) -> String {
    if let Some((e, stage, last_good)) = stop {
        let (stage, reason) = match e {
            SolverError::BlowUp { step, what, .. } => (stage.to_string(), format!("blow-up at step {step} ({what})")),
            SolverError::StepLimit { stage, steps, residual, tolerance } => {
                (stage.clone(), format!("step limit {steps}, residual {residual:.1e} > {tolerance:.0e}"))
            }
            SolverError::UnsupportedLoad { stage, .. } => (stage.clone(), "the loads do not balance".to_string()),
            SolverError::Interrupted { stage, step } => (stage.clone(), format!("interrupted after step {step}")),
            SolverError::Singular { stage, what, .. } => (stage.clone(), format!("singular stiffness ({what})")),
            SolverError::Loose { stage, particles, .. } => {
                (stage.clone(), format!("{} particles held by almost nothing", particles.len()))
            }
            SolverError::LostEquilibrium { stage, failed, .. } => {
                (stage.clone(), format!("no equilibrium after {failed} failures (a collapse)"))
            }
            SolverError::Stalled { stage, iterations, residual, tolerance, .. } => (
                stage.clone(),
                format!("Newton iterations stalled after {iterations}, residual {residual:.1e} > {tolerance:.0e}"),
            ),
        };
        let good = last_good
            .map_or("no last-good.vtu (no checkpoint yet)".to_string(), |p| format!("last good state {}", p.display()));
        let frac = fracture.map_or(String::new(), |f| format!("; so far: {}", fracture_line(f)));
        return format!("stopped in stage {stage}: {reason}; {good}{frac}");
    }
    if let Some(f) = fracture {
        return fracture_line(f);
    }
    let all = stages.iter().all(|s| s.converged);
    let per: Vec<String> = stages
        .iter()
        .map(|s| match s.method {
            "direct" => format!("{} direct, {} iterations {:.1e}", s.name, s.steps, s.residual),
            _ => format!("{} {} steps {:.1e}", s.name, s.steps, s.residual),
        })
        .collect();
    format!("{} — {}", if all { "converged" } else { "not converged" }, per.join(", "))
}

/// The smallest spacing of the particles that can fail (the marker size of the failure map:
/// dx on the lattice, the lining's layers on fitted, graded particles).
fn failing_spacing(sim: &iksph::sph::Simulation) -> f64 {
    let p = &sim.model.particles;
    (0..p.len()).filter(|&i| p.strength[i].is_some()).map(|i| sim.model.spacing(i)).fold(sim.model.lattice.dx, f64::min)
}

#[cfg(test)]
mod tests {
    use super::*;
    use iksph::geometry::LiningZone;
    use iksph::protocol::pressurization::FailureRecord;

    fn stage(name: &str, steps: u64, residual: f64, converged: bool) -> StageSummary {
        StageSummary {
            name: name.into(),
            steps,
            residual,
            kinetic_energy: 0.0,
            converged,
            wall_time_s: 0.1,
            method: "relaxation",
            direct: None,
        }
    }

    fn fracture() -> FractureResult {
        FractureResult {
            protocol: "increments",
            growth: "strength",
            pressure_step: 0.05e6,
            initiation_pressure: Some(1.25e6),
            initiation_at_first_increment: false,
            first_failure: Some(FailureRecord {
                particle: 7,
                position: [0.5, 3.25],
                mode: "tensile",
                criterion: "strength",
                release_rate: None,
                stage: "pressurization".into(),
                pressure: 1.25e6,
                zone: Some(LiningZone::ArchFoot),
            }),
            failure_pressure: Some(1.6e6),
            failed_through_before_pressurization: None,
            failed_before_pressurization: 0,
            lost_equilibrium: None,
            failures: Vec::new(),
            counts: Default::default(),
            curve: vec![(1.25e6, 1), (1.6e6, 30)],
            stopped_by: "failed through".into(),
            patch_trials: Default::default(),
        }
    }

    #[test]
    fn elastic_result_lists_every_stage() {
        let s = [stage("in-situ", 0, 0.0, true), stage("excavation", 4782, 1.0e-4, true)];
        assert_eq!(result_line(&s, None, None), "converged — in-situ 0 steps 0.0e0, excavation 4782 steps 1.0e-4");
        let s = [stage("dynamic", 10, 0.5, false)];
        assert_eq!(result_line(&s, None, None), "not converged — dynamic 10 steps 5.0e-1");
    }

    #[test]
    fn fracture_result_gives_the_intervals_and_the_first_failure() {
        let f = fracture();
        assert_eq!(
            result_line(&[], Some(&f), None),
            "initiation (1.2, 1.25] MPa, first failure tensile in the arch-foot at (0.50, 3.25) m; failure (1.55, 1.6] MPa; Δp 0.05 MPa"
        );
        let mut g = fracture();
        (g.initiation_pressure, g.first_failure, g.failure_pressure) = (None, None, None);
        g.stopped_by = "p_max reached".into();
        assert_eq!(
            result_line(&[], Some(&g), None),
            "no initiation up to 1.6 MPa; no failure through (stopped: p_max reached); Δp 0.05 MPa"
        );
        // the event protocol's pressures are exact
        let mut e = fracture();
        (e.protocol, e.pressure_step, e.initiation_pressure) = ("events", 0.0, Some(1.2314e6));
        assert_eq!(
            result_line(&[], Some(&e), None),
            "initiation 1.231 MPa, first failure tensile in the arch-foot at (0.50, 3.25) m; failure 1.6 MPa; pressure by events"
        );
        // with energy growth: how many failures the fracture energy governed
        e.growth = "energy";
        let first = e.first_failure.clone().unwrap();
        e.failures = vec![first.clone(), FailureRecord { criterion: "energy", release_rate: Some(140.0), ..first }];
        assert!(result_line(&[], Some(&e), None).ends_with("pressure by events; growth by energy (1 of 2 failures)"));
        // a lining that lost its equilibrium: during the pressurization, or before any water
        let (mut c, lost) = (
            fracture(),
            iksph::protocol::pressurization::LostEquilibrium {
                stage: "operation p = 1.1000 MPa round 12".into(),
                pressure: 1.1e6,
                failed: 36,
                reason: String::new(),
            },
        );
        (c.protocol, c.pressure_step, c.failure_pressure) = ("events", 0.0, None);
        c.stopped_by = "the lining lost its equilibrium at p = 1.1000 MPa (a collapse)".into();
        c.lost_equilibrium = Some(lost.clone());
        assert!(result_line(&[], Some(&c), None).ends_with(
            "no failure through: the lining lost its equilibrium at p = 1.1000 MPa (a collapse) after 36 failures; \
             pressure by events"
        ));
        c.lost_equilibrium = Some(iksph::protocol::pressurization::LostEquilibrium {
            stage: "lining round 16".into(),
            pressure: 0.0,
            ..lost
        });
        assert_eq!(
            result_line(&[], Some(&c), None),
            "crushed before any water pressure: no equilibrium in stage lining round 16 after 36 failures"
        );
    }

    #[test]
    fn a_stop_names_stage_reason_and_last_good_state() {
        let e = SolverError::BlowUp {
            step: 120,
            particle: 3,
            position: [0.0, 0.0],
            what: "non-finite stress".into(),
            likely_cause: "dt".into(),
        };
        let p = std::path::Path::new("out/last-good.vtu");
        assert_eq!(
            result_line(&[], None, Some((&e, "excavation", Some(p)))),
            "stopped in stage excavation: blow-up at step 120 (non-finite stress); last good state out/last-good.vtu"
        );
        let e = SolverError::StepLimit { stage: "load".into(), steps: 20, residual: 0.33, tolerance: 1e-6 };
        let line = result_line(&[], Some(&fracture()), Some((&e, "ignored", None)));
        assert!(
            line.starts_with("stopped in stage load: step limit 20, residual 3.3e-1 > 1e-6; no last-good.vtu"),
            "{line}"
        );
        assert!(line.contains("; so far: initiation (1.2, 1.25] MPa"), "{line}");
    }
}
