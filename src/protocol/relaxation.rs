//! Quasi-static solution of a stage by dynamic relaxation: viscous damping at twice
//! the lowest active frequency, estimated every step by the Rayleigh quotient of the
//! step's displacement and force increments (adaptive DR, Underwood 1983), or kinetic
//! damping; a stage is in equilibrium when the L2 norm of the out-of-balance force
//! falls below `solver.tolerance` times its largest value in the stage. The same loop
//! runs dynamic stages (no damping, for `solver.duration`) and the paper's fixed step
//! schedule.

use std::time::Instant;

use super::direct::{DirectReport, Factorised};
use super::observer::{Observer, StageSummary, StepReport};
use super::pressurization::Fracturing;
use crate::config::{Damping, Mode};
use crate::sph::particles::{FailureMode, Phase};
use crate::sph::{Simulation, SolverError};

/// Steps of the paper's in-situ load ramp (§5.3).
pub const RAMP_STEPS: u64 = 1000;
/// Steps of the paper's in-situ hold after the ramp (§5.3).
pub const HOLD_STEPS: u64 = 3000;

/// What a relaxation is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Relaxation {
    /// A stage or a load increment: converged relative to its own largest force.
    LoadCase,
    /// The release after failures at an unchanged load: converged relative to the
    /// force scale of the load case before it.
    AfterFailure,
}

/// The quasi-static driver — dynamic relaxation or the direct solve, as `solver.method`
/// says — and the force scales its residuals are measured against.
#[derive(Debug, Clone, Default)]
pub struct Relaxer {
    /// Largest out-of-balance force norm of the current stage (N/m).
    stage_force_reference: f64,
    /// The same of the last load case (the scale of a release after failures).
    load_case_reference: f64,
    /// The factorised stiffness of the last direct solve (reused while the topology holds).
    factorised: Option<Factorised>,
    /// The stage of the last run: a new stage restarts the stage displacement, a further load
    /// case of the same stage (a pressure increment, a release after failures) does not.
    stage: Option<usize>,
    /// The displacement from which the next load case starts, applied once its force reference
    /// is taken ([`Relaxer::predict`]).
    predictor: Option<Vec<[f64; 2]>>,
}

impl Relaxer {
    /// Starts the next load case from the current state displaced by `du` (a prediction of its
    /// equilibrium, such as the affine response between two pressures of one topology): its
    /// residuals stay measured against the force of the load case unpredicted, so the solve
    /// only has to remove what the prediction missed.
    pub fn predict(&mut self, du: Vec<[f64; 2]>) {
        self.predictor = Some(du);
    }

    /// Relaxes the current state to equilibrium as stage `index` (label `name`); the step
    /// limit is an error.
    pub fn relax(
        &mut self,
        sim: &mut Simulation,
        index: usize,
        name: &str,
        kind: Relaxation,
        observer: &mut dyn Observer,
    ) -> Result<StageSummary, SolverError> {
        let summary = self.run_stage(sim, index, name, kind, observer, None)?;
        if kind == Relaxation::LoadCase {
            self.load_case_reference = self.stage_force_reference;
        }
        observer.stage_finished(sim, &summary);
        if !summary.converged && summary.method == "direct" {
            if let Some(lost) = summary.direct.as_ref().and_then(|d| lost_equilibrium(sim, &summary, d)) {
                return Err(lost);
            }
            return Err(SolverError::Stalled {
                stage: summary.name,
                iterations: summary.steps,
                residual: summary.residual,
                tolerance: sim.model.scene.solver.tolerance,
                likely_cause: sim
                    .suspect_setting()
                    .or_else(|| sim.unsupported_failures())
                    .or_else(|| summary.direct.as_ref().and_then(|d| near_mechanism(sim, d))),
            });
        }
        if !summary.converged {
            return Err(SolverError::StepLimit {
                stage: summary.name,
                steps: summary.steps,
                residual: summary.residual,
                tolerance: sim.model.scene.solver.tolerance,
            });
        }
        Ok(summary)
    }

    /// Runs stage `index` (label `name`) to equilibrium, to its duration (dynamic) or for its
    /// fixed steps (paper steps, with `per_step_failures` checked after every step).
    pub fn run_stage(
        &mut self,
        sim: &mut Simulation,
        index: usize,
        name: &str,
        kind: Relaxation,
        observer: &mut dyn Observer,
        mut per_step_failures: Option<&mut Fracturing>,
    ) -> Result<StageSummary, SolverError> {
        let started = Instant::now();
        // a prediction is for this load case only, whatever ends it
        let predictor = self.predictor.take();
        let solver = sim.model.scene.solver.clone();
        let ramp = index == 0 && sim.load_factor() < 1.0;
        let dynamic = solver.mode == Mode::Dynamic;
        let fixed_steps =
            (solver.mode == Mode::PaperSteps).then(|| solver.stage_steps[index.min(solver.stage_steps.len() - 1)]);
        if self.stage == Some(index) {
            sim.continue_stage();
        } else {
            sim.start_stage();
        }
        self.stage = Some(index);
        // a force that is not finite before any step (material constants or loads out of range)
        // would otherwise pass for "no load" and converge in zero steps
        if !sim.force_norm().is_finite() {
            let p = &sim.model.particles;
            let i = (0..p.len())
                .find(|&i| p.phase[i] == Phase::Solid && !sim.force[i].iter().all(|f| f.is_finite()))
                .unwrap_or(0);
            return Err(SolverError::BlowUp {
                step: sim.step,
                particle: i,
                position: p.position[i],
                what: format!("non-finite force at the start of stage \"{name}\""),
                likely_cause: sim
                    .suspect_setting()
                    .unwrap_or_else(|| "a material constant or a load out of the range of f64 arithmetic".into()),
            });
        }
        let load_case = kind == Relaxation::LoadCase;
        // a release after failures leaves a small net force and moment on a model without
        // supports (dry and wet carriers mixed), in its own round and in every load case after it
        let released = sim.model.particles.failure.iter().any(|f| *f != FailureMode::None);
        let free = !dynamic && !sim.model.boundary.restrains_rigid_motion();
        sim.set_rigid_mode_removal(free && (!load_case || released));
        // after failures the release is local: equilibrium is measured against the force
        // scale of the load case it belongs to, not against the small local imbalance
        self.stage_force_reference =
            if load_case { sim.force_norm() } else { sim.force_norm().max(self.load_case_reference) };
        let mut previous_kinetic_energy = sim.kinetic_energy();
        let tiny = 1e-12 * sim.reference_force_scale();
        // a load case must balance on a model without supports; a release after failures
        // is not a load case
        if load_case && free && !released && self.stage_force_reference > tiny {
            let p = &sim.model.particles;
            let (mut net, mut total) = ([0.0; 2], 0.0);
            for i in (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid) {
                net[0] += sim.force[i][0];
                net[1] += sim.force[i][1];
                total += sim.force[i][0].hypot(sim.force[i][1]);
            }
            let ratio = net[0].hypot(net[1]) / total;
            if ratio > 1e-3 {
                return Err(SolverError::UnsupportedLoad { stage: name.to_string(), net_force_ratio: ratio });
            }
        }
        if let Some(du) = predictor {
            sim.apply_displacement(&du)?;
        }
        if solver.direct() {
            return self.solve_directly(sim, name, kind == Relaxation::AfterFailure, observer, started, tiny);
        }
        let first_step = sim.step;
        let mut omega = sim.lowest_frequency_estimate();
        let mut residual = if self.stage_force_reference > tiny { 1.0 } else { 0.0 };
        let mut converged = !dynamic && !ramp && fixed_steps.is_none() && residual <= solver.tolerance;
        while !converged {
            let local = sim.step - first_step;
            if local >= solver.max_steps && fixed_steps.is_none() {
                break;
            }
            if ramp {
                sim.set_load_factor(((local + 1) as f64 / RAMP_STEPS as f64).min(1.0));
            }
            let damping =
                if !dynamic && solver.damping == Damping::Viscous { 2.0 * solver.damping_ratio * omega } else { 0.0 };
            let omega2 = sim.advance(damping)?;
            if omega2 > 0.0 {
                // adaptive dynamic relaxation (Underwood 1983): track the lowest active mode
                omega = omega2.sqrt().min(2.0 / sim.dt.max(1e-300));
            }
            let mut ke = sim.kinetic_energy();
            if !dynamic && solver.damping == Damping::Kinetic && ke < previous_kinetic_energy {
                for v in sim.model.particles.velocity.iter_mut() {
                    *v = [0.0; 2];
                }
                ke = 0.0;
            }
            previous_kinetic_energy = ke;
            let norm = sim.force_norm();
            self.stage_force_reference = self.stage_force_reference.max(norm);
            residual = if self.stage_force_reference > tiny { norm / self.stage_force_reference } else { 0.0 };
            let report = StepReport {
                step: sim.step,
                time: sim.time,
                dt: sim.dt,
                kinetic_energy: ke,
                force_norm: norm,
                residual,
                load_factor: sim.load_factor(),
                iteration: false,
            };
            observer.step_done(sim, &report);
            if super::stop_requested() {
                return Err(SolverError::Interrupted { stage: name.to_string(), step: sim.step });
            }
            if fixed_steps.is_some()
                && let Some(fracturing) = per_step_failures.as_deref_mut()
            {
                fracturing.fail_and_record(sim, name)?;
            }
            let local = sim.step - first_step;
            converged = if let Some(n) = fixed_steps {
                local >= n
            } else if dynamic {
                sim.time >= solver.duration * (index + 1) as f64 - 1e-15
            } else {
                residual <= solver.tolerance && (!ramp || local >= RAMP_STEPS + HOLD_STEPS)
            };
        }
        Ok(StageSummary {
            name: name.to_string(),
            steps: sim.step - first_step,
            residual,
            kinetic_energy: sim.kinetic_energy(),
            converged,
            wall_time_s: started.elapsed().as_secs_f64(),
            method: "relaxation",
            direct: None,
        })
    }

    /// The stage by the direct solve: K factorised (or the factorisation of the same topology
    /// reused), Newton iterations to round-off, one history row per iteration.
    fn solve_directly(
        &mut self,
        sim: &mut Simulation,
        name: &str,
        after_failure: bool,
        observer: &mut dyn Observer,
        started: Instant,
        tiny: f64,
    ) -> Result<StageSummary, SolverError> {
        if sim.load_factor() < 1.0 {
            // the paper's in-situ ramp only matters to a time-stepping solution
            sim.set_load_factor(1.0);
            sim.continue_stage();
            self.stage_force_reference = self.stage_force_reference.max(sim.force_norm());
        }
        let first_step = sim.step;
        let reference = self.stage_force_reference;
        let mut summary = StageSummary {
            name: name.to_string(),
            steps: 0,
            residual: 0.0,
            kinetic_energy: 0.0,
            converged: true,
            wall_time_s: 0.0,
            method: "direct",
            direct: None,
        };
        if reference > tiny {
            let reused = self.factorised.as_ref().is_some_and(|f| f.is_current(sim));
            if !reused {
                let earlier = self.factorised.take();
                self.factorised = Some(match earlier {
                    Some(earlier) if sim.model.scene.solver.factor_reuse => Factorised::updated(earlier, sim, name)?,
                    _ => Factorised::new(sim, name)?,
                });
            }
            let factorised = self.factorised.as_mut().expect("factorised above");
            let mut row = |sim: &Simulation, residual: f64, force_norm: f64| {
                let report = StepReport {
                    step: sim.step,
                    time: sim.time,
                    dt: 0.0,
                    kinetic_energy: 0.0,
                    force_norm,
                    residual,
                    load_factor: sim.load_factor(),
                    iteration: true,
                };
                observer.step_done(sim, &report);
                if super::stop_requested() {
                    return Err(SolverError::Interrupted { stage: name.to_string(), step: sim.step });
                }
                Ok(())
            };
            let (residual, report) = factorised.solve(sim, reference, reused, name, after_failure, &mut row)?;
            summary.residual = residual;
            summary.converged = residual <= sim.model.scene.solver.tolerance;
            summary.direct = Some(report);
        }
        summary.steps = sim.step - first_step;
        summary.wall_time_s = started.elapsed().as_secs_f64();
        Ok(summary)
    }
}

/// The Newton increment, in spacings √V of the particle it moved most, from which a stalled
/// solve after failures counts as a loss of equilibrium ([`SolverError::LostEquilibrium`]), as
/// a load step of a nonlinear FE analysis that finds no equilibrium reads as a collapse. A
/// round after failures releases the stress of a few particles (strains below 1e-3); where
/// the rest carries the load, the response stays small and decays away from them. Measured,
/// the largest increment of a converged round: 1.3e-3 spacings (the base condition's Weibull
/// run, dx 0.3 m), 1.8e-3 (rock V's lining stage), growing to 0.2–0.43 in the last rounds
/// before a lining is crushed; of the stalled rounds: 0.065–0.87 spacings (docs/method.md
/// 'Loss of equilibrium'). A stall below this stays [`SolverError::Stalled`], a solver failure.
pub const COLLAPSE_INCREMENT: f64 = 0.02;

/// The loss of equilibrium that a stalled direct solve after failures shows: an increment of
/// [`COLLAPSE_INCREMENT`] spacings or more.
fn lost_equilibrium(sim: &Simulation, summary: &StageSummary, direct: &DirectReport) -> Option<SolverError> {
    let p = &sim.model.particles;
    let failed = p.failure.iter().any(|f| *f != FailureMode::None);
    let (particle, increment) = direct.largest_increment?;
    (failed && increment >= COLLAPSE_INCREMENT * p.volume[particle].sqrt())
        .then(|| super::direct::lost_equilibrium(sim, &summary.name, (particle, increment), summary.residual))
}

/// Why Newton iterations after failures stall where no setting is out of range: an increment
/// moved one particle far more than the model's strain would (a near-mechanism that the
/// failures left, K near-singular there), or GMRES no longer solved K.
fn near_mechanism(sim: &Simulation, direct: &DirectReport) -> Option<String> {
    let p = &sim.model.particles;
    let failed = p.failure.iter().filter(|f| **f != FailureMode::None).count();
    if failed == 0 {
        return None;
    }
    let (particle, moved) = direct.largest_increment?;
    let at = p.position[particle];
    Some(format!(
        "a near-mechanism left by {failed} failed particles: a Newton increment moved particle {particle} at \
         ({:.3}, {:.3}) m by {moved:.3e} m (spacing √V {:.3} m), the linear solve reached {:.1e}; the structure may have \
         lost its equilibrium (a collapse), or a sliver that the failures left is held by too few neighbours",
        at[0],
        at[1],
        p.volume[particle].sqrt(),
        direct.linear_residual
    ))
}
