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
}
