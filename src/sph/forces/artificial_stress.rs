//! Gray–Monaghan–Swift artificial stress against the tensile instability (Gray, Monaghan &
//! Swift 2001, eqs. 4.6 and 4.13): R_i = −ε σ'_i/ρ_i² on the tensile principal components,
//! and a_i += Σ_j m_j f_ij^4 (R_i + R_j) ∇W_ij with f_ij = W_ij / W(Δx).

use crate::sph::stress::Stress;

/// R = −ε σ'/ρ² on the tensile principal components (Gray, Monaghan & Swift 2001, eq. 4.6),
/// rotated back to x–y; zero on compressive ones.
pub fn particle_stress(s: &Stress, rho: f64, eps: f64) -> Stress {
    let theta = 0.5 * (2.0 * s.xy).atan2(s.xx - s.yy);
    let (c, sn) = (theta.cos(), theta.sin());
    let s1 = c * c * s.xx + 2.0 * c * sn * s.xy + sn * sn * s.yy;
    let s2 = sn * sn * s.xx - 2.0 * c * sn * s.xy + c * c * s.yy;
    let r1 = if s1 > 0.0 { -eps * s1 / (rho * rho) } else { 0.0 };
    let r2 = if s2 > 0.0 { -eps * s2 / (rho * rho) } else { 0.0 };
    Stress { xx: c * c * r1 + sn * sn * r2, yy: sn * sn * r1 + c * c * r2, xy: c * sn * (r1 - r2), zz: 0.0 }
}

/// The pair's acceleration m_j (W_ij/W(Δx))⁴ (R_i + R_j) ∇W_ij on i; `w_dx` = W(Δx).
#[inline]
pub fn pair_acceleration(m_j: f64, w: f64, w_dx: f64, ri: &Stress, rj: &Stress, g: [f64; 2]) -> [f64; 2] {
    let fij = (w / w_dx).powi(4);
    [
        m_j * fij * ((ri.xx + rj.xx) * g[0] + (ri.xy + rj.xy) * g[1]),
        m_j * fij * ((ri.xy + rj.xy) * g[0] + (ri.yy + rj.yy) * g[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn acts_on_tension_only() {
        let r = particle_stress(&Stress::new(-1.0, -2.0, 0.0, 0.0), 1.0, 0.3);
        assert_eq!((r.xx, r.yy, r.xy), (0.0, 0.0, 0.0));
        let r = particle_stress(&Stress::new(2.0, -1.0, 0.0, 0.0), 1.0, 0.5);
        assert!((r.xx + 1.0).abs() < 1e-12 && r.yy.abs() < 1e-12);
        assert_eq!(pair_acceleration(1.0, 0.5, 0.4, &Stress::ZERO, &Stress::ZERO, [1.0, 1.0]), [0.0, 0.0]);
    }

    #[test]
    fn rotated_tension_is_countered_along_its_direction() {
        // uniaxial tension at 30°: R is −ε σ1/ρ² along the same direction
        let (t, s1, eps, rho) = (std::f64::consts::FRAC_PI_6, 4.0, 0.2, 2.0);
        let (c, s) = (t.cos(), t.sin());
        let r = particle_stress(&Stress::new(s1 * c * c, s1 * s * s, s1 * c * s, 0.0), rho, eps);
        let k = -eps * s1 / (rho * rho);
        assert!(
            (r.xx - k * c * c).abs() < 1e-12 && (r.yy - k * s * s).abs() < 1e-12 && (r.xy - k * c * s).abs() < 1e-12
        );
    }
}
