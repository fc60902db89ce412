//! Materials as the solver uses them: the elastic constants derived from a scene's
//! specification and the Mie–Grüneisen equation of state (paper eq. 4).

use crate::config::{EosParameters, MaterialSpec};

/// A material with the derived constants the solver uses.
#[derive(Debug, Clone, PartialEq)]
pub struct Material {
    /// Name in the scene.
    pub name: String,
    /// The scene's specification.
    pub spec: MaterialSpec,
    /// Shear modulus G = E / (2(1+ν)) (Pa).
    pub shear_modulus: f64,
    /// Bulk modulus K = E / (3(1-2ν)) (Pa).
    pub bulk_modulus: f64,
}

impl Material {
    /// Derives the elastic constants from a validated specification.
    pub fn new(name: &str, spec: MaterialSpec) -> Self {
        let e = spec.youngs_modulus;
        let nu = spec.nu;
        Self {
            name: name.to_string(),
            shear_modulus: e / (2.0 * (1.0 + nu)),
            bulk_modulus: e / (3.0 * (1.0 - 2.0 * nu)),
            spec,
        }
    }

    /// P-wave modulus of plane strain M = K + 4G/3 (Pa).
    pub fn p_wave_modulus(&self) -> f64 {
        self.bulk_modulus + 4.0 / 3.0 * self.shear_modulus
    }

    /// P-wave speed c_p = √(M/ρ) (m/s).
    pub fn p_wave_speed(&self) -> f64 {
        (self.p_wave_modulus() / self.spec.rho).sqrt()
    }

    /// Bulk sound speed c0 = √(K/ρ) (m/s), the Hugoniot intercept.
    pub fn bulk_sound_speed(&self) -> f64 {
        (self.bulk_modulus / self.spec.rho).sqrt()
    }

    /// Mie–Grüneisen pressure increment (paper eq. 4) for the compression
    /// η = ρ/ρ_ref − 1 and specific internal energy e, relative to the reference state.
    pub fn eos_pressure(&self, eta: f64, rho: f64, specific_energy: f64) -> f64 {
        mie_gruneisen_pressure(&self.spec.eos, self.bulk_modulus, eta, rho, specific_energy)
    }
}

/// Mie–Grüneisen pressure (paper eq. 4): p = (1 − Γη/2) p_H + Γ ρ e with the linear-Hugoniot
/// p_H = K η (1+η)/(1 − (s−1)η)² in compression and p_H = K η in tension; K = ρ0 c0².
pub fn mie_gruneisen_pressure(eos: &EosParameters, bulk_modulus: f64, eta: f64, rho: f64, specific_energy: f64) -> f64 {
    let hugoniot = if eta > 0.0 {
        bulk_modulus * eta * (1.0 + eta) / (1.0 - (eos.hugoniot_slope - 1.0) * eta).powi(2)
    } else {
        bulk_modulus * eta
    };
    (1.0 - 0.5 * eos.gruneisen * eta) * hugoniot + eos.gruneisen * rho * specific_energy
}

/// Tangent dp/dη of [`mie_gruneisen_pressure`] at fixed specific energy, with ρ = ρ_ref (1 + η):
/// the bulk stiffness of the linearised EOS (K at η = 0).
pub fn mie_gruneisen_tangent(eos: &EosParameters, bulk_modulus: f64, eta: f64, reference_density: f64, e: f64) -> f64 {
    let (hugoniot, slope) = if eta > 0.0 {
        let q = 1.0 - (eos.hugoniot_slope - 1.0) * eta;
        let p = bulk_modulus * eta * (1.0 + eta) / (q * q);
        let dp =
            bulk_modulus * ((1.0 + 2.0 * eta) * q + 2.0 * (eos.hugoniot_slope - 1.0) * eta * (1.0 + eta)) / q.powi(3);
        (p, dp)
    } else {
        (bulk_modulus * eta, bulk_modulus)
    };
    let g = eos.gruneisen;
    -0.5 * g * hugoniot + (1.0 - 0.5 * g * eta) * slope + g * reference_density * e
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::material::tests::rock;

    #[test]
    fn elastic_constants_of_rock_iii() {
        let m = Material::new("rock", rock());
        assert!((m.shear_modulus - 10e9 / 2.54).abs() < 1.0);
        assert!((m.bulk_modulus - 10e9 / 1.38).abs() < 1.0);
        let lambda = m.bulk_modulus - 2.0 / 3.0 * m.shear_modulus;
        assert!((m.p_wave_modulus() - (lambda + 2.0 * m.shear_modulus)).abs() < 1.0);
    }

    #[test]
    fn eos_slope_is_the_bulk_modulus() {
        let m = Material::new("rock", rock());
        for eta in [-1e-4, 1e-4] {
            let p = m.eos_pressure(eta, 2550.0, 0.0);
            assert!((p / eta / m.bulk_modulus - 1.0).abs() < 1e-7, "eta {eta}: {p}");
        }
        // second-order linear with the default Hugoniot slope
        let eta = 1e-2;
        let p = m.eos_pressure(eta, 2550.0, 0.0);
        assert!((p / (m.bulk_modulus * eta) - 1.0).abs() < 2e-4);
    }

    #[test]
    fn eos_tangent_is_the_derivative_of_the_pressure() {
        let eos = EosParameters { gruneisen: 1.5, hugoniot_slope: 1.4 };
        let (k, rho_ref, e) = (8e9, 2500.0, 300.0);
        let p = |eta: f64| mie_gruneisen_pressure(&eos, k, eta, rho_ref * (1.0 + eta), e);
        for eta in [-3e-3, -1e-5, 1e-5, 2e-3, 4e-2] {
            let h = 1e-7;
            let fd = (p(eta + h) - p(eta - h)) / (2.0 * h);
            let t = mie_gruneisen_tangent(&eos, k, eta, rho_ref, e);
            assert!((t - fd).abs() < 1e-6 * k, "eta {eta}: tangent {t}, difference {fd}");
        }
        assert_eq!(mie_gruneisen_tangent(&EosParameters::default(), k, 0.0, rho_ref, 0.0), k);
    }
}
