//! Heterogeneity of the lining (paper eq. 16, cases.md 'Heterogeneity'): per-particle Weibull draws from a counter-based generator.

use crate::sph::material::Material;
use crate::sph::particles::{Particles, Strength};

/// SplitMix64 mixing step, kept by hand: a counter-based hash makes a draw depend only on
/// (seed, particle, quantity), independent of thread order and of any crate's stream layout.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in (0, 1) for (seed, particle, quantity).
pub fn uniform(seed: u64, particle: usize, quantity: u64) -> f64 {
    let h = splitmix64(splitmix64(splitmix64(seed) ^ particle as u64) ^ quantity);
    ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// Weibull draw (paper eq. 16) with shape m and the scale x0 = mean / Γ(1 + 1/m) that
/// makes the distribution's mean equal `mean` (cases.md 'Heterogeneity'); m = ∞ gives `mean`.
pub fn weibull(mean: f64, shape: f64, u: f64) -> f64 {
    if shape.is_infinite() {
        return mean;
    }
    let scale = mean / libm::tgamma(1.0 + 1.0 / shape);
    scale * (-(1.0 - u).ln()).powf(1.0 / shape)
}

/// The quantities drawn per particle (the `quantity` of [`uniform`]).
pub mod quantity {
    /// Young's modulus.
    pub const YOUNGS_MODULUS: u64 = 1;
    /// Cohesion.
    pub const COHESION: u64 = 2;
    /// Tensile strength.
    pub const TENSILE_STRENGTH: u64 = 3;
}

/// Sets particle i's strength and, under heterogeneity, its Young's modulus, cohesion
/// and tensile strength from Weibull draws with the material's mean (paper eq. 16,
/// cases.md 'Heterogeneity'); ν is kept, so G and K scale with E.
pub fn draw_properties(particles: &mut Particles, i: usize, material: &Material, seed: u64) {
    let spec = &material.spec;
    let m = spec.weibull_shape.unwrap_or(f64::INFINITY);
    let draw = |mean: f64, q: u64| weibull(mean, m, uniform(seed, i, q));
    if m.is_finite() {
        let factor = draw(spec.youngs_modulus, quantity::YOUNGS_MODULUS) / spec.youngs_modulus;
        particles.shear_modulus[i] = material.shear_modulus * factor;
        particles.bulk_modulus[i] = material.bulk_modulus * factor;
    }
    particles.strength[i] = match (spec.can_fail, spec.tensile_strength, spec.cohesion, spec.friction_angle_deg) {
        (true, Some(t), Some(c), Some(phi)) => Some(Strength {
            tensile: draw(t, quantity::TENSILE_STRENGTH),
            cohesion: draw(c, quantity::COHESION),
            friction_angle_deg: phi,
        }),
        _ => None,
    };
}

#[cfg(test)]
mod tests {
    use super::*;
    use libm::tgamma as gamma;

    #[test]
    fn gamma_matches_known_values() {
        assert!((gamma(1.0) - 1.0).abs() < 1e-13);
        assert!((gamma(5.0) - 24.0).abs() < 1e-11);
        assert!((gamma(0.5) - std::f64::consts::PI.sqrt()).abs() < 1e-13);
        assert!((gamma(1.2) - 0.918_168_742_399_761).abs() < 1e-13);
    }

    #[test]
    fn weibull_draws_have_the_table_mean_and_the_shape_spread() {
        let (mean, m) = (1.78e6, 5.0);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|i| weibull(mean, m, uniform(42, i, quantity::TENSILE_STRENGTH))).collect();
        let avg = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - avg).powi(2)).sum::<f64>() / n as f64;
        // exact coefficient of variation of Weibull(m): sqrt(Γ(1+2/m)/Γ(1+1/m)² − 1) = 0.229 for m = 5
        let cv = (gamma(1.0 + 2.0 / m) / gamma(1.0 + 1.0 / m).powi(2) - 1.0).sqrt();
        // sampling error of the mean: cv/√n = 5e-4; 4 standard errors allowed
        assert!((avg / mean - 1.0).abs() < 4.0 * cv / (n as f64).sqrt(), "mean {avg}");
        assert!((var.sqrt() / avg / cv - 1.0).abs() < 0.01, "cv {}", var.sqrt() / avg);
        assert_eq!(weibull(mean, f64::INFINITY, 0.3), mean);
    }

    #[test]
    fn draws_depend_on_seed_particle_and_quantity_only() {
        assert_eq!(uniform(7, 123, 1), uniform(7, 123, 1));
        assert_ne!(uniform(7, 123, 1), uniform(8, 123, 1));
        assert_ne!(uniform(7, 123, 1), uniform(7, 124, 1));
        assert_ne!(uniform(7, 123, 1), uniform(7, 123, 2));
    }
}
