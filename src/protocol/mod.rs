//! Protocols: how a model is taken through its stages. The staged quasi-static run
//! (each stage relaxed to equilibrium, births and deaths superposed), the paper's
//! fixed step schedule, dynamic runs, and the hydraulic-fracturing protocol with its
//! water coupling. Everything here drives an [`sph::Simulation`](crate::sph::Simulation);
//! nothing in `sph` depends on it.

pub mod anderson;
pub mod correction;
pub mod direct;
pub mod energy;
pub mod observer;
pub mod ordering;
pub mod pressurization;
pub mod recycling;
pub mod relaxation;
pub mod subtrees;
pub mod water;

pub use observer::{Observer, Silent, StageSummary, StepReport};
pub use pressurization::{FractureResult, Fracturing};
pub use relaxation::{HOLD_STEPS, RAMP_STEPS, Relaxation, Relaxer};

use std::sync::atomic::{AtomicBool, Ordering};

use crate::config::{Mode, StageSpec};
use crate::sph::particles::Group;
use crate::sph::{Model, Simulation, SolverError};

/// What a run of all stages gives.
#[derive(Debug)]
pub struct RunOutcome {
    /// Every finished stage (and relaxation round) in order, also when the run stopped early.
    pub stages: Vec<StageSummary>,
    /// Why the run stopped early, if it did.
    pub error: Option<SolverError>,
    /// Failures and critical pressures of a fracturing run (scenes with `[fracture]`),
    /// also when the run stopped early.
    pub fracture: Option<FractureResult>,
}

impl RunOutcome {
    /// The finished stages, or the error that stopped the run.
    pub fn into_result(self) -> Result<Vec<StageSummary>, SolverError> {
        match self.error {
            Some(e) => Err(e),
            None => Ok(self.stages),
        }
    }
}

/// Set by a signal handler (SIGINT, SIGTERM): every relaxation stops after its current step.
static STOP_REQUESTED: AtomicBool = AtomicBool::new(false);

/// Asks every running protocol to stop after its current step (safe in a signal handler).
pub fn request_stop() {
    STOP_REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether a stop was requested.
pub fn stop_requested() -> bool {
    STOP_REQUESTED.load(Ordering::SeqCst)
}

/// Runs every stage of the model: the scene's `solver.mode` chooses the staged
/// quasi-static (or dynamic) run or the paper's step schedule.
pub fn run(sim: &mut Simulation, observer: &mut dyn Observer) -> RunOutcome {
    if sim.model.scene.solver.mode == Mode::PaperSteps {
        return run_paper_steps(sim, observer);
    }
    let stages = sim.model.stages.clone();
    let mut summaries = Vec::new();
    let mut relaxer = Relaxer::default();
    let mut fracturing = sim.model.scene.fracture.is_some().then(|| Fracturing::new(sim));
    let result = (|| {
        for (k, stage) in stages.iter().enumerate() {
            begin_stage(sim, k, stage);
            observer.stage_started(sim, k);
            let Some(fr) = fracturing.as_mut() else {
                summaries.push(relaxer.relax(sim, k, &stage.name, Relaxation::LoadCase, observer)?);
                continue;
            };
            if k + 1 == stages.len() {
                fr.pressurize(sim, &mut relaxer, k, observer, &mut summaries)?;
            } else {
                summaries.push(relaxer.relax(sim, k, &stage.name, Relaxation::LoadCase, observer)?);
                if fr.settle(sim, &mut relaxer, k, &stage.name, observer, &mut summaries)? {
                    fr.failed_through_in(&stage.name);
                    break;
                }
            }
        }
        Ok(())
    })();
    let error = match (result, fracturing.as_mut()) {
        (Err(lost @ SolverError::LostEquilibrium { .. }), Some(fr)) => {
            fr.lost_equilibrium(&lost, water_pressure(&sim.model));
            None
        }
        (result, _) => result.err(),
    };
    RunOutcome { stages: summaries, error, fracture: fracturing.map(|f| f.result) }
}

/// Applies stage k's actions: the first stage's on the model as built, later ones as
/// a superposed topology change.
fn begin_stage(sim: &mut Simulation, k: usize, stage: &StageSpec) {
    if k > 0 && !stage.actions.is_empty() {
        sim.change_topology(|model| model.apply_stage(stage));
    } else {
        sim.model.apply_stage(stage);
    }
}

/// The paper's step schedule: every stage a fixed number of steps, failure checked
/// after each step, the water at its full pressure from the operation stage on.
fn run_paper_steps(sim: &mut Simulation, observer: &mut dyn Observer) -> RunOutcome {
    let stages = sim.model.stages.clone();
    let mut summaries = Vec::new();
    let mut relaxer = Relaxer::default();
    let mut fracturing = sim.model.scene.fracture.is_some().then(|| Fracturing::new(sim));
    let mut error = None;
    for (k, stage) in stages.iter().enumerate() {
        begin_stage(sim, k, stage);
        if let Some(f) = fracturing.as_mut() {
            f.set_pressure(water_pressure(&sim.model));
        }
        observer.stage_started(sim, k);
        match relaxer.run_stage(sim, k, &stage.name, Relaxation::LoadCase, observer, fracturing.as_mut()) {
            Ok(summary) => {
                observer.stage_finished(sim, &summary);
                summaries.push(summary);
            }
            Err(e) => {
                error = Some(e);
                break;
            }
        }
    }
    RunOutcome { stages: summaries, error, fracture: fracturing.map(|f| f.finish_paper_steps()) }
}

/// The largest water pressure of the model (water particles and cracks), Pa.
pub fn water_pressure(model: &Model) -> f64 {
    let p = &model.particles;
    (0..p.len())
        .filter(|&i| p.group[i] == Group::Water)
        .map(|i| -p.stress[i].xx)
        .chain(model.cracks.iter().map(|c| c.pressure))
        .fold(0.0, f64::max)
}
