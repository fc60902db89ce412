//! Brittle failure of solid particles (paper §3.2, eqs. 12–14): the failure criterion
//! of cases.md on the full plane-strain stress.
//!
//! A failed particle gets ξ = 0 (eq. 14). The paper applies ξ_i to particle i's own
//! kernel derivatives only, so an intact neighbour j would still read the failed
//! particle's stress and velocity: the pair forces would no longer be equal and
//! opposite and the discrete stiffness would lose its symmetry. Here ξ is symmetric:
//! a failed particle leaves every pair it belongs to and becomes a stress carrier —
//! a dry fissure carries zero stress (a traction-free crack face), a wet one carries
//! the water pressure −p_w I. That is the brittle limit the paper's ξ expresses, with
//! action and reaction kept.

use crate::sph::particles::{FailureMode, Strength};
use crate::sph::stress::Stress;

/// Unit normal of the crack a failure opens: the in-plane direction of the larger principal
/// stress, θ = ½ atan2(2σ_xy, σ_xx − σ_yy) (the cracking-particle crack of Rabczuk & Belytschko,
/// Int. J. Numer. Meth. Eng. 61, 2004, perpendicular to σ1, for both failure modes).
pub fn crack_normal(stress: &Stress) -> [f64; 2] {
    let theta = 0.5 * (2.0 * stress.xy).atan2(stress.xx - stress.yy);
    [theta.cos(), theta.sin()]
}

/// The crack segment through a failed particle at x with crack normal n and spacing s: the
/// chord of its square cell along the crack (half-length ½ s / max(|t_x|, |t_y|), t ⊥ n), so
/// the segments of a straight or diagonal chain of failed cells join up.
pub fn crack_segment(x: [f64; 2], normal: [f64; 2], spacing: f64) -> ([f64; 2], [f64; 2]) {
    let t = [-normal[1], normal[0]];
    let half = 0.5 * spacing / t[0].abs().max(t[1].abs());
    ([x[0] - half * t[0], x[1] - half * t[1]], [x[0] + half * t[0], x[1] + half * t[1]])
}

/// Failure mode of a stress under a strength: tension cut-off first (σ1 ≥ σ_t), then
/// Mohr–Coulomb with compression positive s_1 = −σ3 ≥ s_3 (1+sin φ)/(1−sin φ) + 2c cos φ/(1−sin φ),
/// s_3 = −σ1, on the principal stresses of the full plane-strain tensor (σ_zz included);
/// paper eqs. 12–13 as cases.md states them.
pub fn failure_mode(stress: &Stress, strength: &Strength) -> FailureMode {
    let [s1, _, s3] = stress.principal_3d();
    if s1 >= strength.tensile {
        return FailureMode::Tensile;
    }
    let phi = strength.friction_angle_deg.to_radians();
    let (sin, cos) = phi.sin_cos();
    let (major, minor) = (-s3, -s1);
    if major >= minor * (1.0 + sin) / (1.0 - sin) + 2.0 * strength.cohesion * cos / (1.0 - sin) {
        return FailureMode::Shear;
    }
    FailureMode::None
}

/// How close a stress is to failure: the larger of σ1/σ_t and the Mohr–Coulomb
/// ratio (s_1 − s_3 N_φ)/(2c √N_φ); failure at ≥ 1 in either (for reports and for
/// choosing the first particle to fail).
pub fn failure_index(stress: &Stress, strength: &Strength) -> f64 {
    let [s1, _, s3] = stress.principal_3d();
    let phi = strength.friction_angle_deg.to_radians();
    let n_phi = (1.0 + phi.sin()) / (1.0 - phi.sin());
    let tensile = if strength.tensile > 0.0 { s1 / strength.tensile } else { f64::INFINITY };
    let shear = if strength.cohesion > 0.0 {
        (-s3 + s1 * n_phi) / (2.0 * strength.cohesion * n_phi.sqrt())
    } else {
        f64::INFINITY
    };
    tensile.max(shear)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crack_runs_perpendicular_to_the_largest_principal_stress() {
        let n = crack_normal(&Stress { xx: 1.0, yy: 3.0, xy: 0.0, zz: 0.0 });
        assert!(n[0].abs() < 1e-15 && (n[1].abs() - 1.0).abs() < 1e-15, "{n:?}");
        // pure shear σ_xy > 0: σ1 along (1, 1)/√2
        let n = crack_normal(&Stress { xy: 2.0, ..Stress::ZERO });
        assert!((n[0] - n[1]).abs() < 1e-15 && (n[0] - 0.5f64.sqrt()).abs() < 1e-15, "{n:?}");
        // the chord of the cell: one spacing along an axis, √2 along a diagonal
        let (a, b) = crack_segment([0.0, 0.0], [0.0, 1.0], 0.1);
        assert!(((b[0] - a[0]).hypot(b[1] - a[1]) - 0.1).abs() < 1e-15);
        let (a, b) = crack_segment([0.0, 0.0], n, 0.1);
        assert!(((b[0] - a[0]).hypot(b[1] - a[1]) - 0.1 * 2f64.sqrt()).abs() < 1e-15);
    }

    const C25: Strength = Strength { tensile: 1.78e6, cohesion: 4.16e6, friction_angle_deg: 37.0 };

    #[test]
    fn tension_cut_off_comes_first() {
        let s = Stress::new(1.79e6, -0.5e6, 0.0, 0.2 * 1.29e6);
        assert_eq!(failure_mode(&s, &C25), FailureMode::Tensile);
        let s = Stress::new(1.77e6, 0.0, 0.0, 0.0);
        assert_eq!(failure_mode(&s, &C25), FailureMode::None);
        assert!((failure_index(&s, &C25) - 1.77 / 1.78).abs() < 1e-12);
    }

    #[test]
    fn mohr_coulomb_passes_through_the_uniaxial_compressive_strength() {
        // cases.md: c = f_c (1 − sin φ)/(2 cos φ) puts the line through f_ck = 16.7 MPa
        let phi = 37f64.to_radians();
        let fc = 2.0 * C25.cohesion * phi.cos() / (1.0 - phi.sin());
        assert!((fc - 16.7e6).abs() < 0.05e6, "{fc}");
        assert_eq!(failure_mode(&Stress::new(-1.001 * fc, 0.0, 0.0, 0.0), &C25), FailureMode::Shear);
        assert_eq!(failure_mode(&Stress::new(-0.999 * fc, 0.0, 0.0, 0.0), &C25), FailureMode::None);
        assert!((failure_index(&Stress::new(-fc, 0.0, 0.0, 0.0), &C25) - 1.0).abs() < 1e-9);
        // confinement raises the strength by N_phi per unit of minor stress
        let n_phi = (1.0 + phi.sin()) / (1.0 - phi.sin());
        let confined = Stress::new(-(fc + n_phi * 2e6) * 0.999, -2e6, 0.0, -2e6);
        assert_eq!(failure_mode(&confined, &C25), FailureMode::None);
    }

    #[test]
    fn out_of_plane_stress_counts() {
        // in-plane σ1 below σ_t, but σ_zz above it
        let s = Stress::new(1.0e6, 0.5e6, 0.0, 1.8e6);
        assert_eq!(failure_mode(&s, &C25), FailureMode::Tensile);
    }
}
