//! Building a model from a scene: the paper's "particle domain searching method"
//! (§4.1) by signed-distance shapes paints regions and materials on the particles — the
//! lattice, where cut cells fit curved surfaces that are void from the start, or the fitted
//! layers of [`super::layout`] — and ghost layers carry the edge conditions.

use super::heterogeneity::draw_properties;
use super::layout::{FittedLayers, LayoutPoint, fitted_points};
use crate::config::{Layout, RegionSpec, Scene, StageAction, StageSpec};
use crate::geometry::Shape;
use crate::geometry::distance_to_segment;
use crate::sph::boundary::{Lattice, build_ghosts};
use crate::sph::kernel::{kernel_by_name, kernel_names};
use crate::sph::material::Material;
use crate::sph::model::Model;
use crate::sph::particles::{Group, Particles, Phase};
use crate::sph::stress::Stress;

/// Why a scene does not build into a model; the message names the scene key at fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// `solver.kernel` names no registered kernel.
    #[error("solver.kernel = \"{name}\" is not a kernel; known: {}", kernel_names().join(", "))]
    UnknownKernel {
        /// The kernel name given.
        name: String,
    },
    /// More regions than a particle's region index holds.
    #[error("regions: {count} regions are more than {}", u16::MAX)]
    TooManyRegions {
        /// Number of regions.
        count: usize,
    },
    /// A lattice point that no region covers.
    #[error("regions: the point {point:?} lies in no region; give the first region no shape")]
    NoRegion {
        /// The particle centre (m).
        point: [f64; 2],
    },
    /// A crack through a particle centre (its two faces are undefined there).
    #[error(
        "cracks[{crack}] passes through particle {particle} at {position:?}; move the crack or change domain.dx = {dx}"
    )]
    CrackThroughParticle {
        /// Index of the crack.
        crack: usize,
        /// Index of the particle.
        particle: usize,
        /// The particle's position (m).
        position: [f64; 2],
        /// The particle spacing (m).
        dx: f64,
    },
    /// The edge conditions cannot be built (the message names the `boundary` key).
    #[error("{0}")]
    Boundary(String),
    /// A region that paints no particle (outside the domain, covered by later regions, or
    /// smaller than the particle spacing).
    #[error(
        "{origin}: region \"{region}\" paints no particle at domain.dx = {dx}; it lies outside the domain, is covered by later regions or is thinner than the spacing"
    )]
    EmptyRegion {
        /// Where the region comes from: `regions[k]` or the case key that sizes it.
        origin: String,
        /// The region's name.
        region: String,
        /// The particle spacing (m).
        dx: f64,
    },
    /// No solid particle at the start and none born by a stage.
    #[error("regions: no region paints a solid particle and no stage activates one; give a region a material")]
    NoSolid,
    /// A hole leaves less than one kernel support of solid to the model edge, so the edge
    /// ghosts and the hole's carriers overlap.
    #[error(
        "{origin}: region \"{region}\" comes within {ligament:.4} m of the model edge, less than the kernel support {support:.4} m; shrink it or enlarge the domain"
    )]
    NoRoomToEdge {
        /// Where the region comes from.
        origin: String,
        /// The region's name.
        region: String,
        /// Solid left between the region and the edge (m).
        ligament: f64,
        /// The kernel support radius (m).
        support: f64,
    },
    /// The fitted layout cannot be laid (the message says why and which key to change).
    #[error("domain.layout = \"fitted\": {0}")]
    Layout(String),
    /// A stage action names a region that does not exist.
    #[error("stages[{stage}]: region = \"{region}\" is not a region")]
    UnknownStageRegion {
        /// Index of the stage.
        stage: usize,
        /// The region name given.
        region: String,
    },
}

impl Model {
    /// Builds the model; errors name the scene key at fault.
    pub fn build(scene: &Scene) -> Result<Model, BuildError> {
        let d = scene.domain;
        let lattice = Lattice {
            origin: [-0.5 * d.width, -0.5 * d.height],
            nx: (d.width / d.dx).round() as usize,
            ny: (d.height / d.dx).round() as usize,
            dx: d.dx,
        };
        let kernel = kernel_by_name(&scene.solver.kernel)
            .ok_or_else(|| BuildError::UnknownKernel { name: scene.solver.kernel.clone() })?;
        let h = scene.solver.kappa * d.dx;
        let material_names: Vec<&String> = scene.materials.keys().collect();
        let materials: Vec<Material> = scene.materials.iter().map(|(n, s)| Material::new(n, s.clone())).collect();
        let (regions, boundary, cracks, initial_stress, stages, exact) = match &scene.case {
            Some(case) => {
                let s = case.setup(scene);
                (s.regions, s.boundary, s.cracks, s.initial_stress, s.stages, case.exact_stress(scene))
            }
            None => (
                scene.regions.clone(),
                scene.boundary.expect("validated: boundary present"),
                scene.cracks.clone(),
                scene.initial.stress,
                scene.stages.clone(),
                None,
            ),
        };
        let stages = if stages.is_empty() { vec![StageSpec { name: "load".into(), actions: vec![] }] } else { stages };
        if regions.len() > u16::MAX as usize {
            return Err(BuildError::TooManyRegions { count: regions.len() });
        }
        let mut particles = Particles::default();
        let seed = scene.fracture.as_ref().map_or(1, |f| f.seed);
        let region_at = |x: [f64; 2]| regions.iter().rposition(|r| r.shape.as_ref().is_none_or(|s| s.contains(x)));
        let cell_particle = |centre: [f64; 2]| {
            cut_cell(&regions, &region_at, centre, d.dx).ok_or(BuildError::NoRegion { point: centre })
        };
        let points = match d.layout {
            Layout::Lattice => (0..lattice.ny)
                .flat_map(|j| (0..lattice.nx).map(move |i| (i, j)))
                .map(|(i, j)| {
                    Ok(LayoutPoint {
                        cell: Some(lattice.index(i, j)),
                        ..cell_particle(lattice.centre(i as i64, j as i64))?
                    })
                })
                .collect::<Result<Vec<_>, BuildError>>()?,
            Layout::Fitted => {
                let layers = FittedLayers {
                    dx: d.dx,
                    near: d.near_spacing(),
                    growth: d.growth,
                    band: d.fitted_layers,
                    between: d.lining_layers,
                };
                fitted_points(&lattice, &regions, &cracks, &layers, kernel, h, &region_at, cell_particle)?
            }
        };
        let mut particle_of_cell = vec![None; lattice.nx * lattice.ny];
        for (k, p) in points.iter().enumerate() {
            if let Some(c) = p.cell {
                particle_of_cell[c] = Some(k);
            }
        }
        for cell in &points {
            particles.push_void(cell.position, cell.region as u16, cell.volume);
            let r = &regions[cell.region];
            let k = particles.len() - 1;
            match &r.material {
                Some(m) => {
                    let mi = material_names.iter().position(|n| *n == m).expect("validated material");
                    let mat = &materials[mi];
                    let s0 = initial_stress
                        .map_or(Stress::ZERO, |s| Stress::new(s[0], s[1], s[2], mat.spec.nu * (s[0] + s[1])));
                    particles.make_solid(k, mi as u32, mat.spec.rho, mat.shear_modulus, mat.bulk_modulus, s0);
                    draw_properties(&mut particles, k, mat, seed);
                }
                None => {
                    particles.make_void(k, Stress::pressure(r.pressure));
                    if r.pressure != 0.0 {
                        particles.group[k] = Group::Water;
                    }
                }
            }
        }
        for v in &scene.initial.velocity {
            for i in 0..particles.len() {
                if particles.phase[i] == Phase::Solid && v.shape.contains(particles.position[i]) {
                    particles.velocity[i] = v.velocity;
                }
            }
        }
        for (k, c) in cracks.iter().enumerate() {
            if let Some(i) = particles.position.iter().position(|&p| distance_to_segment(p, c.a, c.b) < 1e-6 * d.dx) {
                return Err(BuildError::CrackThroughParticle {
                    crack: k,
                    particle: i,
                    position: particles.position[i],
                    dx: d.dx,
                });
            }
        }
        check_regions(scene, &regions, &particles, &stages, kernel.support() * h)?;
        let layers = (kernel.support() * h / d.dx).ceil() as usize;
        let exact_ref = exact.as_deref().map(|f| f as &dyn Fn([f64; 2]) -> Stress);
        let mut ghosts = build_ghosts(&lattice, &boundary, layers, exact_ref).map_err(BuildError::Boundary)?;
        for g in &mut ghosts {
            if let Some(cell) = g.source {
                g.source = Some(particle_of_cell[cell].ok_or_else(|| {
                    BuildError::Layout(format!(
                        "the lattice cell at {:?} that an edge ghost mirrors is inside the fitted layers; enlarge the domain or lower domain.fitted_layers",
                        lattice.centre((cell % lattice.nx) as i64, (cell / lattice.nx) as i64)
                    ))
                })?);
            }
        }
        let region_names: Vec<&str> = regions.iter().map(|r| r.name.as_str()).collect();
        for (k, s) in stages.iter().enumerate() {
            for a in &s.actions {
                let region = match a {
                    StageAction::Excavate { region, .. }
                    | StageAction::Activate { region, .. }
                    | StageAction::Pressurize { region, .. } => region,
                };
                if !region_names.contains(&region.as_str()) {
                    return Err(BuildError::UnknownStageRegion { stage: k, region: region.clone() });
                }
            }
        }
        let smoothing = points.iter().map(|p| scene.solver.kappa * p.spacing).collect();
        let mut scene = scene.clone();
        scene.solver.kernel = kernel.name().to_string();
        Ok(Model {
            scene,
            lattice,
            materials,
            regions,
            particles,
            boundary,
            ghosts,
            cracks,
            stages,
            initial_stress,
            kernel,
            smoothing,
            smoothing_length: h,
            exact,
        })
    }
}

/// Every region paints a particle, some particle is solid (or is born solid), and no hole
/// that is void from the start leaves less than a kernel support of solid to the edge.
fn check_regions(
    scene: &Scene,
    regions: &[RegionSpec],
    particles: &Particles,
    stages: &[StageSpec],
    support: f64,
) -> Result<(), BuildError> {
    let origin = |k: usize| match &scene.case {
        Some(case) => format!("case.kind = \"{}\" (its parameters size the region)", case.kind_name()),
        None => format!("regions[{k}]"),
    };
    let mut painted = vec![0usize; regions.len()];
    for &r in &particles.region {
        painted[r as usize] += 1;
    }
    if let Some(k) = painted.iter().position(|&n| n == 0) {
        return Err(BuildError::EmptyRegion {
            origin: origin(k),
            region: regions[k].name.clone(),
            dx: scene.domain.dx,
        });
    }
    let births = stages.iter().flat_map(|s| &s.actions).any(|a| matches!(a, StageAction::Activate { .. }));
    if !births && !particles.phase.contains(&Phase::Solid) {
        return Err(BuildError::NoSolid);
    }
    let half = [0.5 * scene.domain.width, 0.5 * scene.domain.height];
    for (k, r) in regions.iter().enumerate() {
        let Some(shape) = r.shape.as_ref().filter(|s| r.material.is_none() && !matches!(s, Shape::Rectangle { .. }))
        else {
            continue;
        };
        let (lo, hi) = shape.bounding_box();
        let ligament = (half[0] - hi[0]).min(half[1] - hi[1]).min(lo[0] + half[0]).min(lo[1] + half[1]);
        if ligament < support {
            return Err(BuildError::NoRoomToEdge { origin: origin(k), region: r.name.clone(), ligament, support });
        }
    }
    Ok(())
}

/// Sub-samples per cell side for cells cut by a solid–void boundary.
const CUT_SAMPLES: usize = 8;
/// Smallest solid fraction of a cut cell that still makes a solid particle.
const MIN_SOLID_FRACTION: f64 = 0.1;

/// The particle of the cell centred at `centre`. A cell that a region with a material
/// shares with a void region that is void from the start (a hole, water) becomes a
/// solid particle at the centroid of its solid part with that part's volume, so that
/// curved free and loaded surfaces are not staircased; every other cell takes the
/// region at its centre and the full volume dx², keeping the lattice regular inside
/// the solid (where a regular lattice is what makes a uniform stress exact).
fn cut_cell(
    regions: &[RegionSpec],
    region_at: &dyn Fn([f64; 2]) -> Option<usize>,
    centre: [f64; 2],
    dx: f64,
) -> Option<LayoutPoint> {
    let full = LayoutPoint { region: region_at(centre)?, position: centre, volume: dx * dx, spacing: dx, cell: None };
    let near_void = regions
        .iter()
        .any(|r| r.material.is_none() && r.shape.as_ref().is_some_and(|s| s.signed_distance(centre).abs() < 0.75 * dx));
    if !near_void {
        return Some(full);
    }
    let n = CUT_SAMPLES;
    let mut counts = vec![0usize; regions.len()];
    let mut centroid = vec![[0.0; 2]; regions.len()];
    for a in 0..n {
        for b in 0..n {
            let x = [
                centre[0] + ((a as f64 + 0.5) / n as f64 - 0.5) * dx,
                centre[1] + ((b as f64 + 0.5) / n as f64 - 0.5) * dx,
            ];
            if let Some(r) = region_at(x) {
                counts[r] += 1;
                centroid[r][0] += x[0];
                centroid[r][1] += x[1];
            }
        }
    }
    let solid: usize = (0..regions.len()).filter(|&r| regions[r].material.is_some()).map(|r| counts[r]).sum();
    let fraction = solid as f64 / (n * n) as f64;
    // a count ratio, never NaN
    if !(MIN_SOLID_FRACTION..1.0).contains(&fraction) {
        let region = (0..regions.len()).max_by_key(|&r| (counts[r], r)).unwrap_or(full.region);
        return Some(LayoutPoint { region, ..full });
    }
    let region = (0..regions.len()).filter(|&r| regions[r].material.is_some()).max_by_key(|&r| (counts[r], r))?;
    let (mut cx, mut cy) = (0.0, 0.0);
    for r in (0..regions.len()).filter(|&r| regions[r].material.is_some()) {
        cx += centroid[r][0];
        cy += centroid[r][1];
    }
    let position = [cx / solid as f64, cy / solid as f64];
    Some(LayoutPoint { region, position, volume: fraction * dx * dx, spacing: dx, cell: None })
}

#[cfg(test)]
mod tests {
    use crate::config::Scene;
    use crate::config::builtin::scene_text;
    use crate::sph::Model;

    #[test]
    fn an_unknown_kernel_is_named_with_the_known_ones() {
        let scene = Scene::from_toml(scene_text("patch-test").unwrap(), &["solver.kernel=gauss".into()]).unwrap();
        let e = Model::build(&scene).err().expect("gauss is no kernel").to_string();
        assert!(e.contains("solver.kernel = \"gauss\"") && e.contains("cubic-spline"), "{e}");
    }
}
