//! The particle state: one particle per lattice cell of the model, stored as
//! structure-of-arrays. A particle is either *solid* (it moves and deforms) or
//! *void*: a non-moving carrier of a prescribed stress that completes the kernel
//! support of its solid neighbours — excavated core with its fictitious support,
//! water at pressure p_w, a dry fissure, or free space (zero stress).

use serde::Serialize;

use crate::sph::stress::Stress;

/// Whether a particle deforms or only carries a prescribed stress.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Part of the deforming solid (ξ = 1).
    Solid,
    /// A stress carrier: excavated, failed (ξ = 0) or water.
    Void,
}

/// How a particle failed (paper §3.2, cases.md failure criterion).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FailureMode {
    /// Intact.
    #[default]
    None,
    /// Tension cut-off σ1 ≥ σ_t.
    Tensile,
    /// Mohr–Coulomb.
    Shear,
    /// Cut off from the body by failed neighbours (at most two intact solids among its
    /// eight lattice neighbours): removed with them, not by its own stress.
    Detached,
}

impl FailureMode {
    /// Code written to the `failure_mode` output array: 0 intact, 1 tensile, 2 shear, 3 detached.
    pub fn code(self) -> u8 {
        match self {
            FailureMode::None => 0,
            FailureMode::Tensile => 1,
            FailureMode::Shear => 2,
            FailureMode::Detached => 3,
        }
    }
}

/// Strength of one particle (Pa, degrees); cases.md 'Failure criterion'.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Strength {
    /// Tensile strength σ_t (tension cut-off).
    pub tensile: f64,
    /// Cohesion c of the Mohr–Coulomb line.
    pub cohesion: f64,
    /// Friction angle φ (degrees).
    pub friction_angle_deg: f64,
}

/// Group of a particle in the group discrimination of paper §4.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Group {
    /// Intact solid, excavated or free void: neither water nor fissure.
    #[default]
    None,
    /// Water group W: carries the water pressure.
    Water,
    /// Fissure group F: failed, dry (traction-free).
    Fissure,
}

impl Group {
    /// Code written to the `water_group` output array: 0 none, 1 water, 2 dry fissure.
    pub fn code(self) -> u8 {
        match self {
            Group::None => 0,
            Group::Water => 1,
            Group::Fissure => 2,
        }
    }
}

/// Index meaning "no material" (void particles that never were solid).
pub const NO_MATERIAL: u32 = u32::MAX;

/// The particles of a model (structure of arrays, index = particle id).
#[derive(Debug, Clone, Default)]
pub struct Particles {
    /// Current position x (m).
    pub position: Vec<[f64; 2]>,
    /// Position at birth; displacement = position − reference (m).
    pub reference: Vec<[f64; 2]>,
    /// Velocity v (m/s), held at half steps by the leapfrog integrator.
    pub velocity: Vec<[f64; 2]>,
    /// Acceleration from the last force evaluation (m/s²).
    pub acceleration: Vec<[f64; 2]>,
    /// Region index (the scene's `regions`, in order), the `group` output array.
    pub region: Vec<u16>,
    /// Material index, or [`NO_MATERIAL`].
    pub material: Vec<u32>,
    /// Solid or void.
    pub phase: Vec<Phase>,
    /// Volume at birth V0 (m² per metre of thickness): dx², or the solid part of a
    /// lattice cell cut by a solid–void boundary.
    pub volume: Vec<f64>,
    /// Mass m = ρ0 V0 (kg per metre of thickness).
    pub mass: Vec<f64>,
    /// Density ρ (kg/m³).
    pub density: Vec<f64>,
    /// Density at birth, the reference of the equation of state.
    pub reference_density: Vec<f64>,
    /// Pressure at birth (the in-situ part), added to the EOS pressure (Pa).
    pub pressure_offset: Vec<f64>,
    /// Deviatoric stress τ (Pa).
    pub deviatoric: Vec<Stress>,
    /// Specific internal energy e (J/kg); integrated only when the energy equation is active.
    pub energy: Vec<f64>,
    /// Total stress σ = −p I + τ for solids, the carried stress for voids (Pa).
    pub stress: Vec<Stress>,
    /// Shear modulus of this particle (Pa); differs from the material's under heterogeneity.
    pub shear_modulus: Vec<f64>,
    /// Bulk modulus of this particle (Pa).
    pub bulk_modulus: Vec<f64>,
    /// Failure mode (intact unless failed).
    pub failure: Vec<FailureMode>,
    /// Unit normal of the crack through a failed particle — the in-plane direction of σ1 when it
    /// failed (`crate::sph::failure::crack_normal`) — zero where there is none (intact, debris).
    pub crack_normal: Vec<[f64; 2]>,
    /// Strength of a particle that can fail (after the Weibull draw), else `None`.
    pub strength: Vec<Option<Strength>>,
    /// Water / fissure group of paper §4.3.
    pub group: Vec<Group>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Displacement x − x_ref of particle i (m).
    pub fn displacement(&self, i: usize) -> [f64; 2] {
        [self.position[i][0] - self.reference[i][0], self.position[i][1] - self.reference[i][1]]
    }

    /// The fracture flag ξ of paper eq. (14): 1 for solid, 0 for void.
    pub fn xi(&self, i: usize) -> f64 {
        match self.phase[i] {
            Phase::Solid => 1.0,
            Phase::Void => 0.0,
        }
    }

    /// Indices of solid particles.
    pub fn solid_indices(&self) -> Vec<usize> {
        (0..self.len()).filter(|&i| self.phase[i] == Phase::Solid).collect()
    }

    /// Appends one particle at rest, stress-free, with no material (void).
    pub fn push_void(&mut self, position: [f64; 2], region: u16, volume: f64) {
        self.position.push(position);
        self.reference.push(position);
        self.velocity.push([0.0; 2]);
        self.acceleration.push([0.0; 2]);
        self.region.push(region);
        self.material.push(NO_MATERIAL);
        self.phase.push(Phase::Void);
        self.volume.push(volume);
        self.mass.push(0.0);
        self.density.push(0.0);
        self.reference_density.push(0.0);
        self.pressure_offset.push(0.0);
        self.deviatoric.push(Stress::ZERO);
        self.energy.push(0.0);
        self.stress.push(Stress::ZERO);
        self.shear_modulus.push(0.0);
        self.bulk_modulus.push(0.0);
        self.failure.push(FailureMode::None);
        self.crack_normal.push([0.0; 2]);
        self.strength.push(None);
        self.group.push(Group::None);
    }

    /// Makes particle i solid (paper §4.2, "birth"): material, moduli, density, the
    /// initial stress σ0 (zero for a born lining), at rest, displacement measured from now.
    pub fn make_solid(
        &mut self,
        i: usize,
        material: u32,
        density: f64,
        shear_modulus: f64,
        bulk_modulus: f64,
        initial_stress: Stress,
    ) {
        self.phase[i] = Phase::Solid;
        self.material[i] = material;
        self.density[i] = density;
        self.reference_density[i] = density;
        self.mass[i] = density * self.volume[i];
        self.shear_modulus[i] = shear_modulus;
        self.bulk_modulus[i] = bulk_modulus;
        self.pressure_offset[i] = -initial_stress.mean();
        self.deviatoric[i] = initial_stress.deviator();
        self.energy[i] = 0.0;
        self.stress[i] = initial_stress;
        self.velocity[i] = [0.0; 2];
        self.acceleration[i] = [0.0; 2];
        self.reference[i] = self.position[i];
        self.failure[i] = FailureMode::None;
        self.group[i] = Group::None;
    }

    /// Makes particle i a void carrying `carried` (paper §4.2 "death", eq. 14 ξ = 0).
    pub fn make_void(&mut self, i: usize, carried: Stress) {
        self.phase[i] = Phase::Void;
        self.velocity[i] = [0.0; 2];
        self.acceleration[i] = [0.0; 2];
        self.stress[i] = carried;
    }
}

/// A particle or ghost as its neighbours see it during one step.
#[derive(Debug, Clone, Copy)]
pub struct PointState {
    /// Whether it is a solid (else a stress carrier).
    pub solid: bool,
    /// Velocity (m/s).
    pub velocity: [f64; 2],
    /// Stress (Pa).
    pub stress: Stress,
    /// Volume (m²) in the kernel configuration.
    pub volume: f64,
    /// Density (kg/m³); zero for carrier ghosts.
    pub density: f64,
}
