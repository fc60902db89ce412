//! The solver state around a model and the time integration of the 2P-IKSPH
//! equations (paper eqs. 1 and 15) for the solid particles; the protocols that drive
//! it through stages (relaxation, fracturing) are in `crate::protocol`.
//!
//! One step (leapfrog, velocities at half steps):
//! 1. v^{n+½} = v^{n−½} + dt a^n (with viscous or kinetic damping in relaxation);
//! 2. x^{n+1} = x^n + dt v^{n+½};
//! 3. velocity gradient ∇v from the corrected kernel gradient L_i ∇W_ij over solid
//!    neighbours (Bonet–Lok / Randles–Libersky), density by the continuity equation
//!    dρ/dt = −ρ ∇·v, pressure by the Mie–Grüneisen EOS (eq. 4), deviatoric stress by
//!    the Jaumann rate (eqs. 5–7);
//! 4. a^{n+1} from the momentum equation in volume form,
//!    m_i a_i = Σ_j V_i V_j (σ_i + σ_j)·∇W_ij + artificial viscosity and stress, where
//!    j runs over solids, stress-carrying voids, ghosts and crack-crossing pairs (which
//!    see the crack's water stress). For equal densities this is eq. (1); unlike it,
//!    it is exact for a uniform stress across an interface of two densities.

use rayon::prelude::*;

use super::boundary::GhostState;
use super::error::SolverError;
use super::material::mie_gruneisen_pressure;
use super::model::Model;
use super::neighbours::{NeighbourList, RebuildPolicy, cell_list};
use super::particles::{Group, Phase};
use super::stress::{Stress, deviatoric_stress_rate, stress_power};
use crate::config::{InSitu, Kinematics, WaterForm};
use crate::geometry::segments_cross;

/// A particle or ghost as its neighbours see it during one step.
#[derive(Debug, Clone, Copy)]
struct PointState {
    solid: bool,
    velocity: [f64; 2],
    stress: Stress,
    volume: f64,
    density: f64,
}

/// The solver state around a model.
pub struct Simulation {
    /// The model, with the current particle state.
    pub model: Model,
    neighbours: NeighbourList,
    pair_crack: Vec<u16>,
    rebuild: RebuildPolicy,
    /// Positions of particles then ghosts (neighbour search input).
    points: Vec<[f64; 2]>,
    ghost_states: Vec<GhostState>,
    /// State of particles then ghosts as their neighbours see it.
    point_states: Vec<PointState>,
    /// Kernel gradient ∇_i W_ij and value W_ij of every neighbour pair (CSR order).
    pair_kernel: Vec<([f64; 2], f64)>,
    /// Positions at which `pair_kernel` was evaluated (the kernel configuration).
    kernel_points: Vec<[f64; 2]>,
    /// Corrected velocity gradient of each particle at the last step.
    pub velocity_gradient: Vec<[[f64; 2]; 2]>,
    /// Corrected gradient of the displacement since the stage began (hourglass control).
    displacement_gradient: Vec<[[f64; 2]; 2]>,
    /// Positions of particles then ghosts when the current stage began.
    stage_points: Vec<[f64; 2]>,
    /// Kernel-gradient correction matrix L_i of each particle (identity when off).
    pub correction: Vec<[[f64; 2]; 2]>,
    /// Load stress σ̃_i seen by each particle from the stress carriers near it.
    pub load: Vec<Stress>,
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
    /// Remove the net force (releases after failures on a model without supports).
    remove_net_force: bool,
    energy_bound: f64,
    /// Names of the physics modules active in this run.
    pub modules: Vec<String>,
}

/// The 2×2 identity.
const IDENTITY: [[f64; 2]; 2] = [[1.0, 0.0], [0.0, 1.0]];

/// Inverse of a 2×2 matrix, regularised: when the smaller singular value is below
/// 1e-2 of the larger (an almost one-sided or collinear neighbourhood) the isotropic
/// normalisation 2/tr(M) I is used instead.
pub fn regularised_inverse(m: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let frob2 = m[0][0].powi(2) + m[0][1].powi(2) + m[1][0].powi(2) + m[1][1].powi(2);
    // σ_min σ_max = |det|, σ_min² + σ_max² = ‖M‖_F²
    let ratio_ok = det.abs() > 1e-2 * frob2 / (1.0 + 1e-4);
    if ratio_ok && det.is_finite() {
        [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]]
    } else {
        let tr = m[0][0] + m[1][1];
        let s = if tr.abs() > 0.0 { 2.0 / tr } else { 1.0 };
        [[s, 0.0], [0.0, s]]
    }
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
            neighbours: NeighbourList { offsets: vec![0], indices: vec![] },
            pair_crack: vec![],
            rebuild: RebuildPolicy::new(skin),
            points: Vec::new(),
            ghost_states: Vec::new(),
            point_states: Vec::new(),
            pair_kernel: Vec::new(),
            kernel_points: Vec::new(),
            velocity_gradient: vec![[[0.0; 2]; 2]; n],
            displacement_gradient: vec![[[0.0; 2]; 2]; n],
            stage_points: Vec::new(),
            correction: vec![IDENTITY; n],
            load: vec![Stress::ZERO; n],
            force: vec![[0.0; 2]; n],
            previous_force: vec![[0.0; 2]; n],
            carried_force: vec![[0.0; 2]; n],
            step: 0,
            time: 0.0,
            dt: 0.0,
            load_factor: if ramp { 0.0 } else { 1.0 },
            remove_net_force: false,
            energy_bound: f64::INFINITY,
            modules,
            model,
        };
        sim.refresh_points();
        sim.stage_points.clone_from(&sim.points);
        sim.rebuild_neighbours();
        sim.compute_pair_kernel();
        sim
    }

    /// Number of ghost particles.
    pub fn ghost_count(&self) -> usize {
        self.model.ghosts.len()
    }

    /// Neighbour pairs in the current lists.
    pub fn pair_count(&self) -> usize {
        self.neighbours.pair_count()
    }

    fn support_radius(&self) -> f64 {
        self.model.kernel.support() * self.model.smoothing_length
    }

    fn refresh_points(&mut self) {
        let p = &self.model.particles;
        let lf = self.load_factor;
        self.ghost_states = self.model.ghosts.par_iter().map(|g| g.state(p, lf)).collect();
        self.points.clear();
        self.points.extend_from_slice(&p.position);
        self.points.extend(self.ghost_states.iter().map(|g| g.position));
        self.point_states.clear();
        let current_volumes = self.model.scene.solver.kinematics == Kinematics::Updated;
        self.point_states.extend((0..p.len()).map(|j| {
            let solid = p.phase[j] == Phase::Solid;
            // with kernels of the last configuration, volumes are that configuration's too
            let volume = if solid && current_volumes { p.mass[j] / p.density[j] } else { p.volume[j] };
            PointState { solid, velocity: p.velocity[j], stress: p.stress[j], volume, density: p.density[j] }
        }));
        let dx2 = self.model.lattice.dx.powi(2);
        for (g, gs) in self.model.ghosts.iter().zip(&self.ghost_states) {
            let (volume, density) = match g.source {
                Some(s) if gs.solid => (self.point_states[s].volume, p.density[s]),
                _ => (dx2, 0.0),
            };
            self.point_states.push(PointState {
                solid: gs.solid,
                velocity: gs.velocity,
                stress: gs.stress,
                volume,
                density,
            });
        }
    }

    /// Kernel gradients and values of all pairs at the current positions.
    fn compute_pair_kernel(&mut self) {
        let mut cache = std::mem::take(&mut self.pair_kernel);
        let h = self.model.smoothing_length;
        let kernel = self.model.kernel;
        self.kernel_points.clone_from(&self.points);
        let points = &self.points;
        let nl = &self.neighbours;
        cache.clear();
        cache.par_extend((0..nl.len()).into_par_iter().flat_map_iter(|i| {
            let xi = points[i];
            nl.of(i).iter().map(move |&j| {
                let xj = points[j as usize];
                let r = [xi[0] - xj[0], xi[1] - xj[1]];
                (kernel.gradient(r, h), kernel.value((r[0] * r[0] + r[1] * r[1]).sqrt(), h))
            })
        }));
        self.pair_kernel = cache;
    }

    fn rebuild_neighbours(&mut self) {
        let radius = self.support_radius() + self.rebuild.skin();
        let n = self.model.particles.len();
        self.neighbours = cell_list(&self.points, n, radius);
        let cracks = &self.model.cracks;
        let points = &self.points;
        let nl = &self.neighbours;
        self.pair_crack = if cracks.is_empty() {
            vec![0; nl.indices.len()]
        } else {
            (0..n)
                .into_par_iter()
                .flat_map_iter(|i| {
                    nl.of(i).iter().map(move |&j| {
                        cracks
                            .iter()
                            .position(|c| segments_cross(points[i], points[j as usize], c.a, c.b))
                            .map_or(0, |k| k as u16 + 1)
                    })
                })
                .collect()
        };
        self.rebuild.mark_built(&self.points);
    }

    /// Correction matrix of point j: its own for a particle; for a mirror ghost the
    /// source's, reflected (L ↦ R L R flips the off-diagonal for one mirror).
    #[inline]
    fn point_correction(&self, j: usize) -> [[f64; 2]; 2] {
        let n = self.model.particles.len();
        if j < n {
            return self.correction[j];
        }
        let g = &self.model.ghosts[j - n];
        match g.source {
            Some(s) => {
                let l = self.correction[s];
                if g.mirrors.iter().flatten().count() == 1 { [[l[0][0], -l[0][1]], [-l[1][0], l[1][1]]] } else { l }
            }
            None => IDENTITY,
        }
    }

    /// Velocity gradients and correction matrices of all solid particles.
    fn compute_velocity_gradients(&mut self) {
        let mut out = std::mem::take(&mut self.velocity_gradient);
        let mut corr = std::mem::take(&mut self.correction);
        let p = &self.model.particles;
        let correction = self.model.scene.solver.correction;
        let this = &*self;
        let cracks = &self.model.cracks;
        let hourglass = self.model.scene.solver.hourglass > 0.0;
        let directional = self.model.scene.solver.water_form == WaterForm::Directional;
        let displacement =
            |j: usize| [this.points[j][0] - this.stage_points[j][0], this.points[j][1] - this.stage_points[j][1]];
        let both: Vec<([[f64; 2]; 2], [[f64; 2]; 2], [[f64; 2]; 2], Stress, f64)> = (0..p.len())
            .into_par_iter()
            .map(|i| {
                if p.phase[i] != Phase::Solid {
                    return ([[0.0; 2]; 2], [[0.0; 2]; 2], IDENTITY, Stress::ZERO, 0.0);
                }
                let xi = this.kernel_points[i];
                let vi = p.velocity[i];
                let ui = displacement(i);
                let mut m = [[0.0; 2]; 2];
                let mut g_raw = [[0.0; 2]; 2];
                let mut gu_raw = [[0.0; 2]; 2];
                let mut carried = Stress::ZERO;
                let mut carried_weight = 0.0;
                let start = this.neighbours.offsets[i];
                for (k, &j) in this.neighbours.of(i).iter().enumerate() {
                    let j = j as usize;
                    let (g, w) = this.pair_kernel[start + k];
                    if w == 0.0 {
                        continue;
                    }
                    let crack = this.pair_crack[start + k];
                    let pj = &this.point_states[j];
                    if crack != 0 || !pj.solid {
                        let sc = if crack != 0 {
                            Stress::pressure(cracks[crack as usize - 1].pressure)
                        } else if directional && j < p.len() && p.group[j] == Group::Water {
                            // paper eqs. 8–11: σp = p_w n ⊗ n along the unit vector from j to i, compression
                            let xj = this.kernel_points[j];
                            let r = [xi[0] - xj[0], xi[1] - xj[1]];
                            let len = r[0].hypot(r[1]);
                            let (nx, ny) = (r[0] / len, r[1] / len);
                            let p_w = -pj.stress.xx;
                            Stress::new(-p_w * nx * nx, -p_w * ny * ny, -p_w * nx * ny, 0.0)
                        } else {
                            pj.stress
                        };
                        carried = carried.add(sc.scale(w));
                        carried_weight += w;
                        continue;
                    }
                    let (xj, vj, vol) = (this.kernel_points[j], pj.velocity, pj.volume);
                    let uj = if hourglass { displacement(j) } else { [0.0; 2] };
                    for a in 0..2 {
                        for b in 0..2 {
                            m[a][b] += vol * g[a] * (xj[b] - xi[b]);
                            g_raw[a][b] += vol * (vj[a] - vi[a]) * g[b];
                            gu_raw[a][b] += vol * (uj[a] - ui[a]) * g[b];
                        }
                    }
                }
                let own = if carried_weight > 0.0 { carried.scale(1.0 / carried_weight) } else { Stress::ZERO };
                if !correction {
                    return (g_raw, gu_raw, IDENTITY, own, carried_weight);
                }
                let l = regularised_inverse(m);
                // ∇v = Σ V_j (v_j − v_i) ⊗ (L ∇W_ij) = G_raw Lᵀ
                (times_transpose(g_raw, l), times_transpose(gu_raw, l), l, own, carried_weight)
            })
            .collect();
        out.clear();
        corr.clear();
        let mut grad_u = std::mem::take(&mut self.displacement_gradient);
        grad_u.clear();
        let mut own_load = Vec::with_capacity(both.len());
        for (g, gu, l, load, weight) in both {
            out.push(g);
            grad_u.push(gu);
            corr.push(l);
            own_load.push((load, weight));
        }
        self.displacement_gradient = grad_u;
        // Particles without carriers of their own but with carrier-loaded neighbours
        // (the second row, where Σ (L_i + L_j) ∇W_ij ≠ 0 still) take the neighbours' mean load.
        let this = &*self;
        let load: Vec<Stress> = (0..p.len())
            .into_par_iter()
            .map(|i| {
                let (own, weight) = own_load[i];
                if weight > 0.0 || p.phase[i] != Phase::Solid {
                    return own;
                }
                let (mut sum, mut wsum) = (Stress::ZERO, 0.0);
                let start = this.neighbours.offsets[i];
                for (k, &j) in this.neighbours.of(i).iter().enumerate() {
                    let j = j as usize;
                    if j >= p.len() || own_load[j].1 <= 0.0 || p.phase[j] != Phase::Solid {
                        continue;
                    }
                    let w = this.pair_kernel[start + k].1;
                    sum = sum.add(own_load[j].0.scale(w));
                    wsum += w;
                }
                if wsum > 0.0 { sum.scale(1.0 / wsum) } else { Stress::ZERO }
            })
            .collect();
        self.velocity_gradient = out;
        self.correction = corr;
        self.load = load;
    }

    /// Density, pressure and deviatoric stress update of the solids over dt.
    fn update_stress(&mut self, dt: f64) {
        let energy = self.model.scene.solver.energy;
        let spin = self.model.scene.solver.kinematics == Kinematics::Updated;
        let materials = &self.model.materials;
        let grads = &self.velocity_gradient;
        let p = &mut self.model.particles;
        let n = p.len();
        let updated: Vec<Option<(f64, Stress, f64, Stress)>> = (0..n)
            .into_par_iter()
            .map(|i| {
                if p.phase[i] != Phase::Solid {
                    return None;
                }
                let g = grads[i];
                let div = g[0][0] + g[1][1];
                let rho = p.density[i] * (1.0 - dt * div);
                let tau = p.deviatoric[i]
                    .add(deviatoric_stress_rate(&p.deviatoric[i], g, p.shear_modulus[i], spin).scale(dt));
                let mut e = p.energy[i];
                if energy {
                    e += dt * stress_power(&p.stress[i], g) / p.density[i];
                }
                let eos = &materials[p.material[i] as usize].spec.eos;
                let eta = rho / p.reference_density[i] - 1.0;
                let pressure = p.pressure_offset[i] + mie_gruneisen_pressure(eos, p.bulk_modulus[i], eta, rho, e);
                Some((rho, tau, e, tau.add(Stress::pressure(pressure))))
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

    /// Out-of-balance forces and accelerations of the solids.
    ///
    /// The internal force is the adjoint of the corrected strain operator (so the
    /// discrete stiffness is symmetric and relaxation cannot flutter):
    /// f_i = Σ_{j∈S_i} V_i V_j (σ_i L_i + σ_j L_j) ∇W_ij over solid neighbours S_i.
    /// Loads come from the stress carriers C_i (voids, ghosts, crack-crossing pairs):
    /// they fill the part of the kernel support that S_i misses, and their
    /// kernel-weighted mean stress σ̃_i acts as f_i −= σ̃_i · Σ_{j∈S_i} V_i V_j (L_i + L_j) ∇W_ij,
    /// which is zero for a complete support and makes a uniform stress in equilibrium
    /// with its tractions exact (patch test).
    fn compute_forces(&mut self) {
        let s = &self.model.scene.solver;
        let (alpha, beta, eps_as) = (s.viscosity_alpha, s.viscosity_beta, s.artificial_stress);
        let p = &self.model.particles;
        let h = self.model.smoothing_length;
        let dx = self.model.lattice.dx;
        let kernel = self.model.kernel;
        let w_dx = kernel.value(dx, h);
        let this = &*self;
        let artificial: Vec<Stress> = if eps_as > 0.0 {
            (0..p.len()).into_par_iter().map(|i| artificial_stress(&p.stress[i], p.density[i], eps_as)).collect()
        } else {
            Vec::new()
        };
        let hourglass = self.hourglass_forces();
        let n = p.len();
        let hourglass_stress = |j: usize| -> [[f64; 2]; 2] {
            if j < n {
                return hourglass[j].1;
            }
            let g = &this.model.ghosts[j - n];
            let Some(source) = g.source else { return [[0.0; 2]; 2] };
            // a mirror ghost's field is S u(R x) (S the velocity signs, R the mirrors): H ↦ S H R
            let mut reflect = [1.0, 1.0];
            for (axis, _) in g.mirrors.iter().flatten() {
                reflect[*axis] = -reflect[*axis];
            }
            let h = hourglass[source].1;
            let sv = g.velocity_sign;
            [
                [sv[0] * h[0][0] * reflect[0], sv[0] * h[0][1] * reflect[1]],
                [sv[1] * h[1][0] * reflect[0], sv[1] * h[1][1] * reflect[1]],
            ]
        };
        let results: Vec<([f64; 2], [f64; 2])> = (0..p.len())
            .into_par_iter()
            .map(|i| {
                if p.phase[i] != Phase::Solid {
                    return ([0.0; 2], [0.0; 2]);
                }
                let (mut direct, hi) = if hourglass.is_empty() { ([0.0; 2], [[0.0; 2]; 2]) } else { hourglass[i] };
                let xi = this.points[i];
                let vi = p.velocity[i];
                let si = p.stress[i];
                let li = this.correction[i];
                let vol_i = this.point_states[i].volume;
                let ci = ((p.bulk_modulus[i] + 4.0 / 3.0 * p.shear_modulus[i]) / p.density[i]).sqrt();
                let mut f = [0.0; 2];
                let mut deficiency = [0.0; 2];
                let mut acc = [0.0; 2];
                let start = this.neighbours.offsets[i];
                for (k, &j) in this.neighbours.of(i).iter().enumerate() {
                    let j = j as usize;
                    let (g, w) = this.pair_kernel[start + k];
                    let pj = &this.point_states[j];
                    if w == 0.0 || this.pair_crack[start + k] != 0 || !pj.solid {
                        continue;
                    }
                    let xj = this.points[j];
                    let r = [xi[0] - xj[0], xi[1] - xj[1]];
                    let r2 = r[0] * r[0] + r[1] * r[1];
                    let (vj, sj, vol_j) = (pj.velocity, pj.stress, pj.volume);
                    let lj = this.point_correction(j);
                    let a = [li[0][0] * g[0] + li[0][1] * g[1], li[1][0] * g[0] + li[1][1] * g[1]];
                    let b = [lj[0][0] * g[0] + lj[0][1] * g[1], lj[1][0] * g[0] + lj[1][1] * g[1]];
                    let vv = vol_i * vol_j;
                    f[0] += vv * (si.xx * a[0] + si.xy * a[1] + sj.xx * b[0] + sj.xy * b[1]);
                    f[1] += vv * (si.xy * a[0] + si.yy * a[1] + sj.xy * b[0] + sj.yy * b[1]);
                    if !hourglass.is_empty() {
                        let (ha, hb) = (apply(&hi, a), apply(&hourglass_stress(j), b));
                        direct[0] += vv * (ha[0] + hb[0]);
                        direct[1] += vv * (ha[1] + hb[1]);
                    }
                    deficiency[0] += vv * (a[0] + b[0]);
                    deficiency[1] += vv * (a[1] + b[1]);
                    let rho_j = pj.density;
                    let m_j = rho_j * vol_j;
                    if alpha > 0.0 || beta > 0.0 {
                        let v = [vi[0] - vj[0], vi[1] - vj[1]];
                        let vr = v[0] * r[0] + v[1] * r[1];
                        if vr < 0.0 {
                            let mu = h * vr / (r2 + 0.01 * h * h);
                            let rho_bar = 0.5 * (p.density[i] + rho_j);
                            let pi = (-alpha * ci * mu + beta * mu * mu) / rho_bar;
                            acc[0] -= m_j * pi * g[0];
                            acc[1] -= m_j * pi * g[1];
                        }
                    }
                    if eps_as > 0.0 && j < p.len() {
                        let fij = (w / w_dx).powi(4);
                        let (ri, rj) = (artificial[i], artificial[j]);
                        acc[0] += m_j * fij * ((ri.xx + rj.xx) * g[0] + (ri.xy + rj.xy) * g[1]);
                        acc[1] += m_j * fij * ((ri.xy + rj.xy) * g[0] + (ri.yy + rj.yy) * g[1]);
                    }
                }
                let load = this.load[i];
                let carried = this.carried_force[i];
                f[0] += direct[0] + carried[0] - (load.xx * deficiency[0] + load.xy * deficiency[1]);
                f[1] += direct[1] + carried[1] - (load.xy * deficiency[0] + load.yy * deficiency[1]);
                let m_i = p.mass[i];
                (f, [f[0] / m_i + acc[0], f[1] / m_i + acc[1]])
            })
            .collect();
        let p = &mut self.model.particles;
        for (i, (f, a)) in results.into_iter().enumerate() {
            self.force[i] = f;
            p.acceleration[i] = a;
        }
        if self.remove_net_force {
            // no support: the small net force and moment of a release after failures would
            // drive a rigid motion that never settles; both are removed as rigid accelerations
            let solid: Vec<usize> = (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid).collect();
            let total_mass: f64 = solid.iter().map(|&i| p.mass[i]).sum();
            let mut centre = [0.0; 2];
            let mut net = [0.0; 2];
            for &i in &solid {
                for a in 0..2 {
                    centre[a] += p.mass[i] * p.position[i][a] / total_mass;
                    net[a] += self.force[i][a];
                }
            }
            let (mut moment, mut inertia) = (0.0, 0.0);
            for &i in &solid {
                let r = [p.position[i][0] - centre[0], p.position[i][1] - centre[1]];
                moment += r[0] * self.force[i][1] - r[1] * self.force[i][0];
                inertia += p.mass[i] * (r[0] * r[0] + r[1] * r[1]);
            }
            let spin = if inertia > 0.0 { moment / inertia } else { 0.0 };
            for &i in &solid {
                let r = [p.position[i][0] - centre[0], p.position[i][1] - centre[1]];
                let rigid = [net[0] / total_mass - spin * r[1], net[1] / total_mass + spin * r[0]];
                for a in 0..2 {
                    self.force[i][a] -= p.mass[i] * rigid[a];
                    p.acceleration[i][a] -= rigid[a];
                }
            }
        }
    }

    /// Hourglass control: the energy Π = (α/4) Σ_i Σ_j μ_ij V_i V_j W_ij |e_ij|² / r_ij²
    /// over solid particle pairs, with e_ij = u_j − u_i − ½(∇u_i + ∇u_j)(x_j − x_i) the part of
    /// the stage displacement u that the corrected gradients do not explain and μ_ij the
    /// harmonic mean shear modulus. Π vanishes for every linear field (the patch test is
    /// unchanged) and is positive for the odd–even modes that the collocated corrected
    /// gradient cannot see. Its exact gradient is returned per particle as the direct force
    /// α Σ_j μ_ij c_ij e_ij and the "hourglass stress" H_i = −α/(2 V_i) Σ_j μ_ij c_ij e_ij ⊗ r_ji,
    /// which acts through ∇u_i like the stress does through ∇v_i; so the stiffness stays symmetric.
    /// Empty when the control is off.
    fn hourglass_forces(&self) -> Vec<([f64; 2], [[f64; 2]; 2])> {
        let alpha = self.model.scene.solver.hourglass;
        if alpha <= 0.0 {
            return Vec::new();
        }
        let p = &self.model.particles;
        let n = p.len();
        let (points, stage, kp, grad) =
            (&self.points, &self.stage_points, &self.kernel_points, &self.displacement_gradient);
        (0..n)
            .into_par_iter()
            .map(|i| {
                if p.phase[i] != Phase::Solid {
                    return ([0.0; 2], [[0.0; 2]; 2]);
                }
                let ui = [points[i][0] - stage[i][0], points[i][1] - stage[i][1]];
                let vol_i = self.point_states[i].volume;
                let (mut direct, mut moment) = ([0.0; 2], [[0.0; 2]; 2]);
                let start = self.neighbours.offsets[i];
                for (k, &j) in self.neighbours.of(i).iter().enumerate() {
                    let j = j as usize;
                    let w = self.pair_kernel[start + k].1;
                    if j >= n || w == 0.0 || self.pair_crack[start + k] != 0 || p.phase[j] != Phase::Solid {
                        continue;
                    }
                    let r = [kp[j][0] - kp[i][0], kp[j][1] - kp[i][1]];
                    let (gi, gj) = (grad[i], grad[j]);
                    let mean = [
                        [0.5 * (gi[0][0] + gj[0][0]), 0.5 * (gi[0][1] + gj[0][1])],
                        [0.5 * (gi[1][0] + gj[1][0]), 0.5 * (gi[1][1] + gj[1][1])],
                    ];
                    let linear = apply(&mean, r);
                    let uj = [points[j][0] - stage[j][0], points[j][1] - stage[j][1]];
                    let e = [uj[0] - ui[0] - linear[0], uj[1] - ui[1] - linear[1]];
                    let (gm_i, gm_j) = (p.shear_modulus[i], p.shear_modulus[j]);
                    let mu = 2.0 * gm_i * gm_j / (gm_i + gm_j);
                    let c = mu * vol_i * self.point_states[j].volume * w / (r[0] * r[0] + r[1] * r[1]);
                    for a in 0..2 {
                        direct[a] += c * e[a];
                        for b in 0..2 {
                            moment[a][b] += c * e[a] * r[b];
                        }
                    }
                }
                let s = -alpha / (2.0 * vol_i);
                (
                    [alpha * direct[0], alpha * direct[1]],
                    [[s * moment[0][0], s * moment[0][1]], [s * moment[1][0], s * moment[1][1]]],
                )
            })
            .collect()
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
            self.model.scene.solver.cfl * self.model.smoothing_length / ((c + vmax) * amplification)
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
        self.refresh_points();
        self.compute_velocity_gradients();
        self.compute_forces();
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
        self.compute_velocity_gradients();
        self.update_stress(dt);
        self.refresh_points();
        self.previous_force.clone_from(&self.force);
        self.compute_forces();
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
                return Some((
                    i,
                    "non-finite stress, acceleration or position".to_string(),
                    "time step too large (lower solver.cfl) or a material near the incompressible limit".to_string(),
                ));
            }
            let u = p.displacement(i);
            if u[0].hypot(u[1]) > limit {
                return Some((
                    i,
                    format!("displacement {:.3e} m exceeds 10 % of the model size", u[0].hypot(u[1])),
                    "a load without support (check the boundary conditions) or an unstable time step".to_string(),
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
                likely_cause:
                    "energy growth: solver.cfl too large, or tensile instability (set solver.artificial_stress)".into(),
            });
        }
        Ok(())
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
        let old_phase = self.model.particles.phase.clone();
        let old_stress = self.model.particles.stress.clone();
        apply(&mut self.model);
        let p = &mut self.model.particles;
        let new_stress = p.stress.clone();
        for i in 0..p.len() {
            if old_phase[i] != p.phase[i] || p.phase[i] == Phase::Void {
                p.stress[i] = old_stress[i];
            }
        }
        self.refresh_points();
        self.rebuild_neighbours();
        self.compute_pair_kernel();
        self.stage_points.clone_from(&self.points);
        self.carried_force.iter_mut().for_each(|c| *c = [0.0; 2]);
        self.evaluate();
        let p = &mut self.model.particles;
        for i in 0..p.len() {
            self.carried_force[i] =
                if p.phase[i] == Phase::Solid { [-self.force[i][0], -self.force[i][1]] } else { [0.0; 2] };
        }
        p.stress = new_stress;
        self.refresh_points();
    }

    /// Begins a stage or load case at the current state: the stage displacement (the hourglass
    /// control's reference) restarts, forces are evaluated and the kinetic-energy bound of the
    /// blow-up check is set from the loads.
    pub fn start_stage(&mut self) {
        self.refresh_points();
        self.stage_points.clone_from(&self.points);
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

/// A Bᵀ for 2×2 matrices.
fn times_transpose(a: [[f64; 2]; 2], b: [[f64; 2]; 2]) -> [[f64; 2]; 2] {
    let mut c = [[0.0; 2]; 2];
    for (r, row) in c.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = a[r][0] * b[k][0] + a[r][1] * b[k][1];
        }
    }
    c
}

/// M a for a 2×2 matrix and a vector.
#[inline]
fn apply(m: &[[f64; 2]; 2], a: [f64; 2]) -> [f64; 2] {
    [m[0][0] * a[0] + m[0][1] * a[1], m[1][0] * a[0] + m[1][1] * a[1]]
}

/// Largest singular value of a 2×2 matrix.
fn spectral_norm(m: [[f64; 2]; 2]) -> f64 {
    let frob2 = m[0][0].powi(2) + m[0][1].powi(2) + m[1][0].powi(2) + m[1][1].powi(2);
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    (0.5 * (frob2 + (frob2 * frob2 - 4.0 * det * det).max(0.0).sqrt())).sqrt()
}

/// Gray–Monaghan–Swift artificial stress R = −ε σ'/ρ² on the tensile principal
/// components (Gray, Monaghan & Swift 2001, eq. 4.6), rotated back to x–y.
fn artificial_stress(s: &Stress, rho: f64, eps: f64) -> Stress {
    let theta = 0.5 * (2.0 * s.xy).atan2(s.xx - s.yy);
    let (c, sn) = (theta.cos(), theta.sin());
    let s1 = c * c * s.xx + 2.0 * c * sn * s.xy + sn * sn * s.yy;
    let s2 = sn * sn * s.xx - 2.0 * c * sn * s.xy + c * c * s.yy;
    let r1 = if s1 > 0.0 { -eps * s1 / (rho * rho) } else { 0.0 };
    let r2 = if s2 > 0.0 { -eps * s2 / (rho * rho) } else { 0.0 };
    Stress { xx: c * c * r1 + sn * sn * r2, yy: sn * sn * r1 + c * c * r2, xy: c * sn * (r1 - r2), zz: 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regularised_inverse_inverts_well_conditioned_matrices() {
        let m = [[2.0, 0.5], [0.3, 1.5]];
        let l = regularised_inverse(m);
        let id = [
            [m[0][0] * l[0][0] + m[0][1] * l[1][0], m[0][0] * l[0][1] + m[0][1] * l[1][1]],
            [m[1][0] * l[0][0] + m[1][1] * l[1][0], m[1][0] * l[0][1] + m[1][1] * l[1][1]],
        ];
        assert!((id[0][0] - 1.0).abs() < 1e-12 && id[0][1].abs() < 1e-12 && (id[1][1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn regularised_inverse_falls_back_when_singular() {
        let l = regularised_inverse([[1.0, 1.0], [1.0, 1.0]]);
        assert_eq!(l, [[1.0, 0.0], [0.0, 1.0]]);
    }

    #[test]
    fn artificial_stress_acts_on_tension_only() {
        let r = artificial_stress(&Stress::new(-1.0, -2.0, 0.0, 0.0), 1.0, 0.3);
        assert_eq!((r.xx, r.yy, r.xy), (0.0, 0.0, 0.0));
        let r = artificial_stress(&Stress::new(2.0, -1.0, 0.0, 0.0), 1.0, 0.5);
        assert!((r.xx + 1.0).abs() < 1e-12 && r.yy.abs() < 1e-12);
    }
}
