//! The discrete model the solver works on: the particle lattice with regions and
//! materials, ghost layers for the edge conditions, cracks and stages, as data.
//! `crate::model` builds it from a scene and applies its stages.

use crate::config::{BoundarySpec, CrackSpec, RegionSpec, Scene, StageSpec};
use crate::sph::boundary::{Ghost, Lattice};
use crate::sph::kernel::Kernel;
use crate::sph::material::Material;
use crate::sph::particles::{Particles, Phase};
use crate::sph::stress::Stress;

/// The exact solution of a case, if it has one.
pub type ExactStress = std::sync::Arc<dyn Fn([f64; 2]) -> Stress + Send + Sync>;

/// Everything the solver needs, derived once from a scene.
#[derive(Clone)]
pub struct Model {
    /// The scene it was built from (after the case expanded it).
    pub scene: Scene,
    /// The particle lattice.
    pub lattice: Lattice,
    /// Materials, indexed as in `particles.material`.
    pub materials: Vec<Material>,
    /// Regions in painting order (index = `particles.region`).
    pub regions: Vec<RegionSpec>,
    /// The particles.
    pub particles: Particles,
    /// Edge conditions.
    pub boundary: BoundarySpec,
    /// Ghost particles outside the model.
    pub ghosts: Vec<Ghost>,
    /// Cracks.
    pub cracks: Vec<CrackSpec>,
    /// Stages in order.
    pub stages: Vec<StageSpec>,
    /// Initial in-plane stress of the solids.
    pub initial_stress: Option<[f64; 3]>,
    /// The kernel.
    pub kernel: &'static dyn Kernel,
    /// Smoothing length h = κ dx of the lattice (the largest).
    pub smoothing_length: f64,
    /// Smoothing length h_i = κ × nominal spacing of each particle (h on the lattice, finer on
    /// graded layers); pairs use the mean h_ij = (h_i + h_j)/2, ghosts h.
    pub smoothing: Vec<f64>,
    /// The case's exact stress, where it has one.
    pub exact: Option<ExactStress>,
}

impl Model {
    /// Nominal spacing of particle i (m): its smoothing length over κ (dx on the lattice, the
    /// layer's on fitted, graded layers).
    pub fn spacing(&self, i: usize) -> f64 {
        self.smoothing[i] / self.scene.solver.kappa
    }

    /// Index of a region by name.
    pub fn region_index(&self, name: &str) -> Option<u16> {
        self.regions.iter().position(|r| r.name == name).map(|i| i as u16)
    }

    /// Index of a material by name.
    pub fn material_index(&self, name: &str) -> Option<u32> {
        self.materials.iter().position(|m| m.name == name).map(|i| i as u32)
    }

    /// Largest P-wave speed among solid particles (m/s).
    pub fn max_wave_speed(&self) -> f64 {
        let p = &self.particles;
        (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| ((p.bulk_modulus[i] + 4.0 / 3.0 * p.shear_modulus[i]) / p.density[i]).sqrt())
            .fold(0.0, f64::max)
    }
}
