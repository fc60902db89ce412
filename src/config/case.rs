//! The parameters of the built-in cases of cases.md (a scene's `[case]` table) and
//! their validation; what each case generates is in `crate::cases`.

use serde::{Deserialize, Serialize};

use crate::config::{Layout, Scene};

/// A built-in case and its parameters (SI; pressures positive in compression).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CaseSpec {
    /// Lining a → b bonded to rock under internal pressure (cases.md `lined-circular`).
    LinedCircular {
        /// Excavation radius b (m).
        excavation_radius: f64,
        /// Lining thickness t = b − a (m).
        lining_thickness: f64,
        /// Internal water pressure p (Pa).
        internal_pressure: f64,
    },
    /// Unlined circular hole under a far field (cases.md `kirsch`).
    Kirsch {
        /// Hole radius (m).
        radius: f64,
        /// Far field [σx, σy] (Pa, tension positive).
        far_field: [f64; 2],
        /// Pressure in the hole (Pa).
        #[serde(default)]
        internal_pressure: f64,
    },
    /// Pressurized single crack in a confined block (cases.md `crack-block`).
    CrackBlock {
        /// Crack half-length a (m).
        crack_half_length: f64,
        /// Water pressure on the crack faces (Pa).
        crack_pressure: f64,
        /// Confining pressure on the left and right faces (Pa).
        confining_pressure: f64,
    },
    /// The staged Guzeng horseshoe section (cases.md `lined-tunnel`).
    LinedTunnel {
        /// Excavation span B (m).
        span: f64,
        /// Excavation height H (m).
        height: f64,
        /// Lining thickness t (m).
        lining_thickness: f64,
        /// Depth d (m).
        depth: f64,
        /// Gravity g (m/s²).
        gravity: f64,
        /// Lateral pressure ratio λ = σ_h/σ_v.
        lateral_ratio: f64,
        /// Stress release ratio β before the lining is cast.
        stress_release_ratio: f64,
        /// Internal water pressure p (Pa).
        internal_pressure: f64,
    },
}

fn material_names(case: &CaseSpec) -> &'static [&'static str] {
    match case {
        CaseSpec::LinedCircular { .. } | CaseSpec::LinedTunnel { .. } => &["rock", "lining"],
        CaseSpec::Kirsch { .. } => &["rock"],
        CaseSpec::CrackBlock { .. } => &["block"],
    }
}

impl CaseSpec {
    /// The case's name in cases.md.
    pub fn kind_name(&self) -> &'static str {
        match self {
            CaseSpec::LinedCircular { .. } => "lined-circular",
            CaseSpec::Kirsch { .. } => "kirsch",
            CaseSpec::CrackBlock { .. } => "crack-block",
            CaseSpec::LinedTunnel { .. } => "lined-tunnel",
        }
    }

    /// Checks the parameters against the scene (materials present, geometry fits).
    pub fn validate(&self, scene: &Scene) -> Result<(), String> {
        for m in material_names(self) {
            if !scene.materials.contains_key(*m) {
                return Err(format!("case.kind = \"{}\" needs [materials.{m}]", self.kind_name()));
            }
        }
        let half = 0.5 * scene.domain.width.min(scene.domain.height);
        let positive = |k: &str, v: f64| {
            if v.is_finite() && v > 0.0 { Ok(()) } else { Err(format!("case.{k} = {v} must be positive")) }
        };
        let finite = |k: &str, v: f64| {
            if v.is_finite() { Ok(()) } else { Err(format!("case.{k} = {v} must be finite")) }
        };
        // on the lattice a layer thinner than the spacing paints a few scattered particles, not a
        // lining; fitted layers lay at least one layer across it whatever its thickness
        let at_least_one_spacing = |k: &str, v: f64| {
            if scene.domain.layout == Layout::Fitted || v >= scene.domain.dx * (1.0 - 1e-9) {
                Ok(())
            } else {
                Err(format!(
                    "case.{k} = {v} is thinner than one particle spacing domain.dx = {} of the lattice (domain.layout = \"fitted\" lays layers across it)",
                    scene.domain.dx
                ))
            }
        };
        match *self {
            CaseSpec::LinedCircular { excavation_radius, lining_thickness, internal_pressure } => {
                positive("excavation_radius", excavation_radius)?;
                positive("lining_thickness", lining_thickness)?;
                at_least_one_spacing("lining_thickness", lining_thickness)?;
                finite("internal_pressure", internal_pressure)?;
                if lining_thickness >= excavation_radius {
                    return Err(format!(
                        "case.lining_thickness = {lining_thickness} must be less than case.excavation_radius = {excavation_radius}"
                    ));
                }
                if excavation_radius >= half {
                    return Err(format!(
                        "case.excavation_radius = {excavation_radius} does not fit in the domain (half-size {half})"
                    ));
                }
            }
            CaseSpec::Kirsch { radius, far_field, internal_pressure } => {
                positive("radius", radius)?;
                finite("far_field[0]", far_field[0])?;
                finite("far_field[1]", far_field[1])?;
                finite("internal_pressure", internal_pressure)?;
                if radius >= half {
                    return Err(format!("case.radius = {radius} does not fit in the domain (half-size {half})"));
                }
            }
            CaseSpec::CrackBlock { crack_half_length, crack_pressure, confining_pressure } => {
                positive("crack_half_length", crack_half_length)?;
                finite("crack_pressure", crack_pressure)?;
                finite("confining_pressure", confining_pressure)?;
                if crack_half_length >= 0.5 * scene.domain.width {
                    return Err(format!(
                        "case.crack_half_length = {crack_half_length} must be less than half the block width {}",
                        0.5 * scene.domain.width
                    ));
                }
                let rows = (scene.domain.height / scene.domain.dx).round() as i64;
                if rows % 2 != 0 {
                    return Err(format!(
                        "domain.dx = {} puts a particle row on the crack line y = 0; choose dx so that height/dx is even",
                        scene.domain.dx
                    ));
                }
            }
            CaseSpec::LinedTunnel {
                span,
                height,
                lining_thickness,
                depth,
                gravity,
                lateral_ratio,
                stress_release_ratio,
                internal_pressure,
            } => {
                positive("span", span)?;
                positive("height", height)?;
                positive("lining_thickness", lining_thickness)?;
                at_least_one_spacing("lining_thickness", lining_thickness)?;
                finite("depth", depth)?;
                if depth < 0.0 {
                    return Err(format!("case.depth = {depth} must be non-negative"));
                }
                positive("gravity", gravity)?;
                positive("lateral_ratio", lateral_ratio)?;
                finite("internal_pressure", internal_pressure)?;
                if !(0.0..=1.0).contains(&stress_release_ratio) {
                    return Err(format!("case.stress_release_ratio = {stress_release_ratio} must lie in [0, 1]"));
                }
                if height <= span {
                    return Err(format!("case.height = {height} must exceed case.span = {span} (a horseshoe)"));
                }
                if lining_thickness >= 0.5 * span {
                    return Err(format!(
                        "case.lining_thickness = {lining_thickness} is thicker than the opening allows (half-span {})",
                        0.5 * span
                    ));
                }
                if 0.5 * height >= half {
                    return Err(format!("case.height = {height} does not fit in the domain (half-size {half})"));
                }
            }
        }
        Ok(())
    }
}
