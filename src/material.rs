//! Elastic-brittle solid materials: elastic constants, strength (paper eqs. 12–13)
//! and the Mie–Grüneisen equation of state (paper eq. 4).

use serde::{Deserialize, Serialize};

/// Parameters of the Mie–Grüneisen equation of state (paper eq. 4) with a linear
/// shock Hugoniot `U_s = c0 + s U_p`; `c0² = K/ρ0` so that small strains give the
/// bulk modulus K.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EosParameters {
    /// Grüneisen parameter Γ (dimensionless). With Γ = 0 the energy equation does not
    /// influence the pressure and is not integrated.
    #[serde(default)]
    pub gruneisen: f64,
    /// Slope s of the shock Hugoniot U_s = c0 + s U_p. The default 0.5 makes
    /// p_H = Kη(1+η)/(1-(s-1)η)² linear in η to second order, so quasi-static
    /// small-strain results equal linear elasticity (the FEM reference's model).
    #[serde(default = "default_hugoniot_slope")]
    pub hugoniot_slope: f64,
}

fn default_hugoniot_slope() -> f64 {
    0.5
}

impl Default for EosParameters {
    fn default() -> Self {
        Self { gruneisen: 0.0, hugoniot_slope: default_hugoniot_slope() }
    }
}

/// A material as written in a scene (SI units; strengths optional: a material
/// without them never fails).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// Young's modulus E (Pa).
    #[serde(rename = "E")]
    pub youngs_modulus: f64,
    /// Poisson's ratio ν.
    pub nu: f64,
    /// Density ρ (kg/m³).
    pub rho: f64,
    /// Cohesion c (Pa) of the Mohr–Coulomb line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cohesion: Option<f64>,
    /// Friction angle φ (degrees).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_angle_deg: Option<f64>,
    /// Tensile strength σ_t (Pa), the tension cut-off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tensile_strength: Option<f64>,
    /// Weibull shape m for the heterogeneity of E, c and σ_t (paper eq. 16);
    /// absent or infinite means homogeneous.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weibull_shape: Option<f64>,
    /// Whether the material can fail at all (cases.md: rock is elastic and never fails).
    #[serde(default)]
    pub can_fail: bool,
    /// Equation-of-state parameters.
    #[serde(default)]
    pub eos: EosParameters,
}

impl MaterialSpec {
    /// Checks the physical admissibility; the error names the key and the value.
    pub fn validate(&self, name: &str) -> Result<(), String> {
        let key = |k: &str| format!("materials.{name}.{k}");
        if !(self.youngs_modulus.is_finite() && self.youngs_modulus > 0.0) {
            return Err(format!("{} = {} must be positive", key("E"), self.youngs_modulus));
        }
        if !(self.nu.is_finite() && self.nu > -1.0 && self.nu < 0.5) {
            return Err(format!("{} = {} must lie in (-1, 0.5)", key("nu"), self.nu));
        }
        if !(self.rho.is_finite() && self.rho > 0.0) {
            return Err(format!("{} = {} must be positive", key("rho"), self.rho));
        }
        for (k, v) in [("cohesion", self.cohesion), ("tensile_strength", self.tensile_strength)] {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(format!("{} = {v} must be non-negative", key(k)));
            }
        }
        if let Some(phi) = self.friction_angle_deg
            && !(phi.is_finite() && (0.0..90.0).contains(&phi))
        {
            return Err(format!("{} = {phi} must lie in [0, 90)", key("friction_angle_deg")));
        }
        if let Some(m) = self.weibull_shape
            && !(m > 0.0)
        {
            return Err(format!("{} = {m} must be positive (inf = homogeneous)", key("weibull_shape")));
        }
        if self.can_fail
            && (self.cohesion.is_none() || self.friction_angle_deg.is_none() || self.tensile_strength.is_none())
        {
            return Err(format!("{} = true needs cohesion, friction_angle_deg and tensile_strength", key("can_fail")));
        }
        if !(self.eos.gruneisen.is_finite() && self.eos.gruneisen >= 0.0) {
            return Err(format!("{} = {} must be non-negative", key("eos.gruneisen"), self.eos.gruneisen));
        }
        Ok(())
    }
}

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

    fn rock() -> MaterialSpec {
        MaterialSpec {
            youngs_modulus: 10e9,
            nu: 0.27,
            rho: 2550.0,
            cohesion: None,
            friction_angle_deg: None,
            tensile_strength: None,
            weibull_shape: None,
            can_fail: false,
            eos: EosParameters::default(),
        }
    }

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
    fn validation_names_key_and_value() {
        let mut s = rock();
        s.nu = 0.5;
        let e = s.validate("rock").unwrap_err();
        assert!(e.contains("materials.rock.nu") && e.contains("0.5"), "{e}");
        let mut s = rock();
        s.youngs_modulus = -1.0;
        assert!(s.validate("rock").unwrap_err().contains("materials.rock.E = -1"));
        let mut s = rock();
        s.can_fail = true;
        assert!(s.validate("rock").unwrap_err().contains("can_fail"));
    }
}
