//! The local correction of a kept factor: after a topology change (failures) the factor of an
//! earlier K still preconditions GMRES on the new K (`solver.factor_reuse`), but the change
//! has made K differ from it most in the rows the change spliced. One multiplicative Schwarz
//! step per change (Smith, Bjørstad & Gropp, *Domain Decomposition*, 1996) solves the new
//! K exactly on a patch of particles around the change after the kept factor's global solve:
//! z ← M⁻¹ b, then z_P ← z_P + K_PP⁻¹ (b − K z)_P for each change's patch P in order, oldest
//! first, with K_PP the current K's rows and columns of the patch's solids (sparse LU, `faer`).
//! The preconditioner stays a fixed linear map, as right-preconditioned GMRES and its recycled
//! directions need; the residual it leaves is zero on the last patch's rows.

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Lu;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};

use super::direct::{CORRECTION_REACH, Factorised};
use crate::sph::Simulation;
use crate::sph::stiffness::Stiffness;

/// The unknowns of one sector of the interface band ([`interface_corrections`]): the sparse
/// LU of K's block there takes milliseconds, where one LU of the whole band (10 500 unknowns
/// on the rock V model of `tests/direct.rs`) took 7.4 s.
pub const SECTOR_UNKNOWNS: usize = 700;

/// The LU of K's block on one patch of particles, in the unknowns of the topology it was
/// computed for.
#[derive(Debug)]
pub struct LocalCorrection {
    /// (particle, component) of each of the patch's unknowns, particles ascending.
    local: Vec<(usize, usize)>,
    /// The LU of K_PPᵀ (its columns are K's rows), solved transposed.
    lu: Lu<usize, f64>,
}

impl LocalCorrection {
    /// The correction on the solids flagged in `patch`, with `unknown` the unknown of each
    /// (particle, component) (`usize::MAX` for none); None where the patch holds no unknown or
    /// K_PP is singular.
    pub fn new(stiffness: &Stiffness, unknown: &[[usize; 2]], patch: &[bool]) -> Option<LocalCorrection> {
        let mut local_index = vec![[usize::MAX; 2]; unknown.len()];
        let mut local = Vec::new();
        for i in (0..unknown.len()).filter(|&i| patch[i]) {
            for a in (0..2).filter(|&a| unknown[i][a] != usize::MAX) {
                local_index[i][a] = local.len();
                local.push((i, a));
            }
        }
        if local.is_empty() {
            return None;
        }
        let (col_ptr, row_idx, values) = Factorised::columns(stiffness, &local_index, |_, _| true, |_, _, _, _, v| v);
        let symbolic = SymbolicSparseColMat::new_checked(local.len(), local.len(), col_ptr, None, row_idx);
        let lu = SparseColMat::new(symbolic, values).sp_lu().ok()?;
        Some(LocalCorrection { local, lu })
    }

    /// The patch's unknowns.
    pub fn unknowns(&self) -> usize {
        self.local.len()
    }

    /// z ← z + K_PP⁻¹ (b − K z)_P, in the numbering `unknown` of the current topology: a patch
    /// particle that has failed since has no unknowns and takes no part.
    pub fn apply(&self, stiffness: &Stiffness, unknown: &[[usize; 2]], b: &[f64], z: &mut [f64]) {
        let mut residual = Mat::<f64>::zeros(self.local.len(), 1);
        for (k, &(i, a)) in self.local.iter().enumerate() {
            let row = unknown[i][a];
            if row == usize::MAX {
                continue;
            }
            let mut kz = 0.0;
            for (m, block) in stiffness.row(i) {
                for (c, &value) in block[a].iter().enumerate() {
                    if unknown[m][c] != usize::MAX {
                        kz += value * z[unknown[m][c]];
                    }
                }
            }
            residual[(k, 0)] = b[row] - kz;
        }
        self.lu.solve_transpose_in_place(residual.as_mut());
        for (k, &(i, a)) in self.local.iter().enumerate() {
            if unknown[i][a] != usize::MAX {
                z[unknown[i][a]] += residual[(k, 0)];
            }
        }
    }
}

/// The corrections of a factor of K's shifted compact symmetric part
/// ([`crate::protocol::direct::SHIFTED`]) on the material interfaces of the fitted layers:
/// there K has its largest unsymmetric terms (the own-side strain of a stiff lining on a soft
/// rock), which no symmetric factor holds. The band of solids within [`CORRECTION_REACH`]
/// neighbours of an interface, cut into angular sectors about its centroid of about
/// [`SECTOR_UNKNOWNS`] unknowns each, every sector with one neighbour hop of the next for
/// overlap: K solved exactly on each, one multiplicative Schwarz step after another
/// ([`LocalCorrection::apply`]); none where the model has no interface.
pub fn interface_corrections(sim: &Simulation, stiffness: &Stiffness, unknown: &[[usize; 2]]) -> Vec<LocalCorrection> {
    let Some(band) = sim.near_interfaces(CORRECTION_REACH) else {
        return Vec::new();
    };
    let x = &sim.model.particles.reference;
    let members: Vec<usize> = (0..band.len()).filter(|&i| band[i]).collect();
    let centre = [0, 1].map(|a| members.iter().map(|&i| x[i][a]).sum::<f64>() / members.len() as f64);
    let unknowns: usize = members.iter().map(|&i| unknown[i].iter().filter(|&&k| k != usize::MAX).count()).sum();
    let sectors = unknowns.div_ceil(SECTOR_UNKNOWNS).max(1);
    let sector = |i: usize| {
        let turn = ((x[i][1] - centre[1]).atan2(x[i][0] - centre[0]) / std::f64::consts::TAU).rem_euclid(1.0);
        ((turn * sectors as f64) as usize).min(sectors - 1)
    };
    (0..sectors)
        .filter_map(|k| {
            let core = (0..band.len()).map(|i| band[i] && sector(i) == k).collect();
            let patch: Vec<bool> =
                sim.neighbourhood(core, 1).iter().zip(&band).map(|(&near, &on)| near && on).collect();
            LocalCorrection::new(stiffness, unknown, &patch)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::recycling::{Recycled, gmres};

    /// The (−1, 4.1, −1) five-point stiffness of an n × n grid of particles, one unknown
    /// component each (the other pinned), with the links of `cut` particles to their right
    /// neighbours removed and those links' stiffness `defect` kept on one side only — an
    /// unsymmetric change in a few rows, as failures make.
    fn grid(n: usize, cut: &[usize], defect: f64) -> Stiffness {
        let (mut offsets, mut columns, mut blocks) = (vec![0], Vec::new(), Vec::new());
        let block = |v: f64| [[v, 0.0], [0.0, 0.0]];
        for i in 0..n * n {
            let (x, y) = (i % n, i / n);
            let mut row = vec![(i, 4.1)];
            let linked = |from: usize, to: usize| !(cut.contains(&from) && to == from + 1);
            if x > 0 && linked(i - 1, i) {
                row.push((i - 1, -1.0));
            }
            if x + 1 < n {
                row.push((i + 1, if linked(i, i + 1) { -1.0 } else { -defect }));
            }
            if y > 0 {
                row.push((i - n, -1.0));
            }
            if y + 1 < n {
                row.push((i + n, -1.0));
            }
            row.sort_by_key(|e| e.0);
            for (m, v) in row {
                columns.push(m as u32);
                blocks.push(block(v));
            }
            offsets.push(columns.len());
        }
        Stiffness { offsets, columns, blocks }
    }

    #[test]
    fn the_correction_solves_its_patch_and_saves_gmres_iterations_on_a_changed_k() {
        let n = 24;
        let unknown: Vec<[usize; 2]> = (0..n * n).map(|i| [i, usize::MAX]).collect();
        let kept = grid(n, &[], 0.0);
        let cut: Vec<usize> = (8..14).map(|y| y * n + 11).collect();
        let changed = grid(n, &cut, 0.3);
        // the kept factor: the old K solved exactly
        let whole = vec![true; n * n];
        let old = LocalCorrection::new(&kept, &unknown, &whole).expect("the old K is regular");
        let solve_old = |b: &[f64]| {
            let mut z = vec![0.0; b.len()];
            old.apply(&kept, &unknown, b, &mut z);
            z
        };
        // the patch: the cut particles and two rings around them
        let patch: Vec<bool> = (0..n * n)
            .map(|i| cut.iter().any(|&c| (i % n).abs_diff(c % n) <= 3 && (i / n).abs_diff(c / n) <= 2))
            .collect();
        let correction = LocalCorrection::new(&changed, &unknown, &patch).expect("the patch is regular");
        let corrected = |b: &[f64]| {
            let mut z = solve_old(b);
            correction.apply(&changed, &unknown, b, &mut z);
            z
        };
        let b: Vec<f64> = (0..n * n).map(|i| ((i * 37 % 101) as f64 / 101.0) - 0.5).collect();
        let z = corrected(&b);
        let kz = changed.apply(&z.iter().map(|&v| [v, 0.0]).collect::<Vec<_>>());
        let on_patch = (0..n * n).filter(|&i| patch[i]).map(|i| (b[i] - kz[i][0]).abs()).fold(0.0, f64::max);
        assert!(on_patch < 1e-12, "the residual on the patch's rows is {on_patch:e}, not zero");
        let apply =
            |x: &[f64]| changed.apply(&x.iter().map(|&v| [v, 0.0]).collect::<Vec<_>>()).iter().map(|f| f[0]).collect();
        let norm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let (_, plain, plain_converged) = gmres(apply, solve_old, &mut Recycled::default(), &b, 1e-10 * norm, 200);
        let (_, with, with_converged) = gmres(apply, corrected, &mut Recycled::default(), &b, 1e-10 * norm, 200);
        assert!(plain_converged && with_converged);
        assert!(with < plain, "GMRES took {with} iterations with the correction, {plain} without");
    }
}
