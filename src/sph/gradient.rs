//! The corrected kernel gradient (Bonet & Lok 1999; Randles & Libersky 1996):
//! L_i = [Σ_j V_j ∇W_ij ⊗ (x_j − x_i)]⁻¹ (regularised), and with it the velocity and
//! stage-displacement gradients ∇v_i = Σ_j V_j (v_j − v_i) ⊗ L_i ∇W_ij over solid neighbours.
//! The same neighbour pass gathers the carriers' stress for [`crate::sph::forces::carrier_load`].

use super::boundary::Ghost;
use super::forces::carrier_load::{self, CarrierLoad, CarrierSum};
use super::neighbours::NeighbourList;
use super::particles::{Group, Particles, Phase, PointState};
use super::rows;
use super::stress::Stress;
use super::tensor2::{IDENTITY, Mat2, ZERO, times_transpose};
use crate::config::CrackSpec;

/// Inverse of a 2×2 matrix, regularised: when the smaller singular value is below
/// 1e-2 of the larger (an almost one-sided or collinear neighbourhood) the isotropic
/// normalisation 2/tr(M) I is used instead.
pub fn regularised_inverse(m: Mat2) -> Mat2 {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let frob2 = m[0][0].powi(2) + m[0][1].powi(2) + m[1][0].powi(2) + m[1][1].powi(2);
    // σ_min σ_max = |det|, σ_min² + σ_max² = ‖M‖_F²
    let ratio_ok = det.abs() > 1e-2 * frob2 / (1.0 + 1e-4);
    if ratio_ok && det.is_finite() {
        [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]]
    } else {
        let tr = m[0][0] + m[1][1];
        let s = if tr.abs() > 0.0 { 2.0 / tr } else { 1.0 };
        [[s, 0.0], [0.0, s]]
    }
}

/// The sums over the solid neighbours of one particle from which its correction
/// and corrected gradients follow.
#[derive(Debug, Clone, Copy, Default)]
pub struct GradientSums {
    /// M = Σ_j V_j ∇W_ij ⊗ (x_j − x_i), whose regularised inverse is L_i.
    pub moment: Mat2,
    /// Σ_j V_j (v_j − v_i) ⊗ ∇W_ij (the uncorrected velocity gradient).
    pub velocity: Mat2,
    /// Σ_j V_j (u_j − u_i) ⊗ ∇W_ij (the uncorrected stage-displacement gradient).
    pub displacement: Mat2,
}

impl GradientSums {
    /// Adds solid neighbour j of volume `vol` with kernel gradient `g` = ∇_i W_ij.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn add(
        &mut self,
        vol: f64,
        g: [f64; 2],
        xi: [f64; 2],
        xj: [f64; 2],
        vi: [f64; 2],
        vj: [f64; 2],
        ui: [f64; 2],
        uj: [f64; 2],
    ) {
        for a in 0..2 {
            for b in 0..2 {
                self.moment[a][b] += vol * g[a] * (xj[b] - xi[b]);
                self.velocity[a][b] += vol * (vj[a] - vi[a]) * g[b];
                self.displacement[a][b] += vol * (uj[a] - ui[a]) * g[b];
            }
        }
    }

    /// (∇v, ∇u, L): with the correction ∇v = G_raw Lᵀ, i.e. Σ V_j (v_j − v_i) ⊗ (L ∇W_ij);
    /// without it the raw sums and L = I.
    #[inline]
    pub fn finish(&self, correction: bool) -> (Mat2, Mat2, Mat2) {
        if !correction {
            return (self.velocity, self.displacement, IDENTITY);
        }
        let l = regularised_inverse(self.moment);
        (times_transpose(self.velocity, l), times_transpose(self.displacement, l), l)
    }
}

/// Correction matrix of point j: its own for a particle; for a mirror ghost the
/// source's, reflected (L ↦ R L R flips the off-diagonal for one mirror).
#[inline]
pub fn point_correction(correction: &[Mat2], ghosts: &[Ghost], j: usize) -> Mat2 {
    let n = correction.len();
    if j < n {
        return correction[j];
    }
    let g = &ghosts[j - n];
    match g.source {
        Some(s) => {
            let l = correction[s];
            if g.mirrors.iter().flatten().count() == 1 { [[l[0][0], -l[0][1]], [-l[1][0], l[1][1]]] } else { l }
        }
        None => IDENTITY,
    }
}

/// What the gradient pass reads: the step's configuration and pair data.
pub struct GradientInput<'a> {
    /// The particles (phase, velocity, group).
    pub particles: &'a Particles,
    /// Neighbour lists (CSR) of the particles over particles then ghosts.
    pub neighbours: &'a NeighbourList,
    /// ∇_i W_ij and W_ij of every pair (CSR order).
    pub pair_kernel: &'a [([f64; 2], f64)],
    /// What cuts every pair ([`crate::sph::Simulation`]'s pair cut code): 0 nothing, crack
    /// index + 1, or cracks + 1 + k for the failed particle k it runs through.
    pub pair_crack: &'a [u32],
    /// Positions of the kernel configuration (particles then ghosts).
    pub kernel_points: &'a [[f64; 2]],
    /// Displacement since the stage began (particles then ghosts), accumulated from the
    /// increments, not differenced from positions.
    pub stage_displacement: &'a [[f64; 2]],
    /// Particles then ghosts as their neighbours see them.
    pub point_states: &'a [PointState],
    /// The cracks (their water pressure loads crack-crossing pairs).
    pub cracks: &'a [CrackSpec],
    /// Whether the kernel-gradient correction is on.
    pub correction: bool,
    /// Whether the stage-displacement gradient is needed (hourglass control).
    pub hourglass: bool,
    /// Whether water carriers act with the directional form (paper eq. 11).
    pub directional: bool,
    /// The particles to compute, ascending (`None`: all).
    pub rows: Option<&'a [usize]>,
}

/// Corrected gradients and the own carrier load of one particle.
#[derive(Debug, Clone, Copy)]
pub struct ParticleGradient {
    /// Corrected velocity gradient ∂v_a/∂x_b.
    pub velocity: Mat2,
    /// Corrected stage-displacement gradient (zero without hourglass control).
    pub displacement: Mat2,
    /// The correction matrix L_i.
    pub correction: Mat2,
    /// Kernel-weighted mean stress of the carriers in the support, with their weight.
    pub carrier: CarrierLoad,
}

/// The gradients of the particles of `rows` (of every particle with None), in their order,
/// in one neighbour pass (zero, L = I for non-solids).
pub fn compute(input: &GradientInput) -> Vec<ParticleGradient> {
    let p = input.particles;
    let displacement = |j: usize| input.stage_displacement[j];
    rows::map(p.len(), input.rows, |i| {
        if p.phase[i] != Phase::Solid {
            return ParticleGradient {
                velocity: ZERO,
                displacement: ZERO,
                correction: IDENTITY,
                carrier: CarrierLoad { mean: Stress::ZERO, weight: 0.0 },
            };
        }
        let xi = input.kernel_points[i];
        let vi = p.velocity[i];
        let ui = displacement(i);
        let mut sums = GradientSums::default();
        let mut carried = CarrierSum::default();
        let start = input.neighbours.offsets[i];
        for (k, &j) in input.neighbours.of(i).iter().enumerate() {
            let j = j as usize;
            let (g, w) = input.pair_kernel[start + k];
            if w == 0.0 {
                continue;
            }
            let crack = input.pair_crack[start + k];
            let pj = &input.point_states[j];
            if crack != 0 || !pj.solid {
                let cut_by_particle = (crack as usize).checked_sub(input.cracks.len() + 1);
                let sc = if let Some(k) = cut_by_particle {
                    input.point_states[k].stress
                } else if crack != 0 {
                    Stress::pressure(input.cracks[crack as usize - 1].pressure)
                } else if input.directional && j < p.len() && p.group[j] == Group::Water {
                    carrier_load::directional_water(xi, input.kernel_points[j], &pj.stress)
                } else {
                    pj.stress
                };
                carried.add(sc, w);
                continue;
            }
            let uj = if input.hourglass { displacement(j) } else { [0.0; 2] };
            sums.add(pj.volume, g, xi, input.kernel_points[j], vi, pj.velocity, ui, uj);
        }
        let carrier = carried.mean();
        let (velocity, displacement, correction) = sums.finish(input.correction);
        ParticleGradient { velocity, displacement, correction, carrier }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::{CubicSpline, Kernel};
    use crate::sph::tensor2::apply;

    #[test]
    fn regularised_inverse_inverts_well_conditioned_matrices() {
        let m = [[2.0, 0.5], [0.3, 1.5]];
        let l = regularised_inverse(m);
        let id = [
            [m[0][0] * l[0][0] + m[0][1] * l[1][0], m[0][0] * l[0][1] + m[0][1] * l[1][1]],
            [m[1][0] * l[0][0] + m[1][1] * l[1][0], m[1][0] * l[0][1] + m[1][1] * l[1][1]],
        ];
        assert!((id[0][0] - 1.0).abs() < 1e-12 && id[0][1].abs() < 1e-12 && (id[1][1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn regularised_inverse_falls_back_when_singular() {
        let l = regularised_inverse([[1.0, 1.0], [1.0, 1.0]]);
        assert_eq!(l, [[1.0, 0.0], [0.0, 1.0]]);
    }

    #[test]
    fn corrected_gradient_of_a_linear_field_is_exact_at_a_corner() {
        // a corner particle of a 4×4 lattice: one-sided support, yet ∇v is exact for v = A x
        let (dx, h) = (1.0, 1.3);
        let pts: Vec<[f64; 2]> = (0..16).map(|k| [(k % 4) as f64 * dx, (k / 4) as f64 * dx]).collect();
        let grad = [[0.3, -0.2], [0.1, 0.5]];
        let v: Vec<[f64; 2]> = pts.iter().map(|&x| apply(&grad, x)).collect();
        let mut sums = GradientSums::default();
        for j in 1..16 {
            let r = [pts[0][0] - pts[j][0], pts[0][1] - pts[j][1]];
            sums.add(dx * dx, CubicSpline.gradient(r, h), pts[0], pts[j], v[0], v[j], [0.0; 2], [0.0; 2]);
        }
        let (gv, _, l) = sums.finish(true);
        assert_ne!(l, IDENTITY);
        for a in 0..2 {
            for b in 0..2 {
                assert!((gv[a][b] - grad[a][b]).abs() < 1e-12, "{gv:?}");
            }
        }
        let (raw, _, l) = sums.finish(false);
        assert_eq!((raw, l), (sums.velocity, IDENTITY));
    }
}
