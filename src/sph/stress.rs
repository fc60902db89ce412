//! The plane-strain stress tensor σ = −p I + τ (paper eq. 3), tension positive; its
//! update in time is in [`crate::sph::constitutive`].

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
    #[expect(clippy::should_implement_trait, reason = "a by-value method used throughout the solver")]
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
    fn von_mises_of_pure_shear() {
        let s = Stress::new(0.0, 0.0, 1.0, 0.0);
        assert!((s.von_mises() - 3f64.sqrt()).abs() < 1e-12);
    }
}
