//! The `iksph` command line: list and show the built-in scenes, run a scene.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};

use iksph::config::builtin;
use iksph::config::{InSitu, Scene};
use iksph::io::run::{RunSummary, RunWriter, write_summary};
use iksph::model::Model;
use iksph::protocol;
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
    },
    /// Cross-check SPH against the FEniCSx reference on common probes and write a report
    /// (default cases: crack-block and lined-tunnel; `all` adds lined-circular and kirsch).
    Verify {
        /// Cases to check.
        cases: Vec<String>,
        /// Particle spacing for every case.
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
    /// Sweep resolution, kernel, correction, κ, CFL and tolerance against the FEM reference.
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
        /// No progress output.
        #[arg(long)]
        quiet: bool,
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
        Command::Run { scene, out, set, quiet } => run(&scene, out, &set, quiet),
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
        Command::Converge { case, dx, set, out, quiet } => {
            match verify::converge::converge_command(&case, &dx, &set, &out, quiet) {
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

fn run(name_or_path: &str, out: Option<PathBuf>, overrides: &[String], quiet: bool) -> ExitCode {
    let scene = match load_scene(name_or_path, overrides) {
        Ok(s) => s,
        Err(e) => return bad_input(&e),
    };
    let model = match Model::build(&scene) {
        Ok(m) => m,
        Err(e) => return bad_input(&e.to_string()),
    };
    let threads = scene.solver.threads;
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(p) => p,
        Err(e) => return bad_input(&format!("solver.threads = {threads}: {e}")),
    };
    let dir = out.unwrap_or_else(|| PathBuf::from("reports/runs").join(&scene.name));
    let started = Instant::now();
    pool.install(|| {
        let mut sim = Simulation::new(model);
        let mut writer = match RunWriter::create(&dir, &sim, quiet) {
            Ok(w) => w,
            Err(e) => {
                eprintln!("error: cannot write {}: {e}", dir.display());
                return ExitCode::FAILURE;
            }
        };
        writer.initial(&sim);
        let outcome = protocol::run(&mut sim, &mut writer);
        let mut error = None;
        let stages = match outcome.stages {
            Ok(s) => s,
            Err(e) => {
                if matches!(e, SolverError::BlowUp { .. })
                    && let Ok(Some(path)) = writer.keep_last_good()
                {
                    eprintln!("last good state: {}", path.display());
                }
                error = Some(e);
                Vec::new()
            }
        };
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
            error: error.as_ref().map(|e| e.to_string()),
            fracture: outcome.fracture.clone(),
        };
        if let Some(f) = &outcome.fracture
            && let Err(e) = iksph::io::run::write_fracture_figures(&dir, p, f, sim.model.lattice.dx)
        {
            eprintln!("error: cannot plot into {}: {e}", dir.display());
            return ExitCode::FAILURE;
        }
        if let Err(e) = io.and_then(|_| write_summary(&dir, &summary)) {
            eprintln!("error: cannot write {}: {e}", dir.display());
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
            eprintln!("output: {}", dir.display());
        }
        match error {
            Some(e) => {
                eprintln!("error: {e}");
                ExitCode::from(SOLVER_STOPPED)
            }
            None => ExitCode::SUCCESS,
        }
    })
}
