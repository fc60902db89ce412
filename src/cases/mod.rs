//! The built-in cases of `cases.md` (crack-block, lined-tunnel, lined-circular, kirsch), one module each: setup, exact solution, probe sets.
//!
//! Parameters in a scene's `[case]` table generate its regions, edge conditions, cracks, initial stress,
//! stages and (where one exists) the exact solution, so that SPH, FEM and analytic solutions solve the same problem.

pub mod crack_block;
pub mod exact;
pub mod kirsch;
pub mod lined_circular;
pub mod lined_tunnel;
pub mod probes;

pub use crack_block::Griffith;
pub use exact::PlaneStress;
pub use kirsch::Kirsch;
pub use lined_circular::{Lame, LinedCircular};

use crate::config::{BoundarySpec, CaseSpec, CrackSpec, RegionSpec, Scene, StageSpec};
use crate::geometry::Shape;
use crate::sph::stress::Stress;
use probes::ProbeBuilder;

/// What a case generates for the solver.
#[derive(Debug, Clone)]
pub struct CaseSetup {
    /// Regions painted in order.
    pub regions: Vec<RegionSpec>,
    /// Edge conditions.
    pub boundary: BoundarySpec,
    /// Cracks.
    pub cracks: Vec<CrackSpec>,
    /// Initial in-plane stress of all solids.
    pub initial_stress: Option<[f64; 3]>,
    /// Stages.
    pub stages: Vec<StageSpec>,
}

/// An exact stress field: the stress at a point.
pub type ExactStress = std::sync::Arc<dyn Fn([f64; 2]) -> Stress + Send + Sync>;

impl CaseSpec {
    /// In-situ stress σ0 = diag(σ_h, σ_v) of the lined tunnel (cases.md), σ_v = −ρ g d.
    pub fn in_situ_stress(&self, scene: &Scene) -> Option<[f64; 3]> {
        match *self {
            CaseSpec::LinedTunnel { depth, gravity, lateral_ratio, .. } => {
                Some(lined_tunnel::in_situ_stress(scene, depth, gravity, lateral_ratio))
            }
            _ => None,
        }
    }

    /// The regions, boundary, cracks, initial stress and stages of the case.
    pub fn setup(&self, scene: &Scene) -> CaseSetup {
        match *self {
            CaseSpec::LinedCircular { excavation_radius, lining_thickness, internal_pressure } => {
                lined_circular::setup(excavation_radius, lining_thickness, internal_pressure)
            }
            CaseSpec::Kirsch { radius, far_field, internal_pressure } => {
                kirsch::setup(radius, far_field, internal_pressure)
            }
            CaseSpec::CrackBlock { crack_half_length, crack_pressure, confining_pressure } => {
                crack_block::setup(crack_half_length, crack_pressure, confining_pressure)
            }
            CaseSpec::LinedTunnel {
                span, height, lining_thickness, stress_release_ratio, internal_pressure, ..
            } => {
                let s0 = self.in_situ_stress(scene).expect("lined tunnel has an in-situ stress");
                lined_tunnel::setup(s0, span, height, lining_thickness, stress_release_ratio, internal_pressure)
            }
        }
    }

    /// The exact infinite-plane stress of the case, where cases.md gives one.
    pub fn exact_stress(&self, scene: &Scene) -> Option<ExactStress> {
        match *self {
            CaseSpec::LinedCircular { excavation_radius, lining_thickness, internal_pressure } => {
                Some(lined_circular::exact_stress(scene, excavation_radius, lining_thickness, internal_pressure))
            }
            CaseSpec::Kirsch { radius, far_field, internal_pressure } => {
                Some(kirsch::exact_stress(scene, radius, far_field, internal_pressure))
            }
            _ => None,
        }
    }

    /// Adds the case's probe sets (its geometry and the scene's domain decide where) to `b`.
    pub fn probes(&self, scene: &Scene, b: &mut ProbeBuilder) {
        match *self {
            CaseSpec::CrackBlock { crack_half_length, .. } => crack_block::probes(b, scene, crack_half_length),
            CaseSpec::LinedTunnel { span, height, lining_thickness, .. } => {
                lined_tunnel::probes(b, span, height, lining_thickness)
            }
            CaseSpec::LinedCircular { excavation_radius, lining_thickness, .. } => {
                lined_circular::probes(b, scene, excavation_radius, lining_thickness)
            }
            CaseSpec::Kirsch { radius, .. } => kirsch::probes(b, scene, radius),
        }
    }
}

/// A solid region of `material`, the whole domain when `shape` is `None`.
fn solid(name: &str, material: &str, shape: Option<Shape>) -> RegionSpec {
    RegionSpec { name: name.into(), shape, material: Some(material.into()), pressure: 0.0 }
}

/// An empty region (hole, water) whose boundary carries `pressure`.
fn void(name: &str, shape: Shape, pressure: f64) -> RegionSpec {
    RegionSpec { name: name.into(), shape: Some(shape), material: None, pressure }
}

/// One stage without actions.
fn single_stage(name: &str) -> Vec<StageSpec> {
    vec![StageSpec { name: name.into(), actions: vec![] }]
}
