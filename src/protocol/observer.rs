//! What a run reports while it goes: per-step diagnostics, stage summaries and the
//! observer trait that output writers and progress bars implement.

use super::direct::DirectReport;
use crate::sph::Simulation;

/// Per-step diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepReport {
    /// Global step number.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Time step (s).
    pub dt: f64,
    /// Kinetic energy (J per metre of thickness).
    pub kinetic_energy: f64,
    /// L2 norm of the out-of-balance force (N/m).
    pub force_norm: f64,
    /// Relative residual force of the current stage.
    pub residual: f64,
    /// Load factor of ramped loads.
    pub load_factor: f64,
    /// A Newton iteration of the direct solve (every one goes into the history).
    pub iteration: bool,
}

/// Summary of one stage.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct StageSummary {
    /// Stage name.
    pub name: String,
    /// Steps taken in the stage.
    pub steps: u64,
    /// Relative residual at the end.
    pub residual: f64,
    /// Kinetic energy at the end.
    pub kinetic_energy: f64,
    /// Whether the tolerance was reached (quasi-static) or the duration (dynamic).
    pub converged: bool,
    /// Wall time (s).
    pub wall_time_s: f64,
    /// "direct" or "relaxation".
    pub method: &'static str,
    /// The direct solve's matrix, factorisation, iterations and times.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub direct: Option<DirectReport>,
}

/// Observer of a run (output writers, progress bars).
pub trait Observer {
    /// A stage begins.
    fn stage_started(&mut self, _sim: &Simulation, _stage: usize) {}
    /// A step finished.
    fn step_done(&mut self, _sim: &Simulation, _report: &StepReport) {}
    /// A stage ended.
    fn stage_finished(&mut self, _sim: &Simulation, _summary: &StageSummary) {}
}

/// An observer that does nothing.
pub struct Silent;
impl Observer for Silent {}
