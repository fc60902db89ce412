//! The quasi-static hydraulic-fracturing protocol (paper §5.3 made quasi-static,
//! cases.md 'The Guzeng study'): after each stage has relaxed, failed particles
//! are removed (ξ = 0) and the model relaxed again until nothing more fails; in the
//! last stage the internal water pressure is raised in increments Δp, each relaxed
//! the same way, until a connected set of failed lining particles links the lining's
//! inner and outer boundary, `max_failed` particles have failed, or p_max is reached.

use std::collections::BTreeMap;

use serde::Serialize;

use super::observer::{Observer, StageSummary};
use super::relaxation::{Relaxation, Relaxer};
use super::water::wet_fissures;
use crate::config::CaseSpec;
use crate::geometry::LiningZone;
use crate::sph::failure::failure_mode;
use crate::sph::particles::{FailureMode, Group, Phase};
use crate::sph::stress::Stress;
use crate::sph::{Simulation, SolverError};

/// One failed particle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureRecord {
    /// Particle index.
    pub particle: usize,
    /// Reference position (m).
    pub position: [f64; 2],
    /// "tensile", "shear" or "detached".
    pub mode: &'static str,
    /// Stage in which it failed.
    pub stage: String,
    /// Internal water pressure when it failed (Pa; 0 before pressurization).
    pub pressure: f64,
    /// Lining zone of cases.md (lined tunnel only).
    pub zone: Option<LiningZone>,
}

/// Failed-particle counts of one zone.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ModeCounts {
    /// Tension cut-off.
    pub tensile: usize,
    /// Mohr–Coulomb.
    pub shear: usize,
    /// Cut off from the body by failed neighbours.
    pub detached: usize,
}

/// What a fracturing run found.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FractureResult {
    /// Pressure increment Δp (Pa): the resolution of both critical pressures.
    pub pressure_step: f64,
    /// First pressure at which a particle failed during pressurization (Pa); the true
    /// value lies in (p − Δp, p] unless it is the first pressure tried (see
    /// `initiation_at_first_increment`).
    pub initiation_pressure: Option<f64>,
    /// The first failure came at the first increment, so it may lie below p_start.
    pub initiation_at_first_increment: bool,
    /// Where and how the first particle failed during pressurization.
    pub first_failure: Option<FailureRecord>,
    /// First pressure at which failed lining particles linked the inner and outer boundary (Pa).
    pub failure_pressure: Option<f64>,
    /// Stage in which the lining failed through before any water pressure, if it did.
    pub failed_through_before_pressurization: Option<String>,
    /// Particles that failed before pressurization.
    pub failed_before_pressurization: usize,
    /// Every failure in order.
    pub failures: Vec<FailureRecord>,
    /// Counts per lining zone ("all" for cases without zones) and mode.
    pub counts: BTreeMap<String, ModeCounts>,
    /// (pressure, failed particles so far) after each increment.
    pub curve: Vec<(f64, usize)>,
    /// Why the pressurization stopped.
    pub stopped_by: String,
}

/// Inner / outer boundary flags of the particles that can fail: a face neighbour is
/// water (inner) or a solid that cannot fail (outer, the rock).
struct Lining {
    inner: Vec<bool>,
    outer: Vec<bool>,
}

/// Lattice neighbours of particle i: the 8 around it (`diagonal`) or the 4 sharing a face.
fn lattice_neighbours(sim: &Simulation, i: usize, diagonal: bool) -> impl Iterator<Item = usize> + '_ {
    let nx = sim.model.lattice.nx as i64;
    let ny = sim.model.lattice.ny as i64;
    let (ci, cj) = ((i as i64) % nx, (i as i64) / nx);
    (-1..=1).flat_map(move |dj| (-1..=1).map(move |di| (di, dj))).filter_map(move |(di, dj)| {
        let (a, b) = (ci + di, cj + dj);
        let wanted = (di, dj) != (0, 0) && (diagonal || di == 0 || dj == 0);
        (wanted && (0..nx).contains(&a) && (0..ny).contains(&b)).then_some((b * nx + a) as usize)
    })
}

fn lining(sim: &Simulation) -> Lining {
    let p = &sim.model.particles;
    let n = p.len();
    let (mut inner, mut outer) = (vec![false; n], vec![false; n]);
    for i in (0..n).filter(|&i| p.strength[i].is_some() && p.phase[i] == Phase::Solid) {
        for j in lattice_neighbours(sim, i, false) {
            inner[i] |= p.group[j] == Group::Water;
            outer[i] |= p.phase[j] == Phase::Solid && p.strength[j].is_none();
        }
    }
    Lining { inner, outer }
}

/// Whether failed particles, connected through their 8 lattice neighbours (neighbour
/// distance ≤ √2 dx), link an inner and an outer boundary particle.
fn failed_through(sim: &Simulation, lining: &Lining) -> bool {
    let p = &sim.model.particles;
    let mut seen = vec![false; p.len()];
    for start in (0..p.len()).filter(|&i| lining.inner[i] && p.failure[i] != FailureMode::None) {
        if seen[start] {
            continue;
        }
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            if lining.outer[i] {
                return true;
            }
            for j in lattice_neighbours(sim, i, true) {
                if !seen[j] && p.failure[j] != FailureMode::None {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
    }
    false
}

fn springline(sim: &Simulation) -> Option<[f64; 2]> {
    match sim.model.scene.case {
        Some(CaseSpec::LinedTunnel { span, height, .. }) => Some([0.0, 0.5 * height - 0.5 * span]),
        _ => None,
    }
}

/// Sets the water pressure of every water particle and crack.
fn set_water_pressure(sim: &mut Simulation, pressure: f64) {
    let p = &mut sim.model.particles;
    for i in 0..p.len() {
        if p.group[i] == Group::Water {
            p.stress[i] = Stress::pressure(pressure);
        }
    }
    for c in &mut sim.model.cracks {
        c.pressure = pressure;
    }
}

/// The fracturing state carried through a run (the protocol of the module docs).
pub struct Fracturing {
    /// The result so far.
    pub result: FractureResult,
    pressure: f64,
    increment: u32,
}

impl Fracturing {
    /// Starts with nothing failed.
    pub fn new(sim: &Simulation) -> Fracturing {
        let step = sim.model.scene.fracture.as_ref().map_or(0.0, |f| f.pressure_step);
        Fracturing { result: FractureResult { pressure_step: step, ..Default::default() }, pressure: 0.0, increment: 0 }
    }

    /// Sets the water pressure the records carry (paper-steps runs).
    pub fn set_pressure(&mut self, pressure: f64) {
        self.pressure = pressure;
    }

    /// After one step of a paper-steps run: the failures at the current state, and
    /// whether the lining has failed through (recorded once, with the water pressure).
    pub fn fail_and_record(&mut self, sim: &mut Simulation, stage: &str) {
        if self.fail(sim, stage) > 0
            && self.result.failure_pressure.is_none()
            && self.result.failed_through_before_pressurization.is_none()
            && failed_through(sim, &lining(sim))
        {
            if self.pressure > 0.0 {
                self.result.failure_pressure = Some(self.pressure);
            } else {
                self.result.failed_through_before_pressurization = Some(stage.to_string());
            }
        }
    }

    /// The result of a paper-steps run (no pressure search: initiation and failure are at
    /// the one water pressure applied).
    pub fn finish_paper_steps(mut self) -> FractureResult {
        self.result.pressure_step = 0.0;
        self.result.stopped_by = "paper step schedule completed".into();
        self.result
    }

    /// Marks the particles that fail at the current state, lets water into the fissures
    /// it reaches, and returns how many failed.
    fn fail(&mut self, sim: &mut Simulation, stage: &str) -> usize {
        let zone_centre = springline(sim);
        let p = &sim.model.particles;
        let mut failed: Vec<(usize, FailureMode)> = (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .filter_map(|i| {
                let mode = failure_mode(&p.stress[i], p.strength[i].as_ref()?);
                (mode != FailureMode::None).then_some((i, mode))
            })
            .collect();
        if failed.is_empty() {
            return 0;
        }
        // particles that can fail and are left with at most two intact solid neighbours
        // would be loose debris (a near-mechanism the relaxation cannot settle): they go too
        let mut gone = vec![false; p.len()];
        failed.iter().for_each(|&(i, _)| gone[i] = true);
        loop {
            let loose: Vec<usize> = (0..p.len())
                .filter(|&i| p.phase[i] == Phase::Solid && !gone[i] && p.strength[i].is_some())
                .filter(|&i| {
                    let intact =
                        lattice_neighbours(sim, i, true).filter(|&j| p.phase[j] == Phase::Solid && !gone[j]).count();
                    intact <= 2 && lattice_neighbours(sim, i, true).any(|j| gone[j])
                })
                .collect();
            if loose.is_empty() {
                break;
            }
            for i in loose {
                gone[i] = true;
                failed.push((i, FailureMode::Detached));
            }
        }
        for &(i, mode) in &failed {
            let record = FailureRecord {
                particle: i,
                position: p.reference[i],
                mode: match mode {
                    FailureMode::Tensile => "tensile",
                    FailureMode::Shear => "shear",
                    _ => "detached",
                },
                stage: stage.to_string(),
                pressure: self.pressure,
                zone: zone_centre.map(|c| LiningZone::of_point(p.reference[i], c)),
            };
            let counts = self.result.counts.entry(record.zone.map_or("all", |z| z.name()).to_string()).or_default();
            match mode {
                FailureMode::Tensile => counts.tensile += 1,
                FailureMode::Shear => counts.shear += 1,
                _ => counts.detached += 1,
            }
            if self.pressure > 0.0 && self.result.first_failure.is_none() {
                self.result.first_failure = Some(record.clone());
                self.result.initiation_pressure = Some(self.pressure);
                self.result.initiation_at_first_increment = self.increment == 1;
            }
            if self.pressure == 0.0 {
                self.result.failed_before_pressurization += 1;
            }
            self.result.failures.push(record);
        }
        let pressure = self.pressure;
        let d_t = sim.model.scene.fracture.as_ref().map_or(0.0, |f| f.search_radius(sim.model.lattice.dx));
        sim.change_topology(|model| {
            let p = &mut model.particles;
            for &(i, mode) in &failed {
                p.failure[i] = mode;
                p.group[i] = Group::Fissure;
                p.make_void(i, Stress::ZERO);
            }
            // water follows connected cracks at once (flow is fast against the loading)
            if pressure > 0.0 {
                let cracks: Vec<_> = model.cracks.iter().map(|c| (c.a, c.b)).collect();
                loop {
                    let wet = wet_fissures(&p.reference, &p.group, &cracks, d_t);
                    if wet.is_empty() {
                        break;
                    }
                    for i in wet {
                        p.group[i] = Group::Water;
                        p.stress[i] = Stress::pressure(pressure);
                    }
                }
            }
        });
        failed.len()
    }

    /// Relaxation rounds at the current load until nothing more fails; true when the
    /// lining has failed through.
    pub fn settle(
        &mut self,
        sim: &mut Simulation,
        relaxer: &mut Relaxer,
        stage_index: usize,
        stage: &str,
        observer: &mut dyn Observer,
        summaries: &mut Vec<StageSummary>,
    ) -> Result<bool, SolverError> {
        let spec = sim.model.scene.fracture.clone().unwrap_or_default();
        let lining = lining(sim);
        for round in 1..=spec.max_rounds {
            if self.fail(sim, stage) == 0 {
                return Ok(false);
            }
            if failed_through(sim, &lining) {
                return Ok(true);
            }
            if spec.max_failed > 0 && self.result.failures.len() >= spec.max_failed {
                return Ok(false);
            }
            let summary = relaxer.relax(
                sim,
                stage_index,
                &format!("{stage} round {round}"),
                Relaxation::AfterFailure,
                observer,
            )?;
            summaries.push(summary);
        }
        Ok(false)
    }

    /// The pressure increments of the last stage (whose actions are applied): p = p_start + k Δp,
    /// k = 1, 2, …, each relaxed and settled.
    pub fn pressurize(
        &mut self,
        sim: &mut Simulation,
        relaxer: &mut Relaxer,
        stage_index: usize,
        observer: &mut dyn Observer,
        summaries: &mut Vec<StageSummary>,
    ) -> Result<(), SolverError> {
        let spec = sim.model.scene.fracture.clone().unwrap_or_default();
        let name = sim.model.stages[stage_index].name.clone();
        let mut k = 1u32;
        loop {
            self.pressure = spec.pressure_start + spec.pressure_step * k as f64;
            self.increment = k;
            if self.pressure > spec.pressure_max * (1.0 + 1e-9) {
                self.result.stopped_by = format!("p_max = {:.3} MPa reached", spec.pressure_max / 1e6);
                return Ok(());
            }
            set_water_pressure(sim, self.pressure);
            let label = format!("{name} p = {:.3} MPa", self.pressure / 1e6);
            summaries.push(relaxer.relax(sim, stage_index, &label, Relaxation::LoadCase, observer)?);
            let through = self.settle(sim, relaxer, stage_index, &label, observer, summaries)?;
            self.result.curve.push((self.pressure, self.result.failures.len()));
            if through {
                self.result.failure_pressure = Some(self.pressure);
                self.result.stopped_by = "the lining failed through".into();
                return Ok(());
            }
            if spec.max_failed > 0 && self.result.failures.len() >= spec.max_failed {
                self.result.stopped_by = format!("fracture.max_failed = {} particles failed", spec.max_failed);
                return Ok(());
            }
            k += 1;
        }
    }

    /// Records that the lining failed through in a stage before pressurization.
    pub fn failed_through_in(&mut self, stage: &str) {
        self.result.failed_through_before_pressurization = Some(stage.to_string());
        self.result.stopped_by = format!("the lining failed through in stage {stage} before any water pressure");
    }
}
