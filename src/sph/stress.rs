//! The plane-strain stress tensor and the hypoelastic stress update
//! (paper eqs. 3, 5–7): σ = −p I + τ with a Jaumann-rate deviatoric stress τ.

use serde::{Deserialize, Serialize};

/// Symmetric plane-strain stress (Pa, tension positive): in-plane xx, yy, xy and
/// the out-of-plane zz that plane strain (ε_zz = 0) generates.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Stress {
    /// σ_xx.
    pub xx: f64,
    /// σ_yy.
    pub yy: f64,
    /// σ_xy.
    pub xy: f64,
    /// σ_zz.
    pub zz: f64,
}

impl Stress {
    /// The zero stress.
    pub const ZERO: Stress = Stress { xx: 0.0, yy: 0.0, xy: 0.0, zz: 0.0 };

    /// In-plane stress with σ_zz given.
    pub fn new(xx: f64, yy: f64, xy: f64, zz: f64) -> Self {
        Self { xx, yy, xy, zz }
    }

    /// Isotropic stress −p I (a fluid pressure p, positive in compression).
    pub fn pressure(p: f64) -> Self {
        Self { xx: -p, yy: -p, xy: 0.0, zz: -p }
    }

    /// Componentwise sum.
    pub fn add(self, o: Stress) -> Stress {
        Stress { xx: self.xx + o.xx, yy: self.yy + o.yy, xy: self.xy + o.xy, zz: self.zz + o.zz }
    }

    /// Multiplication by a scalar.
    pub fn scale(self, f: f64) -> Stress {
        Stress { xx: self.xx * f, yy: self.yy * f, xy: self.xy * f, zz: self.zz * f }
    }

    /// Mean stress (σxx + σyy + σzz)/3.
    pub fn mean(&self) -> f64 {
        (self.xx + self.yy + self.zz) / 3.0
    }

    /// Traction σ·n on a plane of unit normal n.
    pub fn traction(&self, n: [f64; 2]) -> [f64; 2] {
        [self.xx * n[0] + self.xy * n[1], self.xy * n[0] + self.yy * n[1]]
    }

    /// In-plane principal stresses (σ1, σ3) with σ1 ≥ σ3.
    pub fn principal_in_plane(&self) -> (f64, f64) {
        let c = 0.5 * (self.xx + self.yy);
        let r = (0.25 * (self.xx - self.yy).powi(2) + self.xy * self.xy).sqrt();
        (c + r, c - r)
    }

    /// Principal stresses of the full 3×3 tensor, sorted σ1 ≥ σ2 ≥ σ3
    /// (the failure criterion of cases.md sees σ_zz too).
    pub fn principal_3d(&self) -> [f64; 3] {
        let (a, b) = self.principal_in_plane();
        let mut s = [a, b, self.zz];
        s.sort_by(|x, y| y.total_cmp(x));
        s
    }

    /// Von Mises equivalent stress √(3 J2).
    pub fn von_mises(&self) -> f64 {
        let d = (self.xx - self.yy).powi(2) + (self.yy - self.zz).powi(2) + (self.zz - self.xx).powi(2);
        (0.5 * d + 3.0 * self.xy * self.xy).sqrt()
    }

    /// Deviatoric part τ = σ − σ_m I.
    pub fn deviator(&self) -> Stress {
        let m = self.mean();
        Stress { xx: self.xx - m, yy: self.yy - m, xy: self.xy, zz: self.zz - m }
    }

    /// Mirror image across a line parallel to a coordinate axis (σ_xy changes sign).
    pub fn reflected(&self) -> Stress {
        Stress { xy: -self.xy, ..*self }
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.xx.is_finite() && self.yy.is_finite() && self.xy.is_finite() && self.zz.is_finite()
    }
}

/// Rate of the deviatoric stress by the Jaumann-rate hypoelastic law (paper eqs. 5–7)
/// in plane strain (ε̇_zz = 0, so τ_zz evolves with −2G ε̇_v/3).
/// `grad_v[a][b]` = ∂v_a/∂x_b; with `with_spin` false the rotation terms τΩᵀ + Ωτ are
/// left out (small-strain kinematics); returns dτ/dt.
pub fn deviatoric_stress_rate(tau: &Stress, grad_v: [[f64; 2]; 2], shear_modulus: f64, with_spin: bool) -> Stress {
    let exx = grad_v[0][0];
    let eyy = grad_v[1][1];
    let exy = 0.5 * (grad_v[0][1] + grad_v[1][0]);
    let spin = if with_spin { 0.5 * (grad_v[0][1] - grad_v[1][0]) } else { 0.0 };
    let ev = exx + eyy;
    let g2 = 2.0 * shear_modulus;
    Stress {
        xx: g2 * (exx - ev / 3.0) + 2.0 * spin * tau.xy,
        yy: g2 * (eyy - ev / 3.0) - 2.0 * spin * tau.xy,
        xy: g2 * exy + spin * (tau.yy - tau.xx),
        zz: g2 * (-ev / 3.0),
    }
}

/// Strain-rate power σ:ε̇ per unit volume (W/m³), for the energy equation.
pub fn stress_power(sigma: &Stress, grad_v: [[f64; 2]; 2]) -> f64 {
    sigma.xx * grad_v[0][0] + sigma.yy * grad_v[1][1] + sigma.xy * (grad_v[0][1] + grad_v[1][0])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn principal_stresses_of_a_rotated_tensor() {
        let s = Stress::new(-1.0, -3.0, 1.0, -2.5);
        let (s1, s3) = s.principal_in_plane();
        assert!((s1 - (-2.0 + 2f64.sqrt())).abs() < 1e-12);
        assert!((s3 - (-2.0 - 2f64.sqrt())).abs() < 1e-12);
        let p = s.principal_3d();
        assert!(p[0] >= p[1] && p[1] >= p[2]);
        assert_eq!(p[1], -2.5);
    }

    #[test]
    fn uniaxial_strain_rate_gives_plane_strain_hooke() {
        // constant ε̇_xx for unit time from zero stress: σ = λ ε I + 2G ε on xx, zz = λ ε
        let (e, nu) = (10e9, 0.25);
        let g = e / (2.0 * (1.0 + nu));
        let k = e / (3.0 * (1.0 - 2.0 * nu));
        let lambda = k - 2.0 / 3.0 * g;
        let eps = 1e-4;
        let tau = deviatoric_stress_rate(&Stress::ZERO, [[eps, 0.0], [0.0, 0.0]], g, true);
        let p = -k * eps;
        let sigma = tau.add(Stress::pressure(p));
        assert!((sigma.xx - (lambda + 2.0 * g) * eps).abs() < 1e-3);
        assert!((sigma.yy - lambda * eps).abs() < 1e-3);
        assert!((sigma.zz - lambda * eps).abs() < 1e-3);
    }

    #[test]
    fn rigid_rotation_rotates_the_deviator() {
        // dτ/dt under pure spin keeps the invariants: d/dt (τ:τ) = 0
        let tau = Stress::new(2.0, -1.0, 0.5, -1.0);
        let rate = deviatoric_stress_rate(&tau, [[0.0, 0.3], [-0.3, 0.0]], 1.0, true);
        let d = tau.xx * rate.xx + tau.yy * rate.yy + 2.0 * tau.xy * rate.xy + tau.zz * rate.zz;
        assert!(d.abs() < 1e-12);
    }

    #[test]
    fn von_mises_of_pure_shear() {
        let s = Stress::new(0.0, 0.0, 1.0, 0.0);
        assert!((s.von_mises() - 3f64.sqrt()).abs() < 1e-12);
    }
}
