//! The built-in cases of `cases.md` (crack-block, lined-tunnel, lined-circular,
//! kirsch): parameters in a scene's `[case]` table generate its regions, edge
//! conditions, cracks, initial stress, stages and (where one exists) the exact
//! solution, so that SPH, FEM and analytic solutions solve the same problem.

pub mod analytic;

use crate::config::{BoundarySpec, EdgeCondition};
use crate::config::{CaseSpec, CrackSpec, RegionSpec, Scene, StageAction, StageSpec};
use crate::geometry::Shape;
use crate::sph::stress::Stress;
use analytic::{Kirsch, LinedCircular};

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

impl CaseSpec {
    /// In-situ stress σ0 = diag(σ_h, σ_v) of the lined tunnel (cases.md), σ_v = −ρ g d.
    pub fn in_situ_stress(&self, scene: &Scene) -> Option<[f64; 3]> {
        match *self {
            CaseSpec::LinedTunnel { depth, gravity, lateral_ratio, .. } => {
                let rho = scene.materials["rock"].rho;
                let sv = -rho * gravity * depth;
                Some([lateral_ratio * sv, sv, 0.0])
            }
            _ => None,
        }
    }

    /// The regions, boundary, cracks, initial stress and stages of the case.
    pub fn setup(&self, scene: &Scene) -> CaseSetup {
        let rock = |name: &str, material: &str, shape: Option<Shape>| RegionSpec {
            name: name.into(),
            shape,
            material: Some(material.into()),
            pressure: 0.0,
        };
        let void = |name: &str, shape: Shape, pressure: f64| RegionSpec {
            name: name.into(),
            shape: Some(shape),
            material: None,
            pressure,
        };
        let origin = [0.0, 0.0];
        let single = |name: &str| vec![StageSpec { name: name.into(), actions: vec![] }];
        match *self {
            CaseSpec::LinedCircular { excavation_radius, lining_thickness, internal_pressure } => {
                let inner = excavation_radius - lining_thickness;
                CaseSetup {
                    regions: vec![
                        rock("rock", "rock", None),
                        rock(
                            "lining",
                            "lining",
                            Some(Shape::Annulus {
                                centre: origin,
                                inner_radius: inner,
                                outer_radius: excavation_radius,
                            }),
                        ),
                        void("water", Shape::Circle { centre: origin, radius: inner }, internal_pressure),
                    ],
                    boundary: BoundarySpec::all(EdgeCondition::Exact),
                    cracks: vec![],
                    initial_stress: None,
                    stages: single("operation"),
                }
            }
            CaseSpec::Kirsch { radius, far_field, internal_pressure } => CaseSetup {
                regions: vec![
                    rock("rock", "rock", None),
                    void("hole", Shape::Circle { centre: origin, radius }, internal_pressure),
                ],
                boundary: BoundarySpec::all(EdgeCondition::Exact),
                cracks: vec![],
                initial_stress: Some([far_field[0], far_field[1], 0.0]),
                stages: single("excavated"),
            },
            CaseSpec::CrackBlock { crack_half_length, crack_pressure, confining_pressure } => CaseSetup {
                regions: vec![rock("block", "block", None)],
                boundary: BoundarySpec {
                    left: EdgeCondition::Traction { traction: [confining_pressure, 0.0] },
                    right: EdgeCondition::Traction { traction: [-confining_pressure, 0.0] },
                    bottom: EdgeCondition::Traction { traction: [0.0, 0.0] },
                    top: EdgeCondition::Traction { traction: [0.0, 0.0] },
                },
                cracks: vec![CrackSpec {
                    a: [-crack_half_length, 0.0],
                    b: [crack_half_length, 0.0],
                    pressure: crack_pressure,
                }],
                initial_stress: Some([-confining_pressure, 0.0, 0.0]),
                stages: single("pressurized"),
            },
            CaseSpec::LinedTunnel {
                span, height, lining_thickness, stress_release_ratio, internal_pressure, ..
            } => {
                let s0 = self.in_situ_stress(scene).expect("lined tunnel has an in-situ stress");
                let support = [
                    (1.0 - stress_release_ratio) * s0[0],
                    (1.0 - stress_release_ratio) * s0[1],
                    (1.0 - stress_release_ratio) * s0[2],
                ];
                CaseSetup {
                    regions: vec![
                        rock("rock", "rock", None),
                        rock(
                            "lining",
                            "rock",
                            Some(Shape::HorseshoeLining { centre: origin, span, height, thickness: lining_thickness }),
                        ),
                        rock(
                            "core",
                            "rock",
                            Some(Shape::Horseshoe { centre: origin, span, height, inset: lining_thickness }),
                        ),
                    ],
                    boundary: BoundarySpec {
                        left: EdgeCondition::Roller,
                        bottom: EdgeCondition::Roller,
                        right: EdgeCondition::Traction { traction: [s0[0], 0.0] },
                        top: EdgeCondition::Traction { traction: [0.0, s0[1]] },
                    },
                    cracks: vec![],
                    initial_stress: Some(s0),
                    stages: vec![
                        StageSpec { name: "in-situ".into(), actions: vec![] },
                        StageSpec {
                            name: "excavation".into(),
                            actions: vec![
                                StageAction::Excavate { region: "lining".into(), stress: support },
                                StageAction::Excavate { region: "core".into(), stress: support },
                            ],
                        },
                        StageSpec {
                            name: "lining".into(),
                            actions: vec![
                                StageAction::Activate { region: "lining".into(), material: "lining".into() },
                                StageAction::Excavate { region: "core".into(), stress: [0.0; 3] },
                            ],
                        },
                        StageSpec {
                            name: "operation".into(),
                            actions: vec![StageAction::Pressurize {
                                region: "core".into(),
                                pressure: internal_pressure,
                            }],
                        },
                    ],
                }
            }
        }
    }

    /// The exact infinite-plane stress of the case, where cases.md gives one.
    pub fn exact_stress(&self, scene: &Scene) -> Option<Box<dyn Fn([f64; 2]) -> Stress + Send + Sync>> {
        match *self {
            CaseSpec::LinedCircular { excavation_radius, lining_thickness, internal_pressure } => {
                let rock = &scene.materials["rock"];
                let lining = &scene.materials["lining"];
                let solution = LinedCircular {
                    centre: [0.0, 0.0],
                    inner_radius: excavation_radius - lining_thickness,
                    outer_radius: excavation_radius,
                    lining_e: lining.youngs_modulus,
                    lining_nu: lining.nu,
                    rock_e: rock.youngs_modulus,
                    rock_nu: rock.nu,
                    internal_pressure,
                };
                let (nu_r, nu_c, b) = (rock.nu, lining.nu, excavation_radius);
                Some(Box::new(move |p: [f64; 2]| {
                    let nu = if p[0].hypot(p[1]) < b { nu_c } else { nu_r };
                    match solution.stress(p) {
                        Some(s) => Stress::new(s.sxx, s.syy, s.sxy, nu * (s.sxx + s.syy)),
                        None => Stress::pressure(internal_pressure),
                    }
                }))
            }
            CaseSpec::Kirsch { radius, far_field, internal_pressure } => {
                let solution = Kirsch {
                    centre: [0.0, 0.0],
                    radius,
                    far_sxx: far_field[0],
                    far_syy: far_field[1],
                    internal_pressure,
                };
                let nu = scene.materials["rock"].nu;
                Some(Box::new(move |p: [f64; 2]| {
                    let s = solution.stress(p);
                    Stress::new(s.sxx, s.syy, s.sxy, nu * (s.sxx + s.syy))
                }))
            }
            _ => None,
        }
    }
}
