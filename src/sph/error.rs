//! Why a run stopped early: the errors of the solver and of the protocols that drive it.

/// Why a run stopped early.
#[derive(Debug, Clone, PartialEq)]
pub enum SolverError {
    /// A non-finite value, an escaping particle or growing energy.
    BlowUp {
        /// Step at which it was detected.
        step: u64,
        /// The particle.
        particle: usize,
        /// Its position.
        position: [f64; 2],
        /// What was seen.
        what: String,
        /// The likely cause.
        likely_cause: String,
    },
    /// The loads of a stage do not balance and no edge holds the model.
    UnsupportedLoad {
        /// The stage.
        stage: String,
        /// Net force |Σ f_i| over the sum of |f_i|.
        net_force_ratio: f64,
    },
    /// The run was asked to stop (SIGINT, SIGTERM) and stopped after a whole step.
    Interrupted {
        /// The stage.
        stage: String,
        /// The last step taken.
        step: u64,
    },
    /// The stiffness of a direct solve is singular: a body that nothing holds, or a mechanism.
    Singular {
        /// The stage.
        stage: String,
        /// What was found.
        what: String,
        /// The first (at most 20) particles of the body involved, if one was found.
        particles: Vec<usize>,
        /// How many particles the body has (0 when none was found).
        count: usize,
        /// Centroid of the body's reference positions (NaN when none was found).
        centroid: [f64; 2],
    },
    /// A Newton increment after failures would strain particles that can fail far beyond what
    /// an intact brittle particle carries: they are held by almost nothing (a sliver the
    /// failures left). The fracture protocol detaches them; elsewhere the solve stops.
    Loose {
        /// The stage.
        stage: String,
        /// The particles.
        particles: Vec<usize>,
        /// The largest strain of the increment against a neighbour.
        strain: f64,
    },
    /// The Newton iterations of a direct solve stopped falling short of the tolerance.
    Stalled {
        /// The stage.
        stage: String,
        /// Newton iterations taken.
        iterations: u64,
        /// Residual reached.
        residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
        /// The setting that likely caused it (key, value and why), if one is out of range.
        likely_cause: Option<String>,
    },
    /// The direct solve after failures finds no equilibrium: its Newton iterations stalled with
    /// an increment that moved a particle by [`crate::protocol::relaxation::COLLAPSE_INCREMENT`]
    /// spacings or more, or an increment would leave more than
    /// [`crate::protocol::direct::MAX_LOOSE_PARTICLES`] particles loose. The failed structure's
    /// stiffness is nearly singular under the load it has to carry (a collapse). The fracture
    /// protocol records it as the run's end; elsewhere the solve stops.
    LostEquilibrium {
        /// The stage (the round's label).
        stage: String,
        /// Particles failed so far.
        failed: usize,
        /// The particle the increment moved most.
        particle: usize,
        /// Its position (m).
        position: [f64; 2],
        /// How far (m).
        increment: f64,
        /// Its spacing √V (m).
        spacing: f64,
        /// Residual the Newton iterations reached.
        residual: f64,
    },
    /// A stage did not reach the tolerance within the step limit.
    StepLimit {
        /// The stage.
        stage: String,
        /// Steps taken.
        steps: u64,
        /// Residual reached.
        residual: f64,
        /// The tolerance asked for.
        tolerance: f64,
    },
}

impl std::fmt::Display for SolverError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SolverError::BlowUp { step, particle, position, what, likely_cause } => write!(
                f,
                "numerical blow-up at step {step}: particle {particle} at ({}, {}): {what}; likely cause: {likely_cause}",
                coordinate(position[0]),
                coordinate(position[1])
            ),
            SolverError::Stalled { stage, iterations, residual, tolerance, likely_cause } => {
                write!(
                    f,
                    "stage \"{stage}\": the direct solve's Newton iterations stalled after {iterations} at residual {residual:.3e} > solver.tolerance = {tolerance:.1e}; "
                )?;
                match likely_cause {
                    Some(cause) => write!(f, "likely cause: {cause}"),
                    None => write!(f, "raise solver.tolerance or try solver.method = \"relaxation\""),
                }
            }
            SolverError::Loose { stage, particles, strain } => write!(
                f,
                "stage \"{stage}\": {} particles that can fail are held by almost nothing after the failures (a Newton \
                 increment strains them by up to {strain:.2e} against a neighbour), first {:?}; a sliver between cracks",
                particles.len(),
                &particles[..particles.len().min(20)]
            ),
            SolverError::UnsupportedLoad { stage, net_force_ratio } => write!(
                f,
                "stage \"{stage}\": the loads do not balance (net force {net_force_ratio:.2e} of the total) and no edge is a roller or fixed; add a support in [boundary]"
            ),
            SolverError::Singular { stage, what, particles, count, centroid } => {
                write!(f, "stage \"{stage}\": the stiffness is singular: {what}")?;
                if *count > 0 {
                    write!(
                        f,
                        "; {count} particles around ({:.3}, {:.3}) m, first {:?}; add a support or let the fracture protocol remove them",
                        centroid[0], centroid[1], particles
                    )?;
                }
                Ok(())
            }
            SolverError::LostEquilibrium { stage, failed, particle, position, increment, spacing, residual } => write!(
                f,
                "stage \"{stage}\": no equilibrium after {failed} failed particles (residual {residual:.3e}): \
                 a Newton increment displaces particle {particle} at ({:.3}, {:.3}) m by {increment:.3e} m, {:.2} of its spacing \
                 {spacing:.3} m (the failed structure is nearly a mechanism under its load: a collapse)",
                position[0],
                position[1],
                increment / spacing
            ),
            SolverError::Interrupted { stage, step } => {
                write!(f, "interrupted in stage \"{stage}\" after step {step}")
            }
            SolverError::StepLimit { stage, steps, residual, tolerance } => write!(
                f,
                "stage \"{stage}\" stopped at the step limit solver.max_steps = {steps} with residual {residual:.3e} > solver.tolerance = {tolerance:.1e}; raise solver.max_steps or solver.tolerance"
            ),
        }
    }
}

impl std::error::Error for SolverError {}

/// A coordinate in metres: four decimals, or the exponent form where it has run away.
fn coordinate(x: f64) -> String {
    if x.abs() < 1e6 { format!("{x:.4}") } else { format!("{x:.3e}") }
}
