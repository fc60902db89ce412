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
use std::collections::HashMap;
use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::factor::{lu_in_place, lu_in_place_scratch};
use faer::linalg::lu::partial_pivoting::solve::{solve_in_place_scratch, solve_in_place_with_conj};
use faer::perm::PermRef;
use faer::{Conj, Mat, Par};
use rayon::prelude::*;
use serde::Serialize;

use super::direct::{Factorised, ROUND_OFF_RESIDUAL, remove_modes};
use super::pressurization::{Criterion, Event, Failing, apply_failures, apply_failures_near, with_debris};
use crate::sph::particles::{FailureMode, Phase};
use crate::sph::stiffness::{ProductPlan, Stiffness};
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
    // on those particles only (the modes and the weights vanish elsewhere): the same sums
    let weight: Vec<f64> = on.iter().map(|&i| mass[i]).collect();
    let total: f64 = weight.iter().sum();
    let centre = [0, 1].map(|a| on.iter().zip(&weight).map(|(&i, w)| w * position[i][a]).sum::<f64>() / total);
    let rotation = on.iter().map(|&i| [centre[1] - position[i][1], position[i][0] - centre[0]]).collect();
    let modes = [vec![[1.0, 0.0]; on.len()], vec![[0.0, 1.0]; on.len()], rotation];
    let mut acting: Vec<[f64; 2]> = on.iter().map(|&i| release[i]).collect();
    remove_modes(&mut acting, &modes, &weight, true);
    on.iter().zip(acting).for_each(|(&i, r)| release[i] = r);
}

/// How the displacement Δu = K'⁻¹ r of a trial is solved.
enum Solver {
    /// On the whole model by the direct solve (Newton on the force operator), the
    /// factorisation shared by the trials of one failure.
    Model(Option<Box<Factorised>>),
    /// On the patches of particles within R/2 and R spacings of the candidate (R =
    /// `fracture.release_radius`), the rest held, extrapolated to an unbounded patch; the LUs
    /// shared by the trials of one failure, and those `kept` from the candidate's trial before.
    Patches { radius: f64, kept: Option<PatchFactors>, patches: Option<Box<Patches>> },
}

/// The LUs of a candidate's inner and outer patch, kept for its next trial ([`KeptPatches`]).
#[derive(Clone)]
pub struct PatchFactors(Arc<[Patch; 2]>);

/// The patch LUs of the candidates tried in the last two calls (a settle round's or an
/// event search's trials), by candidate. The next trial of a candidate whose patches hold
/// the same particles solves with them by iterative refinement on its own K' instead of
/// factorising again ([`Patch::refined`]): between the trials of a candidate the failures
/// elsewhere and the moved kernel configuration change K' only a little.
#[derive(Default)]
pub struct KeptPatches {
    factors: HashMap<usize, (PatchFactors, u64)>,
    call: u64,
    /// How the trials so far were solved.
    pub trials: PatchTrials,
}

/// How the trial failures on patches were solved.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct PatchTrials {
    /// Trials whose patch LUs were factorised.
    pub factorised: usize,
    /// Trials solved with the LUs kept from the candidate's trial before.
    pub refined: usize,
}

impl KeptPatches {
    /// Starts a call on `state`: what was kept two calls ago and not used since goes, and so
    /// do the LUs of patches on a particle that has failed since (they cannot hold the same
    /// particles again).
    pub fn next_call(&mut self, state: &Simulation) {
        self.call += 1;
        let (call, phase) = (self.call, &state.model.particles.phase);
        self.factors.retain(|_, (f, kept)| *kept + 2 > call && f.0[1].on_solids(phase));
    }

    /// The LUs kept for candidate c.
    pub fn get(&self, c: usize) -> Option<PatchFactors> {
        self.factors.get(&c).map(|(f, _)| f.clone())
    }

    /// Keeps the LUs of candidate c's trial (none: a trial on the whole model) and counts
    /// whether they were factorised for it or kept from before.
    pub fn keep(&mut self, c: usize, factors: Option<PatchFactors>) {
        let Some(f) = factors else {
            self.factors.remove(&c);
            return;
        };
        match self.factors.get(&c) {
            Some((kept, _)) if Arc::ptr_eq(&kept.0, &f.0) => self.trials.refined += 1,
            _ => self.trials.factorised += 1,
        }
        self.factors.insert(c, (f, self.call));
    }
}

/// The most refinement steps a solve with kept LUs takes before they are factorised again.
/// Each step reduces the residual by about the relative change of K' since the LUs were
/// made: on the base condition's Weibull run (dx 0.3 m) 2.7e-5 → 7e-10 → 3e-14, two steps.
const MAX_REFINEMENTS: usize = 3;
/// The least reduction of the residual a refinement step must make (else K' changed too much
/// since the LUs, a failure near the patch: they are factorised again).
const REFINEMENT_CONTRACTION: f64 = 1e-2;
/// Relative residual ‖r − K'Δu‖/‖r‖ at which a refined solve stops: a solve by the LU of K'
/// itself leaves 2–4e-14 on the base condition's patches (measured, dx 0.3 m).
const REFINED_RESIDUAL: f64 = 1e-13;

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

/// A trial's two patches: the LUs of the inner and the outer patch, factorised from K' on the
/// outer patch's rows (`fresh`, K' kept) or kept from the candidate's trial before (refined
/// with products by K' that assemble nothing, [`Simulation::stiffness_product`]).
struct Patches {
    c: usize,
    radius: f64,
    rows: [Vec<bool>; 2],
    stiffness: Option<Stiffness>,
    /// The plans of the products by K' on the inner and the outer patch, once refined.
    plans: Option<[ProductPlan; 2]>,
    factors: PatchFactors,
    fresh: bool,
}

impl Patches {
    /// The patches of the trial `sim` on the solids within R/2 and R (`radius`) + ½ spacings
    /// of particle c (no lattice particle on the circle, so mirror-image patches are mirror
    /// images); the LUs `kept` where they hold the same particles, else factorised from one
    /// evaluation of the outer patch's rows of K'; None where the outer is every solid (nothing
    /// would hold it).
    fn new(
        sim: &Simulation,
        c: usize,
        radius: f64,
        kept: Option<PatchFactors>,
    ) -> Result<Option<Patches>, SolverError> {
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
        let rows = [within(0.5 * radius), outer];
        let same = |f: &PatchFactors| f.0.iter().zip(&rows).all(|(patch, rows)| patch.holds(rows));
        let (stiffness, factors, fresh) = match kept.filter(same) {
            Some(kept) => (None, kept, false),
            None => {
                let stiffness = sim.stiffness_rows(&rows[1]);
                let factors = Patches::factorise(&stiffness, &rows, c, radius, centre)?;
                (Some(stiffness), factors, true)
            }
        };
        Ok(Some(Patches { c, radius, rows, stiffness, plans: None, factors, fresh }))
    }

    /// The LUs of the inner and the outer patch's K'.
    fn factorise(
        stiffness: &Stiffness,
        rows: &[Vec<bool>; 2],
        c: usize,
        radius: f64,
        centre: [f64; 2],
    ) -> Result<PatchFactors, SolverError> {
        let inner = Patch::new(stiffness, &rows[0], c, 0.5 * radius, centre)?;
        Ok(PatchFactors(Arc::new([inner, Patch::new(stiffness, &rows[1], c, radius, centre)?])))
    }

    /// Δu = K'⁻¹ r on the inner and the outer patch, K' that of the trial `made_on` (the one
    /// the patches were made on): by the kept LUs refined on K', or by LUs of this K' where
    /// they are fresh or the refinement does not converge ([`Patch::refined`]).
    fn solve(&mut self, made_on: &Simulation, release: &[[f64; 2]]) -> Result<[Vec<[f64; 2]>; 2], SolverError> {
        if !self.fresh {
            let [inner, outer] = &*self.factors.0;
            let rows = &self.rows;
            let plans =
                self.plans.get_or_insert_with(|| [0, 1].map(|k| made_on.stiffness_product_plan(Some(&rows[k]))));
            if let (Some(near), Some(far)) = (
                inner.refined(|du| made_on.stiffness_product(&plans[0], du), release),
                outer.refined(|du| made_on.stiffness_product(&plans[1], du), release),
            ) {
                return Ok([near, far]);
            }
            let stiffness = self.stiffness.get_or_insert_with(|| made_on.stiffness_rows(&self.rows[1]));
            let centre = made_on.model.particles.reference[self.c];
            self.factors = Patches::factorise(stiffness, &self.rows, self.c, self.radius, centre)?;
            self.fresh = true;
        }
        let [inner, outer] = &*self.factors.0;
        Ok([inner.solve(release), outer.solve(release)])
    }
}

impl Patch {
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

    /// Whether the patch is on the particles `rows` (then its unknowns are numbered alike).
    fn holds(&self, rows: &[bool]) -> bool {
        self.unknown.len() == rows.len() && self.unknown.iter().zip(rows).all(|(u, &r)| (u[0] != usize::MAX) == r)
    }

    /// Whether every particle of the patch is a solid in `phase`.
    fn on_solids(&self, phase: &[Phase]) -> bool {
        self.unknown.iter().zip(phase).all(|(u, &ph)| u[0] == usize::MAX || ph == Phase::Solid)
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

    /// Δu = K'⁻¹ r on the patch for the K' whose product on the patch's rows is `product`, by
    /// iterative refinement with this LU of an earlier K': Δu ← Δu + LU⁻¹ (r − K'Δu) until the
    /// residual is [`REFINED_RESIDUAL`] of r; None where a step reduces it less than
    /// [`REFINEMENT_CONTRACTION`] or [`MAX_REFINEMENTS`] steps do not reach it.
    fn refined(&self, product: impl Fn(&[[f64; 2]]) -> Vec<[f64; 2]>, release: &[[f64; 2]]) -> Option<Vec<[f64; 2]>> {
        let on: Vec<usize> = (0..self.unknown.len()).filter(|&i| self.unknown[i][0] != usize::MAX).collect();
        let norm = |v: &[[f64; 2]]| on.iter().map(|&i| v[i][0] * v[i][0] + v[i][1] * v[i][1]).sum::<f64>().sqrt();
        let mut last = norm(release);
        let target = REFINED_RESIDUAL * last;
        let mut du = self.solve(release);
        for step in 0..=MAX_REFINEMENTS {
            // Δu is zero outside the patch, so K'Δu is the patch's on its rows
            let k_du = product(&du);
            let mut residual = vec![[0.0; 2]; release.len()];
            for &i in &on {
                residual[i] = [release[i][0] - k_du[i][0], release[i][1] - k_du[i][1]];
            }
            let left = norm(&residual);
            if left <= target {
                return Some(du);
            }
            if step == MAX_REFINEMENTS || left > REFINEMENT_CONTRACTION * last {
                return None;
            }
            last = left;
            for (u, d) in du.iter_mut().zip(self.solve(&residual)) {
                *u = [u[0] + d[0], u[1] + d[1]];
            }
        }
        None
    }
}

impl Solver {
    fn new(radius: f64, kept: Option<PatchFactors>) -> Solver {
        if radius > 0.0 { Solver::Patches { radius, kept, patches: None } } else { Solver::Model(None) }
    }

    /// Δu of `trial` (candidate c) for its release, and the displacement field, factorising
    /// (or taking up the kept LUs) on the first trial of a failure; a later trial of the same
    /// failure (at another pressure) solves with the first's K' on patches (`first`), so that
    /// its Δu is affine in the pressure. On patches: held at
    /// distance R, the release ½ rᵀΔu falls short of the whole model's by an amount that falls
    /// like 1/R (measured on the crack block: 0.47/R of its pressure in spacings, README
    /// 'Fracture energy'), so Δu = 2 Δu_R − Δu_{R/2} (Richardson) removes it; the field is
    /// Δu_R (the extrapolation jumps at R/2).
    fn displacement(
        &mut self,
        trial: &mut Trial,
        first: Option<&Simulation>,
        c: usize,
    ) -> Result<[Vec<[f64; 2]>; 2], SolverError> {
        match self {
            Solver::Patches { radius, kept, patches } => {
                if patches.is_none() {
                    let Some(new) = Patches::new(&trial.sim, c, *radius, kept.take())? else {
                        // a model smaller than the patch: solved whole
                        *self = Solver::Model(None);
                        return self.displacement(trial, first, c);
                    };
                    *patches = Some(Box::new(new));
                }
                let patches = patches.as_mut().expect("made above");
                let [near, far] = patches.solve(first.unwrap_or(&trial.sim), &trial.release)?;
                let extrapolated = near.iter().zip(&far).map(|(n, f)| [2.0 * f[0] - n[0], 2.0 * f[1] - n[1]]).collect();
                Ok([extrapolated, far])
            }
            Solver::Model(factorised) => solve_model(trial, c, factorised).map(|du| [du.clone(), du]),
        }
    }

    /// The patch LUs to keep for the candidate's next trial.
    fn factors(self) -> Option<PatchFactors> {
        match self {
            Solver::Patches { patches, .. } => patches.map(|p| p.factors),
            Solver::Model(_) => None,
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
/// [`trial_base`]: one factorisation, two solves (see the module docs); with the LUs `kept`
/// from the candidate's trial before, and those to keep for its next.
pub fn release_rate(
    at: &Simulation,
    probe: &Simulation,
    from: f64,
    to: f64,
    c: usize,
    kept: Option<PatchFactors>,
) -> Result<(ReleaseRate, Option<PatchFactors>), SolverError> {
    let mut solve = Solver::new(release_radius(at), kept);
    let mut a = fail_on_copy(at, c, from);
    let mut b = fail_on_copy(probe, c, to);
    let [du_a, field_a] = solve.displacement(&mut a, None, c)?;
    let [du_b, field_b] = solve.displacement(&mut b, Some(&a.sim), c)?;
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
    Ok((ReleaseRate { from, to, coefficients, displacement }, solve.factors()))
}

/// G (J/m²) of failing particle c at the equilibrium state whose [`trial_base`] is `state`
/// (water pressure `pressure`), with the displacement of its release; with the LUs `kept`
/// from the candidate's trial before, and those to keep for its next.
pub fn release_rate_now(
    state: &Simulation,
    pressure: f64,
    c: usize,
    kept: Option<PatchFactors>,
) -> Result<(f64, Prediction, Option<PatchFactors>), SolverError> {
    let mut trial = fail_on_copy(state, c, pressure);
    let mut solve = Solver::new(release_radius(state), kept);
    let [du, field] = solve.displacement(&mut trial, None, c)?;
    let u = stored(state, &trial.failed, |_, s| *s);
    let g = (0.5 * dot(&trial.release, &du) + u) / state.model.particles.volume[c].sqrt();
    Ok((g, sparse(&field), solve.factors()))
}

fn release_radius(sim: &Simulation) -> f64 {
    sim.model.scene.fracture.as_ref().map_or(0.0, |f| f.release_radius)
}

/// The particles of `state` that fail at its pressure: `violators` (particle, mode, failure
/// index ≥ 1) meet the strength criterion; those away from fronts fail by it, a front particle
/// only when its release reaches its G_F as well (recorded as governed by the energy: at one
/// pressure it is the condition that came last). Returns the failures with their criticality
/// (the failure index, or G/G_F at a front) and, at a front, the displacement of the release;
/// the trials' patch LUs are taken from and kept in `kept`.
pub fn coupled(
    state: &Simulation,
    pressure: f64,
    violators: Vec<(usize, FailureMode, f64)>,
    kept: &mut KeptPatches,
) -> Result<Vec<Event>, SolverError> {
    let front = front(state);
    // the trials are independent: a few at a time, one per thread (each holds a copy of the
    // model), their results taken in the violators' order whatever the threads and the order
    // they ran in
    let mut at_front: Vec<usize> = violators.iter().map(|v| v.0).filter(|&i| front[i]).collect();
    let base = if at_front.is_empty() { Cow::Borrowed(state) } else { trial_base(state) };
    let mut rates = HashMap::with_capacity(at_front.len());
    kept.next_call(state);
    // those with kept LUs first, so that the trials of a few at a time take about as long
    at_front.sort_by_key(|&i| kept.get(i).is_none());
    for chunk in at_front.chunks(rayon::current_num_threads().max(1)) {
        let chunk_rates: Vec<_> =
            chunk.par_iter().map(|&i| release_rate_now(&base, pressure, i, kept.get(i))).collect();
        for (&i, rate) in chunk.iter().zip(chunk_rates) {
            let (g, displacement, factors) = rate?;
            kept.keep(i, factors);
            rates.insert(i, (g, displacement));
        }
    }
    let mut out = Vec::new();
    for (i, mode, index) in violators {
        if !front[i] {
            out.push((Failing::by_strength(i, mode), index, None));
            continue;
        }
        let (g, displacement) = rates.remove(&i).expect("a release rate per front violator");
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

    /// A chain of n particles, each tied to the next by a spring of stiffness k in x and y,
    /// the first to the ground, with a small unsymmetric coupling (as traction edges make).
    fn chain(n: usize, k: f64, skew: f64) -> Stiffness {
        let (mut offsets, mut columns, mut blocks) = (vec![0], Vec::new(), Vec::new());
        for i in 0..n {
            let mut row = vec![(i, [[2.0 * k, skew], [0.0, 2.0 * k]])];
            if i > 0 {
                row.push((i - 1, [[-k, 0.0], [0.0, -k]]));
            }
            if i + 1 < n {
                row.push((i + 1, [[-k, 0.0], [0.0, -k]]));
            } else {
                row[0].1 = [[k, skew], [0.0, k]];
            }
            row.sort_by_key(|r| r.0);
            for (m, b) in row {
                columns.push(m as u32);
                blocks.push(b);
            }
            offsets.push(columns.len());
        }
        Stiffness { offsets, columns, blocks }
    }

    #[test]
    fn kept_lus_refined_on_a_changed_stiffness_solve_it_to_round_off() {
        let n = 12;
        let rows = vec![true; n];
        let release: Vec<[f64; 2]> = (0..n).map(|i| [(i as f64).sin(), (i as f64 * 0.7).cos()]).collect();
        let kept = Patch::new(&chain(n, 1e9, 1e7), &rows, 0, 1.0, [0.0; 2]).unwrap();
        assert!(kept.holds(&rows) && !kept.holds(&vec![false; n]));
        // K' changed by 1e-5 relative (the kernel configuration moved): the same solution as
        // K''s own LU, to round-off
        let changed = chain(n, 1e9 * (1.0 + 1e-5), 1e7);
        let fresh = Patch::new(&changed, &rows, 0, 1.0, [0.0; 2]).unwrap().solve(&release);
        let refined = kept.refined(|u| changed.apply(u), &release).expect("a small change converges");
        let scale = fresh.iter().map(|u| u[0].hypot(u[1])).fold(0.0, f64::max);
        let error = fresh.iter().zip(&refined).map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1])).fold(0.0, f64::max);
        assert!(error <= 1e-12 * scale, "refined differs from the fresh LU's solve by {error:e} of {scale:e}");
        // K' changed by a tenth: the kept LUs are given up
        let far = chain(n, 1.1e9, 1e7);
        assert!(kept.refined(|u| far.apply(u), &release).is_none());
    }
}
