//! Hourglass control: the energy Π = (α/4) Σ_i Σ_j μ_ij V_i V_j W_ij |e_ij|² / r_ij² over solid
//! particle pairs (after Ganzenmüller 2015, "An hourglass control algorithm for Lagrangian SPH"),
//! with e_ij = u_j − u_i − ½(∇u_i + ∇u_j)(x_j − x_i) the part of the stage displacement u that
//! the corrected gradients do not explain and μ_ij the harmonic mean shear modulus.
//!
//! Π vanishes for every linear field (the patch test is unchanged) and is positive for the
//! odd–even modes that the collocated corrected gradient cannot see. Its exact gradient is,
//! per particle, the direct force α Σ_j μ_ij c_ij e_ij and the "hourglass stress"
//! H_i = −α/(2 V_i) Σ_j μ_ij c_ij e_ij ⊗ r_ji, which acts through ∇u_i like the stress does
//! through ∇v_i (the force V_i V_j (H_i a + H_j b) per pair), so the stiffness stays symmetric.

use crate::sph::boundary::Ghost;
use crate::sph::neighbours::NeighbourList;
use crate::sph::particles::{Phase, PointState};
use crate::sph::rows;
use crate::sph::tensor2::{Mat2, ZERO, apply};

/// Direct force and hourglass stress H of one particle.
pub type HourglassTerms = ([f64; 2], Mat2);

/// e_ij = u_j − u_i − ½(∇u_i + ∇u_j) r for r = x_j − x_i in the kernel configuration.
#[inline]
pub fn mismatch(grad_i: &Mat2, grad_j: &Mat2, r: [f64; 2], ui: [f64; 2], uj: [f64; 2]) -> [f64; 2] {
    let (gi, gj) = (grad_i, grad_j);
    let mean = [
        [0.5 * (gi[0][0] + gj[0][0]), 0.5 * (gi[0][1] + gj[0][1])],
        [0.5 * (gi[1][0] + gj[1][0]), 0.5 * (gi[1][1] + gj[1][1])],
    ];
    let linear = apply(&mean, r);
    [uj[0] - ui[0] - linear[0], uj[1] - ui[1] - linear[1]]
}

/// c_ij = μ_ij V_i V_j W_ij / r², μ_ij = 2 G_i G_j / (G_i + G_j).
#[inline]
pub fn pair_coefficient(gm_i: f64, gm_j: f64, vol_i: f64, vol_j: f64, w: f64, r: [f64; 2]) -> f64 {
    let mu = 2.0 * gm_i * gm_j / (gm_i + gm_j);
    mu * vol_i * vol_j * w / (r[0] * r[0] + r[1] * r[1])
}

/// The sums Σ_j c_ij e_ij and Σ_j c_ij e_ij ⊗ r of one particle.
#[derive(Debug, Clone, Copy, Default)]
pub struct HourglassSums {
    /// Σ_j c_ij e_ij.
    pub direct: [f64; 2],
    /// Σ_j c_ij e_ij ⊗ r_ji.
    pub moment: Mat2,
}

impl HourglassSums {
    /// Adds a pair of coefficient c, mismatch e and separation r = x_j − x_i.
    #[inline]
    pub fn add(&mut self, c: f64, e: [f64; 2], r: [f64; 2]) {
        for (a, &ea) in e.iter().enumerate() {
            self.direct[a] += c * ea;
            for (b, &rb) in r.iter().enumerate() {
                self.moment[a][b] += c * ea * rb;
            }
        }
    }

    /// Direct force α Σ c e and hourglass stress −α/(2 V_i) Σ c e ⊗ r.
    #[inline]
    pub fn finish(&self, alpha: f64, vol_i: f64) -> HourglassTerms {
        let (direct, moment) = (self.direct, self.moment);
        let s = -alpha / (2.0 * vol_i);
        (
            [alpha * direct[0], alpha * direct[1]],
            [[s * moment[0][0], s * moment[0][1]], [s * moment[1][0], s * moment[1][1]]],
        )
    }
}

/// The pair's share V_i V_j (H_i a + H_j b) of the force on i, a = L_i ∇W_ij, b = L_j ∇W_ij.
#[inline]
pub fn pair_force(vv: f64, hi: &Mat2, a: [f64; 2], hj: &Mat2, b: [f64; 2]) -> [f64; 2] {
    let (ha, hb) = (apply(hi, a), apply(hj, b));
    [vv * (ha[0] + hb[0]), vv * (ha[1] + hb[1])]
}

/// Hourglass stress of point j: its own for a particle; a mirror ghost's field is
/// S u(R x) (S the velocity signs, R the mirrors), so H ↦ S H R; zero for other ghosts.
#[inline]
pub fn point_stress(terms: &[HourglassTerms], ghosts: &[Ghost], j: usize) -> Mat2 {
    let n = terms.len();
    if j < n {
        return terms[j].1;
    }
    let g = &ghosts[j - n];
    let Some(source) = g.source else { return ZERO };
    let mut reflect = [1.0, 1.0];
    for (axis, _) in g.mirrors.iter().flatten() {
        reflect[*axis] = -reflect[*axis];
    }
    let h = terms[source].1;
    let sv = g.velocity_sign;
    [
        [sv[0] * h[0][0] * reflect[0], sv[0] * h[0][1] * reflect[1]],
        [sv[1] * h[1][0] * reflect[0], sv[1] * h[1][1] * reflect[1]],
    ]
}

/// What the hourglass pass reads.
pub struct HourglassInput<'a> {
    /// The control's α (off when ≤ 0).
    pub alpha: f64,
    /// Phase of each particle.
    pub phase: &'a [Phase],
    /// Shear modulus of each particle (Pa).
    pub shear_modulus: &'a [f64],
    /// Neighbour lists of the particles.
    pub neighbours: &'a NeighbourList,
    /// ∇_i W_ij and W_ij of every pair (CSR order).
    pub pair_kernel: &'a [([f64; 2], f64)],
    /// Crack index + 1 crossed by every pair, 0 for none.
    pub pair_crack: &'a [u32],
    /// Displacement since the stage began (particles then ghosts), accumulated from the
    /// increments, not differenced from positions.
    pub stage_displacement: &'a [[f64; 2]],
    /// Positions of the kernel configuration.
    pub kernel_points: &'a [[f64; 2]],
    /// Corrected stage-displacement gradient of each particle.
    pub displacement_gradient: &'a [Mat2],
    /// Particles then ghosts as their neighbours see them (volumes).
    pub point_states: &'a [PointState],
    /// The particles to compute, ascending (`None`: all); the others get zero terms.
    pub rows: Option<&'a [usize]>,
}

/// Direct force and hourglass stress of every particle over its solid particle
/// neighbours (zero for non-solids and the particles outside `rows`); empty when the control
/// is off.
pub fn particle_terms(input: &HourglassInput) -> Vec<HourglassTerms> {
    let alpha = input.alpha;
    if alpha <= 0.0 {
        return Vec::new();
    }
    let (phase, nl) = (input.phase, input.neighbours);
    let n = phase.len();
    let (u, kp, grad) = (input.stage_displacement, input.kernel_points, input.displacement_gradient);
    let terms = rows::map(n, input.rows, |i| {
        if phase[i] != Phase::Solid {
            return ([0.0; 2], ZERO);
        }
        let ui = u[i];
        let vol_i = input.point_states[i].volume;
        let mut sums = HourglassSums::default();
        let start = nl.offsets[i];
        for (k, &j) in nl.of(i).iter().enumerate() {
            let j = j as usize;
            let w = input.pair_kernel[start + k].1;
            if j >= n || w == 0.0 || input.pair_crack[start + k] != 0 || phase[j] != Phase::Solid {
                continue;
            }
            let r = [kp[j][0] - kp[i][0], kp[j][1] - kp[i][1]];
            let e = mismatch(&grad[i], &grad[j], r, ui, u[j]);
            let sm = input.shear_modulus;
            let c = pair_coefficient(sm[i], sm[j], vol_i, input.point_states[j].volume, w, r);
            sums.add(c, e, r);
        }
        sums.finish(alpha, vol_i)
    });
    rows::spread(n, input.rows, terms, ([0.0; 2], ZERO))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::forces::tests::Lattice;

    /// Hourglass terms of the lattice with stage displacement u and displacement gradient ∇u.
    fn terms(lat: &Lattice, u: &[[f64; 2]], grad: &[Mat2]) -> Vec<HourglassTerms> {
        let phase = vec![Phase::Solid; lat.len()];
        let states = lat.point_states();
        particle_terms(&HourglassInput {
            alpha: 0.5,
            phase: &phase,
            shear_modulus: &vec![3.0e9; lat.len()],
            neighbours: &lat.neighbours,
            pair_kernel: &lat.pair_kernel,
            pair_crack: &vec![0; lat.pair_kernel.len()],
            stage_displacement: u,
            kernel_points: &lat.points,
            displacement_gradient: grad,
            point_states: &states,
            rows: None,
        })
    }

    #[test]
    fn linear_displacement_field_has_no_hourglass_force() {
        let lat = Lattice::new(8, 8, |_, _| true);
        let g = [[1e-3, -2e-4], [5e-4, 3e-4]];
        let u: Vec<[f64; 2]> = lat.points.iter().map(|&x| apply(&g, x)).collect();
        let t = terms(&lat, &u, &vec![g; lat.len()]);
        let scale = 3.0e9 * 1e-3;
        for (direct, h) in t {
            assert!(direct[0].hypot(direct[1]) < 1e-9 * scale);
            assert!(h.iter().flatten().all(|v| v.abs() < 1e-9 * scale));
        }
    }

    #[test]
    fn odd_even_mode_meets_a_restoring_force() {
        // u_x = ±ε on a checkerboard; its corrected gradient vanishes in the interior
        let lat = Lattice::new(8, 8, |_, _| true);
        let eps = 1e-4;
        let u: Vec<[f64; 2]> =
            lat.cells.iter().map(|&(ix, iy)| [eps * if (ix + iy) % 2 == 0 { 1.0 } else { -1.0 }, 0.0]).collect();
        let t = terms(&lat, &u, &vec![ZERO; lat.len()]);
        for (i, (direct, _)) in t.iter().enumerate().filter(|&(i, _)| lat.interior(i, 2)) {
            assert!(direct[0] * u[i][0] < 0.0, "particle {i}: {direct:?} against u {:?}", u[i]);
            assert!(direct[0].abs() > 1e-3 * 3.0e9 * eps && direct[1].abs() < 1e-9 * direct[0].abs());
        }
    }

    #[test]
    fn pair_force_acts_through_both_corrected_gradients() {
        let h = [[1.0, 2.0], [0.0, -1.0]];
        assert_eq!(pair_force(2.0, &h, [1.0, 0.0], &h, [0.0, 1.0]), [6.0, -2.0]);
    }
}
