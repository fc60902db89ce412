//! Quasi-static equilibrium by a direct solve (`solver.method = "direct"`): the tangent
//! stiffness K of the SPH force operator ([`crate::sph::stiffness`]) is assembled once per
//! topology and the stage is solved by the Newton iteration u ← u + K⁻¹ f(u) on the real force
//! operator, which differs from the linear one only by the EOS's curvature: two or three
//! iterations reach round-off, to the same equilibrium of the same discretisation that
//! dynamic relaxation approaches. K⁻¹ f is GMRES on K, preconditioned by the sparse Cholesky
//! factor (`faer`) of the symmetric part of the compact stiffness — K less the neighbours'
//! hourglass stress, the one term that reaches three kernel radii — because K is not
//! symmetric where traction edges copy the tangential stress of their source into the
//! carrier load, and because the compact stencil has less than half the non-zeros: on the
//! 60 m lined tunnel at dx 0.3 m this took the factorisation from 9–13 s (Cholesky of the
//! symmetric part of K; LU of K: 16–24 s at dx 0.6 m) to 4–5 s. Without hourglass control
//! and with K symmetric, K itself is factorised and solved directly. The factorisation is
//! reused while the topology holds (the pressure increments and events of fracturing), and
//! after a topology change (failures) it stays the preconditioner of GMRES on the new K while
//! that converges within [`STALE_FACTOR_ITERATIONS`] (`solver.factor_reuse`): the failures
//! change K in a few rows, a low-rank change that GMRES resolves in a few more iterations,
//! fewer still with the kept factor corrected on each change's rows ([`super::correction`]).
//! A preconditioner's factor is kept in single precision (GMRES on K in double does the rest:
//! the same iterations, the back-substitution — which streams the factor — in ~60 % of the
//! time) and each linear solve stops at the residual the Newton target needs
//! ([`NEWTON_TARGET_FRACTION`]).
//! The back-substitution runs on the elimination tree's subtrees at once
//! ([`super::subtrees`]). The GMRES solves on one K recycle their directions
//! ([`super::recycling`]).
//!
//! Rigid modes that no support holds (a model without rollers or fixed edges, cases.md's
//! crack block) are pinned: one particle near the centre holds the translations and one far
//! from it the rotation; the rigid part of the load (its net force and moment, round-off
//! and the release after failures) is removed first, as the relaxation does after failures,
//! and the rigid part of the solution after, so the body's centre of mass does not move. A
//! free rigid mode of any other connected body (a piece cut off by failures) makes K
//! singular: the solve stops with [`SolverError::Singular`] naming its particles.

use std::sync::Arc;
use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::solvers::Solve;
use faer::perm::PermRef;
use faer::sparse::linalg::LltError;
use faer::sparse::linalg::cholesky::supernodal::SupernodalLltRef;
use faer::sparse::linalg::cholesky::{
    LltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMat, SparseColMatRef, SymbolicSparseColMat};
use faer::traits::ComplexField;
use faer::{Conj, Mat, MatMut, Par, Side};
use serde::Serialize;

use super::anderson::Anderson;
use super::correction::{LocalCorrection, interface_corrections};
use super::ordering::nested_dissection;
use super::recycling::{self, Recycled};
use super::subtrees::SubtreeSplit;
use crate::sph::particles::{FailureMode, Phase};
use crate::sph::stiffness::{Asymmetry, Stiffness};
use crate::sph::{Simulation, SolverError};

/// Relative residual at which the Newton iteration stops (round-off of the force sums).
pub const ROUND_OFF_RESIDUAL: f64 = 1e-9;
/// Relative residual of each GMRES solve: about what one Newton iteration gains on the real
/// force operator, of which K is the linearisation in the kernel configuration of its
/// assembly (inexact Newton: the outer iteration converges to round-off). Measured on the base
/// condition's Weibull run (60 m, dx 0.3 m) with 1e-6: a solve's first Newton iteration left
/// 5e-6 – 1.7e-5 of its force after a failure, 1.3e-6 – 5.9e-6 at the responses to the
/// pressure, 3e-5 – 1.4e-4 at the stages, so a tighter GMRES solve bought nothing there.
/// 1e-5 took that run's GMRES iterations 703 → 671, with one factorisation fewer and the
/// same 87 Newton iterations; 3e-5 665, but 90 Newton (README 'Fracturing runs').
pub const LINEAR_TOLERANCE: f64 = 1e-5;
/// The fraction of the Newton target ([`ROUND_OFF_RESIDUAL`]) to which a linear solve brings
/// the residual: a GMRES solve stops at the looser of [`LINEAR_TOLERANCE`] and this absolute
/// level, but reduces its right-hand side by [`FORCING`] at least (inexact Newton with a
/// forcing term, Eisenstat & Walker 1996), so the iteration that starts near the target needs a
/// few GMRES iterations instead of a full solve. Measured on the base condition's fracturing
/// runs (60 m, dx 0.3 m): a tenth of the target took 419 → 333 GMRES iterations on the
/// homogeneous run against 1e-6 of the right-hand side alone; 0.3 took 284 → 271
/// (homogeneous) and 896 → 850 (Weibull m = 5) against a tenth, the Newton iterations the
/// same, the same failures at pressures that moved by 1e-11; 0.6 added Newton iterations on
/// the Weibull run (86 → 89).
const NEWTON_TARGET_FRACTION: f64 = 0.3;
/// The least reduction of its right-hand side a GMRES solve makes, whatever the Newton target:
/// the residual also holds what the unknowns do not reach (the pinned components), which
/// falls only as the rest is solved.
const FORCING: f64 = 0.1;
/// Neighbour hops around the particles a topology change changed within which the rows of K
/// change ([`Factorised::updated`]): the force pass's reach of a change
/// ([`crate::sph::simulation::CHANGE_REACH`], one hop of margin included) and K's own
/// three-ring chain from gradients through stresses to forces, less the hop they share.
pub const CHANGED_ROWS_REACH: usize = 6;
/// Neighbour hops around the particles a topology change changed that the kept factor's
/// local correction of that change covers ([`LocalCorrection`]). Measured on the base
/// condition's Weibull run (m = 5, seed 1, 60 m, dx 0.3 m): GMRES 671 iterations and 4
/// factorisations without the correction; with it 498 (2 hops), 450 (3), 421 (6, one patch
/// over all changes, whose LU took 1–2.7 s each time), 2 factorisations each. The first
/// failure also changes the group of the core's 1 257 water particles, so its patch is the
/// ring of lining beside the core (about 6 000 unknowns at 3 hops, its LU 0.3 s); a later
/// failure's patch holds 300–500.
pub const CORRECTION_REACH: usize = 3;
/// The share of K's unknowns that a kept factor's local corrections may hold in all before the
/// next topology change factorises K anew: each correction costs every GMRES iteration a pass
/// over its patch's rows of K and its LU's solve. On the Weibull base run (dx 0.3 m) its 20
/// corrections held 13 950 of 88 600 unknowns (16 %) at the end; applying them took 4.6 s
/// of the run's 417 preconditioner solves with corrections, 7.5 ms of each for the first
/// failure's ring (6 056 unknowns) and 0.1–0.35 ms for each later patch, against about 70 ms
/// for a GMRES iteration. At a quarter of the unknowns in such patches the corrections would
/// cost about a quarter of an iteration (extrapolated: no run measured has reached the limit),
/// where a refactorisation costs about 40 iterations.
pub const MAX_CORRECTED_FRACTION: f64 = 0.25;
/// Newton iterations per solve before the solve gives up.
pub const MAX_ITERATIONS: u64 = 50;
/// The ratio of successive Newton residuals above which the rest of a solve is Anderson
/// accelerated ([`Anderson`]): K of an earlier kernel configuration gives linear convergence,
/// at 0.02–0.3 per iteration on the base condition's runs (left as they are), at 0.9–0.93 where
/// failures have left a near-mechanism (rock V, β = 0.7), which stalled the solve before.
pub const SLOW_CONVERGENCE: f64 = 0.5;
/// Asymmetry max |K − Kᵀ| / max |K| below which K is factorised by Cholesky.
pub const SYMMETRY_TOLERANCE: f64 = 1e-12;
/// The factorisation label of GMRES on K preconditioned by the Cholesky factor of the compact
/// stiffness's symmetric part.
pub const PRECONDITIONED: &str = "gmres on K, cholesky of the compact symmetric part";
/// The same with the compact symmetric part shifted by [`INDEFINITE_SHIFT`] of its diagonal
/// (where it is not positive definite and the model has material interfaces) and K solved
/// exactly on the interfaces' band ([`interface_corrections`]).
pub const SHIFTED: &str = "gmres on K, cholesky of the compact symmetric part shifted, interface corrections";
/// The same with the Cholesky factor of the energy Hessian, K without the unsymmetric terms
/// (where not even the shifted compact part is positive definite).
pub const SYMMETRIC_PART: &str = "gmres on K, cholesky of the energy hessian";
/// The relative shift P_ii ← (1 + s) P_ii of the compact symmetric part's diagonal where that
/// part is not positive definite. Measured on rock V (E = 1 GPa, ν = 0.38) beside the
/// 30 GPa lining (30 m model of `tests/direct.rs`, dx 0.3 m): in the lining stage the part is
/// indefinite, 1e-5 not enough, 1e-4 and 1e-3 positive definite with the same GMRES
/// iterations (72–79 per solve with no interface corrections, 13–18 with them). The
/// energy Hessian it replaces there (of the full stencil) took 6.4 s to factorise against
/// 1 s.
pub const INDEFINITE_SHIFT: f64 = 1e-4;
/// ‖K φ‖ / (max K_ii ‖φ‖) below which a rigid mode φ of a body is free.
const FREE_MODE: f64 = 1e-8;
/// GMRES iterations of one linear solve with a factor of K itself (or its compact part).
const GMRES_MAX_ITERATIONS: usize = 300;
/// GMRES iterations of one linear solve within which the factor of an earlier topology stays
/// the preconditioner of the new K (`solver.factor_reuse`); a solve that needs more factorises
/// K anew and starts again, and a kept factor whose last solves needed more than three
/// quarters of this is not kept again. Measured on the 60 m lined tunnel (88 600 unknowns): a
/// factorisation costs about 40 GMRES iterations, a fresh factor needs 8 per linear solve and a
/// topology change 2–3 solves, so a kept factor pays while it needs fewer than about 20.
pub const STALE_FACTOR_ITERATIONS: usize = 20;
/// How far a Newton increment may move a particle that can fail away from the median increment
/// of its solid neighbours, in its spacings √V, before the particle counts as loose
/// ([`SolverError::Loose`]): intact brittle particles break at strains of order σ_t/E ≈ 1e-4,
/// so a linear step that strains one by 5 % against its neighbourhood finds it held by almost
/// nothing, and would carry the state far from where K was assembled. The median keeps the
/// neighbours of a loose particle from counting as loose with it.
pub const LOOSE_STRAIN: f64 = 0.05;
/// More particles than this loose in one increment are no sliver between cracks but the failed
/// structure moving as a mechanism: a loss of equilibrium ([`SolverError::LostEquilibrium`]),
/// not a detachment. Measured: the groups of particles detached at once in the heavy study runs
/// (rock V and β = 0.7, seed 1) held 1–6 particles; the one loose set of β = 0.7 seed 1, in its
/// lining round 37 (the stiffness near-singular after 37 failures), 1 009 particles at strains
/// up to 782 spacings.
pub const MAX_LOOSE_PARTICLES: usize = 50;

/// What one direct solve did (in `summary.json` with each stage).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DirectReport {
    /// "cholesky" (of K), [`PRECONDITIONED`], [`SHIFTED`], [`SYMMETRIC_PART`] or "lu" (of K).
    pub factorization: &'static str,
    /// Unknowns (two per solid particle, less the pinned ones).
    pub unknowns: usize,
    /// Non-zeros of K.
    pub non_zeros: usize,
    /// max |K − Kᵀ| / max |K|.
    pub asymmetry: f64,
    /// Rigid modes pinned (model without supports).
    pub pinned_modes: usize,
    /// Whether the factorisation of an earlier solve (same topology) was reused.
    pub reused_factorization: bool,
    /// Topology changes since the factor was computed: 0 for a factor of this K, more where
    /// the factor of an earlier topology preconditions GMRES on it (`solver.factor_reuse`).
    pub factor_age: u64,
    /// Local corrections of a kept factor: one per topology change since it was computed
    /// ([`LocalCorrection`]).
    pub local_corrections: usize,
    /// The unknowns of those corrections' patches in all.
    pub correction_unknowns: usize,
    /// The unknowns of the interface band's corrections ([`SHIFTED`]; 0 without).
    pub interface_unknowns: usize,
    /// Newton iterations (one back-substitution and one force evaluation each).
    pub iterations: u64,
    /// GMRES iterations of all the Newton iterations (0 where K's own factor solves directly).
    pub linear_iterations: usize,
    /// ‖f − K u‖/‖f‖ of the last linear solve.
    pub linear_residual: f64,
    /// The particle that a Newton increment moved most, and by how much (m): the largest of
    /// the solve's increments.
    pub largest_increment: Option<(usize, f64)>,
    /// Assembly of K (s).
    pub assembly_s: f64,
    /// Symbolic and numeric factorisation (s).
    pub factorization_s: f64,
    /// Back-substitutions and force evaluations (s).
    pub solve_s: f64,
}

/// A sparse Cholesky factor LLᵀ (`faer`, supernodal) with the parallelism of
/// each step fixed: the factorisation on two threads (its sums split by that degree, whatever
/// `solver.threads` is), every solve on one — a single right-hand side through the supernodes'
/// small products gains nothing from a second thread and waking it cost more (measured on the
/// base condition's fracturing run: a tenth of its CPU time in futex wakes).
#[derive(Debug, Clone)]
struct Cholesky {
    symbolic: Arc<SymbolicCholesky<usize>>,
    /// The subtrees whose back-substitutions run at once (a supernodal factor).
    split: Option<Arc<SubtreeSplit>>,
    values: FactorValues,
}

/// The numbers of a Cholesky factor: single precision for a preconditioner (GMRES on K in
/// double precision does the rest; the solve streams the factor, so half the bytes take half
/// the time), double for a factor that solves K itself.
#[derive(Debug, Clone)]
enum FactorValues {
    Single(Vec<f32>),
    Double(Vec<f64>),
}

/// The numeric LLᵀ of `lower` on `symbolic`.
pub(super) fn numeric_llt<T: ComplexField + Copy>(
    symbolic: &SymbolicCholesky<usize>,
    lower: SparseColMatRef<'_, usize, T>,
    zero: T,
) -> Result<Vec<T>, LltError> {
    let par = Par::rayon(2);
    let mut values = vec![zero; symbolic.len_val()];
    let mut memory = MemBuffer::new(symbolic.factorize_numeric_llt_scratch::<T>(par, Default::default()));
    symbolic
        .factorize_numeric_llt(
            &mut values,
            lower,
            Side::Lower,
            Default::default(),
            par,
            MemStack::new(&mut memory),
            Default::default(),
        )
        .map_err(LltError::Numeric)?;
    Ok(values)
}

impl Cholesky {
    /// The factor of the symmetric matrix whose lower triangle is `lower`, in single precision
    /// where `single` and that succeeds, in the elimination order `order` (the k-th unknown
    /// eliminated is `order[k]`; None: approximate minimum degree).
    fn new(
        lower: SparseColMatRef<'_, usize, f64>,
        single: bool,
        order: Option<&[usize]>,
    ) -> Result<Cholesky, LltError> {
        let inverse: Option<Vec<usize>> = order.map(|order| {
            let mut inverse = vec![0; order.len()];
            order.iter().enumerate().for_each(|(k, &i)| inverse[i] = k);
            inverse
        });
        let ordering = match (order, &inverse) {
            (Some(order), Some(inverse)) => {
                SymmetricOrdering::Custom(PermRef::new_checked(order, inverse, order.len()))
            }
            _ => SymmetricOrdering::Amd,
        };
        let symbolic = factorize_symbolic_cholesky(lower.symbolic(), Side::Lower, ordering, Default::default())
            .map_err(LltError::Generic)?;
        let rounded = |pattern: SymbolicSparseColMat<usize>| {
            let matrix = SparseColMat::new(pattern, lower.val().iter().map(|&v| v as f32).collect());
            numeric_llt(&symbolic, matrix.as_ref(), 0.0f32)
        };
        // a matrix positive definite in double precision may not be in single: then double
        let values = match single.then(|| lower.symbolic().to_owned().map_err(LltError::Generic).and_then(rounded)) {
            Some(Ok(values)) => FactorValues::Single(values),
            _ => FactorValues::Double(numeric_llt(&symbolic, lower, 0.0f64)?),
        };
        let split = match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(supernodal) => Some(Arc::new(SubtreeSplit::new(supernodal))),
            SymbolicCholeskyRaw::Simplicial(_) => None,
        };
        Ok(Cholesky { symbolic: Arc::new(symbolic), split, values })
    }

    /// rhs ← (LLᵀ)⁻¹ rhs.
    fn solve_in_place(&self, mut rhs: MatMut<'_, f64>) {
        match &self.values {
            FactorValues::Double(values) => self.back_substitute(values, rhs),
            FactorValues::Single(values) => {
                let mut single = Mat::<f32>::from_fn(rhs.nrows(), rhs.ncols(), |i, j| rhs[(i, j)] as f32);
                self.back_substitute(values, single.as_mut());
                for j in 0..rhs.ncols() {
                    for i in 0..rhs.nrows() {
                        rhs[(i, j)] = single[(i, j)] as f64;
                    }
                }
            }
        }
    }

    /// rhs ← (LLᵀ)⁻¹ rhs with the factor `values`: a supernodal factor's subtrees at once
    /// ([`SubtreeSplit::solve`]), a simplicial one on one thread.
    fn back_substitute<T>(&self, values: &[T], mut rhs: MatMut<'_, T>)
    where
        T: ComplexField + Copy + From<f32> + std::ops::AddAssign + Send + Sync,
    {
        let (SymbolicCholeskyRaw::Supernodal(supernodal), Some(split)) = (self.symbolic.raw(), &self.split) else {
            let mut memory = MemBuffer::new(self.symbolic.solve_in_place_scratch::<T>(rhs.ncols(), Par::Seq));
            LltRef::new(&self.symbolic, values).solve_in_place_with_conj(
                Conj::No,
                rhs,
                Par::Seq,
                MemStack::new(&mut memory),
            );
            return;
        };
        let factor = SupernodalLltRef::new(supernodal, values);
        let Some(perm) = self.symbolic.perm() else {
            split.solve(factor, rhs);
            return;
        };
        let (forward, inverse) = perm.arrays();
        let mut x = Mat::<T>::from_fn(rhs.nrows(), rhs.ncols(), |i, j| rhs[(forward[i], j)]);
        split.solve(factor, x.as_mut());
        for j in 0..rhs.ncols() {
            for (i, &at) in inverse.iter().enumerate() {
                rhs[(i, j)] = x[(at, j)];
            }
        }
    }
}

#[derive(Debug, Clone)]
enum Factor {
    Cholesky(Cholesky),
    /// The LU of Kᵀ (the block rows of K are the columns of Kᵀ); solved transposed.
    Lu(Box<Lu<usize, f64>>),
}

/// A factorised stiffness with its numbering of the unknowns, valid for one topology.
#[derive(Debug, Clone)]
pub struct Factorised {
    topology_version: u64,
    stiffness: Stiffness,
    /// K's asymmetry row by row (updated where a splice changes rows, [`Factorised::updated`]).
    asymmetries: Asymmetry,
    /// Unknown of (particle, component), `usize::MAX` for non-solids and pinned ones.
    unknown: Vec<[usize; 2]>,
    unknowns: usize,
    /// The free rigid modes of the body (removed from loads and solutions).
    free_modes: Vec<Vec<[f64; 2]>>,
    /// Mass of each solid particle, zero elsewhere (the weight of the rigid modes).
    mass: Vec<f64>,
    factor: Factor,
    /// The numbering of the factor's unknowns: `unknown` of the topology it was computed for.
    factor_unknown: Vec<[usize; 2]>,
    factor_unknowns: usize,
    /// The most GMRES iterations one linear solve with this factor has needed.
    most_linear_iterations: usize,
    /// Directions of the earlier GMRES solves on this K, kept for the next ones.
    recycled: Recycled,
    /// A kept factor's local corrections, one per topology change since it was computed,
    /// oldest first.
    corrections: Vec<Arc<LocalCorrection>>,
    /// The corrections of a [`SHIFTED`] factor on the interface band, computed with it and
    /// applied before the others.
    interface_corrections: Vec<Arc<LocalCorrection>>,
    report: DirectReport,
}

/// The unknowns of a topology: their numbering, the free rigid modes and the pinned ones.
struct Numbering {
    unknown: Vec<[usize; 2]>,
    unknowns: usize,
    free_modes: Vec<Vec<[f64; 2]>>,
    pinned_modes: usize,
}

/// The three rigid modes (x, y translation, rotation about the centroid) over `members`, in
/// the kernel configuration (where K's null space is exact).
fn rigid_modes(sim: &Simulation, members: &[usize]) -> [Vec<[f64; 2]>; 3] {
    let x = sim.kernel_configuration();
    let n = sim.model.particles.len();
    let c = [0, 1].map(|a| members.iter().map(|&i| x[i][a]).sum::<f64>() / members.len() as f64);
    let mut modes = [vec![[0.0; 2]; n], vec![[0.0; 2]; n], vec![[0.0; 2]; n]];
    for &i in members {
        let r = [x[i][0] - c[0], x[i][1] - c[1]];
        modes[0][i] = [1.0, 0.0];
        modes[1][i] = [0.0, 1.0];
        modes[2][i] = [-r[1], r[0]];
    }
    modes
}

/// Connected bodies of solid particles through the blocks of K, largest first.
fn bodies(k: &Stiffness, phase: &[Phase]) -> Vec<Vec<usize>> {
    let n = k.len();
    let mut seen = vec![false; n];
    let mut bodies = Vec::new();
    for start in 0..n {
        if seen[start] || phase[start] != Phase::Solid {
            continue;
        }
        seen[start] = true;
        let (mut stack, mut body) = (vec![start], Vec::new());
        while let Some(i) = stack.pop() {
            body.push(i);
            for (m, _) in k.row(i) {
                if !seen[m] {
                    seen[m] = true;
                    stack.push(m);
                }
            }
        }
        body.sort_unstable();
        bodies.push(body);
    }
    bodies.sort_by_key(|b| std::cmp::Reverse(b.len()));
    bodies
}

fn dot(a: &[[f64; 2]], b: &[[f64; 2]], weight: &dyn Fn(usize) -> f64) -> f64 {
    a.iter().zip(b).enumerate().map(|(i, (x, y))| weight(i) * (x[0] * y[0] + x[1] * y[1])).sum()
}

fn norm(a: &[[f64; 2]]) -> f64 {
    dot(a, a, &|_| 1.0).sqrt()
}

/// Removes the rigid part of a displacement (`load` false: u ← u − Φ c, (ΦᵀMΦ) c = ΦᵀM u, the
/// centre of mass stays) or of a load (`load` true: f ← f − MΦ c, (ΦᵀMΦ) c = Φᵀ f, a rigid
/// acceleration, leaving Φᵀ f = 0) for the rigid modes Φ and the masses M (zero off the body).
pub(super) fn remove_modes(v: &mut [[f64; 2]], modes: &[Vec<[f64; 2]>], mass: &[f64], load: bool) {
    let k = modes.len();
    if k == 0 {
        return;
    }
    let m = |i: usize| mass[i];
    let mut gram = vec![vec![0.0; k]; k];
    let mut rhs = vec![0.0; k];
    for a in 0..k {
        rhs[a] = if load { dot(&modes[a], v, &|_| 1.0) } else { dot(&modes[a], v, &m) };
        for b in 0..k {
            gram[a][b] = dot(&modes[a], &modes[b], &m);
        }
    }
    // Gaussian elimination on the (at most 3×3, positive definite) Gram system
    for col in 0..k {
        for row in col + 1..k {
            let f = gram[row][col] / gram[col][col];
            let pivot_row = gram[col].clone();
            for (g, p) in gram[row].iter_mut().zip(&pivot_row).skip(col) {
                *g -= f * p;
            }
            rhs[row] -= f * rhs[col];
        }
    }
    let mut c = vec![0.0; k];
    for row in (0..k).rev() {
        let s: f64 = (row + 1..k).map(|j| gram[row][j] * c[j]).sum();
        c[row] = (rhs[row] - s) / gram[row][row];
    }
    for (i, vi) in v.iter_mut().enumerate() {
        let scale = if load { mass[i] } else { 1.0 };
        for (a, mode) in modes.iter().enumerate() {
            vi[0] -= scale * c[a] * mode[i][0];
            vi[1] -= scale * c[a] * mode[i][1];
        }
    }
}

impl Factorised {
    /// Assembles and factorises K at the current state of `sim` (stage `stage` for errors).
    pub fn new(sim: &Simulation, stage: &str) -> Result<Factorised, SolverError> {
        let (stiffness, assembly_s) = Self::assemble(sim);
        let numbering = Self::numbering(sim, &stiffness, stage)?;
        Self::factorise(sim, stage, stiffness, None, numbering, assembly_s)
    }

    /// `stiffness` (its row asymmetries where known) factorised in `numbering`.
    fn factorise(
        sim: &Simulation,
        stage: &str,
        stiffness: Stiffness,
        asymmetries: Option<Asymmetry>,
        numbering: Numbering,
        assembly_s: f64,
    ) -> Result<Factorised, SolverError> {
        let started = Instant::now();
        let asymmetries = asymmetries.unwrap_or_else(|| stiffness.row_asymmetries());
        let (factor, factorization) = Self::factor(sim, stage, &stiffness, asymmetries.value(), &numbering)?;
        let factorization_s = started.elapsed().as_secs_f64();
        let times = (assembly_s, factorization_s);
        let mut out = Self::with_factor(sim, stiffness, asymmetries, numbering, factor, factorization, times);
        out.correct_interfaces(sim);
        Ok(out)
    }

    /// The interface band's corrections of a [`SHIFTED`] factor ([`interface_corrections`]),
    /// their time added to the factorisation's.
    fn correct_interfaces(&mut self, sim: &Simulation) {
        self.interface_corrections.clear();
        if self.report.factorization == SHIFTED {
            let started = Instant::now();
            let corrections = interface_corrections(sim, &self.stiffness, &self.unknown);
            self.interface_corrections = corrections.into_iter().map(Arc::new).collect();
            self.report.factorization_s += started.elapsed().as_secs_f64();
        }
        self.report.interface_unknowns = self.interface_corrections.iter().map(|c| c.unknowns()).sum();
    }

    /// Assembles K at the current state of `sim` and keeps `earlier`'s factor (of an earlier
    /// topology of the same model) as its preconditioner, where that factor's unknowns cover
    /// the new ones; else factorises K as [`Factorised::new`]. A solve on which the kept factor
    /// stops paying off factorises K then (`STALE_FACTOR_ITERATIONS`). Where the factor is kept
    /// after one topology change without births (failures) of a supported model, only the rows
    /// of K within [`CHANGED_ROWS_REACH`] neighbours of the changed particles are assembled
    /// anew and the rest kept from `earlier`: the change's rows are exact, the rest differ from
    /// the current kernel configuration's (which a topology change re-evaluates) by the strain
    /// since `earlier`'s assembly, about 1e-4 — the size of the Newton iteration's own
    /// linearisation error — and Newton on the real force operator converges to the same
    /// equilibrium.
    pub fn updated(mut earlier: Factorised, sim: &Simulation, stage: &str) -> Result<Factorised, SolverError> {
        let exhausted = earlier.report.factor_age > 0
            && (4 * earlier.most_linear_iterations > 3 * STALE_FACTOR_ITERATIONS
                || earlier.correction_unknowns() as f64 > MAX_CORRECTED_FRACTION * earlier.unknowns as f64);
        // a model without supports finds its free rigid modes as K's null space, which only a
        // K of one kernel configuration has exactly
        let spliced = sim.model.boundary.restrains_rigid_motion();
        let near = if exhausted || !spliced || sim.topology_version() != earlier.topology_version + 1 {
            None
        } else {
            sim.near_last_change(CHANGED_ROWS_REACH)
        };
        let (stiffness, asymmetries, assembly_s) = match &near {
            Some(rows) => {
                let started = Instant::now();
                let mut stiffness = std::mem::take(&mut earlier.stiffness);
                stiffness.splice(&sim.stiffness_rows(rows), rows);
                let asymmetries = stiffness.spliced_asymmetries(&earlier.asymmetries, rows);
                (stiffness, Some(asymmetries), started.elapsed().as_secs_f64())
            }
            None => {
                let (stiffness, assembly_s) = Self::assemble(sim);
                (stiffness, None, assembly_s)
            }
        };
        let numbering = Self::numbering(sim, &stiffness, stage)?;
        let covered = numbering.free_modes.len() == earlier.free_modes.len()
            && numbering.unknown.len() == earlier.factor_unknown.len()
            && numbering
                .unknown
                .iter()
                .zip(&earlier.factor_unknown)
                .all(|(new, old)| (0..2).all(|a| new[a] == usize::MAX || old[a] != usize::MAX));
        if !covered || exhausted {
            // the earlier factor's memory is free before the new one is computed
            drop(earlier);
            return Self::factorise(sim, stage, stiffness, asymmetries, numbering, assembly_s);
        }
        let Factorised {
            factor,
            factor_unknown,
            factor_unknowns,
            most_linear_iterations,
            mut corrections,
            interface_corrections,
            report,
            ..
        } = earlier;
        let asymmetries = asymmetries.unwrap_or_else(|| stiffness.row_asymmetries());
        let mut out =
            Self::with_factor(sim, stiffness, asymmetries, numbering, factor, report.factorization, (assembly_s, 0.0));
        out.factor_unknown = factor_unknown;
        out.factor_unknowns = factor_unknowns;
        out.most_linear_iterations = most_linear_iterations;
        out.report.factor_age = report.factor_age + 1;
        out.report.interface_unknowns = report.interface_unknowns;
        out.interface_corrections = interface_corrections;
        // the spliced rows are the change's; after a full assembly the change is not known and
        // only the earlier corrections stand
        if near.is_some()
            && let Some(patch) = sim.near_last_change(CORRECTION_REACH)
            && let Some(correction) = LocalCorrection::new(&out.stiffness, &out.unknown, &patch)
        {
            corrections.push(Arc::new(correction));
        }
        out.corrections = corrections;
        Ok(out)
    }

    /// K at the current state of `sim` and the time its assembly took (s).
    fn assemble(sim: &Simulation) -> (Stiffness, f64) {
        // faer's parallel kernels split their sums by the parallelism they are given, not by the
        // pool they run on: a fixed degree keeps the results independent of `solver.threads`
        faer::set_global_parallelism(faer::Par::rayon(2));
        let started = Instant::now();
        let stiffness = sim.stiffness();
        (stiffness, started.elapsed().as_secs_f64())
    }

    /// The unknowns of the current topology: solids less the pins of the free rigid modes; a
    /// free body other than a model without supports is singular.
    fn numbering(sim: &Simulation, stiffness: &Stiffness, stage: &str) -> Result<Numbering, SolverError> {
        let p = &sim.model.particles;
        let n = p.len();
        let diagonal = |i: usize| stiffness.block(i, i).map_or(0.0, |b| b[0][0].abs().max(b[1][1].abs()));
        let mut unknown = vec![[usize::MAX; 2]; n];
        let mut free_modes = Vec::new();
        let mut pinned_modes = 0;
        let free_body = !sim.model.boundary.restrains_rigid_motion();
        for (b, body) in bodies(stiffness, &p.phase).iter().enumerate() {
            let scale = body.iter().map(|&i| diagonal(i)).fold(0.0, f64::max);
            let free: Vec<Vec<[f64; 2]>> = rigid_modes(sim, body)
                .into_iter()
                .filter(|mode| norm(&stiffness.apply(mode)) <= FREE_MODE * scale * norm(mode))
                .collect();
            if free.is_empty() {
                continue;
            }
            if b > 0 || !free_body {
                return Err(singular(sim, stage, body, "a body that no support holds (a piece cut off by failures)"));
            }
            pinned_modes = free.len();
            free_modes = free;
        }
        // pins: translations at the particle nearest the centroid, rotation at the farthest one
        let mut pinned = vec![[false; 2]; n];
        if !free_modes.is_empty() {
            let solids: Vec<usize> = (0..n).filter(|&i| p.phase[i] == Phase::Solid).collect();
            let c = [0, 1].map(|a| solids.iter().map(|&i| p.position[i][a]).sum::<f64>() / solids.len() as f64);
            let distance = |i: usize| (p.position[i][0] - c[0]).hypot(p.position[i][1] - c[1]);
            let centre = *solids.iter().min_by(|&&a, &&b| distance(a).total_cmp(&distance(b))).expect("a solid");
            let far = *solids.iter().max_by(|&&a, &&b| distance(a).total_cmp(&distance(b))).expect("a solid");
            for mode in &free_modes {
                if mode[centre] == [1.0, 0.0] {
                    pinned[centre][0] = true;
                } else if mode[centre] == [0.0, 1.0] {
                    pinned[centre][1] = true;
                } else {
                    let r = [p.position[far][0] - p.position[centre][0], p.position[far][1] - p.position[centre][1]];
                    pinned[far][if r[0].abs() >= r[1].abs() { 1 } else { 0 }] = true;
                }
            }
        }
        let mut unknowns = 0;
        for i in (0..n).filter(|&i| p.phase[i] == Phase::Solid) {
            for a in 0..2 {
                if !pinned[i][a] {
                    unknown[i][a] = unknowns;
                    unknowns += 1;
                }
            }
        }
        Ok(Numbering { unknown, unknowns, free_modes, pinned_modes })
    }

    /// The factor of K (or of its compact symmetric part) in `numbering`, and its label; K's
    /// `asymmetry` decides which.
    fn factor(
        sim: &Simulation,
        stage: &str,
        stiffness: &Stiffness,
        asymmetry: f64,
        numbering: &Numbering,
    ) -> Result<(Factor, &'static str), SolverError> {
        let (unknown, unknowns) = (&numbering.unknown, numbering.unknowns);
        // The factor: Cholesky of K where K is symmetric and has no hourglass coupling beyond two
        // kernel radii; else of the symmetric part ½(P + Pᵀ) of the compact stiffness P (K less
        // the neighbours' hourglass stress: less than half the non-zeros and a much smaller
        // factor), with GMRES on K doing the rest; LU of K only where that part is not positive
        // definite.
        let exact = asymmetry <= SYMMETRY_TOLERANCE && sim.model.scene.solver.hourglass <= 0.0;
        // where the compact part is not positive definite and the model has material
        // interfaces (a stiff lining on soft rock), that part shifted, with the interface
        // corrections; elsewhere (the crack block's, Kirsch's) or where not even that, the
        // symmetric energy Hessian (K without the unsymmetric terms) of the full stencil
        let cholesky = |k: &Stiffness, symmetric: bool, single: bool, shift: f64| {
            Self::cholesky(k, &sim.model.particles.reference, unknown, unknowns, symmetric, single, shift)
        };
        let factored = if exact {
            cholesky(stiffness, true, false, 0.0).map(|llt| (llt, "cholesky"))
        } else {
            let compact = sim.preconditioner_stiffness(true);
            cholesky(&compact, false, true, 0.0)
                .map(|llt| (llt, PRECONDITIONED))
                .or_else(|e| match sim.near_interfaces(0) {
                    Some(_) => cholesky(&compact, false, true, INDEFINITE_SHIFT).map(|llt| (llt, SHIFTED)),
                    None => Err(e),
                })
                .or_else(|_| {
                    cholesky(&sim.preconditioner_stiffness(false), true, true, 0.0).map(|llt| (llt, SYMMETRIC_PART))
                })
        };
        Ok(match factored {
            Ok((llt, label)) => (Factor::Cholesky(llt), label),
            Err(e) if exact => {
                let what =
                    format!("K is not positive definite ({e:?}): a mechanism the hourglass control does not hold");
                return Err(singular(sim, stage, &[], &what));
            }
            Err(_) => {
                let (col_ptr, row_idx, values) = Self::columns(stiffness, unknown, |_, _| true, |_, _, _, _, v| v);
                let symbolic = SymbolicSparseColMat::new_checked(unknowns, unknowns, col_ptr, None, row_idx);
                let lu = SparseColMat::new(symbolic, values)
                    .sp_lu()
                    .map_err(|e| singular(sim, stage, &[], &format!("K is singular ({e:?})")))?;
                (Factor::Lu(Box::new(lu)), "lu")
            }
        })
    }

    /// The factorised stiffness of the current topology of `sim` (K with its asymmetry) with
    /// `factor` in its own numbering (the caller changes that for a kept factor); `times`: the
    /// assembly's and the factorisation's (s).
    fn with_factor(
        sim: &Simulation,
        stiffness: Stiffness,
        asymmetries: Asymmetry,
        numbering: Numbering,
        factor: Factor,
        factorization: &'static str,
        (assembly_s, factorization_s): (f64, f64),
    ) -> Factorised {
        let p = &sim.model.particles;
        let Numbering { unknown, unknowns, free_modes, pinned_modes } = numbering;
        let report = DirectReport {
            factorization,
            unknowns,
            non_zeros: stiffness.non_zeros(),
            asymmetry: asymmetries.value(),
            pinned_modes,
            reused_factorization: false,
            factor_age: 0,
            local_corrections: 0,
            correction_unknowns: 0,
            interface_unknowns: 0,
            iterations: 0,
            linear_iterations: 0,
            linear_residual: 0.0,
            largest_increment: None,
            assembly_s,
            factorization_s,
            solve_s: 0.0,
        };
        let mass = (0..p.len()).map(|i| if p.phase[i] == Phase::Solid { p.mass[i] } else { 0.0 }).collect();
        Factorised {
            topology_version: sim.topology_version(),
            stiffness,
            asymmetries,
            factor_unknown: unknown.clone(),
            factor_unknowns: unknowns,
            most_linear_iterations: 0,
            recycled: Recycled::default(),
            corrections: Vec::new(),
            interface_corrections: Vec::new(),
            unknown,
            unknowns,
            free_modes,
            mass,
            factor,
            report,
        }
    }

    /// Factorises this topology's K anew (the kept factor of an earlier one stopped paying off).
    fn refactor(&mut self, sim: &Simulation, stage: &str) -> Result<(), SolverError> {
        let started = Instant::now();
        let numbering = Numbering {
            unknown: self.unknown.clone(),
            unknowns: self.unknowns,
            free_modes: self.free_modes.clone(),
            pinned_modes: self.report.pinned_modes,
        };
        let (factor, factorization) = Self::factor(sim, stage, &self.stiffness, self.report.asymmetry, &numbering)?;
        self.factor = factor;
        self.factor_unknown = numbering.unknown;
        self.factor_unknowns = numbering.unknowns;
        self.report.factorization = factorization;
        self.report.factor_age = 0;
        self.most_linear_iterations = 0;
        self.corrections.clear();
        self.report.factorization_s += started.elapsed().as_secs_f64();
        self.correct_interfaces(sim);
        Ok(())
    }

    /// The block rows of K as the columns of Kᵀ in the unknowns' numbering, the entries kept by
    /// `keep(row, col)` with the values `value(i, a, m, c, K[(i,a),(m,c)])`.
    pub(super) fn columns(
        stiffness: &Stiffness,
        unknown: &[[usize; 2]],
        keep: impl Fn(usize, usize) -> bool,
        value: impl Fn(usize, usize, usize, usize, f64) -> f64,
    ) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let (mut col_ptr, mut row_idx, mut values) = (vec![0usize], Vec::new(), Vec::new());
        for (i, idx) in unknown.iter().enumerate() {
            for (a, &col) in idx.iter().enumerate() {
                if col == usize::MAX {
                    continue;
                }
                for (m, block) in stiffness.row(i) {
                    for c in 0..2 {
                        let row = unknown[m][c];
                        if row != usize::MAX && keep(row, col) {
                            row_idx.push(row);
                            values.push(value(i, a, m, c, block[a][c]));
                        }
                    }
                }
                col_ptr.push(row_idx.len());
            }
        }
        (col_ptr, row_idx, values)
    }

    /// Cholesky factor of the lower triangle of `stiffness` (`symmetric`) or of its symmetric
    /// part on its pattern, its diagonal raised by `shift` of itself, in single precision where
    /// `single` (a preconditioner's), in the nested-dissection order of the particles at
    /// `position` ([`nested_dissection`]).
    fn cholesky(
        stiffness: &Stiffness,
        position: &[[f64; 2]],
        unknown: &[[usize; 2]],
        unknowns: usize,
        symmetric: bool,
        single: bool,
        shift: f64,
    ) -> Result<Cholesky, LltError> {
        let value = |i: usize, a: usize, m: usize, c: usize, v: f64| {
            let v = if symmetric { v } else { 0.5 * (v + stiffness.block(m, i).map_or(0.0, |t| t[c][a])) };
            if i == m && a == c { v * (1.0 + shift) } else { v }
        };
        let (col_ptr, row_idx, values) = Self::columns(stiffness, unknown, |row, col| row >= col, value);
        let mut point = vec![[0.0; 2]; unknowns];
        for (i, idx) in unknown.iter().enumerate() {
            for &k in idx.iter().filter(|&&k| k != usize::MAX) {
                point[k] = position[i];
            }
        }
        let order = nested_dissection(&col_ptr, &row_idx, &point);
        let symbolic = SymbolicSparseColMat::new_checked(unknowns, unknowns, col_ptr, None, row_idx);
        Cholesky::new(SparseColMat::new(symbolic, values).as_ref(), single, Some(&order))
    }

    /// Whether this factorisation belongs to the current topology of `sim`.
    pub fn is_current(&self, sim: &Simulation) -> bool {
        self.topology_version == sim.topology_version()
    }

    /// The increment Δu = K⁻¹ f (pinned components zero, the free rigid part removed; GMRES to
    /// the absolute residual `target` or [`LINEAR_TOLERANCE`] ‖f‖, whichever is looser, at most
    /// [`FORCING`] ‖f‖) and the GMRES iterations; None where a kept factor of an earlier
    /// topology needs more than [`STALE_FACTOR_ITERATIONS`].
    fn increment(&mut self, force: &[[f64; 2]], target: f64) -> Option<(Vec<[f64; 2]>, usize)> {
        let b = self.gather(force);
        let (x, iterations) = if self.symmetric() && self.report.factor_age == 0 {
            (self.precondition(&b), 0)
        } else if self.report.factor_age == 0 {
            let (x, iterations, _) = self.gmres(&b, target, GMRES_MAX_ITERATIONS);
            (x, iterations)
        } else {
            match self.gmres(&b, target, STALE_FACTOR_ITERATIONS) {
                (x, iterations, true) => (x, iterations),
                _ => return None,
            }
        };
        let mut du = self.scatter(&x);
        remove_modes(&mut du, &self.free_modes, &self.mass, false);
        Some((du, iterations))
    }

    /// The linear residual ‖f − K Δu‖/‖f‖ of the increment `du` for the force `force`.
    fn linear_residual(&self, force: &[[f64; 2]], du: &[[f64; 2]]) -> f64 {
        let ku = self.stiffness.apply(du);
        let diff: Vec<[f64; 2]> = force.iter().zip(&ku).map(|(f, k)| [f[0] - k[0], f[1] - k[1]]).collect();
        norm(&diff) / norm(force).max(f64::MIN_POSITIVE)
    }

    /// The unknowns of the kept factor's local corrections in all.
    fn correction_unknowns(&self) -> usize {
        self.corrections.iter().map(|c| c.unknowns()).sum()
    }

    /// Whether the factor is of K itself (else of its symmetric part).
    fn symmetric(&self) -> bool {
        self.report.factorization == "cholesky" || self.report.factorization == "lu"
    }

    /// Per-particle vector → unknowns.
    fn gather(&self, v: &[[f64; 2]]) -> Vec<f64> {
        let mut out = vec![0.0; self.unknowns];
        for (idx, vi) in self.unknown.iter().zip(v) {
            for a in 0..2 {
                if idx[a] != usize::MAX {
                    out[idx[a]] = vi[a];
                }
            }
        }
        out
    }

    /// Unknowns → per-particle vector (zero for pinned components and non-solids).
    fn scatter(&self, x: &[f64]) -> Vec<[f64; 2]> {
        self.unknown.iter().map(|idx| idx.map(|k| if k == usize::MAX { 0.0 } else { x[k] })).collect()
    }

    /// The factor's solve M⁻¹ b, through the factor's numbering of the unknowns (a kept
    /// factor's unknowns that this topology lacks are held at zero), then a kept factor's local
    /// corrections in order.
    fn precondition(&self, b: &[f64]) -> Vec<f64> {
        let mut rhs = Mat::<f64>::zeros(self.factor_unknowns, 1);
        let pairs =
            || self.unknown.iter().zip(&self.factor_unknown).flat_map(|(new, old)| (0..2).map(|a| (new[a], old[a])));
        for (new, old) in pairs().filter(|&(new, _)| new != usize::MAX) {
            rhs[(old, 0)] = b[new];
        }
        match &self.factor {
            Factor::Cholesky(llt) => llt.solve_in_place(rhs.as_mut()),
            Factor::Lu(lu) => lu.solve_transpose_in_place(rhs.as_mut()),
        }
        let mut x = vec![0.0; b.len()];
        for (new, old) in pairs().filter(|&(new, _)| new != usize::MAX) {
            x[new] = rhs[(old, 0)];
        }
        for correction in self.interface_corrections.iter().chain(&self.corrections) {
            correction.apply(&self.stiffness, &self.unknown, b, &mut x);
        }
        x
    }

    /// K x = b by GMRES(30) right-preconditioned with the factor, outside the directions
    /// recycled from the earlier solves on this K ([`recycling::gmres`]), to the residual
    /// max(`target`, [`LINEAR_TOLERANCE`] ‖b‖), at most [`FORCING`] ‖b‖, within
    /// `max_iterations`; K applied as assembled, unsymmetric where traction edges make it so.
    /// Returns x, the iterations and whether it converged.
    fn gmres(&mut self, b: &[f64], target: f64, max_iterations: usize) -> (Vec<f64>, usize, bool) {
        let b_norm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        if b_norm == 0.0 {
            return (vec![0.0; b.len()], 0, true);
        }
        let tolerance = target.max(LINEAR_TOLERANCE * b_norm).min(FORCING * b_norm);
        let mut recycled = std::mem::take(&mut self.recycled);
        let apply = |x: &[f64]| self.gather(&self.stiffness.apply(&self.scatter(x)));
        let out = recycling::gmres(apply, |v| self.precondition(v), &mut recycled, b, tolerance, max_iterations);
        self.recycled = recycled;
        out
    }

    /// The out-of-balance force of `sim` with the free rigid part removed.
    fn balanced_force(&self, sim: &Simulation) -> Vec<[f64; 2]> {
        let p = &sim.model.particles;
        let mut f: Vec<[f64; 2]> =
            (0..p.len()).map(|i| if p.phase[i] == Phase::Solid { sim.force[i] } else { [0.0; 2] }).collect();
        remove_modes(&mut f, &self.free_modes, &self.mass, true);
        f
    }

    /// Newton iterations from the current state until the residual ‖f‖ / `reference` reaches
    /// round-off or stops falling; `report` gets (residual, ‖f‖) after each iteration.
    /// Returns the residual reached and the iterations' report. With `detect_loose`, an
    /// increment that would strain particles that can fail beyond [`LOOSE_STRAIN`] is not
    /// applied: [`SolverError::Loose`] names them.
    pub fn solve(
        &mut self,
        sim: &mut Simulation,
        reference: f64,
        reused: bool,
        stage: &str,
        detect_loose: bool,
        report: &mut dyn FnMut(&Simulation, f64, f64) -> Result<(), SolverError>,
    ) -> Result<(f64, DirectReport), SolverError> {
        let started = Instant::now();
        let mut force = self.balanced_force(sim);
        let mut residual = norm(&force) / reference;
        let (mut iterations, mut linear_iterations, mut stalled) = (0, 0, 0);
        let (mut largest_increment, mut last_increment) = (None, None);
        let target = NEWTON_TARGET_FRACTION * ROUND_OFF_RESIDUAL * reference;
        let (mut anderson, mut accelerate) = (Anderson::default(), false);
        while residual > ROUND_OFF_RESIDUAL && iterations < MAX_ITERATIONS && stalled < 2 {
            let (proposed, gmres) = match self.increment(&force, target) {
                Some(increment) => increment,
                None => {
                    linear_iterations += STALE_FACTOR_ITERATIONS;
                    self.refactor(sim, stage)?;
                    anderson.reset();
                    self.increment(&force, target).expect("K's own factor gives an increment")
                }
            };
            linear_iterations += gmres;
            self.most_linear_iterations = self.most_linear_iterations.max(gmres);
            if proposed.iter().flatten().any(|v| !v.is_finite()) {
                return Err(singular(sim, stage, &[], "the solve gave a non-finite displacement"));
            }
            let du = anderson.step(&proposed, accelerate);
            let largest = du.iter().map(|d| d[0].hypot(d[1])).enumerate().max_by(|a, b| a.1.total_cmp(&b.1));
            if detect_loose {
                let (particles, strain) = loose_particles(sim, &du);
                if particles.len() > MAX_LOOSE_PARTICLES {
                    let moved = largest.expect("a loose particle was moved");
                    return Err(lost_equilibrium(sim, stage, moved, residual));
                }
                if !particles.is_empty() {
                    return Err(SolverError::Loose { stage: stage.to_string(), particles, strain });
                }
            }
            if largest.map(|l| l.1) > largest_increment.map(|l: (usize, f64)| l.1) {
                largest_increment = largest;
            }
            sim.apply_displacement(&du)?;
            iterations += 1;
            let applied = std::mem::replace(&mut force, self.balanced_force(sim));
            last_increment = Some((applied, proposed));
            let next = norm(&force) / reference;
            if next > residual {
                anderson.reset();
            }
            accelerate |= next > SLOW_CONVERGENCE * residual;
            stalled = if next > 0.9 * residual { stalled + 1 } else { 0 };
            residual = next;
            report(sim, residual, norm(&force))?;
        }
        let mut out = self.report.clone();
        out.reused_factorization = reused;
        out.local_corrections = self.corrections.len();
        out.correction_unknowns = self.correction_unknowns();
        out.iterations = iterations;
        out.linear_iterations = linear_iterations;
        // of the last increment only (the report's), not of every one: a product with K each
        out.linear_residual = last_increment.map_or(0.0, |(f, du)| self.linear_residual(&f, &du));
        out.largest_increment = largest_increment;
        out.solve_s = started.elapsed().as_secs_f64();
        if reused {
            out.assembly_s = 0.0;
            out.factorization_s = 0.0;
        }
        Ok((residual, out))
    }
}

/// A loss of equilibrium at stage `stage` whose Newton increment moved `particle` most, by
/// `increment` (m), the Newton iterations at `residual`.
pub fn lost_equilibrium(
    sim: &Simulation,
    stage: &str,
    (particle, increment): (usize, f64),
    residual: f64,
) -> SolverError {
    let p = &sim.model.particles;
    SolverError::LostEquilibrium {
        stage: stage.to_string(),
        failed: p.failure.iter().filter(|f| **f != FailureMode::None).count(),
        particle,
        position: p.position[particle],
        increment,
        spacing: p.volume[particle].sqrt(),
        residual,
    }
}

/// The intact particles that can fail and that the increment `du` moves more than
/// [`LOOSE_STRAIN`] spacings away from the median increment of their solid neighbours, and the
/// largest such strain.
pub fn loose_particles(sim: &Simulation, du: &[[f64; 2]]) -> (Vec<usize>, f64) {
    let p = &sim.model.particles;
    let median = |mut v: Vec<f64>| {
        v.sort_by(f64::total_cmp);
        let n = v.len();
        if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
    };
    let mut loose = Vec::new();
    let mut largest: f64 = 0.0;
    for i in 0..p.len() {
        if p.phase[i] != Phase::Solid || p.strength[i].is_none() || p.failure[i] != FailureMode::None {
            continue;
        }
        let around: Vec<usize> = sim
            .neighbours_of(i)
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| j < p.len() && j != i && p.phase[j] == Phase::Solid)
            .collect();
        if around.is_empty() {
            continue;
        }
        let centre = [0, 1].map(|a| median(around.iter().map(|&j| du[j][a]).collect()));
        let strain = (du[i][0] - centre[0]).hypot(du[i][1] - centre[1]) / p.volume[i].sqrt();
        if strain > LOOSE_STRAIN {
            loose.push(i);
            largest = largest.max(strain);
        }
    }
    (loose, largest)
}

/// The error for a singular K: the stage, what (with the setting that likely caused it, if one
/// is out of range), and the particles involved (a body, or none).
fn singular(sim: &Simulation, stage: &str, body: &[usize], what: &str) -> SolverError {
    let what = match sim.suspect_setting() {
        Some(cause) => format!("{what}; likely cause: {cause}"),
        None => what.to_string(),
    };
    let p = &sim.model.particles;
    let centroid = if body.is_empty() {
        [f64::NAN; 2]
    } else {
        [0, 1].map(|a| body.iter().map(|&i| p.reference[i][a]).sum::<f64>() / body.len() as f64)
    };
    SolverError::Singular {
        stage: stage.to_string(),
        what,
        particles: body.iter().take(20).copied().collect(),
        count: body.len(),
        centroid,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lower triangle of the n × n matrix `entry(i, j)` (dense pattern).
    fn lower(n: usize, entry: impl Fn(usize, usize) -> f64) -> SparseColMat<usize, f64> {
        let (mut col_ptr, mut row_idx, mut values) = (vec![0usize], Vec::new(), Vec::new());
        for j in 0..n {
            for i in j..n {
                row_idx.push(i);
                values.push(entry(i, j));
            }
            col_ptr.push(row_idx.len());
        }
        SparseColMat::new(SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx), values)
    }

    /// A 1-D Laplacian with a spring to ground: symmetric positive definite.
    fn laplacian(i: usize, j: usize) -> f64 {
        if i == j {
            2.01
        } else if i.abs_diff(j) == 1 {
            -1.0
        } else {
            0.0
        }
    }

    fn residual(n: usize, x: &Mat<f64>, b: &[f64]) -> f64 {
        let r: f64 = (0..n)
            .map(|i| (b[i] - (0..n).map(|j| laplacian(i, j) * x[(j, 0)]).sum::<f64>()).powi(2))
            .sum::<f64>()
            .sqrt();
        r / b.iter().map(|v| v * v).sum::<f64>().sqrt()
    }

    #[test]
    fn a_single_precision_factor_solves_to_single_precision_and_a_double_one_to_round_off() {
        let n = 40;
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.1).collect();
        let solve = |single: bool| {
            let factor = Cholesky::new(lower(n, laplacian).as_ref(), single, None).expect("positive definite");
            assert_eq!(matches!(factor.values, FactorValues::Single(_)), single);
            let mut x = Mat::<f64>::from_fn(n, 1, |i, _| b[i]);
            factor.solve_in_place(x.as_mut());
            residual(n, &x, &b)
        };
        let (single, double) = (solve(true), solve(false));
        // the condition number here is about 1.6e3: f32's 6e-8 times it bounds the first
        assert!(single < 1e-4 && single > 1e-12, "single {single:e}");
        assert!(double < 1e-13, "double {double:e}");
    }

    #[test]
    fn a_matrix_singular_in_single_precision_is_factorised_in_double() {
        // [[1, 1 − 1e-9], [1 − 1e-9, 1]] is positive definite; rounded to f32 it is singular
        let close = |i: usize, j: usize| if i == j { 1.0 } else { 1.0 - 1e-9 };
        let factor = Cholesky::new(lower(2, close).as_ref(), true, None).expect("positive definite in f64");
        assert!(matches!(factor.values, FactorValues::Double(_)));
    }
}
