//! The tangent stiffness K = −∂f/∂u of the quasi-static force operator of
//! [`super::forces`] in small-strain kinematics, assembled exactly (not by differences) as a
//! sparse matrix of 2×2 blocks: dynamic relaxation iterates toward K u = f, the direct solve
//! of `crate::protocol::direct` solves it.
//!
//! The force is affine in the displacement u of the solids once the EOS is linearised: the
//! corrected gradient ∇u_i = Σ_j V_j (u_j − u_i) ⊗ L_i ∇W_ij (mirror ghosts move with their
//! source, reflected), the stress σ_i = σ_i⁰ + D_i : sym ∇u_i (plane strain, tangent bulk
//! stiffness of the Mie–Grüneisen EOS at the current density), the internal force and the
//! hourglass control through the same pair sums as the force pass, the carrier load, which
//! moves with the tangential stress that traction ghosts copy from their source, and the
//! own-stress balance of the deficiency where no carrier is in reach. The
//! chain is assembled per particle in sparse rows (gradient → stress and hourglass → force),
//! each row in a fixed order, so K does not depend on the thread count.

use rayon::prelude::*;

use super::boundary::{Ghost, GhostKind};
use super::forces::hourglass::pair_coefficient;
use super::gradient::point_correction;
use super::interface::InterfaceStrain;
use super::neighbours::NeighbourList;
use super::particles::{Phase, PointState};
use super::rows;
use super::tensor2::{Mat2, apply};

/// A 2×2 block: `block[a][c]` couples force component a of the row particle with
/// displacement component c of the column particle.
pub type Block = [[f64; 2]; 2];

/// The stiffness matrix in block-row form: one row per particle (empty for non-solids),
/// columns sorted.
#[derive(Debug, Clone, PartialEq)]
pub struct Stiffness {
    /// Start of each particle's row in `columns` and `blocks` (length particles + 1).
    pub offsets: Vec<usize>,
    /// Column particle of each block.
    pub columns: Vec<u32>,
    /// The blocks K_im = −∂f_i/∂u_m.
    pub blocks: Vec<Block>,
}

impl Default for Stiffness {
    /// The K of no particles.
    fn default() -> Self {
        Stiffness { offsets: vec![0], columns: Vec::new(), blocks: Vec::new() }
    }
}

/// The asymmetry of K row by row: each row's largest |K_im − K_miᵀ| and largest |K_im|.
#[derive(Debug, Clone, PartialEq)]
pub struct Asymmetry(Vec<[f64; 2]>);

impl Asymmetry {
    /// max |K_im − K_miᵀ| over max |K_im| (zero for an empty K).
    pub fn value(&self) -> f64 {
        let (worst, largest) = self.0.iter().fold((0.0f64, 0.0f64), |(w, l), r| (w.max(r[0]), l.max(r[1])));
        if largest > 0.0 { worst / largest } else { 0.0 }
    }
}

impl Stiffness {
    /// Number of particle rows.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// Whether there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The blocks of row i with their column particles.
    pub fn row(&self, i: usize) -> impl Iterator<Item = (usize, &Block)> {
        let range = self.offsets[i]..self.offsets[i + 1];
        self.columns[range.clone()].iter().map(|&m| m as usize).zip(&self.blocks[range])
    }

    /// Scalar non-zeros (4 per block).
    pub fn non_zeros(&self) -> usize {
        4 * self.blocks.len()
    }

    /// K u for displacements u of every particle.
    pub fn apply(&self, u: &[[f64; 2]]) -> Vec<[f64; 2]> {
        (0..self.len())
            .into_par_iter()
            .map(|i| {
                let mut f = [0.0; 2];
                for (m, b) in self.row(i) {
                    for (a, fa) in f.iter_mut().enumerate() {
                        *fa += b[a][0] * u[m][0] + b[a][1] * u[m][1];
                    }
                }
                f
            })
            .collect()
    }

    /// max |K_im − K_miᵀ| over max |K_im|: the asymmetry of the operator.
    pub fn asymmetry(&self) -> f64 {
        self.row_asymmetries().value()
    }

    /// [`Stiffness::asymmetry`] row by row.
    pub fn row_asymmetries(&self) -> Asymmetry {
        Asymmetry((0..self.len()).into_par_iter().map(|i| self.row_asymmetry(i)).collect())
    }

    /// The row asymmetries of this K, which has the rows flagged in `rows` of its own and the
    /// others of the K whose row asymmetries are `earlier` ([`Stiffness::splice`]): computed
    /// again where a row or a column is flagged, kept elsewhere — the same numbers as
    /// [`Stiffness::row_asymmetries`] at the cost of the flagged rows' neighbourhood.
    pub fn spliced_asymmetries(&self, earlier: &Asymmetry, rows: &[bool]) -> Asymmetry {
        Asymmetry(
            (0..self.len())
                .into_par_iter()
                .map(|i| {
                    let columns = &self.columns[self.offsets[i]..self.offsets[i + 1]];
                    if rows[i] || columns.iter().any(|&m| rows[m as usize]) {
                        self.row_asymmetry(i)
                    } else {
                        earlier.0[i]
                    }
                })
                .collect(),
        )
    }

    /// Row i's largest |K_im − K_miᵀ| and largest |K_im| (entry by entry).
    fn row_asymmetry(&self, i: usize) -> [f64; 2] {
        let (mut worst, mut largest) = (0.0f64, 0.0f64);
        for (m, b) in self.row(i) {
            let t = self.block(m, i);
            for a in 0..2 {
                for c in 0..2 {
                    worst = worst.max((b[a][c] - t.map_or(0.0, |t| t[c][a])).abs());
                    largest = largest.max(b[a][c].abs());
                }
            }
        }
        [worst, largest]
    }

    /// This K with the rows flagged in `rows` taken from `replaced` (the rows of a patch,
    /// [`crate::sph::Simulation::stiffness_rows`]).
    pub fn with_rows(&self, replaced: &Stiffness, rows: &[bool]) -> Stiffness {
        let mut spliced = self.clone();
        spliced.splice(replaced, rows);
        spliced
    }

    /// Takes the rows flagged in `rows` from `replaced`, in place: the kept rows move within
    /// the arrays, those moving left in ascending order and those moving right in descending
    /// order (neither overwrites a row not yet moved), then the new rows are written — no second
    /// copy of K, whose fresh pages cost more than the copy itself.
    pub fn splice(&mut self, replaced: &Stiffness, rows: &[bool]) {
        let n = self.len();
        let length = |k: &Stiffness, i: usize| k.offsets[i + 1] - k.offsets[i];
        let mut offsets = Vec::with_capacity(n + 1);
        offsets.push(0);
        for i in 0..n {
            offsets.push(offsets[i] + if rows[i] { length(replaced, i) } else { length(self, i) });
        }
        let total = offsets[n].max(self.columns.len());
        self.columns.resize(total, 0);
        self.blocks.resize(total, [[0.0; 2]; 2]);
        let mut shift = |i: usize| {
            let range = self.offsets[i]..self.offsets[i + 1];
            self.columns.copy_within(range.clone(), offsets[i]);
            self.blocks.copy_within(range, offsets[i]);
        };
        let kept = |i: &usize| !rows[*i];
        (0..n).filter(kept).filter(|&i| offsets[i] < self.offsets[i]).for_each(&mut shift);
        (0..n).rev().filter(kept).filter(|&i| offsets[i] > self.offsets[i]).for_each(&mut shift);
        for i in (0..n).filter(|&i| rows[i]) {
            let range = replaced.offsets[i]..replaced.offsets[i + 1];
            self.columns[offsets[i]..offsets[i + 1]].copy_from_slice(&replaced.columns[range.clone()]);
            self.blocks[offsets[i]..offsets[i + 1]].copy_from_slice(&replaced.blocks[range]);
        }
        self.columns.truncate(offsets[n]);
        self.blocks.truncate(offsets[n]);
        self.offsets = offsets;
    }

    /// Block (i, m), if stored.
    pub fn block(&self, i: usize, m: usize) -> Option<&Block> {
        let range = self.offsets[i]..self.offsets[i + 1];
        let cols = &self.columns[range.clone()];
        cols.binary_search(&(m as u32)).ok().map(|k| &self.blocks[range.start + k])
    }
}

/// What the assembly reads: the state of the force pass at the start of a solve.
pub struct StiffnessInput<'a> {
    /// Phase of each particle.
    pub phase: &'a [Phase],
    /// Shear modulus G of each particle (Pa).
    pub shear_modulus: &'a [f64],
    /// Tangent bulk stiffness of each particle: dp/dε_v of the EOS at its density (Pa).
    pub bulk_tangent: &'a [f64],
    /// The ghosts (points n.. of the neighbour lists).
    pub ghosts: &'a [Ghost],
    /// Neighbour lists of the particles over particles then ghosts.
    pub neighbours: &'a NeighbourList,
    /// ∇_i W_ij and W_ij of every pair (CSR order).
    pub pair_kernel: &'a [([f64; 2], f64)],
    /// Crack index + 1 crossed by every pair, 0 for none.
    pub pair_crack: &'a [u32],
    /// Positions of the kernel configuration (particles then ghosts).
    pub kernel_points: &'a [[f64; 2]],
    /// Particles then ghosts as their neighbours see them (solid flag, volume).
    pub point_states: &'a [PointState],
    /// Correction matrix L_i of each particle.
    pub correction: &'a [Mat2],
    /// The own-side strain map of each interface particle (empty: none).
    pub interface_strain: &'a [Option<InterfaceStrain>],
    /// Hourglass control α (off when ≤ 0).
    pub hourglass: f64,
    /// Leave out the neighbours' hourglass stress (V_i V_j H_j L_j ∇W_ij), the only term that
    /// reaches three kernel radii: a matrix of two-radius stencil, less than half the
    /// non-zeros of K, for preconditioning.
    pub compact: bool,
    /// Include the three terms that make K unsymmetric: the carrier load's dependence on the
    /// traction ghosts' source stress, the own-stress balance of the deficiency of particles
    /// without carriers (zero on a regular lattice, the integration-constraint correction of
    /// fitted layers), and the own-side strain of interface particles
    /// ([`crate::sph::interface`]). Without them, and without `compact`, K is the Hessian of
    /// the elastic and hourglass energy: symmetric, positive semi-definite.
    pub unsymmetric: bool,
    /// Assemble only these rows (the others empty), computing the intermediate rows only
    /// where they reach: the rows of a patch (`crate::protocol::energy`). None: all rows.
    pub rows: Option<&'a [bool]>,
}

/// A sparse row: (column particle, coefficient) sorted by column.
type Row<T> = Vec<(u32, T)>;

/// The carrier-load sensitivity of one particle: (source particle, weight, stress component
/// 0 = xx or 1 = yy) of the traction ghosts whose stress its mean carrier stress follows.
type LoadRow = Vec<(u32, f64, usize)>;

/// A sparse accumulator over particle columns (one per worker thread).
struct Accumulator<T> {
    slot: Vec<u32>,
    entries: Vec<(u32, T)>,
}

impl<T: Copy + Default> Accumulator<T> {
    fn new(n: usize) -> Self {
        Accumulator { slot: vec![u32::MAX; n], entries: Vec::new() }
    }

    fn at(&mut self, m: usize) -> &mut T {
        if self.slot[m] == u32::MAX {
            self.slot[m] = self.entries.len() as u32;
            self.entries.push((m as u32, T::default()));
        }
        &mut self.entries[self.slot[m] as usize].1
    }

    fn take(&mut self) -> Row<T> {
        for &(m, _) in &self.entries {
            self.slot[m as usize] = u32::MAX;
        }
        let mut row = std::mem::take(&mut self.entries);
        row.sort_unstable_by_key(|e| e.0);
        row
    }
}

/// A solid pair (i, j) as the force row of i reads it.
struct ForcePair {
    /// V_i V_j.
    volumes: f64,
    /// L_i ∇W_ij and L_j ∇W_ij.
    corrected: [[f64; 2]; 2],
    /// The particle whose stress and hourglass values point j carries (a ghost's source).
    source: usize,
    /// The sign of that shear stress at j.
    shear: f64,
    /// The sign of each hourglass stress component at j (a ghost's mirror images).
    map: [[f64; 2]; 2],
}

impl ForcePair {
    /// Adds V_i V_j L_i ∇W to `own_sum` and V_i V_j (L_i + L_j) ∇W to `deficiency`; returns
    /// V_i V_j L_j ∇W, the weight of j's stress in the force on i.
    fn add_sums(&self, own_sum: &mut [f64; 2], deficiency: &mut [f64; 2]) -> [f64; 2] {
        let ([a, b], vv) = (self.corrected, self.volumes);
        for k in 0..2 {
            own_sum[k] += vv * a[k];
            deficiency[k] += vv * (a[k] + b[k]);
        }
        [vv * b[0], vv * b[1]]
    }
}

/// Where a solid neighbour point's displacement comes from: its particle and the sign of
/// each component for the velocity (stress) and the position (hourglass) of the point.
fn point_source(ghosts: &[Ghost], n: usize, j: usize) -> (usize, [f64; 2], [f64; 2]) {
    if j < n {
        return (j, [1.0; 2], [1.0; 2]);
    }
    let g = &ghosts[j - n];
    let mut reflect = [1.0; 2];
    for (axis, _) in g.mirrors.iter().flatten() {
        reflect[*axis] = -reflect[*axis];
    }
    (g.source.expect("a solid ghost mirrors a particle"), g.velocity_sign, reflect)
}

impl StiffnessInput<'_> {
    fn particles(&self) -> usize {
        self.phase.len()
    }

    /// The particles within one and within two neighbour rings of the wanted rows (ghosts
    /// standing for their sources), ascending: what the intermediate rows reach. A force row
    /// reads the stress, hourglass and own-carrier rows of its neighbours (one ring); a stress
    /// or hourglass row reads the gradient rows of its neighbours, and a second-row carrier
    /// load the stresses of its neighbours' traction-ghost sources (two rings). None: all.
    fn rings(&self) -> Option<[Vec<usize>; 2]> {
        let n = self.particles();
        let mut reached = self.rows?.to_vec();
        let mut frontier = rows::listed(&reached);
        let mut ring = || {
            let mut next = Vec::new();
            for &i in &frontier {
                for &j in self.neighbours.of(i) {
                    let j = j as usize;
                    let j = if j < n { j } else { self.ghosts[j - n].source.unwrap_or(usize::MAX) };
                    if j < n && !reached[j] {
                        reached[j] = true;
                        next.push(j);
                    }
                }
            }
            frontier = next;
            rows::listed(&reached)
        };
        Some([ring(), ring()])
    }

    fn solid(&self, i: usize) -> bool {
        self.phase[i] == Phase::Solid
    }

    /// The solid pairs of i that the gradient and the force pass use: (pair index, point j).
    fn solid_pairs(&self, i: usize) -> impl Iterator<Item = (usize, usize)> + '_ {
        let start = self.neighbours.offsets[i];
        self.neighbours.of(i).iter().enumerate().filter_map(move |(k, &j)| {
            let (j, pair) = (j as usize, start + k);
            let usable = self.pair_kernel[pair].1 != 0.0 && self.pair_crack[pair] == 0 && self.point_states[j].solid;
            usable.then_some((pair, j))
        })
    }

    /// ∇u_i as Σ_m c_m[a][b] u_m[a] for the velocity (stress) and position (hourglass) images.
    fn gradient_rows(&self, i: usize, acc: &mut Accumulator<(Block, Block)>) -> (Row<Block>, Row<Block>) {
        let li = self.correction[i];
        for (pair, j) in self.solid_pairs(i) {
            let a = apply(&li, self.pair_kernel[pair].0);
            let vol = self.point_states[j].volume;
            let (m, sv, sx) = point_source(self.ghosts, self.particles(), j);
            let (cv, cx) = acc.at(m);
            for r in 0..2 {
                for b in 0..2 {
                    cv[r][b] += vol * sv[r] * a[b];
                    cx[r][b] += vol * sx[r] * a[b];
                }
            }
            let (cv, cx) = acc.at(i);
            for r in 0..2 {
                for b in 0..2 {
                    cv[r][b] -= vol * a[b];
                    cx[r][b] -= vol * a[b];
                }
            }
        }
        let both = acc.take();
        (both.iter().map(|&(m, (v, _))| (m, v)).collect(), both.into_iter().map(|(m, (_, x))| (m, x)).collect())
    }

    /// δσ_i = D_i : sym ∇u_i as (xx, yy, xy) rows, `stress[s][c]` the coefficient of u_m[c].
    fn stress_row(&self, i: usize, gradient: &Row<Block>) -> Row<[[f64; 2]; 3]> {
        let (g, k) = (self.shear_modulus[i], self.bulk_tangent[i]);
        let (normal, lateral) = (k + 4.0 / 3.0 * g, k - 2.0 / 3.0 * g);
        if let Some(Some(map)) = self.interface_strain.get(i).filter(|_| self.unsymmetric) {
            // δσ_i = D_i : sym P_i(∇u_i): the gradient of u_m[c] alone is row c of c_m
            return gradient
                .iter()
                .map(|&(m, c)| {
                    let mut s = [[0.0; 2]; 3];
                    for comp in 0..2 {
                        let mut alone = [[0.0; 2]; 2];
                        alone[comp] = c[comp];
                        let e = map.own_gradient(alone);
                        s[0][comp] = normal * e[0][0] + lateral * e[1][1];
                        s[1][comp] = lateral * e[0][0] + normal * e[1][1];
                        s[2][comp] = g * (e[0][1] + e[1][0]);
                    }
                    (m, s)
                })
                .collect();
        }
        gradient
            .iter()
            .map(|&(m, c)| {
                (
                    m,
                    [
                        [normal * c[0][0], lateral * c[1][1]],
                        [lateral * c[0][0], normal * c[1][1]],
                        [g * c[0][1], g * c[1][0]],
                    ],
                )
            })
            .collect()
    }

    /// The solid pairs of i as its force row reads them.
    fn force_pairs(&self, i: usize) -> impl Iterator<Item = ForcePair> + '_ {
        let (n, li, vol_i) = (self.particles(), self.correction[i], self.point_states[i].volume);
        self.solid_pairs(i).map(move |(pair, j)| {
            let g = self.pair_kernel[pair].0;
            let lj = point_correction(self.correction, self.ghosts, j);
            let (source, velocity_sign, reflect) = point_source(self.ghosts, n, j);
            let map = if j < n { [[1.0; 2]; 2] } else { [0, 1].map(|a| [0, 1].map(|b| velocity_sign[a] * reflect[b])) };
            ForcePair {
                volumes: vol_i * self.point_states[j].volume,
                corrected: [apply(&li, g), apply(&lj, g)],
                source,
                shear: if j < n { 1.0 } else { self.ghosts[j - n].shear_sign },
                map,
            }
        })
    }

    /// The pairs of i that the hourglass control couples (solid particles, not cut, inside the
    /// support): (j, r = x_j − x_i in the kernel configuration, the pair coefficient c_ij).
    fn hourglass_pairs(&self, i: usize) -> impl Iterator<Item = (usize, [f64; 2], f64)> + '_ {
        let n = self.particles();
        let vol_i = self.point_states[i].volume;
        let start = self.neighbours.offsets[i];
        self.neighbours.of(i).iter().enumerate().filter_map(move |(k, &j)| {
            let (j, pair) = (j as usize, start + k);
            let w = self.pair_kernel[pair].1;
            if j >= n || w == 0.0 || self.pair_crack[pair] != 0 || !self.solid(j) {
                return None;
            }
            let kp = self.kernel_points;
            let r = [kp[j][0] - kp[i][0], kp[j][1] - kp[i][1]];
            let sm = self.shear_modulus;
            Some((j, r, pair_coefficient(sm[i], sm[j], vol_i, self.point_states[j].volume, w, r)))
        })
    }

    /// Hourglass direct force and stress of i as rows: `direct[a]` and `stress[a][b]` are the
    /// coefficients of u_m[a] (the mismatch e_ij[a] involves only component a).
    fn hourglass_rows(
        &self,
        i: usize,
        position_gradient: &[Row<Block>],
        acc: &mut Accumulator<([f64; 2], Block)>,
    ) -> (Row<[f64; 2]>, Row<Block>) {
        let alpha = self.hourglass;
        let scale = -alpha / (2.0 * self.point_states[i].volume);
        for (j, r, c) in self.hourglass_pairs(i) {
            // e_ij[a] = u_j[a] − u_i[a] − ½ Σ_b (∇u_i + ∇u_j)[a][b] r_b
            let mut add = |m: usize, e: [f64; 2]| {
                let (direct, stress) = acc.at(m);
                for a in 0..2 {
                    direct[a] += alpha * c * e[a];
                    for b in 0..2 {
                        stress[a][b] += scale * c * e[a] * r[b];
                    }
                }
            };
            add(j, [1.0, 1.0]);
            add(i, [-1.0, -1.0]);
            for &(m, g) in position_gradient[i].iter().chain(&position_gradient[j]) {
                let e = [-0.5 * (g[0][0] * r[0] + g[0][1] * r[1]), -0.5 * (g[1][0] * r[0] + g[1][1] * r[1])];
                add(m as usize, e);
            }
        }
        let both = acc.take();
        (both.iter().map(|&(m, (d, _))| (m, d)).collect(), both.into_iter().map(|(m, (_, s))| (m, s)).collect())
    }

    /// The traction ghosts among i's carriers whose stress follows a solid source:
    /// (source, weight over the total carrier weight, component 0 = xx or 1 = yy), and the
    /// total carrier weight.
    fn own_carrier_row(&self, i: usize) -> (LoadRow, f64) {
        let n = self.particles();
        let mut row = Vec::new();
        let mut weight = 0.0;
        let start = self.neighbours.offsets[i];
        for (k, &j) in self.neighbours.of(i).iter().enumerate() {
            let (j, pair) = (j as usize, start + k);
            let w = self.pair_kernel[pair].1;
            let crack = self.pair_crack[pair];
            if w == 0.0 || (crack == 0 && self.point_states[j].solid) {
                continue;
            }
            weight += w;
            if crack != 0 || j < n {
                continue;
            }
            let g = &self.ghosts[j - n];
            if let (GhostKind::Traction { normal_x, .. }, Some(s)) = (g.kind, g.source)
                && self.solid(s)
            {
                row.push((s as u32, w, if normal_x { 1 } else { 0 }));
            }
        }
        row.iter_mut().for_each(|e| e.1 /= weight);
        (row, weight)
    }

    /// The carrier-load sensitivity of every wanted row ([`LoadRow`]) and whether a carrier
    /// is within two rows (else the own stress balances): a particle with carriers follows
    /// its own traction ghosts, one without takes its carrier-loaded neighbours' mean (the
    /// force pass's second row). `one_ring` and `wanted` as [`StiffnessInput::rings`] gives
    /// them (None: all).
    fn load_rows(&self, one_ring: Option<&[usize]>, wanted: Option<&[usize]>) -> Vec<(LoadRow, bool)> {
        let n = self.particles();
        let own = rows::map(n, one_ring, |i| if self.solid(i) { self.own_carrier_row(i) } else { Default::default() });
        let own: Vec<(LoadRow, f64)> = rows::spread(n, one_ring, own, Default::default());
        let load: Vec<(LoadRow, bool)> = rows::map(n, wanted, |i| {
            if !self.solid(i) || own[i].1 > 0.0 {
                return (own[i].0.clone(), true);
            }
            let start = self.neighbours.offsets[i];
            let (mut row, mut total) = (Vec::new(), 0.0);
            for (k, &j) in self.neighbours.of(i).iter().enumerate() {
                let j = j as usize;
                if j >= n || own[j].1 <= 0.0 || !self.solid(j) {
                    continue;
                }
                // as the force pass's second row: a neighbour outside the support (W = 0)
                // adds no load, so the row has entries only where the total weight is positive
                let w = self.pair_kernel[start + k].1;
                if w == 0.0 {
                    continue;
                }
                total += w;
                row.extend(own[j].0.iter().map(|&(s, o, comp)| (s, w * o, comp)));
            }
            row.iter_mut().for_each(|e| e.1 /= total);
            (row, total > 0.0)
        });
        // a row not computed has no carrier load of its own: its own stress balances
        rows::spread(n, wanted, load, (Vec::new(), true))
    }
}

/// Assembles K = −∂f/∂u at the current state (see the module docs).
pub fn assemble(input: &StiffnessInput) -> Stiffness {
    let n = input.particles();
    // each pass over the rows that the wanted ones read it at (None: all)
    let rings = input.rings();
    let (one_ring, two_rings) = match &rings {
        Some([one, two]) => (Some(one.as_slice()), Some(two.as_slice())),
        None => (None, None),
    };
    let wanted = input.rows.map(rows::listed);
    let wanted = wanted.as_deref();
    let (velocity_gradient, position_gradient): (Vec<Row<Block>>, Vec<Row<Block>>) = rows::map_init(
        n,
        two_rings,
        || Accumulator::new(n),
        |acc, i| if input.solid(i) { input.gradient_rows(i, acc) } else { (Vec::new(), Vec::new()) },
    )
    .into_iter()
    .unzip();
    let velocity_gradient = rows::spread(n, two_rings, velocity_gradient, Vec::new());
    let position_gradient = rows::spread(n, two_rings, position_gradient, Vec::new());
    let stress: Vec<Row<[[f64; 2]; 3]>> =
        rows::map(
            n,
            two_rings,
            |i| if input.solid(i) { input.stress_row(i, &velocity_gradient[i]) } else { Vec::new() },
        );
    let stress = rows::spread(n, two_rings, stress, Vec::new());
    let hourglass: Vec<(Row<[f64; 2]>, Row<Block>)> = if input.hourglass > 0.0 {
        let terms = rows::map_init(
            n,
            one_ring,
            || Accumulator::new(n),
            |acc, i| if input.solid(i) { input.hourglass_rows(i, &position_gradient, acc) } else { Default::default() },
        );
        rows::spread(n, one_ring, terms, Default::default())
    } else {
        vec![Default::default(); n]
    };
    let load = input.load_rows(one_ring, wanted);
    let blocks_by_row: Vec<Row<Block>> = rows::map_init(
        n,
        wanted,
        || Accumulator::<Block>::new(n),
        |acc, i| {
            if !input.solid(i) {
                return Vec::new();
            }
            // ∂f_i/∂u_m, negated at the end
            let add_stress = |acc: &mut Accumulator<Block>, row: &Row<[[f64; 2]; 3]>, v: [f64; 2], shear: f64| {
                for &(m, s) in row {
                    let d = acc.at(m as usize);
                    for c in 0..2 {
                        d[0][c] += s[0][c] * v[0] + shear * s[2][c] * v[1];
                        d[1][c] += shear * s[2][c] * v[0] + s[1][c] * v[1];
                    }
                }
            };
            let add_hourglass = |acc: &mut Accumulator<Block>, row: &Row<Block>, v: [f64; 2], map: [[f64; 2]; 2]| {
                for &(m, h) in row {
                    let d = acc.at(m as usize);
                    for a in 0..2 {
                        d[a][a] += map[a][0] * h[a][0] * v[0] + map[a][1] * h[a][1] * v[1];
                    }
                }
            };
            let (mut own_sum, mut deficiency) = ([0.0; 2], [0.0; 2]);
            for pair in input.force_pairs(i) {
                let vb = pair.add_sums(&mut own_sum, &mut deficiency);
                add_stress(acc, &stress[pair.source], vb, pair.shear);
                if input.hourglass > 0.0 && !input.compact {
                    add_hourglass(acc, &hourglass[pair.source].1, vb, pair.map);
                }
            }
            add_stress(acc, &stress[i], own_sum, 1.0);
            if input.hourglass > 0.0 {
                add_hourglass(acc, &hourglass[i].1, own_sum, [[1.0; 2]; 2]);
                for &(m, d) in &hourglass[i].0 {
                    let block = acc.at(m as usize);
                    block[0][0] += d[0];
                    block[1][1] += d[1];
                }
            }
            let (load_row, carried) = &load[i];
            if !carried && input.unsymmetric {
                // no carrier within two rows: f_i −= σ_i · d_i
                add_stress(acc, &stress[i], [-deficiency[0], -deficiency[1]], 1.0);
            }
            // carrier load f_i −= σ̃_i · d_i, σ̃_i moving with the traction ghosts' sources
            for &(s, weight, comp) in load_row.iter().filter(|_| input.unsymmetric) {
                let direction = if comp == 0 { [deficiency[0], 0.0] } else { [0.0, deficiency[1]] };
                for &(m, st) in &stress[s as usize] {
                    let d = acc.at(m as usize);
                    for c in 0..2 {
                        d[0][c] -= weight * st[comp][c] * direction[0];
                        d[1][c] -= weight * st[comp][c] * direction[1];
                    }
                }
            }
            let mut row = acc.take();
            for (_, b) in row.iter_mut() {
                *b = b.map(|r| r.map(|v| -v));
            }
            row
        },
    );
    let mut offsets = Vec::with_capacity(n + 1);
    offsets.push(0);
    let (mut columns, mut blocks) = (Vec::new(), Vec::new());
    for row in rows::spread(n, wanted, blocks_by_row, Vec::new()) {
        for (m, b) in row {
            columns.push(m);
            blocks.push(b);
        }
        offsets.push(columns.len());
    }
    Stiffness { offsets, columns, blocks }
}

/// What products by K on some rows read besides u, made once for a patch's few products
/// ([`product`]): the wanted rows, the particles within one and two neighbour rings of them
/// (whose stress, hourglass and gradient values the rows read), a numbering of the two
/// rings, and the rows' carrier loads.
pub struct ProductPlan {
    wanted: Vec<usize>,
    one_ring: Vec<usize>,
    two_rings: Vec<usize>,
    /// Position of each particle in `two_rings` (`u32::MAX` where absent).
    local: Vec<u32>,
    /// The carrier loads of the wanted rows ([`StiffnessInput::load_rows`]), in their order.
    load: Vec<(LoadRow, bool)>,
}

impl ProductPlan {
    /// The plan of `input`'s rows (all where `input.rows` is None). Reads the topology only
    /// (neighbours, ghosts, kernel weights), not the moduli.
    pub fn new(input: &StiffnessInput) -> ProductPlan {
        let n = input.particles();
        let [one_ring, two_rings] = input.rings().unwrap_or_else(|| [(0..n).collect(), (0..n).collect()]);
        let wanted = input.rows.map_or_else(|| (0..n).collect(), rows::listed);
        let mut local = vec![u32::MAX; n];
        for (k, &i) in two_rings.iter().enumerate() {
            local[i] = k as u32;
        }
        let all = input.load_rows(Some(&one_ring), Some(&wanted));
        let load = wanted.iter().map(|&i| all[i].clone()).collect();
        ProductPlan { wanted, one_ring, two_rings, local, load }
    }

    /// The particles whose bulk tangent the products read.
    pub fn reads_moduli_of(&self) -> &[usize] {
        &self.two_rings
    }
}

/// K u without assembling K: the chain of [`assemble`] (gradient → stress and hourglass →
/// force) applied to u particle by particle, on the wanted rows of `plan` (the others zero),
/// the intermediate values only where those read them. The same product as the assembled
/// K's [`Stiffness::apply`] but for the order of the sums (round-off), at the cost of two
/// passes over the pairs of the rows' two rings instead of the rows' blocks.
pub fn product(input: &StiffnessInput, plan: &ProductPlan, u: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let n = input.particles();
    let ghosts = input.ghosts;
    let at = |i: usize| plan.local[i] as usize;
    // ∇u_i of the velocity (stress) and position (hourglass) images of the neighbours
    let gradients: Vec<(Mat2, Mat2)> = plan
        .two_rings
        .par_iter()
        .map(|&i| {
            let (mut velocity, mut position) = ([[0.0; 2]; 2], [[0.0; 2]; 2]);
            if !input.solid(i) {
                return (velocity, position);
            }
            let li = input.correction[i];
            for (pair, j) in input.solid_pairs(i) {
                let a = apply(&li, input.pair_kernel[pair].0);
                let vol = input.point_states[j].volume;
                let (m, sv, sx) = point_source(ghosts, n, j);
                for r in 0..2 {
                    for b in 0..2 {
                        velocity[r][b] += vol * a[b] * (sv[r] * u[m][r] - u[i][r]);
                        position[r][b] += vol * a[b] * (sx[r] * u[m][r] - u[i][r]);
                    }
                }
            }
            (velocity, position)
        })
        .collect();
    // δσ_i = D_i : sym ∇u_i as (xx, yy, xy)
    let stress: Vec<[f64; 3]> = plan
        .two_rings
        .par_iter()
        .zip(&gradients)
        .map(|(&i, gradient)| {
            if !input.solid(i) {
                return [0.0; 3];
            }
            let (g, k) = (input.shear_modulus[i], input.bulk_tangent[i]);
            let (normal, lateral) = (k + 4.0 / 3.0 * g, k - 2.0 / 3.0 * g);
            let mut e = gradient.0;
            if let Some(Some(map)) = input.interface_strain.get(i).filter(|_| input.unsymmetric) {
                e = map.own_gradient(e);
            }
            [normal * e[0][0] + lateral * e[1][1], lateral * e[0][0] + normal * e[1][1], g * (e[0][1] + e[1][0])]
        })
        .collect();
    // the hourglass direct force Σ c e_ij and stress −α/(2V_i) Σ c e_ij ⊗ r of each particle
    // of the first ring (numbered as the two rings, zero on the second)
    let mut hourglass: Vec<([f64; 2], Mat2)> = vec![Default::default(); plan.two_rings.len()];
    if input.hourglass > 0.0 {
        let terms: Vec<([f64; 2], Mat2)> = plan
            .one_ring
            .par_iter()
            .map(|&i| {
                let (mut direct, mut moment) = ([0.0; 2], [[0.0; 2]; 2]);
                if !input.solid(i) {
                    return (direct, moment);
                }
                let alpha = input.hourglass;
                let scale = -alpha / (2.0 * input.point_states[i].volume);
                for (j, r, c) in input.hourglass_pairs(i) {
                    let (gi, gj) = (gradients[at(i)].1, gradients[at(j)].1);
                    for a in 0..2 {
                        let mean = 0.5 * ((gi[a][0] + gj[a][0]) * r[0] + (gi[a][1] + gj[a][1]) * r[1]);
                        let e = u[j][a] - u[i][a] - mean;
                        direct[a] += alpha * c * e;
                        for b in 0..2 {
                            moment[a][b] += scale * c * e * r[b];
                        }
                    }
                }
                (direct, moment)
            })
            .collect();
        for (&i, term) in plan.one_ring.iter().zip(terms) {
            hourglass[at(i)] = term;
        }
    }
    let traction =
        |s: &[f64; 3], v: [f64; 2], shear: f64| [s[0] * v[0] + shear * s[2] * v[1], shear * s[2] * v[0] + s[1] * v[1]];
    let force: Vec<[f64; 2]> = plan
        .wanted
        .par_iter()
        .zip(&plan.load)
        .map(|(&i, (load_row, carried))| {
            let mut f = [0.0; 2];
            if !input.solid(i) {
                return f;
            }
            let mut add = |v: [f64; 2]| {
                f[0] += v[0];
                f[1] += v[1];
            };
            let (mut own_sum, mut deficiency) = ([0.0; 2], [0.0; 2]);
            for pair in input.force_pairs(i) {
                let vb = pair.add_sums(&mut own_sum, &mut deficiency);
                add(traction(&stress[at(pair.source)], vb, pair.shear));
                if input.hourglass > 0.0 && !input.compact {
                    let (h, map) = (hourglass[at(pair.source)].1, pair.map);
                    add([0, 1].map(|a| map[a][0] * h[a][0] * vb[0] + map[a][1] * h[a][1] * vb[1]));
                }
            }
            add(traction(&stress[at(i)], own_sum, 1.0));
            if input.hourglass > 0.0 {
                let (d, h) = hourglass[at(i)];
                add([0, 1].map(|a| h[a][0] * own_sum[0] + h[a][1] * own_sum[1] + d[a]));
            }
            if !carried && input.unsymmetric {
                add(traction(&stress[at(i)], [-deficiency[0], -deficiency[1]], 1.0));
            }
            for &(s, weight, comp) in load_row.iter().filter(|_| input.unsymmetric) {
                let direction = if comp == 0 { [deficiency[0], 0.0] } else { [0.0, deficiency[1]] };
                let st = stress[at(s as usize)][comp];
                add([-weight * st * direction[0], -weight * st * direction[1]]);
            }
            [-f[0], -f[1]]
        })
        .collect();
    let mut out = vec![[0.0; 2]; n];
    for (&i, f) in plan.wanted.iter().zip(force) {
        out[i] = f;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A K of n rows, row i holding `length(i)` blocks whose entries tell their row, column
    /// and `tag`.
    fn made(n: usize, length: impl Fn(usize) -> usize, tag: f64) -> Stiffness {
        let (mut offsets, mut columns, mut blocks) = (vec![0], Vec::new(), Vec::new());
        for i in 0..n {
            for k in 0..length(i) {
                columns.push(((i + k) % n) as u32);
                blocks.push([[i as f64, k as f64], [tag, -tag]]);
            }
            offsets.push(columns.len());
        }
        Stiffness { offsets, columns, blocks }
    }

    #[test]
    fn a_splice_in_place_is_the_rows_copied_into_a_new_k() {
        let n = 40;
        let old = made(n, |i| 3 + i % 5, 1.0);
        // the replacement rows shorter, longer, both, at the ends, none and all: (length of
        // the replacement row, replaced or not) by row
        type Case = (fn(usize) -> usize, fn(usize) -> bool);
        let cases: [Case; 6] = [
            (|i| 1 + i % 2, |i| i % 7 == 3),
            (|i| 9 + i % 3, |i| i % 6 == 1),
            (|i| if i < 20 { 12 } else { 0 }, |i| i % 4 == 0),
            (|_| 8, |i| i == 0 || i == 39),
            (|_| 2, |_| false),
            (|i| i % 9, |_| true),
        ];
        for (k, (length, flag)) in cases.iter().enumerate() {
            let replaced = made(n, *length, 2.0);
            let rows: Vec<bool> = (0..n).map(*flag).collect();
            let mut spliced = old.clone();
            spliced.splice(&replaced, &rows);
            for (i, &new) in rows.iter().enumerate() {
                let from = if new { &replaced } else { &old };
                assert_eq!(spliced.row(i).collect::<Vec<_>>(), from.row(i).collect::<Vec<_>>(), "case {k}, row {i}");
            }
            assert_eq!(spliced.columns.len(), spliced.offsets[n], "case {k}");
            assert_eq!(spliced.blocks.len(), spliced.offsets[n], "case {k}");
        }
    }
}
