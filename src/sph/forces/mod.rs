//! Out-of-balance forces and accelerations of the solids, one file per term, summed in one
//! neighbour pass per step by [`compute`]:
//!
//! - [`internal`]: f_i = Σ_{j∈S_i} V_i V_j (σ_i L_i + σ_j L_j) ∇W_ij over solid neighbours S_i;
//! - [`carrier_load`]: f_i −= σ̃_i · Σ_{j∈S_i} V_i V_j (L_i + L_j) ∇W_ij from the carriers' mean stress
//!   (σ_i itself where no carrier is within two rows: the integration-constraint correction);
//! - [`hourglass`]: the exact gradient of the hourglass energy (direct force and hourglass stress);
//! - [`viscosity`] and [`artificial_stress`]: accelerations of the Monaghan viscosity and the
//!   Gray–Monaghan–Swift artificial stress;
//! - the carried force of [`crate::sph::Simulation::change_topology`], added per particle;
//! - [`rigid_modes`]: removal of the net force and moment, applied after the pass.

pub mod artificial_stress;
pub mod carrier_load;
pub mod hourglass;
pub mod internal;
pub mod rigid_modes;
pub mod viscosity;

use rayon::prelude::*;

use super::boundary::Ghost;
use super::gradient::point_correction;
use super::neighbours::NeighbourList;
use super::particles::{Particles, Phase, PointState};
use super::rows;
use super::stress::Stress;
use super::tensor2::{Mat2, ZERO, apply};
use hourglass::HourglassInput;
use viscosity::Viscosity;

/// What the force pass reads: the step's state, pair data and term parameters.
pub struct ForceInput<'a> {
    /// The particles (phase, stress, velocity, density, moduli, mass).
    pub particles: &'a Particles,
    /// The ghosts (points n.. of the neighbour lists).
    pub ghosts: &'a [Ghost],
    /// Neighbour lists of the particles over particles then ghosts.
    pub neighbours: &'a NeighbourList,
    /// ∇_i W_ij and W_ij of every pair (CSR order).
    pub pair_kernel: &'a [([f64; 2], f64)],
    /// Crack index + 1 crossed by every pair, 0 for none.
    pub pair_crack: &'a [u32],
    /// Current positions (particles then ghosts).
    pub points: &'a [[f64; 2]],
    /// Displacement since the stage began (particles then ghosts), accumulated from the
    /// increments, not differenced from positions.
    pub stage_displacement: &'a [[f64; 2]],
    /// Positions of the kernel configuration.
    pub kernel_points: &'a [[f64; 2]],
    /// Particles then ghosts as their neighbours see them.
    pub point_states: &'a [PointState],
    /// Correction matrix L_i of each particle.
    pub correction: &'a [Mat2],
    /// Corrected stage-displacement gradient of each particle.
    pub displacement_gradient: &'a [Mat2],
    /// Carrier load σ̃_i of each particle (`None`: no carrier within two rows).
    pub load: &'a [Option<Stress>],
    /// Carried force of each particle (N/m).
    pub carried_force: &'a [[f64; 2]],
    /// The artificial viscosity.
    pub viscosity: Viscosity,
    /// Artificial-stress ε (off when ≤ 0).
    pub artificial_stress: f64,
    /// Kernel value at the lattice spacing, W(Δx), for the artificial stress.
    pub w_dx: f64,
    /// Hourglass control α (off when ≤ 0).
    pub hourglass: f64,
    /// The particles whose force to compute and the particles within one neighbour of them,
    /// ascending (`None`: all).
    pub rows: Option<(&'a [usize], &'a [usize])>,
}

/// Force (N/m) and acceleration of each particle whose force `rows` asks for (of every
/// particle with None), in their order (zero for non-solids), before the removal of rigid
/// modes.
pub fn compute(input: &ForceInput) -> Vec<([f64; 2], [f64; 2])> {
    let p = input.particles;
    let eps_as = input.artificial_stress;
    let visc = input.viscosity;
    let artificial: Vec<Stress> = if eps_as > 0.0 {
        (0..p.len())
            .into_par_iter()
            .map(|i| artificial_stress::particle_stress(&p.stress[i], p.density[i], eps_as))
            .collect()
    } else {
        Vec::new()
    };
    let hourglass = hourglass::particle_terms(&HourglassInput {
        alpha: input.hourglass,
        phase: &p.phase,
        shear_modulus: &p.shear_modulus,
        neighbours: input.neighbours,
        pair_kernel: input.pair_kernel,
        pair_crack: input.pair_crack,
        stage_displacement: input.stage_displacement,
        kernel_points: input.kernel_points,
        displacement_gradient: input.displacement_gradient,
        point_states: input.point_states,
        rows: input.rows.map(|(_, around)| around),
    });
    let n = p.len();
    rows::map(n, input.rows.map(|(inner, _)| inner), |i| {
        if p.phase[i] != Phase::Solid {
            return ([0.0; 2], [0.0; 2]);
        }
        let (mut direct, hi) = if hourglass.is_empty() { ([0.0; 2], ZERO) } else { hourglass[i] };
        let xi = input.points[i];
        let vi = p.velocity[i];
        let si = p.stress[i];
        let li = input.correction[i];
        let vol_i = input.point_states[i].volume;
        let ci = ((p.bulk_modulus[i] + 4.0 / 3.0 * p.shear_modulus[i]) / p.density[i]).sqrt();
        let mut f = [0.0; 2];
        let mut deficiency = [0.0; 2];
        let mut acc = [0.0; 2];
        let start = input.neighbours.offsets[i];
        for (k, &j) in input.neighbours.of(i).iter().enumerate() {
            let j = j as usize;
            let (g, w) = input.pair_kernel[start + k];
            let pj = &input.point_states[j];
            if w == 0.0 || input.pair_crack[start + k] != 0 || !pj.solid {
                continue;
            }
            let xj = input.points[j];
            let r = [xi[0] - xj[0], xi[1] - xj[1]];
            let lj = point_correction(input.correction, input.ghosts, j);
            let (a, b) = (apply(&li, g), apply(&lj, g));
            let vv = vol_i * pj.volume;
            let fi = internal::pair_force(vv, &si, a, &pj.stress, b);
            f[0] += fi[0];
            f[1] += fi[1];
            if !hourglass.is_empty() {
                let hj = hourglass::point_stress(&hourglass, input.ghosts, j);
                let fh = hourglass::pair_force(vv, &hi, a, &hj, b);
                direct[0] += fh[0];
                direct[1] += fh[1];
            }
            let d = carrier_load::pair_deficiency(vv, a, b);
            deficiency[0] += d[0];
            deficiency[1] += d[1];
            let m_j = pj.density * pj.volume;
            if visc.is_on()
                && let Some(q) = visc.pair_acceleration(vi, pj.velocity, r, ci, p.density[i], pj.density, m_j, g)
            {
                acc[0] -= q[0];
                acc[1] -= q[1];
            }
            if eps_as > 0.0 && j < n {
                let q = artificial_stress::pair_acceleration(m_j, w, input.w_dx, &artificial[i], &artificial[j], g);
                acc[0] += q[0];
                acc[1] += q[1];
            }
        }
        let t = carrier_load::load_traction(&carrier_load::balancing_stress(&input.load[i], &si), deficiency);
        let carried = input.carried_force[i];
        f[0] += direct[0] + carried[0] - t[0];
        f[1] += direct[1] + carried[1] - t[1];
        let m_i = p.mass[i];
        (f, [f[0] / m_i + acc[0], f[1] / m_i + acc[1]])
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use crate::sph::gradient::GradientSums;
    use crate::sph::kernel::{CubicSpline, Kernel};
    use crate::sph::neighbours::{NeighbourList, brute_force};
    use crate::sph::particles::PointState;
    use crate::sph::stress::Stress;
    use crate::sph::tensor2::Mat2;

    /// A regular lattice (Δx = 1 m, h = 1.3 m, cubic spline) for the per-term tests.
    pub struct Lattice {
        /// Lattice indices (ix, iy) of each point.
        pub cells: Vec<(usize, usize)>,
        /// Positions.
        pub points: Vec<[f64; 2]>,
        /// Whether each point is a solid (else a stress carrier).
        pub solid: Vec<bool>,
        /// Neighbour lists within the kernel support.
        pub neighbours: NeighbourList,
        /// ∇_i W_ij and W_ij of every pair.
        pub pair_kernel: Vec<([f64; 2], f64)>,
        /// Particle volume Δx².
        pub volume: f64,
        nx: usize,
        ny: usize,
    }

    impl Lattice {
        /// An nx × ny lattice with solids where `solid(ix, iy)`.
        pub fn new(nx: usize, ny: usize, solid: impl Fn(usize, usize) -> bool) -> Self {
            let h = 1.3;
            let cells: Vec<(usize, usize)> = (0..nx * ny).map(|k| (k % nx, k / nx)).collect();
            let points: Vec<[f64; 2]> = cells.iter().map(|&(ix, iy)| [ix as f64, iy as f64]).collect();
            let neighbours = brute_force(&points, points.len(), CubicSpline.support() * h);
            let mut pair_kernel = Vec::new();
            for i in 0..points.len() {
                for &j in neighbours.of(i) {
                    let xj = points[j as usize];
                    let r = [points[i][0] - xj[0], points[i][1] - xj[1]];
                    pair_kernel.push((CubicSpline.gradient(r, h), CubicSpline.value(r[0].hypot(r[1]), h)));
                }
            }
            let solid = cells.iter().map(|&(ix, iy)| solid(ix, iy)).collect();
            Lattice { cells, points, solid, neighbours, pair_kernel, volume: 1.0, nx, ny }
        }

        /// Number of points.
        pub fn len(&self) -> usize {
            self.points.len()
        }

        /// Whether point i is at least `margin` cells from every edge of the lattice.
        pub fn interior(&self, i: usize, margin: usize) -> bool {
            let (ix, iy) = self.cells[i];
            ix >= margin && iy >= margin && ix + margin < self.nx && iy + margin < self.ny
        }

        /// (j, ∇_i W_ij, W_ij) over the neighbours of i.
        pub fn pairs(&self, i: usize) -> impl Iterator<Item = (usize, [f64; 2], f64)> + '_ {
            let start = self.neighbours.offsets[i];
            self.neighbours.of(i).iter().enumerate().map(move |(k, &j)| {
                let (g, w) = self.pair_kernel[start + k];
                (j as usize, g, w)
            })
        }

        /// Correction matrices L_i over the solid neighbours of each solid.
        pub fn corrections(&self) -> Vec<Mat2> {
            (0..self.len())
                .map(|i| {
                    let mut sums = GradientSums::default();
                    for (j, g, _) in self.pairs(i).filter(|&(j, _, _)| self.solid[j]) {
                        let z = [0.0; 2];
                        sums.add(self.volume, g, self.points[i], self.points[j], z, z, z, z);
                    }
                    sums.finish(true).2
                })
                .collect()
        }

        /// Resting point states of unit density.
        pub fn point_states(&self) -> Vec<PointState> {
            self.solid
                .iter()
                .map(|&solid| PointState {
                    solid,
                    velocity: [0.0; 2],
                    stress: Stress::ZERO,
                    volume: self.volume,
                    density: 1.0,
                })
                .collect()
        }
    }
}
