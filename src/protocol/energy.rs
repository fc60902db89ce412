//! Crack growth by fracture energy (`fracture.growth = "energy"`, cases.md 'Fracture energy').
//!
//! At a crack tip the elastic stress is singular, so the pressure at which the tip particle
//! meets a strength criterion falls like √dx. A particle at a crack *front* — intact, able to
//! fail, within the front radius ([`front_radius`]) of a failed particle or of the end of a
//! crack line — therefore fails only when it meets the strength criterion *and* its failure releases at
//! least G_F Δa, Δa = √V its width (the crack advances one particle): the coupled criterion of
//! Leguillon (Eur. J. Mech. A/Solids 21, 2002) with the crack growing particle by particle.
//! Away from fronts the strength criterion alone governs initiation from smooth fields. The
//! paper's ξ = 0 failure is unchanged: a particle that fails still drops its stress at once;
//! the energy only decides when.
//!
//! The release is measured, not estimated: the candidate is failed on a copy of the model,
//! with the debris and the water it lets in as a real failure would, and the copy is brought
//! to equilibrium by the direct solve, on patches around the candidate or on the whole model
//! (`fracture.release_radius`). On patches the copy is one of the state's rebased copy
//! ([`trial_base`]), on which the failure recomputes only its neighbourhood
//! ([`Simulation::change_topology_near`]), to the bit what a change of the whole copy gives.
//! For the linear system the drop of the potential energy is then exactly ΔΠ = Σ U + ½ rᵀ Δu:
//! the strain energy U = ½ σ:S:σ V the failed particles held and the work of the
//! out-of-balance force r the failure leaves (the
//! released stress, the water on the new faces) over the displacement Δu = K'⁻¹ r to the new
//! equilibrium. Between topology changes the state is affine in the water pressure, and so
//! are r, Δu and σ; from the states at two pressures, G(q) = ΔΠ(q)/Δa is a quadratic in q
//! exactly, and the pressure at which a candidate's release reaches G_F needs no more solves.

use std::borrow::Cow;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::linalg::lu::partial_pivoting::solve::{solve_in_place_scratch, solve_in_place_with_conj};
use faer::perm::PermRef;
use faer::{Conj, Mat, Par};
use rayon::prelude::*;

use super::direct::{Factorised, ROUND_OFF_RESIDUAL, remove_modes};
use super::pressurization::{Criterion, Event, Failing, apply_failures, apply_failures_near, with_debris};
use crate::sph::particles::{FailureMode, Phase};
use crate::sph::stiffness::Stiffness;
use crate::sph::stress::Stress;
use crate::sph::{Simulation, SolverError};

/// The particles at a crack front: intact particles that can fail within the front radius
/// ([`front_radius`]) of a failed particle or of the end of a crack line.
pub fn front(sim: &Simulation) -> Vec<bool> {
    let p = &sim.model.particles;
    let mut tips: Vec<[f64; 2]> = sim.model.cracks.iter().flat_map(|c| [c.a, c.b]).collect();
    tips.extend((0..p.len()).filter(|&j| p.failure[j] != FailureMode::None).map(|j| p.reference[j]));
    (0..p.len())
        .map(|i| {
            if p.phase[i] != Phase::Solid || p.strength[i].is_none() {
                return false;
            }
            let (x, reach) = (p.reference[i], front_radius(sim, i));
            tips.iter().any(|t| (x[0] - t[0]).hypot(x[1] - t[1]) < reach)
        })
        .collect()
}

/// The front radius of particle i: Irwin's radius r_p = E′ G_F / (2π σ_t²), E′ = E/(1 − ν²),
/// within which the singular field of a crack tip at K_I = K_Ic exceeds the tensile strength
/// (a particle there that met only its strength would fail ahead of a tip that cannot yet
/// grow), and at least 1.5 spacings (the particles adjacent to a tip).
pub fn front_radius(sim: &Simulation, i: usize) -> f64 {
    let p = &sim.model.particles;
    let (g, k) = (p.shear_modulus[i], p.bulk_modulus[i]);
    let plane_strain_modulus = 4.0 * g * (3.0 * k + g) / (3.0 * k + 4.0 * g);
    let tensile = p.strength[i].as_ref().map_or(f64::INFINITY, |s| s.tensile);
    let irwin = plane_strain_modulus * fracture_energy(sim, i) / (2.0 * std::f64::consts::PI * tensile * tensile);
    irwin.max(1.5 * sim.model.spacing(i))
}

/// Fracture energy G_F (J/m²) of particle i's material (zero where none is given).
pub fn fracture_energy(sim: &Simulation, i: usize) -> f64 {
    let p = &sim.model.particles;
    sim.model.materials[p.material[i] as usize].spec.fracture_energy.unwrap_or(0.0)
}

/// Strain energy ½ σ:S:σ V (J/m) of a linear isotropic particle with shear modulus G and bulk
/// modulus K (plane strain, the full 3×3 stress): V (s:s/(4G) + (tr σ)²/(18K)), s the deviator.
pub fn strain_energy(s: &Stress, shear_modulus: f64, bulk_modulus: f64, volume: f64) -> f64 {
    let mean = (s.xx + s.yy + s.zz) / 3.0;
    let deviator = (s.xx - mean).powi(2) + (s.yy - mean).powi(2) + (s.zz - mean).powi(2) + 2.0 * s.xy * s.xy;
    volume * (deviator / (4.0 * shear_modulus) + mean * mean / (2.0 * bulk_modulus))
}

/// A trial failure of one particle on a copy of a state: the copy after the topology change,
/// the failed particles (the candidate and its debris) with their stresses before, the
/// out-of-balance force r the failure leaves on the solids, and what its self-equilibration
/// adds to the raw force on the particles recomputed (`near`; carried by the copy only where
/// it is solved whole, [`solve_model`]).
struct Trial {
    sim: Simulation,
    failed: Vec<(usize, Stress)>,
    release: Vec<[f64; 2]>,
    correction: Vec<[f64; 2]>,
    near: Vec<bool>,
}

/// The state on which the trial failures of `state` are made: where the release is solved on
/// patches, a rebased copy ([`Simulation::rebased`]: its kernel configuration made the current
/// one, as the trial's topology change would make it), so that each trial recomputes only
/// its neighbourhood — the same numbers as a change of the whole copy, one global change per
/// state instead of per trial; on the whole model, the state itself.
pub fn trial_base(state: &Simulation) -> Cow<'_, Simulation> {
    if release_radius(state) > 0.0 { Cow::Owned(state.rebased()) } else { Cow::Borrowed(state) }
}

/// Fails particle c (and its debris) on a copy of `base` ([`trial_base`]) at water pressure
/// `pressure`.
fn fail_on_copy(base: &Simulation, c: usize, pressure: f64) -> Trial {
    let mut sim = base.clone();
    let failing = with_debris(&sim, vec![Failing::by_strength(c, FailureMode::Tensile)]);
    let failed = failing.iter().map(|f| (f.particle, base.model.particles.stress[f.particle])).collect();
    let near = if release_radius(base) > 0.0 {
        apply_failures_near(&mut sim, &failing, pressure)
    } else {
        apply_failures(&mut sim, &failing, pressure);
        sim.continue_stage();
        vec![true; base.model.particles.len()]
    };
    let p = &sim.model.particles;
    let raw: Vec<[f64; 2]> =
        (0..p.len()).map(|i| if p.phase[i] == Phase::Solid { sim.force[i] } else { [0.0; 2] }).collect();
    let mut release = raw.clone();
    self_equilibrate(&mut release, &p.reference, &p.mass);
    let correction: Vec<[f64; 2]> = release.iter().zip(&raw).map(|(b, r)| [b[0] - r[0], b[1] - r[1]]).collect();
    Trial { sim, failed, release, correction, near }
}

/// Removes the net force and moment of a release over the particles it acts on (a rigid
/// acceleration of them, as the direct solve removes a free body's): the continuum's release
/// of a stress is self-equilibrated, the carrier loads that replace a failed particle's pairs
/// are not quite (a net force of about 14 % of Σ|r| at the crack block's tips), and a net
/// point force in the plane does work that grows with the log of the distance at which it is
/// held, so the release would depend on the model's size.
fn self_equilibrate(release: &mut [[f64; 2]], position: &[[f64; 2]], mass: &[f64]) {
    // the particles it acts on: above the round-off that the force sums leave everywhere
    let largest = release.iter().map(|r| r[0].hypot(r[1])).fold(0.0, f64::max);
    let acts = |r: &[f64; 2]| r[0].hypot(r[1]) > 1e-9 * largest;
    let on: Vec<usize> = (0..release.len()).filter(|&i| acts(&release[i])).collect();
    if on.is_empty() {
        return;
    }
    let weight: Vec<f64> = (0..release.len()).map(|i| if acts(&release[i]) { mass[i] } else { 0.0 }).collect();
    let total: f64 = on.iter().map(|&i| weight[i]).sum();
    let centre = [0, 1].map(|a| on.iter().map(|&i| weight[i] * position[i][a]).sum::<f64>() / total);
    let mut modes = vec![vec![[0.0; 2]; release.len()]; 3];
    for &i in &on {
        let r = [position[i][0] - centre[0], position[i][1] - centre[1]];
        modes[0][i] = [1.0, 0.0];
        modes[1][i] = [0.0, 1.0];
        modes[2][i] = [-r[1], r[0]];
    }
    remove_modes(release, &modes, &weight, true);
}

/// How the displacement Δu = K'⁻¹ r of a trial is solved.
enum Solver {
    /// On the whole model by the direct solve (Newton on the force operator), the
    /// factorisation shared by the trials of one failure.
    Model(Option<Box<Factorised>>),
    /// On the patches of particles within R/2 and R spacings of the candidate (R =
    /// `fracture.release_radius`), the rest held, extrapolated to an unbounded patch; the LUs
    /// shared by the trials of one failure.
    Patches { radius: f64, factors: Option<Box<[Patch; 2]>> },
}

/// The linear stiffness of a patch around a candidate, its outside held fixed, as a dense
/// LU with partial pivoting: a patch couples each of its ~10³ unknowns to a fifth of the
/// others, where a sparse LU spends most of its time ordering the columns (measured on the
/// base condition's patches of 10 and 20 spacings, 480 and 1 110 unknowns: 7 and 36 ms).
struct Patch {
    unknown: Vec<[usize; 2]>,
    /// L (unit lower) and U of P K' = L U, in one matrix.
    lu: Mat<f64>,
    row_perm: Vec<usize>,
    row_perm_inverse: Vec<usize>,
}

impl Patch {
    /// K' of the trial `sim` on the solids within R/2 and R (`radius`) + ½ spacings of particle
    /// c (no lattice particle on the circle, so mirror-image patches are mirror images), from
    /// one evaluation of the outer patch's rows, LU-factorised; None where the outer is every
    /// solid (nothing would hold it).
    fn pair(sim: &Simulation, c: usize, radius: f64) -> Result<Option<[Patch; 2]>, SolverError> {
        let p = &sim.model.particles;
        let centre = p.reference[c];
        let within = |r: f64| -> Vec<bool> {
            let reach = (r + 0.5) * sim.model.spacing(c);
            (0..p.len())
                .map(|i| {
                    let x = p.reference[i];
                    p.phase[i] == Phase::Solid && (x[0] - centre[0]).hypot(x[1] - centre[1]) <= reach
                })
                .collect()
        };
        let outer = within(radius);
        if (0..p.len()).all(|i| outer[i] || p.phase[i] != Phase::Solid) {
            return Ok(None);
        }
        let stiffness = sim.stiffness_rows(&outer);
        let factor = |rows: &[bool], r: f64| Patch::new(&stiffness, rows, c, r, centre);
        Ok(Some([factor(&within(0.5 * radius), 0.5 * radius)?, factor(&outer, radius)?]))
    }

    /// The LU of `stiffness` on the particles `rows` (the patch of `radius` spacings about
    /// particle c at `centre`).
    fn new(
        stiffness: &Stiffness,
        rows: &[bool],
        c: usize,
        radius: f64,
        centre: [f64; 2],
    ) -> Result<Patch, SolverError> {
        let mut unknown = vec![[usize::MAX; 2]; rows.len()];
        let mut unknowns = 0;
        for i in (0..rows.len()).filter(|&i| rows[i]) {
            unknown[i] = [unknowns, unknowns + 1];
            unknowns += 2;
        }
        let mut lu = Mat::<f64>::zeros(unknowns, unknowns);
        for i in (0..rows.len()).filter(|&i| rows[i]) {
            for (m, block) in stiffness.row(i).filter(|(m, _)| rows[*m]) {
                for (a, &row) in unknown[i].iter().enumerate() {
                    for (k, &col) in unknown[m].iter().enumerate() {
                        lu[(row, col)] += block[a][k];
                    }
                }
            }
        }
        let (mut row_perm, mut row_perm_inverse) = (vec![0usize; unknowns], vec![0usize; unknowns]);
        let scratch = lu_in_place_scratch::<usize, f64>(unknowns, unknowns, Par::Seq, Default::default());
        lu_in_place(
            lu.as_mut(),
            &mut row_perm,
            &mut row_perm_inverse,
            Par::Seq,
            MemStack::new(&mut MemBuffer::new(scratch)),
            Default::default(),
        );
        let largest = (0..unknowns).map(|k| lu[(k, k)].abs()).fold(0.0, f64::max);
        let zero_pivot = |k: usize| lu[(k, k)].is_nan() || lu[(k, k)].abs() <= f64::EPSILON * largest;
        if !largest.is_finite() || (0..unknowns).any(zero_pivot) {
            return Err(SolverError::Singular {
                stage: format!("trial failure of particle {c}"),
                what: format!(
                    "the stiffness of the patch of {radius} spacings around it is singular (a zero pivot): a loose piece inside it"
                ),
                particles: vec![c],
                count: 1,
                centroid: centre,
            });
        }
        Ok(Patch { unknown, lu, row_perm, row_perm_inverse })
    }

    /// Δu = K'⁻¹ r on the patch, zero outside.
    fn solve(&self, release: &[[f64; 2]]) -> Vec<[f64; 2]> {
        let unknowns = self.lu.nrows();
        let mut rhs = Mat::<f64>::zeros(unknowns, 1);
        for (idx, r) in self.unknown.iter().zip(release) {
            if idx[0] != usize::MAX {
                rhs[(idx[0], 0)] = r[0];
                rhs[(idx[1], 0)] = r[1];
            }
        }
        let perm = PermRef::new_checked(&self.row_perm, &self.row_perm_inverse, unknowns);
        let scratch = solve_in_place_scratch::<usize, f64>(unknowns, 1, Par::Seq);
        solve_in_place_with_conj(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            Conj::No,
            rhs.as_mut(),
            Par::Seq,
            MemStack::new(&mut MemBuffer::new(scratch)),
        );
        self.unknown.iter().map(|idx| idx.map(|k| if k == usize::MAX { 0.0 } else { rhs[(k, 0)] })).collect()
    }
}

impl Solver {
    fn new(radius: f64) -> Solver {
        if radius > 0.0 { Solver::Patches { radius, factors: None } } else { Solver::Model(None) }
    }

    /// Δu of `trial` (candidate c) for its release, and the displacement field, factorising
    /// on the first trial of a failure. On patches: held at distance R, the release ½ rᵀΔu
    /// falls short of the whole model's by an amount that falls like 1/R (measured on the crack
    /// block: 0.47/R of its pressure in spacings, README 'Fracture energy'), so Δu = 2 Δu_R −
    /// Δu_{R/2} (Richardson) removes it; the field is Δu_R (the extrapolation jumps at R/2).
    fn displacement(&mut self, trial: &mut Trial, c: usize) -> Result<[Vec<[f64; 2]>; 2], SolverError> {
        match self {
            Solver::Patches { radius, factors } => {
                if factors.is_none() {
                    let Some(pair) = Patch::pair(&trial.sim, c, *radius)? else {
                        // a model smaller than the patch: solved whole
                        *self = Solver::Model(None);
                        return self.displacement(trial, c);
                    };
                    *factors = Some(Box::new(pair));
                }
                let [inner, outer] = &**factors.as_ref().expect("factorised above");
                let (near, far) = (inner.solve(&trial.release), outer.solve(&trial.release));
                let extrapolated = near.iter().zip(&far).map(|(n, f)| [2.0 * f[0] - n[0], 2.0 * f[1] - n[1]]).collect();
                Ok([extrapolated, far])
            }
            Solver::Model(factorised) => solve_model(trial, c, factorised).map(|du| [du.clone(), du]),
        }
    }
}

/// Δu of a trial by the direct solve of the whole model (Newton to the round-off of the
/// release's own force).
fn solve_model(
    trial: &mut Trial,
    c: usize,
    factorised: &mut Option<Box<Factorised>>,
) -> Result<Vec<[f64; 2]>, SolverError> {
    let label = format!("trial failure of particle {c}");
    let sim = &mut trial.sim;
    sim.add_carried_force_near(&trial.correction, &trial.near);
    let before = sim.model.particles.position.clone();
    let reference = dot(&trial.release, &trial.release).sqrt();
    if reference > 0.0 {
        let reused = factorised.as_ref().is_some_and(|f| f.is_current(sim));
        if !reused {
            *factorised = Some(Box::new(Factorised::new(sim, &label)?));
        }
        let f = factorised.as_mut().expect("factorised above");
        let (residual, report) = f.solve(sim, reference, reused, &label, false, &mut |_, _, _| Ok(()))?;
        if residual > 1e3 * ROUND_OFF_RESIDUAL {
            return Err(SolverError::Stalled {
                stage: label,
                iterations: report.iterations,
                residual,
                tolerance: 1e3 * ROUND_OFF_RESIDUAL,
                likely_cause: sim.suspect_setting().or_else(|| sim.unsupported_failures()),
            });
        }
    }
    let p = &sim.model.particles;
    let du: Vec<[f64; 2]> = (0..p.len())
        .map(|i| {
            if p.phase[i] == Phase::Solid {
                [p.position[i][0] - before[i][0], p.position[i][1] - before[i][1]]
            } else {
                [0.0; 2]
            }
        })
        .collect();
    Ok(du)
}

fn dot(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x[0] * y[0] + x[1] * y[1]).sum()
}

/// Strain energy of the failed particles of a trial at stresses `stress(i, σ_before)`.
fn stored(state: &Simulation, failed: &[(usize, Stress)], stress: impl Fn(usize, &Stress) -> Stress) -> f64 {
    let p = &state.model.particles;
    failed
        .iter()
        .map(|(i, s)| strain_energy(&stress(*i, s), p.shear_modulus[*i], p.bulk_modulus[*i], p.volume[*i]))
        .sum()
}

/// The displacement by which a trial failure's release moves the solids, where it is not
/// zero (particle, Δu): a prediction of the equilibrium after the same failure of the state.
pub type Prediction = Vec<(usize, [f64; 2])>;

/// The energy release rate G(q) (J/m²) of failing one particle, a quadratic in the water
/// pressure q between topology changes, with the displacement of its release, affine in q.
#[derive(Debug, Clone, PartialEq)]
pub struct ReleaseRate {
    /// The pressure of the first state (Pa).
    pub from: f64,
    /// The pressure of the second state (Pa).
    pub to: f64,
    /// G = c₀ + c₁ t + c₂ t², t = (q − from)/(to − from).
    pub coefficients: [f64; 3],
    /// Δu = Δu₀ + t Δu₁ where not zero: (particle, Δu₀, Δu₁).
    displacement: Vec<(usize, [f64; 2], [f64; 2])>,
}

impl ReleaseRate {
    /// G at pressure q (J/m²).
    pub fn at(&self, q: f64) -> f64 {
        let t = (q - self.from) / (self.to - self.from);
        let [c0, c1, c2] = self.coefficients;
        c0 + t * (c1 + t * c2)
    }

    /// The displacement of the release at pressure q.
    pub fn displacement_at(&self, q: f64) -> Prediction {
        let t = (q - self.from) / (self.to - self.from);
        self.displacement.iter().map(|&(i, u, du)| (i, [u[0] + t * du[0], u[1] + t * du[1]])).collect()
    }
}

/// The entries of a displacement that are not zero.
fn sparse(du: &[[f64; 2]]) -> Prediction {
    du.iter().enumerate().filter(|(_, u)| **u != [0.0; 2]).map(|(i, u)| (i, *u)).collect()
}

/// G(q) of failing particle c from its trial failures on the equilibrium states `at` (water
/// pressure `from`) and `probe` (pressure `to`) of the same topology, each given as its
/// [`trial_base`]: one factorisation, two solves (see the module docs).
pub fn release_rate(
    at: &Simulation,
    probe: &Simulation,
    from: f64,
    to: f64,
    c: usize,
) -> Result<ReleaseRate, SolverError> {
    let mut solve = Solver::new(release_radius(at));
    let mut a = fail_on_copy(at, c, from);
    let mut b = fail_on_copy(probe, c, to);
    let [du_a, field_a] = solve.displacement(&mut a, c)?;
    let [du_b, field_b] = solve.displacement(&mut b, c)?;
    let dr: Vec<[f64; 2]> = a.release.iter().zip(&b.release).map(|(x, y)| [y[0] - x[0], y[1] - x[1]]).collect();
    let du: Vec<[f64; 2]> = du_a.iter().zip(&du_b).map(|(x, y)| [y[0] - x[0], y[1] - x[1]]).collect();
    let work = [0.5 * dot(&a.release, &du_a), 0.5 * (dot(&a.release, &du) + dot(&dr, &du_a)), 0.5 * dot(&dr, &du)];
    // σ(t) = σ_a + t (σ_b − σ_a): U(t) = U(σ_a) + [U(σ_b) − U(σ_a) − U(Δσ)] t + U(Δσ) t²
    let sb = |i: usize| probe.model.particles.stress[i];
    let u0 = stored(at, &a.failed, |_, s| *s);
    let u1 = stored(at, &a.failed, |i, _| sb(i));
    let u2 = stored(at, &a.failed, |i, s| sb(i).add(s.scale(-1.0)));
    let width = at.model.particles.volume[c].sqrt();
    let coefficients = [(work[0] + u0) / width, (work[1] + u1 - u0 - u2) / width, (work[2] + u2) / width];
    let displacement = (0..field_a.len())
        .filter(|&i| field_a[i] != [0.0; 2] || field_b[i] != [0.0; 2])
        .map(|i| (i, field_a[i], [field_b[i][0] - field_a[i][0], field_b[i][1] - field_a[i][1]]))
        .collect();
    Ok(ReleaseRate { from, to, coefficients, displacement })
}

/// G (J/m²) of failing particle c at the equilibrium state whose [`trial_base`] is `state`
/// (water pressure `pressure`), with the displacement of its release.
pub fn release_rate_now(state: &Simulation, pressure: f64, c: usize) -> Result<(f64, Prediction), SolverError> {
    let mut trial = fail_on_copy(state, c, pressure);
    let [du, field] = Solver::new(release_radius(state)).displacement(&mut trial, c)?;
    let u = stored(state, &trial.failed, |_, s| *s);
    Ok(((0.5 * dot(&trial.release, &du) + u) / state.model.particles.volume[c].sqrt(), sparse(&field)))
}

fn release_radius(sim: &Simulation) -> f64 {
    sim.model.scene.fracture.as_ref().map_or(0.0, |f| f.release_radius)
}

/// The particles of `state` that fail at its pressure: `violators` (particle, mode, failure
/// index ≥ 1) meet the strength criterion; those away from fronts fail by it, a front particle
/// only when its release reaches its G_F as well (recorded as governed by the energy: at one
/// pressure it is the condition that came last). Returns the failures with their criticality
/// (the failure index, or G/G_F at a front) and, at a front, the displacement of the release.
pub fn coupled(
    state: &Simulation,
    pressure: f64,
    violators: Vec<(usize, FailureMode, f64)>,
) -> Result<Vec<Event>, SolverError> {
    let front = front(state);
    // the trials are independent: a few at a time, one per thread (each holds a copy of the
    // model), their results taken in the violators' order whatever the threads
    let at_front: Vec<usize> = violators.iter().map(|v| v.0).filter(|&i| front[i]).collect();
    let base = if at_front.is_empty() { Cow::Borrowed(state) } else { trial_base(state) };
    let mut rates = Vec::with_capacity(at_front.len());
    for chunk in at_front.chunks(rayon::current_num_threads().max(1)) {
        let chunk_rates: Vec<Result<(f64, Prediction), SolverError>> =
            chunk.par_iter().map(|&i| release_rate_now(&base, pressure, i)).collect();
        for rate in chunk_rates {
            rates.push(rate?);
        }
    }
    let mut rates = rates.into_iter();
    let mut out = Vec::new();
    for (i, mode, index) in violators {
        if !front[i] {
            out.push((Failing::by_strength(i, mode), index, None));
            continue;
        }
        let (g, displacement) = rates.next().expect("a release rate per front violator");
        let g_f = fracture_energy(state, i);
        if g >= g_f {
            let failing = Failing { particle: i, mode, criterion: Criterion::Energy, release_rate: Some(g) };
            out.push((failing, g / g_f, Some(displacement)));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strain_energy_of_uniaxial_plane_strain_stress() {
        // uniaxial strain ε_xx in plane strain: σ_xx = (K + 4G/3) ε, σ_yy = σ_zz = (K − 2G/3) ε,
        // energy density ½ σ_xx ε
        let (g, k, e) = (3.0e9, 5.0e9, 1e-4);
        let lateral = (k - 2.0 * g / 3.0) * e;
        let s = Stress { xx: (k + 4.0 * g / 3.0) * e, yy: lateral, xy: 0.0, zz: lateral };
        let expected = 0.5 * s.xx * e * 2.0;
        assert!((strain_energy(&s, g, k, 2.0) - expected).abs() < 1e-12 * expected);
        // pure shear σ_xy = 2 G γ/2: density σ_xy²/(2G)
        let s = Stress { xy: 1e6, ..Stress::ZERO };
        assert!((strain_energy(&s, g, k, 1.0) - 1e12 / (2.0 * g)).abs() < 1e-9);
    }

    #[test]
    fn release_rate_is_the_quadratic_through_its_coefficients() {
        let g = ReleaseRate { from: 1e6, to: 2e6, coefficients: [10.0, 4.0, 2.0], displacement: Vec::new() };
        assert_eq!(g.at(1e6), 10.0);
        assert_eq!(g.at(2e6), 16.0);
        assert_eq!(g.at(3e6), 10.0 + 8.0 + 8.0);
        let g = ReleaseRate { displacement: vec![(3, [1.0, 2.0], [0.5, -1.0])], ..g };
        assert_eq!(g.displacement_at(1.5e6), vec![(3, [1.25, 1.5])]);
    }
}
