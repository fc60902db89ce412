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
    /// Fracture energy G_F (J/m², plane strain per unit thickness): what crack growth must
    /// release per unit crack area with `fracture.growth = "energy"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture_energy: Option<f64>,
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
        for (k, v) in [
            ("cohesion", self.cohesion),
            ("tensile_strength", self.tensile_strength),
            ("fracture_energy", self.fracture_energy),
        ] {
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
            && (m.is_nan() || m <= 0.0)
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn rock() -> MaterialSpec {
        MaterialSpec {
            youngs_modulus: 10e9,
            nu: 0.27,
            rho: 2550.0,
            cohesion: None,
            friction_angle_deg: None,
            tensile_strength: None,
            weibull_shape: None,
            can_fail: false,
            fracture_energy: None,
            eos: EosParameters::default(),
        }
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
