//! Stages (paper §4.2, birth and death): excavation, activation of a material,
//! water in a void.

use super::heterogeneity::draw_properties;
use crate::config::{StageAction, StageSpec};
use crate::sph::model::Model;
use crate::sph::particles::{Group, Phase};
use crate::sph::stress::Stress;

impl Model {
    /// Applies a stage's actions (paper §4.2 birth and death).
    pub fn apply_stage(&mut self, stage: &StageSpec) {
        for action in &stage.actions {
            match action {
                StageAction::Excavate { region, stress } => {
                    let r = self.region_index(region).expect("validated region");
                    let carried = Stress::new(stress[0], stress[1], stress[2], 0.0);
                    for i in 0..self.particles.len() {
                        if self.particles.region[i] == r {
                            self.particles.make_void(i, carried);
                        }
                    }
                }
                StageAction::Activate { region, material } => {
                    let r = self.region_index(region).expect("validated region");
                    let mi = self.material_index(material).expect("validated material");
                    let m = &self.materials[mi as usize];
                    let seed = self.scene.fracture.as_ref().map_or(1, |f| f.seed);
                    for i in 0..self.particles.len() {
                        if self.particles.region[i] == r {
                            self.particles.make_solid(i, mi, m.spec.rho, m.shear_modulus, m.bulk_modulus, Stress::ZERO);
                            draw_properties(&mut self.particles, i, m, seed);
                        }
                    }
                }
                StageAction::Pressurize { region, pressure } => {
                    let r = self.region_index(region).expect("validated region");
                    for i in 0..self.particles.len() {
                        if self.particles.region[i] == r && self.particles.phase[i] == Phase::Void {
                            self.particles.stress[i] = Stress::pressure(*pressure);
                            self.particles.group[i] = Group::Water;
                        }
                    }
                }
            }
        }
    }
}
