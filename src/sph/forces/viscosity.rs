//! Monaghan artificial viscosity (Monaghan 1992, "Smoothed particle hydrodynamics", eq. 4.2):
//! a_i −= Σ_j m_j Π_ij ∇W_ij with Π_ij = (−α c_i μ_ij + β μ_ij²)/ρ̄_ij for approaching pairs,
//! μ_ij = h v_ij·r_ij / (r_ij² + 0.01 h²), and zero for separating ones.

/// The coefficients of the viscosity.
#[derive(Debug, Clone, Copy)]
pub struct Viscosity {
    /// Linear coefficient α.
    pub alpha: f64,
    /// Quadratic coefficient β.
    pub beta: f64,
    /// Smoothing length h (m).
    pub h: f64,
}

impl Viscosity {
    /// Whether either coefficient is on.
    #[inline]
    pub fn is_on(&self) -> bool {
        self.alpha > 0.0 || self.beta > 0.0
    }

    /// The acceleration m_j Π_ij ∇W_ij that the pair subtracts from a_i, or `None` when the
    /// pair separates (or moves rigidly); r = x_i − x_j, c_i the sound speed of i.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    pub fn pair_acceleration(
        &self,
        vi: [f64; 2],
        vj: [f64; 2],
        r: [f64; 2],
        ci: f64,
        rho_i: f64,
        rho_j: f64,
        m_j: f64,
        g: [f64; 2],
    ) -> Option<[f64; 2]> {
        let (alpha, beta, h) = (self.alpha, self.beta, self.h);
        let r2 = r[0] * r[0] + r[1] * r[1];
        let v = [vi[0] - vj[0], vi[1] - vj[1]];
        let vr = v[0] * r[0] + v[1] * r[1];
        if vr < 0.0 {
            let mu = h * vr / (r2 + 0.01 * h * h);
            let rho_bar = 0.5 * (rho_i + rho_j);
            let pi = (-alpha * ci * mu + beta * mu * mu) / rho_bar;
            Some([m_j * pi * g[0], m_j * pi * g[1]])
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::kernel::{CubicSpline, Kernel};

    const VISC: Viscosity = Viscosity { alpha: 1.0, beta: 2.0, h: 1.3 };

    fn pair(vi: [f64; 2], vj: [f64; 2]) -> Option<[f64; 2]> {
        let r = [1.0, 0.5];
        VISC.pair_acceleration(vi, vj, r, 3000.0, 2500.0, 2600.0, 2550.0, CubicSpline.gradient(r, VISC.h))
    }

    #[test]
    fn zero_for_rigid_translation_and_separation() {
        assert!(pair([3.0, -1.0], [3.0, -1.0]).is_none());
        assert!(pair([1.0, 0.0], [-1.0, 0.0]).is_none());
    }

    #[test]
    fn approaching_pair_is_pushed_apart() {
        let q = pair([-1.0, 0.0], [1.0, 0.0]).expect("approaching");
        // a_i −= q must point from j to i, along r = x_i − x_j
        let r = [1.0, 0.5];
        assert!(-(q[0] * r[0] + q[1] * r[1]) > 0.0, "{q:?}");
    }

    #[test]
    fn off_without_coefficients() {
        assert!(!Viscosity { alpha: 0.0, beta: 0.0, h: 1.0 }.is_on());
        assert!(VISC.is_on());
    }
}
