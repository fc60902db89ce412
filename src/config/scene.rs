//! Scenes: the TOML description of a run (domain and dx, materials, regions from
//! shapes or from a built-in case, boundary conditions, stages, solver settings,
//! outputs). Unknown keys are rejected; every error names the key and the value.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::config::BoundarySpec;
use crate::config::CaseSpec;
use crate::config::MaterialSpec;
use crate::geometry::Shape;

/// A complete scene.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Short name (used for output file names).
    pub name: String,
    /// What the scene models.
    #[serde(default)]
    pub description: String,
    /// The rectangular model, centred on the origin, and the particle spacing.
    pub domain: Domain,
    /// Numerical settings.
    #[serde(default)]
    pub solver: SolverSettings,
    /// Materials by name.
    pub materials: BTreeMap<String, MaterialSpec>,
    /// A built-in case of cases.md that generates regions, boundary, cracks and stages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub case: Option<CaseSpec>,
    /// Regions painted in order on the particle lattice (later ones win).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub regions: Vec<RegionSpec>,
    /// Edge conditions (required unless a case gives them).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub boundary: Option<BoundarySpec>,
    /// Pre-existing cracks (line segments with an internal pressure).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub cracks: Vec<CrackSpec>,
    /// Initial state.
    #[serde(default)]
    pub initial: InitialSpec,
    /// Load stages, run in order (none: one stage with the scene as given).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub stages: Vec<StageSpec>,
    /// What to write.
    #[serde(default)]
    pub output: OutputSpec,
    /// Brittle failure and the quasi-static pressurization (paper §3.2–§4.3); absent: elastic.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fracture: Option<FractureSpec>,
}

/// Failure, water following the cracks, and the pressure increments of the last stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FractureSpec {
    /// Increment Δp of the internal water pressure (Pa).
    pub pressure_step: f64,
    /// Pressure below the first increment (Pa): the increments are p_start + k Δp, k ≥ 1.
    pub pressure_start: f64,
    /// Largest internal pressure p_max tried (Pa).
    pub pressure_max: f64,
    /// Search radius d_t of the water group (m); 0 means 2.5 dx. Must exceed 2 dx (paper §4.3).
    pub water_search_radius: f64,
    /// Seed of the Weibull draws.
    pub seed: u64,
    /// Stop when this many particles have failed (0 = no limit).
    pub max_failed: usize,
    /// Failure–relaxation rounds allowed at one pressure.
    pub max_rounds: usize,
    /// How the pressure rises: "events" (the next failure pressure found exactly from the
    /// state's linear response to the pressure, one most critical particle at a time) or
    /// "increments" (p_start + k Δp, every violator failing at once).
    pub protocol: PressureProtocol,
    /// What a particle at a crack front must meet to fail: "strength" (the paper's criterion
    /// alone) or "energy" (the strength criterion and a release of at least G_F per unit
    /// crack area, `crate::protocol::energy`; cases.md 'Fracture energy').
    #[serde(skip_serializing_if = "CrackGrowth::is_strength")]
    pub growth: CrackGrowth,
    /// With `growth = "energy"`: the radius, in the candidate's particle spacings, of the
    /// patch on which the release of a trial failure is solved with the rest of the model
    /// held; 0 solves it on the whole model (exact for the discretisation, one factorisation
    /// per trial).
    pub release_radius: f64,
    /// Whether a failed particle cuts the pairs of solids that cross its crack segment (a
    /// cracking particle: `crate::sph::failure::crack_segment`), so its two sides separate; the default
    /// is on with `growth = "energy"`, whose release is that of a crack extension, and off with
    /// `growth = "strength"` (the paper: a failed particle only stops interacting).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub opaque_failures: Option<bool>,
}

/// What governs the growth of a crack from its tips (`fracture.growth`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CrackGrowth {
    /// The strength criterion of paper eqs. 12–13 everywhere.
    #[default]
    Strength,
    /// At a crack front the strength criterion and the fracture energy together (coupled
    /// criterion); initiation away from cracks by strength.
    Energy,
}

impl CrackGrowth {
    fn is_strength(&self) -> bool {
        *self == CrackGrowth::Strength
    }

    /// The name in scenes and reports.
    pub fn name(self) -> &'static str {
        match self {
            CrackGrowth::Strength => "strength",
            CrackGrowth::Energy => "energy",
        }
    }
}

/// How a fracturing run raises the internal water pressure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PressureProtocol {
    /// Event-driven: the smallest pressure at which an intact particle fails, from the
    /// affine dependence of the state on the pressure between topology changes.
    Events,
    /// Fixed increments Δp.
    Increments,
}

impl Default for FractureSpec {
    fn default() -> Self {
        Self {
            pressure_step: 0.05e6,
            pressure_start: 0.0,
            pressure_max: 10.0e6,
            water_search_radius: 0.0,
            seed: 1,
            max_failed: 0,
            max_rounds: 200,
            protocol: PressureProtocol::Events,
            growth: CrackGrowth::Strength,
            release_radius: DEFAULT_RELEASE_RADIUS,
            opaque_failures: None,
        }
    }
}

/// Default `fracture.release_radius` (particle spacings).
pub const DEFAULT_RELEASE_RADIUS: f64 = 20.0;

/// Most pressure increments a fracturing run may take from p_start to p_max.
pub const MAX_PRESSURE_INCREMENTS: u32 = 10_000;

impl FractureSpec {
    /// Whether failed particles cut the pairs through them (`opaque_failures`, by default with
    /// energy growth).
    pub fn opaque_failures(&self) -> bool {
        self.opaque_failures.unwrap_or(self.growth == CrackGrowth::Energy)
    }

    /// d_t for spacing dx.
    pub fn search_radius(&self, dx: f64) -> f64 {
        if self.water_search_radius > 0.0 { self.water_search_radius } else { 2.5 * dx }
    }

    fn check(&self, dx: f64) -> Result<(), String> {
        if !(self.pressure_step.is_finite() && self.pressure_step > 0.0) {
            return Err(format!("fracture.pressure_step = {} must be positive", self.pressure_step));
        }
        if !(self.pressure_start.is_finite() && self.pressure_start >= 0.0) {
            return Err(format!("fracture.pressure_start = {} must be non-negative", self.pressure_start));
        }
        if !(self.pressure_max.is_finite() && self.pressure_max >= self.pressure_start + self.pressure_step) {
            return Err(format!(
                "fracture.pressure_max = {} must be at least fracture.pressure_start + fracture.pressure_step = {}",
                self.pressure_max,
                self.pressure_start + self.pressure_step
            ));
        }
        let increments = (self.pressure_max - self.pressure_start) / self.pressure_step;
        if increments > MAX_PRESSURE_INCREMENTS as f64 {
            return Err(format!(
                "fracture.pressure_step = {} needs {increments:.0} increments to fracture.pressure_max = {}; at most {MAX_PRESSURE_INCREMENTS} (raise the step or lower p_max)",
                self.pressure_step, self.pressure_max
            ));
        }
        let d_t = self.search_radius(dx);
        if !(d_t.is_finite() && d_t > 2.0 * dx) {
            return Err(format!("fracture.water_search_radius = {d_t} must exceed 2 dx = {} (paper §4.3)", 2.0 * dx));
        }
        if self.max_rounds == 0 {
            return Err("fracture.max_rounds = 0 must be positive".into());
        }
        if !(self.release_radius == 0.0 || (self.release_radius.is_finite() && self.release_radius >= 3.0)) {
            return Err(format!(
                "fracture.release_radius = {} must be 0 (the whole model) or at least 3 particle spacings",
                self.release_radius
            ));
        }
        Ok(())
    }
}

/// The model rectangle [−W/2, W/2] × [−H/2, H/2] and the lattice spacing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Width W (m).
    pub width: f64,
    /// Height H (m).
    pub height: f64,
    /// Particle spacing dx (m); must divide W and H.
    pub dx: f64,
    /// How the particles are laid out; the four keys below describe the fitted layout and are
    /// ignored by the lattice (so `domain.layout = "lattice"` reproduces a lattice run of any
    /// scene).
    #[serde(default, skip_serializing_if = "Layout::is_lattice")]
    pub layout: Layout,
    /// Fitted layout: layers of thickness dx beyond the outermost and the innermost outline.
    #[serde(default = "default_fitted_layers", skip_serializing_if = "is_default_fitted_layers")]
    pub fitted_layers: usize,
    /// Fitted layout: layers across each gap between two outlines (the lining); 0 for the gap
    /// over dx, rounded (at least one).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub lining_layers: usize,
    /// Fitted layout: particle spacing at the fitted outlines (m), growing by `growth` per layer
    /// away from them up to dx; absent for dx (no grading).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_dx: Option<f64>,
    /// Fitted layout: ratio of the thicknesses of successive graded layers.
    #[serde(default = "default_growth", skip_serializing_if = "is_default_growth")]
    pub growth: f64,
}

/// The particle layout (`domain.layout`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    /// The regular lattice of spacing dx (curved surfaces that are void from the start cut
    /// their cells; outlines excavated by a stage are staircases).
    #[default]
    Lattice,
    /// Particles in layers along the curved outlines of the regions, blending into the lattice
    /// (`crate::model::layout`).
    Fitted,
}

impl Layout {
    fn is_lattice(&self) -> bool {
        *self == Layout::Lattice
    }
}

fn default_fitted_layers() -> usize {
    4
}

fn is_default_fitted_layers(n: &usize) -> bool {
    *n == default_fitted_layers()
}

fn default_growth() -> f64 {
    1.25
}

fn is_default_growth(g: &f64) -> bool {
    *g == default_growth()
}

impl Domain {
    /// The spacing at the fitted outlines: `near_dx`, or dx without grading.
    pub fn near_spacing(&self) -> f64 {
        self.near_dx.unwrap_or(self.dx)
    }
}

fn is_true(b: &bool) -> bool {
    *b
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// A region of the lattice: solid of a material, or a void carrying a pressure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Name (the `group` of its particles).
    pub name: String,
    /// Where it is; absent means everywhere.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<Shape>,
    /// Material of the solid; absent means a void.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub material: Option<String>,
    /// Pressure carried by a void (water), Pa, positive in compression.
    #[serde(default)]
    pub pressure: f64,
}

/// A straight crack: particle pairs whose connecting segment crosses it do not
/// interact, and each sees the crack's water pressure instead of the other.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrackSpec {
    /// One end.
    pub a: [f64; 2],
    /// The other end.
    pub b: [f64; 2],
    /// Water pressure on both faces (Pa, positive in compression).
    #[serde(default)]
    pub pressure: f64,
}

/// The state before the first stage.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Uniform in-plane stress [σxx, σyy, σxy] of every solid particle (σzz = ν(σxx + σyy)).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress: Option<[f64; 3]>,
    /// Initial velocities by shape.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub velocity: Vec<VelocitySpec>,
}

/// An initial velocity in a shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocitySpec {
    /// Where.
    pub shape: Shape,
    /// Velocity (m/s).
    pub velocity: [f64; 2],
}

/// One stage: actions on regions (paper §4.2, birth and death), then relaxation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StageSpec {
    /// Name.
    pub name: String,
    /// What changes at the start of the stage.
    #[serde(default)]
    pub actions: Vec<StageAction>,
}

/// A change at the start of a stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "action", rename_all = "kebab-case", deny_unknown_fields)]
pub enum StageAction {
    /// Death: the region's solid particles become voids carrying `stress` [σxx, σyy, σxy]
    /// (a fictitious support; [0, 0, 0] is free).
    Excavate {
        /// Region name.
        region: String,
        /// Carried stress.
        #[serde(default)]
        stress: [f64; 3],
    },
    /// Birth: the region's particles become solid of `material`, stress-free and at rest.
    Activate {
        /// Region name.
        region: String,
        /// Material name.
        material: String,
    },
    /// The region's voids carry water at `pressure` (Pa, positive in compression).
    Pressurize {
        /// Region name.
        region: String,
        /// Pressure.
        pressure: f64,
    },
}

/// Damping of the dynamic relaxation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Damping {
    /// Kinetic damping: all velocities are zeroed at each peak of the kinetic energy.
    Kinetic,
    /// Viscous damping a −= c v with c = `damping_ratio` · 2 ω, ω the lowest active frequency
    /// estimated every step by the Rayleigh quotient (adaptive dynamic relaxation, Underwood 1983).
    Viscous,
    /// No damping (dynamic runs).
    None,
}

/// How the in-situ stress is established.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum InSitu {
    /// Every particle starts at σ0 with matching edge tractions: exact equilibrium.
    Initial,
    /// The paper's §5.3 schedule: edge tractions ramped over 1000 steps, held 3000.
    Ramp,
}

/// Kinematics of the stress update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kinematics {
    /// Kernel gradients, correction and volumes of the configuration at the last
    /// neighbour rebuild (a particle moved 0.1 dx) or stage change, and the Jaumann spin
    /// terms dropped: the small-strain linear elasticity of the FEM reference. Without this,
    /// a pre-stress of tens of MPa drives the near zero-energy rotation modes unstable
    /// through the geometric and spin terms.
    SmallStrain,
    /// Fully updated Lagrangian: kernels and volumes at the current positions every step,
    /// the full Jaumann rate (paper eqs. 5–7).
    Updated,
}

/// How a quasi-static stage reaches equilibrium.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The tangent stiffness K of the SPH operator assembled and factorised, Newton
    /// iterations on the force operator to round-off (`crate::protocol::direct`).
    Direct,
    /// Dynamic relaxation to `solver.tolerance` (`crate::protocol::relaxation`).
    Relaxation,
}

/// Quasi-static (each stage relaxed to equilibrium) or dynamic (fixed duration).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Dynamic relaxation of each stage to the residual tolerance.
    QuasiStatic,
    /// Explicit dynamics for `duration` seconds per stage, no damping unless set.
    Dynamic,
    /// The paper's step schedule (§5.3): each stage runs exactly `stage_steps` steps of
    /// damped relaxation (balance 4000, excavation at 4000, lining at 5000, water at 6000),
    /// failure checked after every step, the water at its full pressure.
    PaperSteps,
}

/// Numerical settings (every key optional).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSettings {
    /// Kernel name (see `iksph kernels`): cubic-spline, wendland-c2, quintic-spline; checked
    /// against the kernel registry when the model is built.
    pub kernel: String,
    /// Smoothing length over spacing κ = h/dx (the paper uses 1).
    pub kappa: f64,
    /// Kernel-gradient correction (Bonet–Lok / Randles–Libersky) of the velocity gradient.
    pub correction: bool,
    /// Small-strain or fully updated-Lagrangian kinematics.
    pub kinematics: Kinematics,
    /// Courant number of dt = CFL h / (c_p + |v|max).
    pub cfl: f64,
    /// Monaghan artificial viscosity α.
    pub viscosity_alpha: f64,
    /// Monaghan artificial viscosity β.
    pub viscosity_beta: f64,
    /// Gray–Monaghan–Swift artificial stress ε (0 = off).
    pub artificial_stress: f64,
    /// How water particles load the solid: "isotropic" (−p_w I) or "directional" (paper eq. 11).
    pub water_form: WaterForm,
    /// Hourglass control α: penalty on the part of the stage displacement that the
    /// particle's linear field does not explain, relative to the shear modulus (0 = off).
    pub hourglass: f64,
    /// At a bonded material interface, take each particle's stress from its own side's strain
    /// (`crate::sph::interface`) instead of from the corrected gradient's blend of both
    /// materials' strains. Only on the fitted layout, whose layers put every outline midway
    /// between two of them; the lattice's staircase has no such interface, and lattice runs
    /// reproduce the earlier results.
    pub interface_strain: bool,
    /// Integrate the energy equation (needed only when a material has Γ > 0).
    pub energy: bool,
    /// Quasi-static or dynamic.
    pub mode: Mode,
    /// How quasi-static stages are solved: "direct" (default) or "relaxation"; dynamic and
    /// paper-steps runs always step in time.
    pub method: Method,
    /// With the direct solve: after a topology change (failures), keep the factor of an
    /// earlier topology as the preconditioner of GMRES on the new K while it converges within
    /// `crate::protocol::direct::STALE_FACTOR_ITERATIONS`, instead of factorising anew.
    #[serde(skip_serializing_if = "is_true")]
    pub factor_reuse: bool,
    /// Duration of each stage in dynamic mode (s).
    pub duration: f64,
    /// Steps of each stage in `paper-steps` mode (the last entry repeats).
    pub stage_steps: Vec<u64>,
    /// Damping of the relaxation.
    pub damping: Damping,
    /// Fraction of critical damping of the lowest mode (viscous damping).
    pub damping_ratio: f64,
    /// Relative residual force at which a stage is in equilibrium.
    pub tolerance: f64,
    /// Step limit per stage.
    pub max_steps: u64,
    /// Worker threads (0 = all cores).
    pub threads: usize,
    /// In-situ stress: initial state or the paper's ramp.
    pub in_situ: InSitu,
}

/// Default hourglass control α (measured in the README's hourglass table).
pub const HOURGLASS_DEFAULT: f64 = 1.0;

impl Default for SolverSettings {
    fn default() -> Self {
        Self {
            kernel: "cubic-spline".into(),
            kappa: 1.3,
            correction: true,
            kinematics: Kinematics::SmallStrain,
            cfl: 0.3,
            viscosity_alpha: 0.0,
            viscosity_beta: 0.0,
            artificial_stress: 0.0,
            hourglass: HOURGLASS_DEFAULT,
            water_form: WaterForm::Isotropic,
            interface_strain: true,
            energy: false,
            mode: Mode::QuasiStatic,
            method: Method::Direct,
            factor_reuse: true,
            duration: 0.0,
            stage_steps: vec![4000, 1000, 1000, 4000],
            damping: Damping::Viscous,
            damping_ratio: 1.0,
            tolerance: 1e-4,
            max_steps: 200_000,
            threads: 0,
            in_situ: InSitu::Initial,
        }
    }
}

impl SolverSettings {
    /// The worker threads on a machine with `cores` cores: `threads`, or all cores for 0,
    /// capped at `cores` (more threads than cores only add switching), with the warning
    /// to show when the cap applies.
    pub fn worker_threads(&self, cores: usize) -> (usize, Option<String>) {
        let cores = cores.max(1);
        match self.threads {
            0 => (cores, None),
            t if t > cores => (cores, Some(format!("solver.threads = {t} exceeds the {cores} cores; using {cores}"))),
            t => (t, None),
        }
    }

    /// Whether quasi-static stages are solved directly (method direct, quasi-static mode).
    pub fn direct(&self) -> bool {
        self.method == Method::Direct && self.mode == Mode::QuasiStatic
    }

    fn check(&self) -> Result<(), String> {
        let positive = [("kappa", self.kappa), ("cfl", self.cfl), ("tolerance", self.tolerance)];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("solver.{k} = {v} must be positive"));
            }
        }
        if self.tolerance >= 1.0 {
            return Err(format!(
                "solver.tolerance = {} must be below 1 (the residual is relative to the stage's largest force)",
                self.tolerance
            ));
        }
        if self.cfl > 2.0 {
            return Err(format!("solver.cfl = {} must not exceed 2", self.cfl));
        }
        for (k, v) in [
            ("viscosity_alpha", self.viscosity_alpha),
            ("viscosity_beta", self.viscosity_beta),
            ("artificial_stress", self.artificial_stress),
            ("hourglass", self.hourglass),
            ("damping_ratio", self.damping_ratio),
            ("duration", self.duration),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("solver.{k} = {v} must be non-negative"));
            }
        }
        if self.max_steps == 0 {
            return Err("solver.max_steps = 0 must be positive".into());
        }
        if self.mode == Mode::PaperSteps && (self.stage_steps.is_empty() || self.stage_steps.contains(&0)) {
            return Err(format!(
                "solver.stage_steps = {:?} must be a non-empty list of positive step counts",
                self.stage_steps
            ));
        }
        if self.direct() && self.kinematics != Kinematics::SmallStrain {
            return Err(
                "solver.method = \"direct\" needs solver.kinematics = \"small-strain\" (the direct solve linearises the kinematics); set solver.method = \"relaxation\" for updated-Lagrangian runs".into(),
            );
        }
        if self.mode == Mode::Dynamic && self.duration <= 0.0 {
            return Err(format!("solver.duration = {} must be positive in dynamic mode", self.duration));
        }
        Ok(())
    }
}

/// Snapshot and history output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSpec {
    /// Write a VTU snapshot at the end of every stage (and of the initial state).
    pub stage_snapshots: bool,
    /// Also write a snapshot every this many steps (0 = never).
    pub snapshot_every: u64,
    /// Write a history row every this many steps.
    pub history_every: u64,
}

impl Default for OutputSpec {
    fn default() -> Self {
        Self { stage_snapshots: true, snapshot_every: 0, history_every: 100 }
    }
}

/// A scene error: the message names the key and the value.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneError(pub String);

impl std::fmt::Display for SceneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.0)
    }
}

impl std::error::Error for SceneError {}

impl Scene {
    /// Parses a scene from TOML text, applies `key=value` overrides (dotted keys,
    /// values in TOML syntax, bare words taken as strings) and validates it.
    pub fn from_toml(text: &str, overrides: &[String]) -> Result<Scene, SceneError> {
        let mut value: toml::Table = toml::from_str(text).map_err(|e| SceneError(format!("scene: {e}")))?;
        for o in overrides {
            apply_override(&mut value, o)?;
        }
        let scene: Scene = serde_path_to_error::deserialize(toml::Value::Table(value)).map_err(|e| {
            let path = e.path().to_string();
            let message = e.inner().message().to_string();
            let from_set = overrides.iter().filter_map(|o| o.split_once('=')).any(|(k, _)| {
                let k = k.trim();
                k == path || path.starts_with(&format!("{k}.")) || k.starts_with(&format!("{path}."))
            });
            let line = if from_set {
                " (from --set)".to_string()
            } else {
                key_line(text, &path).map_or(String::new(), |n| format!(" (line {n})"))
            };
            SceneError(if path == "." { format!("scene: {message}") } else { format!("{path}{line}: {message}") })
        })?;
        scene.validate()?;
        Ok(scene)
    }

    /// The scene as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a scene serialises to TOML")
    }

    /// Checks everything that deserialisation cannot.
    pub fn validate(&self) -> Result<(), SceneError> {
        let e = SceneError;
        check_name(&self.name).map_err(e)?;
        let d = self.domain;
        for (k, v) in [("width", d.width), ("height", d.height), ("dx", d.dx)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(e(format!("domain.{k} = {v} must be positive")));
            }
        }
        for (k, v) in [("width", d.width), ("height", d.height)] {
            let n = (v / d.dx).round();
            if n < 4.0 || (n * d.dx - v).abs() > 1e-9 * v {
                return Err(e(format!("domain.dx = {} must divide domain.{k} = {v} into at least 4 cells", d.dx)));
            }
        }
        // the range only binds the fitted layout (the lattice ignores near_dx, so a lattice run
        // at any dx of a scene with a fitted default stays possible)
        if let Some(v) = d.near_dx
            && !(v.is_finite() && v > 0.0 && (d.layout == Layout::Lattice || (v >= d.dx / 20.0 && v <= d.dx)))
        {
            return Err(e(format!(
                "domain.near_dx = {v} must lie between domain.dx / 20 = {} and domain.dx = {} (the far-field lattice spacing)",
                d.dx / 20.0,
                d.dx
            )));
        }
        if !(d.growth > 1.0 && d.growth <= 2.0) {
            return Err(e(format!("domain.growth = {} must be greater than 1 and at most 2", d.growth)));
        }
        if !(1..=20).contains(&d.fitted_layers) {
            return Err(e(format!("domain.fitted_layers = {} must be between 1 and 20", d.fitted_layers)));
        }
        if d.lining_layers > 100 {
            return Err(e(format!("domain.lining_layers = {} must be at most 100", d.lining_layers)));
        }
        if d.width / d.dx * d.height / d.dx > 2.0e7 {
            return Err(e(format!("domain.dx = {} gives more than 20 million particles", d.dx)));
        }
        self.solver.check().map_err(e)?;
        if let Some(f) = &self.fracture {
            f.check(d.dx).map_err(e)?;
        }
        for (name, m) in &self.materials {
            m.validate(name).map_err(e)?;
        }
        if let Some(f) = self.fracture.as_ref().filter(|f| f.growth == CrackGrowth::Energy) {
            if !self.solver.direct() {
                return Err(e(format!(
                    "fracture.growth = \"energy\" measures each release with the direct solve: it needs solver.method = \"direct\" and solver.mode = \"quasi-static\" (got {:?}, {:?})",
                    self.solver.method, self.solver.mode
                )));
            }
            if f.protocol != PressureProtocol::Events {
                return Err(e("fracture.growth = \"energy\" needs fracture.protocol = \"events\"".into()));
            }
            for (name, m) in self.materials.iter().filter(|(_, m)| m.can_fail) {
                if !m.fracture_energy.is_some_and(|g| g > 0.0) {
                    return Err(e(format!(
                        "materials.{name}.fracture_energy = {} must be positive with fracture.growth = \"energy\" (J/m²; cases.md 'Fracture energy')",
                        m.fracture_energy.map_or("(missing)".to_string(), |g| g.to_string())
                    )));
                }
            }
        }
        match &self.case {
            Some(case) => {
                if !self.regions.is_empty()
                    || self.boundary.is_some()
                    || !self.cracks.is_empty()
                    || !self.stages.is_empty()
                {
                    return Err(e(format!(
                        "case.kind = \"{}\" generates regions, boundary, cracks and stages; remove those tables or the case",
                        case.kind_name()
                    )));
                }
                case.validate(self).map_err(e)?;
            }
            None => {
                if self.regions.is_empty() {
                    return Err(e("regions: a scene without a case needs at least one region".into()));
                }
                if self.boundary.is_none() {
                    return Err(e(
                        "boundary: a scene without a case needs [boundary] with left, right, bottom, top".into()
                    ));
                }
            }
        }
        let half = [d.width / 2.0, d.height / 2.0];
        for (k, r) in self.regions.iter().enumerate() {
            if self.regions[..k].iter().any(|o| o.name == r.name) {
                return Err(e(format!("regions[{k}].name = \"{}\" is used by an earlier region", r.name)));
            }
            if let Some(m) = &r.material
                && !self.materials.contains_key(m)
            {
                return Err(e(format!("regions[{k}].material = \"{m}\" is not in [materials]")));
            }
            if let Some(s) = &r.shape {
                s.validate().map_err(|m| e(format!("regions[{k}].shape: {m}")))?;
                check_inside(s, half).map_err(|m| e(format!("regions[{k}].shape: {m}")))?;
            }
            if !(r.pressure.is_finite()) {
                return Err(e(format!("regions[{k}].pressure = {} must be finite", r.pressure)));
            }
        }
        for (k, c) in self.cracks.iter().enumerate() {
            for p in [c.a, c.b] {
                if p[0].abs() >= half[0] || p[1].abs() >= half[1] {
                    return Err(e(format!("cracks[{k}]: end {p:?} lies outside the domain")));
                }
            }
            if c.a == c.b {
                return Err(e(format!("cracks[{k}]: a = b = {:?} has zero length", c.a)));
            }
        }
        let names: Vec<&str> = self.regions.iter().map(|r| r.name.as_str()).collect();
        for (k, s) in self.stages.iter().enumerate() {
            for a in &s.actions {
                let (region, material) = match a {
                    StageAction::Excavate { region, .. } | StageAction::Pressurize { region, .. } => (region, None),
                    StageAction::Activate { region, material } => (region, Some(material)),
                };
                if !names.contains(&region.as_str()) {
                    return Err(e(format!("stages[{k}].actions: region = \"{region}\" is not a region")));
                }
                if let Some(m) = material
                    && !self.materials.contains_key(m)
                {
                    return Err(e(format!("stages[{k}].actions: material = \"{m}\" is not in [materials]")));
                }
            }
        }
        Ok(())
    }
}

/// Longest scene name: the output files are named after it.
pub const MAX_NAME_LENGTH: usize = 100;

/// A scene name is a plain file name (the run's files are named after it and must stay
/// inside the output directory): not empty, no path separator, no `..`, no control
/// character, at most [`MAX_NAME_LENGTH`] characters.
fn check_name(name: &str) -> Result<(), String> {
    let why = if name.trim().is_empty() {
        Some("must not be empty".to_string())
    } else if name.contains(['/', '\\']) || name.contains("..") {
        Some("must be a plain file name (no '/', '\\' or '..')".to_string())
    } else if name.chars().any(char::is_control) {
        Some("must not contain control characters".to_string())
    } else if name.chars().count() > MAX_NAME_LENGTH {
        Some(format!("is longer than {MAX_NAME_LENGTH} characters"))
    } else {
        None
    };
    match why {
        Some(why) => Err(format!("name = {name:?} {why}")),
        None => Ok(()),
    }
}

fn check_inside(s: &Shape, half: [f64; 2]) -> Result<(), String> {
    if matches!(s, Shape::Rectangle { .. }) {
        return Ok(()); // rectangles may cover the whole model
    }
    let (lo, hi) = s.bounding_box();
    if lo[0] < -half[0] - 1e-12 || lo[1] < -half[1] - 1e-12 || hi[0] > half[0] + 1e-12 || hi[1] > half[1] + 1e-12 {
        return Err(format!("extends to {lo:?}..{hi:?}, outside the domain ±{half:?}"));
    }
    Ok(())
}

/// The line (1-based) of the key at `path` (`a.b.c`) in a scene's text, when one line
/// assigns that key (`c = …`) and none other does; None otherwise (e.g. set by `--set`).
fn key_line(text: &str, path: &str) -> Option<usize> {
    let last = path.rsplit('.').next()?.trim_end_matches(']');
    let last = last.rsplit('[').next()?;
    let mut found = text.lines().enumerate().filter(|(_, l)| {
        let l = l.trim_start();
        l.strip_prefix(last).is_some_and(|rest| rest.trim_start().starts_with('='))
    });
    match (found.next(), found.next()) {
        (Some((n, _)), None) => Some(n + 1),
        _ => None,
    }
}

/// Applies one `key=value` override to a parsed TOML table.
fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), SceneError> {
    let Some((key, raw)) = assignment.split_once('=') else {
        return Err(SceneError(format!("--set {assignment}: expected key=value")));
    };
    let key = key.trim();
    let raw = raw.trim();
    let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {raw}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    // TOML has no infinite literal like 1e400: a number too large for f64 is not a string
    if let toml::Value::String(s) = &value
        && s.parse::<f64>().is_ok_and(|v| !v.is_finite())
        && !["inf", "+inf", "-inf", "nan"].contains(&s.to_ascii_lowercase().as_str())
    {
        return Err(SceneError(format!("{} = {raw} is not a finite number (out of range for f64)", key.trim())));
    }
    let parts: Vec<&str> = key.split('.').collect();
    let mut cur = table;
    for (n, part) in parts.iter().enumerate() {
        if part.is_empty() {
            return Err(SceneError(format!("--set {assignment}: empty key segment")));
        }
        if n + 1 == parts.len() {
            cur.insert(part.to_string(), value);
            return Ok(());
        }
        let entry = cur.entry(part.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| SceneError(format!("--set {assignment}: {part} is not a table")))?;
    }
    Ok(())
}

/// How water acts on the solid particles next to it (paper §3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaterForm {
    /// A water particle carries −p_w I: the full pressure on every face it touches.
    #[default]
    Isotropic,
    /// Paper eq. 11: water particle j acts on solid i with σp = −p_w n_ij ⊗ n_ij,
    /// n_ij the unit vector from j to i (eqs. 8–10).
    Directional,
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
name = "block"
[domain]
width = 1.0
height = 1.0
dx = 0.1
[materials.block]
E = 10e9
nu = 0.25
rho = 2500
[[regions]]
name = "block"
material = "block"
[boundary]
left = { type = "roller" }
right = { type = "traction", traction = [-1e6, 0] }
bottom = { type = "roller" }
top = { type = "traction", traction = [0, -1e6] }
"#;

    #[test]
    fn minimal_scene_parses() {
        let s = Scene::from_toml(MINIMAL, &[]).unwrap();
        assert_eq!(s.solver.kernel, "cubic-spline");
        assert_eq!(s.regions.len(), 1);
    }

    #[test]
    fn overrides_reach_nested_keys() {
        let s = Scene::from_toml(MINIMAL, &["solver.kappa=1.0".into(), "solver.kernel=wendland-c2".into()]).unwrap();
        assert_eq!(s.solver.kappa, 1.0);
        assert_eq!(s.solver.kernel, "wendland-c2");
    }

    #[test]
    fn threads_above_the_cores_are_capped_with_a_warning() {
        let s = |threads| SolverSettings { threads, ..Default::default() };
        assert_eq!(s(0).worker_threads(4), (4, None));
        assert_eq!(s(2).worker_threads(4), (2, None));
        let (n, w) = s(64).worker_threads(4);
        assert_eq!(n, 4);
        assert!(w.unwrap().contains("solver.threads = 64 exceeds the 4 cores"));
    }

    #[test]
    fn errors_name_the_key_and_value() {
        let bad = |o: &str| Scene::from_toml(MINIMAL, &[o.to_string()]).unwrap_err().0;
        assert!(bad("materials.block.nu=0.5").contains("materials.block.nu = 0.5"));
        assert!(bad("domain.dx=-0.1").contains("domain.dx = -0.1"));
        assert!(bad("domain.dx=0.3").contains("domain.dx = 0.3"));
        assert!(bad("materials.block.E=0").contains("materials.block.E = 0"));
        let unknown = bad("solver.kapa=1.0");
        assert!(unknown.contains("kapa"), "{unknown}");
    }

    #[test]
    fn the_near_spacing_range_binds_the_fitted_layout_only() {
        let with = |o: &[&str]| Scene::from_toml(MINIMAL, &o.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        let fitted = "domain.layout=\"fitted\"";
        let too_fine = with(&[fitted, "domain.near_dx=0.001"]).unwrap_err().0;
        assert!(too_fine.contains("domain.near_dx = 0.001") && too_fine.contains("domain.dx / 20"), "{too_fine}");
        assert!(with(&[fitted, "domain.near_dx=0.2"]).is_err());
        assert!(with(&[fitted, "domain.near_dx=0.005"]).is_ok());
        assert!(with(&["domain.near_dx=0.001"]).is_ok(), "the lattice ignores near_dx");
        assert!(with(&["domain.near_dx=-0.001"]).unwrap_err().0.contains("domain.near_dx = -0.001"));
    }

    #[test]
    fn round_trip_through_toml() {
        let s = Scene::from_toml(MINIMAL, &[]).unwrap();
        let again = Scene::from_toml(&s.to_toml(), &[]).unwrap();
        assert_eq!(s, again);
    }
}
