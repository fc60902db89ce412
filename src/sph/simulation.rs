//! The solver state around a model and the time integration of the 2P-IKSPH
//! equations (paper eqs. 1 and 15) for the solid particles; the protocols that drive
//! it through stages (relaxation, fracturing) are in `crate::protocol`.
//!
//! One step (leapfrog, velocities at half steps):
//! 1. v^{n+½} = v^{n−½} + dt a^n (with viscous or kinetic damping in relaxation);
//! 2. x^{n+1} = x^n + dt v^{n+½};
//! 3. velocity gradient ∇v from the corrected kernel gradient L_i ∇W_ij over solid
//!    neighbours (Bonet–Lok / Randles–Libersky) and the carriers' load σ̃_i
//!    ([`super::gradient`]); density by the continuity equation dρ/dt = −ρ ∇·v, pressure by
//!    the Mie–Grüneisen EOS (eq. 4), deviatoric stress by the Jaumann rate (eqs. 5–7)
//!    ([`super::constitutive`]);
//! 4. a^{n+1} from the momentum equation in volume form ([`super::forces`]),
//!    m_i a_i = Σ_j V_i V_j (σ_i L_i + σ_j L_j) ∇W_ij over solid neighbours, the carrier load
//!    −σ̃_i · Σ_j V_i V_j (L_i + L_j) ∇W_ij of the stress-carrying voids, ghosts and
//!    crack-crossing pairs (which see the crack's water stress), hourglass control,
//!    artificial viscosity and stress. For equal densities this is eq. (1); unlike it,
//!    it is exact for a uniform stress across an interface of two densities.

use std::sync::{Arc, OnceLock};

use rayon::prelude::*;

use super::boundary::{Ghost, GhostState};
use super::constitutive::{self, StressState};
use super::error::SolverError;
use super::failure::crack_segment;
use super::forces::viscosity::Viscosity;
use super::forces::{self, ForceInput, carrier_load, rigid_modes};
use super::gradient::{self, GradientInput};
use super::interface::{self, InterfaceInput, InterfaceStrain};
use super::material::mie_gruneisen_tangent;
use super::model::Model;
use super::neighbours::{NeighbourList, RebuildPolicy, cell_list};
use super::particles::{FailureMode, Group, Particles, Phase, PointState};
use super::rows;
use super::stiffness::{self, ProductPlan, Stiffness, StiffnessInput};
use super::stress::Stress;
use super::tensor2::{IDENTITY, Mat2, ZERO, spectral_norm};
use crate::config::{InSitu, Kinematics, Layout, Mode, WaterForm};
use crate::geometry::segments_cross;

/// Relative distance below the support radius within which a pair counts as outside the
/// support (round-off of lattice positions; the kernel there is below 1e-27 of its peak).
pub const SUPPORT_ROUND_OFF: f64 = 1e-9;

/// A setting's value as a user writes it: plain for moderate magnitudes, else in exponent form
/// (`1e-300`, `1e6`), so that a message quotes the value the scene set.
pub fn setting_value(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) || !v.is_finite() { format!("{v}") } else { format!("{v:e}") }
}

/// Neighbour hops within which a change of particles (phase, group, stress, crack) reaches
/// every quantity of the force pass: the cut pairs and gradients of their neighbours, the
/// interface maps, second-row loads and hourglass terms one further, the forces one further
/// again, and one hop of margin ([`Simulation::change_topology_near`]).
pub const CHANGE_REACH: usize = 4;

/// Poisson's ratio above which a blow-up is put down to near-incompressibility.
const NEAR_INCOMPRESSIBLE: f64 = 0.49;

/// Acceleration M/(ρ h) of a unit strain (m/s²) beyond which a blow-up is put down to the
/// density (rock: about 1e5; the products of a step then overflow f64).
const OVERFLOWING_ACCELERATION: f64 = 1e100;

/// Strain σ_load/E below which a failed solve is put down to a material too stiff for the
/// loads: the displacement is then within 1e-5 of the positions' round-off (f64, 1e-16).
const STIFF_STRAIN: f64 = 1e-11;

/// Strain σ_max/E above which a blow-up is put down to a material too soft for the loads
/// (the small-strain kinematics assume strains far below it).
const SOFT_STRAIN: f64 = 0.1;

/// The solver state around a model (cloned for trial failures: `crate::protocol::energy`).
#[derive(Clone)]
pub struct Simulation {
    /// The model, with the current particle state.
    pub model: Model,
    /// Shared with the trial copies (`crate::protocol::energy`), which never change it.
    neighbours: Arc<NeighbourList>,
    /// The neighbour list turned round ([`NeighbourList::seen_by`], a ghost standing for its
    /// source), made when first needed; replaced with the list.
    seen_by: Arc<OnceLock<NeighbourList>>,
    /// What cuts each pair: 0 nothing, crack index + 1, or cracks + 1 + k for a failed particle
    /// k whose crack it crosses (with `fracture.opaque_failures`); a cut pair is a stress carrier.
    pair_crack: Arc<Vec<u32>>,
    rebuild: RebuildPolicy,
    /// Positions of particles then ghosts (neighbour search input).
    points: Vec<[f64; 2]>,
    ghost_states: Vec<GhostState>,
    /// State of particles then ghosts as their neighbours see it.
    point_states: Vec<PointState>,
    /// Kernel gradient ∇_i W_ij and value W_ij of every neighbour pair (CSR order); shared
    /// with the trial copies, which never change it.
    pair_kernel: Arc<Vec<([f64; 2], f64)>>,
    /// Positions at which `pair_kernel` was evaluated (the kernel configuration).
    kernel_points: Vec<[f64; 2]>,
    /// Corrected velocity gradient of each particle at the last step.
    pub velocity_gradient: Vec<Mat2>,
    /// Corrected gradient of the displacement since the stage began (hourglass control).
    displacement_gradient: Vec<Mat2>,
    /// Displacement of each particle since the current stage began (or the last topology
    /// change), accumulated from its increments: a difference of positions would carry their
    /// round-off (1e-16 of coordinates of metres, against displacements of micrometres).
    displacement: Vec<[f64; 2]>,
    /// The same of particles then ghosts (a mirror ghost's mirrored, a fixed one's zero).
    stage_displacement: Vec<[f64; 2]>,
    /// Kernel-gradient correction matrix L_i of each particle (identity when off).
    pub correction: Vec<Mat2>,
    /// The own-side strain map of each particle at a material interface (empty when
    /// `solver.interface_strain` is off).
    interface_strain: Vec<Option<InterfaceStrain>>,
    /// What the interface maps of every particle were computed from, while it holds (their
    /// inputs change with the kernel configuration, the phases and the volumes only).
    interface_maps_of: Option<Arc<MapInputs>>,
    /// Counts the changes of the kernel configuration: neighbours, kernels, cut pairs.
    kernel_generation: u64,
    /// Load stress σ̃_i seen by each particle from the stress carriers near it (`None`: no
    /// carrier within two rows, its own stress balances its deficiency).
    pub load: Vec<Option<Stress>>,
    /// Out-of-balance elastic force of each particle at the last step (N/m).
    pub force: Vec<[f64; 2]>,
    /// The force of the step before (for the Rayleigh quotient of the relaxation).
    previous_force: Vec<[f64; 2]>,
    /// Constant force that keeps the state before a topology change in equilibrium
    /// (see [`Simulation::change_topology`]).
    carried_force: Vec<[f64; 2]>,
    /// Steps taken so far.
    pub step: u64,
    /// Simulated time (s).
    pub time: f64,
    /// Current time step (s).
    pub dt: f64,
    load_factor: f64,
    /// Counts topology changes (a cached factorisation of K is valid while it is unchanged).
    topology_version: u64,
    /// Remove the net force (releases after failures on a model without supports).
    remove_net_force: bool,
    /// The particles the last topology change changed (None: none yet, or a birth).
    last_change: Option<Vec<bool>>,
    energy_bound: f64,
    /// Names of the physics modules active in this run.
    pub modules: Vec<String>,
}

impl Simulation {
    /// Prepares the solver for a model (neighbour lists, in-situ treatment).
    pub fn new(mut model: Model) -> Simulation {
        let s = &model.scene.solver;
        let mut modules = vec![format!("kernel {} (kappa {})", model.kernel.name(), s.kappa)];
        if s.correction {
            modules.push("kernel-gradient correction".into());
        }
        if s.viscosity_alpha > 0.0 || s.viscosity_beta > 0.0 {
            modules.push("artificial viscosity".into());
        }
        if s.artificial_stress > 0.0 {
            modules.push("artificial stress".into());
        }
        if s.energy {
            modules.push("energy equation".into());
        }
        if !model.cracks.is_empty() {
            modules.push("crack water pressure".into());
        }
        if s.water_form == WaterForm::Directional {
            modules.push("directional water pressure (paper eq. 11)".into());
        }
        if s.hourglass > 0.0 {
            modules.push(format!("hourglass control (alpha {})", s.hourglass));
        }
        if model.stages.len() > 1 || model.scene.fracture.is_some() {
            modules.push(
                "superposed topology changes (the state before a birth, death or failure stays in equilibrium)".into(),
            );
        }
        if let Some(f) = &model.scene.fracture {
            modules.push(format!(
                "brittle failure and water groups (d_t {:.3} m), pressure increments {:.3} MPa to {:.3} MPa, seed {}",
                f.search_radius(model.lattice.dx),
                f.pressure_step / 1e6,
                f.pressure_max / 1e6,
                f.seed
            ));
        }
        let ramp = s.in_situ == InSitu::Ramp && model.initial_stress.is_some();
        if model.initial_stress.is_some() {
            modules.push(
                if ramp { "in-situ stress by ramp (1000 + 3000 steps)" } else { "in-situ stress as initial state" }
                    .into(),
            );
        }
        if ramp {
            let p = &mut model.particles;
            for i in 0..p.len() {
                if p.phase[i] == Phase::Solid {
                    p.pressure_offset[i] = 0.0;
                    p.deviatoric[i] = Stress::ZERO;
                    p.stress[i] = Stress::ZERO;
                }
            }
        }
        let skin = 0.2 * model.lattice.dx;
        let n = model.particles.len();
        let mut sim = Simulation {
            neighbours: Arc::new(NeighbourList { offsets: vec![0], indices: vec![] }),
            seen_by: Arc::default(),
            pair_crack: Arc::default(),
            rebuild: RebuildPolicy::new(skin),
            points: Vec::new(),
            ghost_states: Vec::new(),
            point_states: Vec::new(),
            pair_kernel: Arc::default(),
            kernel_points: Vec::new(),
            velocity_gradient: vec![ZERO; n],
            displacement_gradient: vec![ZERO; n],
            displacement: vec![[0.0; 2]; n],
            stage_displacement: Vec::new(),
            correction: vec![IDENTITY; n],
            interface_strain: Vec::new(),
            interface_maps_of: None,
            kernel_generation: 0,
            load: vec![None; n],
            force: vec![[0.0; 2]; n],
            previous_force: vec![[0.0; 2]; n],
            carried_force: vec![[0.0; 2]; n],
            step: 0,
            time: 0.0,
            dt: 0.0,
            load_factor: if ramp { 0.0 } else { 1.0 },
            topology_version: 0,
            remove_net_force: false,
            last_change: None,
            energy_bound: f64::INFINITY,
            modules,
            model,
        };
        sim.refresh_points();
        sim.rebuild_neighbours();
        sim.compute_pair_kernel();
        sim
    }

    /// Number of ghost particles.
    pub fn ghost_count(&self) -> usize {
        self.model.ghosts.len()
    }

    /// The neighbours of particle i in the current lists (particles, then ghosts from index
    /// `particles.len()` on), within a kernel support and the rebuild skin.
    pub fn neighbours_of(&self, i: usize) -> &[u32] {
        self.neighbours.of(i)
    }

    /// Neighbour pairs in the current lists.
    pub fn pair_count(&self) -> usize {
        self.neighbours.pair_count()
    }

    fn support_radius(&self) -> f64 {
        self.model.kernel.support() * self.model.smoothing_length
    }

    /// Whether the particles' smoothing lengths differ (graded layers).
    fn graded(&self) -> bool {
        let h = self.model.smoothing_length;
        self.model.smoothing.iter().any(|&hi| hi != h)
    }

    fn refresh_points(&mut self) {
        let p = &self.model.particles;
        let lf = self.load_factor;
        self.ghost_states = self.model.ghosts.par_iter().map(|g| g.state(p, lf)).collect();
        self.points.clear();
        self.points.extend_from_slice(&p.position);
        self.points.extend(self.ghost_states.iter().map(|g| g.position));
        self.stage_displacement.clone_from(&self.displacement);
        self.stage_displacement.extend(self.model.ghosts.iter().map(|g| ghost_displacement(g, &self.displacement)));
        self.point_states.clear();
        self.point_states.extend((0..p.len()).map(|j| particle_point_state(&self.model, j)));
        for (g, gs) in self.model.ghosts.iter().zip(&self.ghost_states) {
            let state = ghost_point_state(&self.model, g, gs, &self.point_states);
            self.point_states.push(state);
        }
    }

    /// [`Simulation::refresh_points`] of the `flagged` particles and of the ghosts of flagged
    /// sources (all with None): the whole refresh where no other particle changed since the
    /// last one, at the cost of the flagged ones.
    fn refresh_points_of(&mut self, flagged: Option<&[bool]>) {
        let Some(flagged) = flagged else {
            return self.refresh_points();
        };
        let p = &self.model.particles;
        let n = p.len();
        for j in (0..n).filter(|&j| flagged[j]) {
            self.points[j] = p.position[j];
            self.stage_displacement[j] = self.displacement[j];
            self.point_states[j] = particle_point_state(&self.model, j);
        }
        for (k, g) in self.model.ghosts.iter().enumerate() {
            if g.source.is_some_and(|s| flagged[s]) {
                let gs = g.state(p, self.load_factor);
                self.points[n + k] = gs.position;
                self.stage_displacement[n + k] = ghost_displacement(g, &self.displacement);
                self.point_states[n + k] = ghost_point_state(&self.model, g, &gs, &self.point_states);
                self.ghost_states[k] = gs;
            }
        }
    }

    /// Kernel gradients and values of all pairs at the current positions.
    fn compute_pair_kernel(&mut self) {
        let mut cache = Arc::try_unwrap(std::mem::take(&mut self.pair_kernel)).unwrap_or_default();
        let smoothing = point_smoothing(&self.model);
        let kernel = self.model.kernel;
        // a pair within round-off of the support radius is outside it: at κ = 1, 1.5 or 2 lattice
        // neighbours lie exactly on the support's edge, and round-off would otherwise decide which
        // of two mirror-image pairs interact (a carrier with W ≈ 1e-48 makes a particle carrier-loaded
        // on one side only, and the loads of a balanced patch no longer balance)
        let edge = kernel.support() * (1.0 - SUPPORT_ROUND_OFF);
        self.kernel_points.clone_from(&self.points);
        let points = &self.points;
        let nl = &self.neighbours;
        cache.clear();
        cache.par_extend((0..nl.len()).into_par_iter().flat_map_iter(|i| {
            let xi = points[i];
            let smoothing = &smoothing;
            nl.of(i).iter().map(move |&j| {
                let xj = points[j as usize];
                let r = [xi[0] - xj[0], xi[1] - xj[1]];
                let h = 0.5 * (smoothing(i) + smoothing(j as usize));
                let distance = (r[0] * r[0] + r[1] * r[1]).sqrt();
                if distance >= edge * h { ([0.0; 2], 0.0) } else { (kernel.gradient(r, h), kernel.value(distance, h)) }
            })
        }));
        self.pair_kernel = Arc::new(cache);
        self.kernel_generation += 1;
    }

    fn rebuild_neighbours(&mut self) {
        let radius = self.support_radius() + self.rebuild.skin();
        let n = self.model.particles.len();
        self.neighbours = Arc::new(cell_list(&self.points, n, radius));
        if self.graded() {
            // keep the pairs within the support of their mean smoothing length (and the skin)
            let smoothing = point_smoothing(&self.model);
            let (support, skin, points) = (self.model.kernel.support(), self.rebuild.skin(), &self.points);
            let rows: Vec<Vec<u32>> = (0..n)
                .into_par_iter()
                .map(|i| {
                    let (xi, hi) = (points[i], smoothing(i));
                    let keep = |&&j: &&u32| {
                        let xj = points[j as usize];
                        let reach = support * 0.5 * (hi + smoothing(j as usize)) + skin;
                        (xi[0] - xj[0]).powi(2) + (xi[1] - xj[1]).powi(2) < reach * reach
                    };
                    self.neighbours.of(i).iter().filter(keep).copied().collect()
                })
                .collect();
            let mut offsets = Vec::with_capacity(n + 1);
            offsets.push(0);
            let mut indices = Vec::with_capacity(rows.iter().map(Vec::len).sum());
            for row in rows {
                indices.extend(row);
                offsets.push(indices.len());
            }
            self.neighbours = Arc::new(NeighbourList { offsets, indices });
        }
        self.seen_by = Arc::default();
        self.pair_crack = Arc::new(self.cut_pairs(None));
        self.kernel_generation += 1;
        self.rebuild.mark_built(&self.points);
    }

    /// What cuts each pair ([`Simulation::pair_crack`]) of the particles in `rows` (`None`: all;
    /// the other rows keep theirs): the crack lines, and with `fracture.opaque_failures` the
    /// failed particles' cracks — a failed particle cuts the pairs that cross the crack through
    /// it (its cell's chord perpendicular to σ1 at failure), so a chain of failed particles
    /// separates its two sides.
    fn cut_pairs(&self, rows: Option<&[bool]>) -> Vec<u32> {
        let cracks = &self.model.cracks;
        let points = &self.points;
        let nl = &self.neighbours;
        let p = &self.model.particles;
        let n = p.len();
        let opaque = self.model.scene.fracture.as_ref().is_some_and(|f| f.opaque_failures());
        // a failed particle's crack, where it has one (computed for the rows' neighbours only)
        let cuts = |k: usize| opaque && p.phase[k] != Phase::Solid && p.crack_normal[k] != [0.0; 2];
        if cracks.is_empty() && !(0..n).any(cuts) {
            return vec![0; nl.indices.len()];
        }
        let row = |i: usize| {
            let blockers: Vec<_> = nl
                .of(i)
                .iter()
                .map(|&k| k as usize)
                .filter(|&k| k < n && cuts(k))
                .map(|k| (k, crack_segment(points[k], p.crack_normal[k], self.model.spacing(k))))
                .collect();
            nl.of(i).iter().map(move |&j| {
                let (xi, xj) = (points[i], points[j as usize]);
                if let Some(k) = cracks.iter().position(|c| segments_cross(xi, xj, c.a, c.b)) {
                    return k as u32 + 1;
                }
                blockers
                    .iter()
                    .find(|&&(k, (a, b))| k != j as usize && k != i && segments_cross(xi, xj, a, b))
                    .map_or(0, |&(k, _)| (cracks.len() + 1 + k) as u32)
            })
        };
        let Some(rows) = rows else {
            return (0..n).into_par_iter().flat_map_iter(row).collect();
        };
        let recut: Vec<(usize, Vec<u32>)> =
            (0..n).into_par_iter().filter(|&i| rows[i]).map(|i| (i, row(i).collect())).collect();
        let mut cut = self.pair_crack.to_vec();
        for (i, values) in recut {
            cut[nl.offsets[i]..nl.offsets[i + 1]].copy_from_slice(&values);
        }
        cut
    }

    /// Velocity gradients, correction matrices and carrier loads of all solid particles
    /// (one neighbour pass, then the second-row averaging of the carrier load); with `rows`
    /// (inner, outer: the inner particles and their neighbours), the gradients and interface
    /// maps of the outer particles and the loads of the inner ones (ascending), the others kept.
    fn compute_velocity_gradients(&mut self, rows: Option<(&[usize], &[usize])>) {
        let s = &self.model.scene.solver;
        let outer = rows.map(|(_, outer)| outer);
        let grads = gradient::compute(&GradientInput {
            particles: &self.model.particles,
            neighbours: &self.neighbours,
            pair_kernel: &self.pair_kernel,
            pair_crack: &self.pair_crack,
            kernel_points: &self.kernel_points,
            stage_displacement: &self.stage_displacement,
            point_states: &self.point_states,
            cracks: &self.model.cracks,
            correction: s.correction,
            hourglass: s.hourglass > 0.0,
            directional: s.water_form == WaterForm::Directional,
            rows: outer,
        });
        let n = self.model.particles.len();
        // a particle not computed carries no load of its own (the non-solids' value)
        let mut own_load = vec![carrier_load::CarrierLoad { mean: Stress::ZERO, weight: 0.0 }; n];
        for (i, g) in rows::particles(n, outer).zip(grads) {
            self.velocity_gradient[i] = g.velocity;
            self.displacement_gradient[i] = g.displacement;
            self.correction[i] = g.correction;
            own_load[i] = g.carrier;
        }
        if s.interface_strain && s.correction && self.model.scene.domain.layout == Layout::Fitted {
            let current = outer.is_none() && self.interface_maps_of.as_deref().is_some_and(|m| m.hold_for(self));
            if !current {
                let maps = interface::strain_maps(&InterfaceInput {
                    model: &self.model,
                    neighbours: &self.neighbours,
                    pair_kernel: &self.pair_kernel,
                    pair_crack: &self.pair_crack,
                    kernel_points: &self.kernel_points,
                    point_states: &self.point_states,
                    correction: &self.correction,
                    rows: outer,
                });
                if outer.is_none() {
                    self.interface_strain = maps;
                    self.interface_maps_of = MapInputs::of(self).map(Arc::new);
                } else {
                    for (i, map) in rows::particles(n, outer).zip(maps) {
                        self.interface_strain[i] = map;
                    }
                    self.interface_maps_of = None;
                }
            }
            for i in rows::particles(n, outer) {
                if let Some(map) = &self.interface_strain[i] {
                    self.velocity_gradient[i] = map.own_gradient(self.velocity_gradient[i]);
                }
            }
        } else {
            self.interface_strain.clear();
        }
        let inner = rows.map(|(inner, _)| inner);
        let load = carrier_load::second_row(
            &self.model.particles.phase,
            &self.neighbours,
            &self.pair_kernel,
            &own_load,
            inner,
        );
        if let Some(inner) = inner {
            for (&i, l) in inner.iter().zip(load) {
                self.load[i] = l;
            }
        } else {
            self.load = load;
        }
    }

    /// Density, pressure and deviatoric stress update of the solids over dt, or (`dt` None) by
    /// the finite displacement increment whose gradient `velocity_gradient` holds.
    fn update_stress(&mut self, dt: Option<f64>) {
        let energy = self.model.scene.solver.energy;
        let spin = self.model.scene.solver.kinematics == Kinematics::Updated;
        let materials = &self.model.materials;
        let grads = &self.velocity_gradient;
        let p = &mut self.model.particles;
        let updated: Vec<Option<(f64, Stress, f64, Stress)>> = (0..p.len())
            .into_par_iter()
            .map(|i| {
                if p.phase[i] != Phase::Solid {
                    return None;
                }
                let state = StressState {
                    density: p.density[i],
                    reference_density: p.reference_density[i],
                    pressure_offset: p.pressure_offset[i],
                    deviatoric: p.deviatoric[i],
                    stress: p.stress[i],
                    energy: p.energy[i],
                    shear_modulus: p.shear_modulus[i],
                    bulk_modulus: p.bulk_modulus[i],
                };
                let eos = &materials[p.material[i] as usize].spec.eos;
                Some(match dt {
                    Some(dt) => constitutive::update(&state, eos, grads[i], dt, energy, spin),
                    None => constitutive::update_by_increment(&state, eos, grads[i], energy),
                })
            })
            .collect();
        for (i, u) in updated.into_iter().enumerate() {
            if let Some((rho, tau, e, sigma)) = u {
                p.density[i] = rho;
                p.deviatoric[i] = tau;
                p.energy[i] = e;
                p.stress[i] = sigma;
            }
        }
    }

    /// Out-of-balance forces and accelerations of the solids (the terms are in
    /// [`crate::sph::forces`]), then the removal of rigid modes when it is on; with `rows`
    /// (inner, outer as [`Simulation::compute_velocity_gradients`]) of the inner particles only,
    /// the others kept.
    fn compute_forces(&mut self, rows: Option<(&[usize], &[usize])>) {
        let s = &self.model.scene.solver;
        let h = self.model.smoothing_length;
        let results = forces::compute(&ForceInput {
            particles: &self.model.particles,
            ghosts: &self.model.ghosts,
            neighbours: &self.neighbours,
            pair_kernel: &self.pair_kernel,
            pair_crack: &self.pair_crack,
            points: &self.points,
            stage_displacement: &self.stage_displacement,
            kernel_points: &self.kernel_points,
            point_states: &self.point_states,
            correction: &self.correction,
            displacement_gradient: &self.displacement_gradient,
            load: &self.load,
            carried_force: &self.carried_force,
            viscosity: Viscosity { alpha: s.viscosity_alpha, beta: s.viscosity_beta, h },
            artificial_stress: s.artificial_stress,
            w_dx: self.model.kernel.value(self.model.lattice.dx, h),
            hourglass: s.hourglass,
            rows,
        });
        let p = &mut self.model.particles;
        for (i, (f, a)) in rows::particles(p.len(), rows.map(|(inner, _)| inner)).zip(results) {
            self.force[i] = f;
            p.acceleration[i] = a;
        }
        if self.remove_net_force {
            // no support: the small net force and moment of a release after failures would
            // drive a rigid motion that never settles; both are removed as rigid accelerations
            debug_assert!(rows.is_none(), "a change near a few particles of a model without supports");
            let solid: Vec<usize> = (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid).collect();
            rigid_modes::remove(&solid, &p.mass, &p.position, &mut self.force, &mut p.acceleration);
        }
    }

    fn stable_time_step(&self) -> f64 {
        let p = &self.model.particles;
        let vmax = (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| p.velocity[i][0].hypot(p.velocity[i][1]))
            .fold(0.0, f64::max);
        let c = self.model.max_wave_speed();
        // The correction scales the strain of a particle with a one-sided neighbourhood by
        // up to ‖L_i‖, and its wave speed with it: beyond ‖L‖ = 2 (free corners) the step shrinks.
        let amplification = (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| spectral_norm(self.correction[i]))
            .fold(2.0, f64::max)
            / 2.0;
        if c + vmax > 0.0 {
            let h_min = self.model.smoothing.iter().copied().fold(self.model.smoothing_length, f64::min);
            self.model.scene.solver.cfl * h_min / ((c + vmax) * amplification)
        } else {
            0.0
        }
    }

    /// Kinetic energy of the solids (J/m).
    pub fn kinetic_energy(&self) -> f64 {
        let p = &self.model.particles;
        (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| 0.5 * p.mass[i] * (p.velocity[i][0].powi(2) + p.velocity[i][1].powi(2)))
            .sum()
    }

    /// L2 norm of the out-of-balance force over solids (N/m).
    pub fn force_norm(&self) -> f64 {
        let p = &self.model.particles;
        (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| self.force[i][0].powi(2) + self.force[i][1].powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// Recomputes stress-dependent forces for the current state (after a stage change).
    pub fn evaluate(&mut self) {
        self.evaluate_rows(None);
    }

    /// [`Simulation::evaluate`] of the inner particles of `rows` (inner, outer: the inner ones
    /// and their neighbours; `None`: all), the others kept.
    fn evaluate_rows(&mut self, rows: Option<(&[bool], &[bool])>) {
        self.refresh_points_of(rows.map(|(_, outer)| outer));
        let listed = rows.map(|(inner, outer)| (rows::listed(inner), rows::listed(outer)));
        let rows = listed.as_ref().map(|(inner, outer)| (inner.as_slice(), outer.as_slice()));
        self.compute_velocity_gradients(rows);
        self.compute_forces(rows);
    }

    /// One leapfrog step with viscous damping coefficient `damping` (1/s); returns the
    /// Rayleigh-quotient estimate ω² = −Σ Δx·Δf / Σ m |Δx|² of the mode the step moved.
    pub fn advance(&mut self, damping: f64) -> Result<f64, SolverError> {
        let dt = self.stable_time_step();
        self.dt = dt;
        {
            let p = &mut self.model.particles;
            let (c1, c2) = ((1.0 - 0.5 * damping * dt) / (1.0 + 0.5 * damping * dt), dt / (1.0 + 0.5 * damping * dt));
            for i in 0..p.len() {
                if p.phase[i] != Phase::Solid {
                    continue;
                }
                for a in 0..2 {
                    p.velocity[i][a] = c1 * p.velocity[i][a] + c2 * p.acceleration[i][a];
                    p.position[i][a] += dt * p.velocity[i][a];
                    self.displacement[i][a] += dt * p.velocity[i][a];
                }
            }
        }
        self.refresh_points();
        let rebuilt = self.rebuild.needs_rebuild(&self.points);
        if rebuilt {
            self.rebuild_neighbours();
        }
        if rebuilt || self.model.scene.solver.kinematics == Kinematics::Updated {
            self.compute_pair_kernel();
        }
        self.compute_velocity_gradients(None);
        self.update_stress(Some(dt));
        self.refresh_points();
        self.previous_force.clone_from(&self.force);
        self.compute_forces(None);
        self.step += 1;
        self.time += dt;
        self.check_health()?;
        let p = &self.model.particles;
        let (mut work, mut inertia) = (0.0, 0.0);
        for i in 0..p.len() {
            if p.phase[i] != Phase::Solid {
                continue;
            }
            let du = [dt * p.velocity[i][0], dt * p.velocity[i][1]];
            work -= du[0] * (self.force[i][0] - self.previous_force[i][0])
                + du[1] * (self.force[i][1] - self.previous_force[i][1]);
            inertia += p.mass[i] * (du[0] * du[0] + du[1] * du[1]);
        }
        Ok(if inertia > 0.0 { work / inertia } else { 0.0 })
    }

    fn check_health(&self) -> Result<(), SolverError> {
        let p = &self.model.particles;
        let d = self.model.scene.domain;
        let limit = 0.1 * d.width.min(d.height);
        let bad = (0..p.len()).find_map(|i| {
            if p.phase[i] != Phase::Solid {
                return None;
            }
            let finite = p.stress[i].is_finite()
                && p.acceleration[i].iter().all(|a| a.is_finite())
                && p.position[i].iter().all(|a| a.is_finite());
            if !finite {
                return Some((i, "non-finite stress, acceleration or position".to_string(), self.non_finite_cause()));
            }
            let u = p.displacement(i);
            if u[0].hypot(u[1]) > limit {
                return Some((
                    i,
                    format!("displacement {:.3e} m exceeds 10 % of the model size", u[0].hypot(u[1])),
                    self.displacement_cause(),
                ));
            }
            None
        });
        if let Some((i, what, likely_cause)) = bad {
            return Err(SolverError::BlowUp {
                step: self.step,
                particle: i,
                position: p.position[i],
                what,
                likely_cause,
            });
        }
        let ke = self.kinetic_energy();
        if ke > self.energy_bound {
            let i = (0..p.len())
                .filter(|&i| p.phase[i] == Phase::Solid)
                .max_by(|&a, &b| {
                    let va = p.velocity[a][0].hypot(p.velocity[a][1]);
                    let vb = p.velocity[b][0].hypot(p.velocity[b][1]);
                    va.total_cmp(&vb)
                })
                .unwrap_or(0);
            return Err(SolverError::BlowUp {
                step: self.step,
                particle: i,
                position: p.position[i],
                what: format!(
                    "kinetic energy {ke:.3e} J/m exceeds the bound {:.3e} J/m set by the loads",
                    self.energy_bound
                ),
                likely_cause: self.energy_growth_cause(),
            });
        }
        Ok(())
    }

    /// The setting most likely to have made the solution fail, named by its key and value with
    /// the reason, if one is out of the range the solver handles: a density so small that force
    /// over mass overflows, an artificial stress ε above 1, a material near the incompressible
    /// limit, a material too soft for the loads. Used by the blow-up checks of the time-stepping
    /// methods and by the direct solve's singular or stalled iterations.
    pub fn suspect_setting(&self) -> Option<String> {
        let p = &self.model.particles;
        let h = self.model.smoothing_length;
        let mut used: Vec<&super::material::Material> = Vec::new();
        for i in (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid) {
            let m = &self.model.materials[p.material[i] as usize];
            if !used.iter().any(|u| u.name == m.name) {
                used.push(m);
            }
        }
        // a strain so small that the displacement drowns in the round-off of the positions
        let stress = self.load_stress();
        if let Some(m) = used
            .iter()
            .filter(|m| stress > 0.0 && stress / m.spec.youngs_modulus < STIFF_STRAIN)
            .max_by(|a, b| a.spec.youngs_modulus.total_cmp(&b.spec.youngs_modulus))
        {
            return Some(format!(
                "materials.{}.E = {} Pa is too stiff for the loads: their stress {:.3e} Pa is a strain of {:.1e}, and the displacement is lost in the round-off of the positions",
                m.name,
                setting_value(m.spec.youngs_modulus),
                stress,
                stress / m.spec.youngs_modulus
            ));
        }
        // the acceleration of a unit strain, M/(ρ h), beyond any physical scale: the density
        let acceleration = |m: &super::material::Material| m.p_wave_modulus() / (m.spec.rho * h);
        if let Some(m) = used.iter().find(|m| acceleration(m) > OVERFLOWING_ACCELERATION) {
            return Some(format!(
                "materials.{}.rho = {} kg/m³: a unit strain accelerates a particle by {:.1e} m/s², and force over mass overflows; give the material's real density",
                m.name,
                setting_value(m.spec.rho),
                acceleration(m)
            ));
        }
        let eps = self.model.scene.solver.artificial_stress;
        if eps > 1.0 {
            return Some(format!(
                "solver.artificial_stress = {} is above 1: the artificial stress exceeds the tensile stress it corrects (0.2-0.3 is usual)",
                setting_value(eps)
            ));
        }
        if let Some(m) =
            used.iter().filter(|m| m.spec.nu > NEAR_INCOMPRESSIBLE).max_by(|a, b| a.spec.nu.total_cmp(&b.spec.nu))
        {
            return Some(format!(
                "materials.{}.nu = {} is near the incompressible limit (the bulk modulus is {:.1e} times the shear modulus)",
                m.name,
                setting_value(m.spec.nu),
                m.bulk_modulus / m.shear_modulus
            ));
        }
        if let Some(m) = used
            .iter()
            .filter(|m| stress / m.spec.youngs_modulus > SOFT_STRAIN)
            .min_by(|a, b| a.spec.youngs_modulus.total_cmp(&b.spec.youngs_modulus))
        {
            return Some(format!(
                "materials.{}.E = {} Pa is too soft for the loads: their stress {:.3e} Pa is a strain of {:.2e}",
                m.name,
                setting_value(m.spec.youngs_modulus),
                stress,
                stress / m.spec.youngs_modulus
            ));
        }
        None
    }

    /// The largest stress the loads prescribe (Pa): edge tractions and carriers, the in-situ
    /// stress and the crack pressures; not the particles' own (which a blow-up inflates).
    fn load_stress(&self) -> f64 {
        let norm = |s: &Stress| s.xx.abs().max(s.yy.abs()).max(s.xy.abs());
        let edges = self.model.ghosts.iter().map(|g| match &g.kind {
            super::boundary::GhostKind::Traction { prescribed, .. } => norm(prescribed),
            super::boundary::GhostKind::Carrier(s) => norm(s),
            super::boundary::GhostKind::Mirror => 0.0,
        });
        let in_situ = self.model.initial_stress.iter().flatten().map(|v| v.abs());
        let cracks = self.model.cracks.iter().map(|c| c.pressure.abs());
        edges.chain(in_situ).chain(cracks).fold(0.0, f64::max)
    }

    /// Where failures have released a model that no support holds (every edge a traction),
    /// the count: pieces that the failures cut loose move freely, and a solution diverges.
    pub fn unsupported_failures(&self) -> Option<String> {
        if self.model.boundary.restrains_rigid_motion() {
            return None;
        }
        let failed = self.model.particles.failure.iter().filter(|f| **f != FailureMode::None).count();
        (failed > 0).then(|| {
            format!(
                "{failed} failed particles may have cut a piece loose from a model that no support holds (no edge in [boundary] is a roller or fixed); add a support or lower fracture.max_failed"
            )
        })
    }

    /// Why the state became non-finite, naming the key and its value.
    fn non_finite_cause(&self) -> String {
        self.suspect_setting().unwrap_or_else(|| {
            format!("time step too large: lower solver.cfl = {}", setting_value(self.model.scene.solver.cfl))
        })
    }

    /// Why a particle moved more than 10 % of the model size, naming the key and its value.
    fn displacement_cause(&self) -> String {
        if !self.model.boundary.restrains_rigid_motion() && self.model.scene.solver.mode == Mode::Dynamic {
            return "a load without support in a dynamic run: no edge in [boundary] is a roller or fixed".into();
        }
        let failed = self.model.particles.failure.iter().filter(|f| **f != FailureMode::None).count();
        self.suspect_setting().or_else(|| self.unsupported_failures()).unwrap_or_else(|| match failed {
            // a Newton step, not a time step: K was near-singular
            _ if !self.model.scene.solver.direct() => {
                format!("an unstable time step: lower solver.cfl = {}", setting_value(self.model.scene.solver.cfl))
            }
            0 => {
                "a near-singular stiffness in the direct solve (a mechanism); try solver.method = \"relaxation\"".into()
            }
            n => format!(
                "a near-singular stiffness in the direct solve after {n} failures (failed particles that nearly cut \
                 a piece loose or leave a mechanism); try solver.method = \"relaxation\""
            ),
        })
    }

    /// Why the kinetic energy grew past its bound, naming the key and its value.
    fn energy_growth_cause(&self) -> String {
        self.suspect_setting().unwrap_or_else(|| {
            let s = &self.model.scene.solver;
            format!(
                "energy growth: solver.cfl = {} too large (lower it), or the tensile instability (solver.artificial_stress = {}; 0.2-0.3 counters it)",
                setting_value(s.cfl),
                setting_value(s.artificial_stress)
            )
        })
    }

    /// Upper bound for the kinetic energy: 1000 × the strain energy that the largest
    /// stress in the model would store in every particle, plus the initial kinetic energy.
    fn compute_energy_bound(&self) -> f64 {
        let p = &self.model.particles;
        let s_max = self.largest_stress();
        let strain: f64 = (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| {
                (p.mass[i] / p.density[i]) * s_max * s_max
                    / (2.0 * (p.bulk_modulus[i] + 4.0 / 3.0 * p.shear_modulus[i]))
            })
            .sum();
        1000.0 * strain + 10.0 * self.kinetic_energy()
    }

    /// Changes the particles' roles (births, deaths, failures, carried loads) with the
    /// state before the change kept in equilibrium: the state as it was — born particles
    /// still carrying what they carried as voids, dead ones as carriers of the stress they
    /// had — is evaluated in the new topology, and its out-of-balance force, which the
    /// continuum does not have, is cancelled by a constant per-particle force. Only the
    /// change then loads the model: a lining born stress-free beside rock at σ0 + Δσ2 feels
    /// the released support (cases.md 'Stages', superposition), not the discretisation
    /// error of the rock's large hoop stress against the lining's small one; a failed
    /// particle releases exactly the stress it carried.
    pub fn change_topology(&mut self, apply: impl FnOnce(&mut Model)) {
        let before = Before::of(&self.model.particles);
        apply(&mut self.model);
        let (changed, born) = self.changes_from(&before);
        self.last_change = (!born).then_some(changed);
        self.changed_topology(&before, None);
    }

    /// The particles whose phase, group, stress or crack differ from `before`, and whether
    /// one of them was born (became solid).
    fn changes_from(&self, before: &Before) -> (Vec<bool>, bool) {
        let p = &self.model.particles;
        let changed = (0..p.len())
            .map(|i| {
                before.phase[i] != p.phase[i]
                    || before.group[i] != p.group[i]
                    || before.stress[i] != p.stress[i]
                    || before.crack_normal[i] != p.crack_normal[i]
            })
            .collect();
        let born = (0..p.len()).any(|i| before.phase[i] != Phase::Solid && p.phase[i] == Phase::Solid);
        (changed, born)
    }

    /// The rest of [`Simulation::change_topology`] after the change, from the particles
    /// before it: on the whole model (new neighbours and kernels at the current positions), or
    /// with `near` (inner, outer as [`Simulation::evaluate_rows`]) on a rebased state whose
    /// kernels stay, only the cut pairs of the outer particles and the carried force of the
    /// inner ones.
    fn changed_topology(&mut self, before: &Before, near: Option<(&[bool], &[bool])>) {
        let (old_phase, old_stress) = (&before.phase, &before.stress);
        let p = &mut self.model.particles;
        let new_stress = p.stress.clone();
        for i in 0..p.len() {
            if old_phase[i] != p.phase[i] || p.phase[i] == Phase::Void {
                p.stress[i] = old_stress[i];
            }
        }
        let around = near.map(|(_, around)| around);
        self.refresh_points_of(around);
        match near {
            None => {
                self.rebuild_neighbours();
                self.compute_pair_kernel();
                self.displacement.fill([0.0; 2]);
            }
            Some((_, around)) => {
                self.pair_crack = Arc::new(self.cut_pairs(Some(around)));
                self.kernel_generation += 1;
            }
        }
        let carried = |i: usize| near.is_none_or(|(inner, _)| inner[i]);
        for (_, c) in self.carried_force.iter_mut().enumerate().filter(|(i, _)| carried(*i)) {
            *c = [0.0; 2];
        }
        self.topology_version += 1;
        self.evaluate_rows(near);
        let p = &mut self.model.particles;
        for i in (0..p.len()).filter(|&i| carried(i)) {
            self.carried_force[i] =
                if p.phase[i] == Phase::Solid { [-self.force[i][0], -self.force[i][1]] } else { [0.0; 2] };
        }
        p.stress = new_stress;
        self.refresh_points_of(around);
        // near a change there is no birth (`change_topology_near`), so no formation stress
        if near.is_none() {
            self.add_formation_stress(old_phase, old_stress);
        }
    }

    /// The particles within `hops` neighbours of those that the last topology change changed
    /// (phase, group, stress, crack); None before any change and after a birth (its
    /// interface's formation stress reaches further).
    pub fn near_last_change(&self, hops: usize) -> Option<Vec<bool>> {
        Some(self.neighbourhood(self.last_change.clone()?, hops))
    }

    /// The particles within `hops` neighbours of a material interface of the fitted layers
    /// (those with an interface map, `solver.interface_strain`); None where there is none.
    pub fn near_interfaces(&self, hops: usize) -> Option<Vec<bool>> {
        let n = self.model.particles.len();
        let at: Vec<bool> = (0..n).map(|i| self.interface_strain.get(i).is_some_and(Option::is_some)).collect();
        at.contains(&true).then(|| self.neighbourhood(at, hops))
    }

    /// The `flagged` particles and those within `hops` neighbours of them.
    pub fn neighbourhood(&self, mut flagged: Vec<bool>, hops: usize) -> Vec<bool> {
        for _ in 0..hops {
            flagged = self.with_neighbours(&flagged);
        }
        flagged
    }

    /// A copy of this state with its kernel configuration made the current one — a topology
    /// change that changes nothing, its out-of-balance force carried — and its forces
    /// evaluated: the base on which [`Simulation::change_topology_near`] changes a few
    /// particles as [`Simulation::change_topology`] would, at the cost of their neighbourhood.
    pub fn rebased(&self) -> Simulation {
        let mut base = self.clone();
        base.change_topology(|_| {});
        base.evaluate();
        base
    }

    /// [`Simulation::change_topology`] then [`Simulation::evaluate`], on a state whose kernel
    /// configuration is the current one ([`Simulation::rebased`]): only the particles within
    /// [`CHANGE_REACH`] neighbours of those `apply` changed (phase, group, stress, crack) are
    /// recomputed — the same numbers as the whole model's, since nothing else reads a changed
    /// value — and returned as flags (`apply` changes no position, velocity or density of a
    /// particle whose phase, group, stress and crack it leaves). A birth (its interface's formation stress), a model
    /// without supports (its rigid-mode removal sums over every particle) or a state not
    /// rebased changes the whole model; then every flag is set.
    pub fn change_topology_near(&mut self, apply: impl FnOnce(&mut Model)) -> Vec<bool> {
        let n = self.model.particles.len();
        let rebased = self.kernel_points == self.points && self.displacement.iter().all(|u| *u == [0.0; 2]);
        if !rebased || self.remove_net_force {
            self.change_topology(apply);
            self.evaluate();
            return vec![true; n];
        }
        let before = Before::of(&self.model.particles);
        apply(&mut self.model);
        let (mut changed, born) = self.changes_from(&before);
        if born {
            // the formation stress of a birth's interface reaches further
            self.last_change = None;
            self.changed_topology(&before, None);
            self.evaluate();
            return vec![true; n];
        }
        self.last_change = Some(changed.clone());
        for _ in 0..CHANGE_REACH {
            changed = self.with_neighbours(&changed);
        }
        let around = self.with_neighbours(&changed);
        let rows = Some((changed.as_slice(), around.as_slice()));
        self.changed_topology(&before, rows);
        self.evaluate_rows(rows);
        changed
    }

    /// The flagged particles and the particles they are neighbours of (a ghost neighbour
    /// counts as its source): at the cost of the flagged ones' lists.
    fn with_neighbours(&self, flagged: &[bool]) -> Vec<bool> {
        let n = flagged.len();
        let ghosts = &self.model.ghosts;
        let seen_by = self
            .seen_by
            .get_or_init(|| self.neighbours.seen_by(n, |j| if j < n { Some(j) } else { ghosts[j - n].source }));
        let mut out = flagged.to_vec();
        for s in (0..n).filter(|&s| flagged[s]) {
            seen_by.of(s).iter().for_each(|&i| out[i as usize] = true);
        }
        out
    }

    /// Where a material was born beside another (`old_phase`, `old_stress`: before the change),
    /// the stress that the interface's out-of-balance traction adds to the particles beside it
    /// ([`InterfaceStrain::formation_stress`]); part of the change's load, not cancelled. The
    /// older material's traction at the interface is the stress its born neighbours carried
    /// on it before (the excavation's support), not its particles' own stress half a spacing
    /// and more inside it.
    fn add_formation_stress(&mut self, old_phase: &[Phase], old_stress: &[Stress]) {
        // `change_topology` evaluated the new topology: its maps are current
        if self.interface_strain.is_empty() {
            return;
        }
        let p = &mut self.model.particles;
        let born = |k: usize| old_phase[k] != Phase::Solid && p.phase[k] == Phase::Solid;
        let added: Vec<(usize, Stress)> = (0..p.len())
            .filter_map(|i| {
                let map = self.interface_strain[i].as_ref()?;
                let j = map.nearest_other;
                let (own, other) = match (born(i), born(j)) {
                    (true, false) => (p.stress[i], old_stress[i]),
                    (false, true) => (old_stress[j], p.stress[j]),
                    _ => return None,
                };
                Some((i, map.formation_stress(&own, &other)))
            })
            .collect();
        for (i, d) in added {
            p.stress[i] = p.stress[i].add(d);
            p.deviatoric[i] = p.deviatoric[i].add(d.deviator());
            p.pressure_offset[i] -= d.mean();
        }
    }

    /// Adds a constant force to every solid particle from now on (with the force carried since
    /// the last topology change) and evaluates: a trial failure's release made
    /// self-equilibrated (`crate::protocol::energy`). The force is zero outside the flags
    /// `near` of [`Simulation::change_topology_near`]: only their forces are evaluated.
    pub fn add_carried_force_near(&mut self, extra: &[[f64; 2]], near: &[bool]) {
        for ((c, e), _) in self.carried_force.iter_mut().zip(extra).zip(near).filter(|(_, r)| **r) {
            c[0] += e[0];
            c[1] += e[1];
        }
        if near.iter().all(|&r| r) {
            self.evaluate();
        } else {
            let around = self.with_neighbours(near);
            self.evaluate_rows(Some((near, &around)));
        }
    }

    /// Particle positions of the kernel configuration (where kernels and corrections were
    /// evaluated: the stage start or the last neighbour rebuild).
    pub fn kernel_configuration(&self) -> &[[f64; 2]] {
        &self.kernel_points[..self.model.particles.len()]
    }

    /// How many topology changes the model has seen: the stiffness K (and a factorisation of
    /// it) changes with this, not with the loads.
    pub fn topology_version(&self) -> u64 {
        self.topology_version
    }

    /// The tangent stiffness K = −∂f/∂u of the force operator at the current state (small-strain
    /// kinematics; see [`super::stiffness`]).
    pub fn stiffness(&self) -> Stiffness {
        self.stiffness_with(false, true, None)
    }

    /// The rows of K of the particles flagged in `rows` (the others empty): a patch's
    /// stiffness at the cost of the patch.
    pub fn stiffness_rows(&self, rows: &[bool]) -> Stiffness {
        self.stiffness_with(false, true, Some(rows))
    }

    /// K for preconditioning: without the unsymmetric terms (the carrier load's coupling to the
    /// traction ghosts, the own-stress balance of the deficiency, the interface particles'
    /// own-side strain) and, when `compact`, without
    /// the neighbours' hourglass stress (a two-radius stencil).
    pub fn preconditioner_stiffness(&self, compact: bool) -> Stiffness {
        self.stiffness_with(compact, false, None)
    }

    /// The plan of products by K on the rows flagged in `rows` (None: all rows), for
    /// [`Simulation::stiffness_product`].
    pub fn stiffness_product_plan(&self, rows: Option<&[bool]>) -> ProductPlan {
        self.with_stiffness_input(false, true, rows, Some(&[]), ProductPlan::new)
    }

    /// K u on the rows of `plan` (the others zero) without assembling K
    /// ([`stiffness::product`]): the product [`Simulation::stiffness_rows`] would give, to
    /// round-off, at a fraction of the cost where a patch needs a few products.
    pub fn stiffness_product(&self, plan: &ProductPlan, u: &[[f64; 2]]) -> Vec<[f64; 2]> {
        self.with_stiffness_input(false, true, None, Some(plan.reads_moduli_of()), |input| {
            stiffness::product(input, plan, u)
        })
    }

    fn stiffness_with(&self, compact: bool, unsymmetric: bool, rows: Option<&[bool]>) -> Stiffness {
        self.with_stiffness_input(compact, unsymmetric, rows, None, stiffness::assemble)
    }

    /// `f` of the [`StiffnessInput`] of the current state, the bulk tangent evaluated at the
    /// particles `moduli_at` (zero elsewhere; None: everywhere).
    fn with_stiffness_input<T>(
        &self,
        compact: bool,
        unsymmetric: bool,
        rows: Option<&[bool]>,
        moduli_at: Option<&[usize]>,
        f: impl FnOnce(&StiffnessInput) -> T,
    ) -> T {
        let p = &self.model.particles;
        let tangent = |i: usize| {
            if p.phase[i] != Phase::Solid {
                return 0.0;
            }
            let eos = &self.model.materials[p.material[i] as usize].spec.eos;
            let ratio = p.density[i] / p.reference_density[i];
            let e = p.energy[i];
            ratio * mie_gruneisen_tangent(eos, p.bulk_modulus[i], ratio - 1.0, p.reference_density[i], e)
        };
        let bulk_tangent: Vec<f64> = match moduli_at {
            None => (0..p.len()).map(tangent).collect(),
            Some(at) => {
                let mut values = vec![0.0; p.len()];
                at.iter().for_each(|&i| values[i] = tangent(i));
                values
            }
        };
        f(&StiffnessInput {
            phase: &p.phase,
            shear_modulus: &p.shear_modulus,
            bulk_tangent: &bulk_tangent,
            ghosts: &self.model.ghosts,
            neighbours: &self.neighbours,
            pair_kernel: &self.pair_kernel,
            pair_crack: &self.pair_crack,
            kernel_points: &self.kernel_points,
            point_states: &self.point_states,
            correction: &self.correction,
            interface_strain: &self.interface_strain,
            hourglass: self.model.scene.solver.hourglass,
            compact,
            unsymmetric,
            rows,
        })
    }

    /// Moves the solids by the displacement increment `du` (one per particle) in one update —
    /// the stresses by the same constitutive law as a time step, with v dt = Δu — and
    /// evaluates the forces there: one iteration of the direct solve. Counts as a step.
    pub fn apply_displacement(&mut self, du: &[[f64; 2]]) -> Result<(), SolverError> {
        {
            let p = &mut self.model.particles;
            for i in (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid) {
                p.velocity[i] = du[i];
                p.position[i] = [p.position[i][0] + du[i][0], p.position[i][1] + du[i][1]];
                self.displacement[i] = [self.displacement[i][0] + du[i][0], self.displacement[i][1] + du[i][1]];
            }
        }
        self.refresh_points();
        if self.rebuild.needs_rebuild(&self.points) {
            self.rebuild_neighbours();
            self.compute_pair_kernel();
        }
        self.compute_velocity_gradients(None);
        self.update_stress(None);
        self.model.particles.velocity.iter_mut().for_each(|v| *v = [0.0; 2]);
        // the carrier loads follow the new stresses at once (a time step lets them lag a step)
        self.evaluate();
        self.step += 1;
        self.check_health()
    }

    /// Begins a stage or load case at the current state: the stage displacement (the hourglass
    /// control's reference) restarts, forces are evaluated and the kinetic-energy bound of the
    /// blow-up check is set from the loads.
    pub fn start_stage(&mut self) {
        self.displacement.fill([0.0; 2]);
        self.continue_stage();
    }

    /// Begins another load case of the same stage (a pressure increment): as
    /// [`Simulation::start_stage`] but the stage displacement, from which the hourglass control
    /// measures, runs on — otherwise every increment would release the hourglass force of the
    /// displacement before it, and the state would depend on the increments taken.
    pub fn continue_stage(&mut self) {
        self.evaluate();
        self.energy_bound = self.compute_energy_bound();
    }

    /// The factor on ramped loads (ghost tractions and carriers).
    pub fn load_factor(&self) -> f64 {
        self.load_factor
    }

    /// Sets the factor on ramped loads (the paper's in-situ ramp).
    pub fn set_load_factor(&mut self, factor: f64) {
        self.load_factor = factor;
    }

    /// Removes the net force and moment of the solids as rigid accelerations (a release after
    /// failures in a model without supports, which would otherwise drift).
    pub fn set_rigid_mode_removal(&mut self, on: bool) {
        self.remove_net_force = on;
    }

    /// Largest in-plane stress component of particles, ghosts and crack pressures (Pa).
    pub fn largest_stress(&self) -> f64 {
        self.model
            .particles
            .stress
            .iter()
            .chain(self.ghost_states.iter().map(|g| &g.stress))
            .map(|s| s.xx.abs().max(s.yy.abs()).max(s.xy.abs()))
            .fold(0.0, f64::max)
            .max(self.model.cracks.iter().map(|c| c.pressure.abs()).fold(0.0, f64::max))
    }

    /// A force scale σ_max dx √N for deciding that a stage starts in equilibrium.
    pub fn reference_force_scale(&self) -> f64 {
        let p = &self.model.particles;
        let s_max = self.largest_stress();
        s_max * self.model.lattice.dx * (p.len() as f64).sqrt()
    }

    /// ω₁ ≈ π c_s / L, the lowest shear frequency of the model (for viscous damping).
    pub fn lowest_frequency_estimate(&self) -> f64 {
        let p = &self.model.particles;
        let cs = (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .map(|i| (p.shear_modulus[i] / p.density[i]).sqrt())
            .fold(f64::INFINITY, f64::min);
        let d = self.model.scene.domain;
        std::f64::consts::PI * cs / d.width.max(d.height)
    }
}

/// What a topology change is read against: the particles' phase, group, stress and crack
/// before it ([`Simulation::change_topology`]).
struct Before {
    phase: Vec<Phase>,
    group: Vec<Group>,
    stress: Vec<Stress>,
    crack_normal: Vec<[f64; 2]>,
}

impl Before {
    fn of(p: &Particles) -> Before {
        Before {
            phase: p.phase.clone(),
            group: p.group.clone(),
            stress: p.stress.clone(),
            crack_normal: p.crack_normal.clone(),
        }
    }
}

/// Particle j as its neighbours see it; with kernels of the last configuration
/// (updated kinematics), its volume is that configuration's too.
fn particle_point_state(model: &Model, j: usize) -> PointState {
    let p = &model.particles;
    let solid = p.phase[j] == Phase::Solid;
    let volume = if solid && model.scene.solver.kinematics == Kinematics::Updated {
        p.mass[j] / p.density[j]
    } else {
        p.volume[j]
    };
    PointState { solid, velocity: p.velocity[j], stress: p.stress[j], volume, density: p.density[j] }
}

/// Ghost g (state `gs`) as its neighbours see it: a solid source's volume and density
/// (`particles`: the particles' point states), else a lattice cell and no density.
fn ghost_point_state(model: &Model, g: &Ghost, gs: &GhostState, particles: &[PointState]) -> PointState {
    let (volume, density) = match g.source {
        Some(s) if gs.solid => (particles[s].volume, model.particles.density[s]),
        _ => (model.lattice.dx.powi(2), 0.0),
    };
    PointState { solid: gs.solid, velocity: gs.velocity, stress: gs.stress, volume, density }
}

/// The stage displacement of ghost g from the particles' `displacement`: a mirror ghost's
/// mirrored, a fixed one's zero.
fn ghost_displacement(g: &Ghost, displacement: &[[f64; 2]]) -> [f64; 2] {
    match g.source {
        Some(s) if g.mirrors.iter().any(Option::is_some) => {
            let mut u = displacement[s];
            for (axis, _) in g.mirrors.iter().flatten() {
                u[*axis] = -u[*axis];
            }
            u
        }
        _ => [0.0; 2],
    }
}

/// What the interface maps ([`interface::strain_maps`]) of a state depend on besides its
/// model's materials: the kernel configuration (its neighbours, kernels and cut pairs, by
/// its count of changes), the phases and the volumes.
struct MapInputs {
    kernel_generation: u64,
    phase: Vec<Phase>,
    volume: Vec<f64>,
}

impl MapInputs {
    /// The inputs of `sim`'s maps; None with updated kinematics (the volumes follow the
    /// deformation, so the maps change with every step).
    fn of(sim: &Simulation) -> Option<MapInputs> {
        let p = &sim.model.particles;
        (sim.model.scene.solver.kinematics != Kinematics::Updated).then(|| MapInputs {
            kernel_generation: sim.kernel_generation,
            phase: p.phase.clone(),
            volume: p.volume.clone(),
        })
    }

    /// Whether maps computed from these inputs (made only without updated kinematics,
    /// [`MapInputs::of`]) are those of `sim`.
    fn hold_for(&self, sim: &Simulation) -> bool {
        let p = &sim.model.particles;
        self.kernel_generation == sim.kernel_generation && self.phase == p.phase && self.volume == p.volume
    }
}

/// The smoothing length of point j (particles, then ghosts, which take the lattice's).
fn point_smoothing(model: &crate::sph::Model) -> impl Fn(usize) -> f64 + Sync + '_ {
    move |j| model.smoothing.get(j).copied().unwrap_or(model.smoothing_length)
}
