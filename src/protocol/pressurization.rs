//! The quasi-static hydraulic-fracturing protocol (paper §5.3 made quasi-static,
//! cases.md 'The Guzeng study'): after each stage has relaxed, failed particles
//! are removed (ξ = 0) and the model relaxed again until nothing more fails; in the
//! last stage the internal water pressure is raised in increments Δp, each relaxed
//! the same way, until a connected set of failed lining particles links the lining's
//! inner and outer boundary, `max_failed` particles have failed, or p_max is reached.

use std::collections::BTreeMap;

use rayon::prelude::*;
use serde::Serialize;

use super::energy;
use super::observer::{Observer, StageSummary};
use super::relaxation::{Relaxation, Relaxer};
use super::water::wet_fissures;
use crate::config::{CaseSpec, Layout};
use crate::config::{CrackGrowth, PressureProtocol};
use crate::geometry::LiningZone;
use crate::sph::failure::{crack_normal, failure_index, failure_mode};
use crate::sph::particles::{FailureMode, Group, Phase, Strength};
use crate::sph::stress::Stress;
use crate::sph::{Model, Simulation, SolverError};

/// One failed particle.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FailureRecord {
    /// Particle index.
    pub particle: usize,
    /// Reference position (m).
    pub position: [f64; 2],
    /// "tensile", "shear" or "detached".
    pub mode: &'static str,
    /// What governed it: "strength", "energy" or "debris" ([`Criterion`]).
    pub criterion: &'static str,
    /// Energy release rate G of the failure (J/m²) where it was measured (a crack front with
    /// `fracture.growth = "energy"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub release_rate: Option<f64>,
    /// Stage in which it failed.
    pub stage: String,
    /// Internal water pressure when it failed (Pa; 0 before pressurization).
    pub pressure: f64,
    /// Lining zone of cases.md (lined tunnel only).
    pub zone: Option<LiningZone>,
}

/// The end of a run whose failures left a structure that cannot carry its load
/// ([`SolverError::LostEquilibrium`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LostEquilibrium {
    /// The stage (the round's label).
    pub stage: String,
    /// Internal water pressure (Pa; 0 before pressurization).
    pub pressure: f64,
    /// Particles failed by then.
    pub failed: usize,
    /// The solver's account (the increment, the particle, the residual).
    pub reason: String,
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
    /// "events" or "increments" (`fracture.protocol`).
    pub protocol: &'static str,
    /// "strength" or "energy" (`fracture.growth`).
    pub growth: &'static str,
    /// Pressure increment Δp (Pa): the resolution of both critical pressures; 0 for the event
    /// protocol, whose pressures are exact.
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
    /// Where the failed lining lost its equilibrium (a collapse), if it did: the run ends there.
    pub lost_equilibrium: Option<LostEquilibrium>,
    /// Every failure in order.
    pub failures: Vec<FailureRecord>,
    /// Counts per lining zone ("all" for cases without zones) and mode.
    pub counts: BTreeMap<String, ModeCounts>,
    /// (pressure, failed particles so far) after each increment.
    pub curve: Vec<(f64, usize)>,
    /// Why the pressurization stopped.
    pub stopped_by: String,
    /// Trial failures at crack fronts solved on patches (`fracture.growth = "energy"`):
    /// with their LUs factorised, and with the LUs kept from the candidate's trial before
    /// (refined on the new stiffness, [`energy::KeptPatches`]).
    pub patch_trials: energy::PatchTrials,
}

/// Relative tolerance within which failures count as simultaneous (event pressures, failure
/// indices): symmetric models fail their mirror-image particles together.
pub const TIE_TOLERANCE: f64 = 1e-6;
/// Times a relaxation round after failures may detach loose particles and start again
/// ([`SolverError::Loose`]) before the last try's outcome stands.
pub const MAX_DETACHMENTS: usize = 10;

/// The smallest q in (from, to] at which `reached(q)` holds: the first of 64 equal steps at
/// which it does, refined by bisection to 1e-12 of q (a crossing that appears and disappears
/// again within one step is not seen); None when it holds nowhere up to `to`.
pub fn first_crossing(from: f64, to: f64, reached: impl Fn(f64) -> bool) -> Option<f64> {
    const STEPS: usize = 64;
    let (mut lo, mut hi) = (from, None);
    for k in 1..=STEPS {
        let q = from + (to - from) * k as f64 / STEPS as f64;
        if reached(q) {
            hi = Some(q);
            break;
        }
        lo = q;
    }
    let mut hi = hi?;
    while hi - lo > 1e-12 * hi.abs().max(1.0) {
        let mid = 0.5 * (lo + hi);
        if reached(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// The smallest pressure q in (p, p_max] at which the stress σ(q) = σ(p) + (q − p) s meets the
/// criterion of `strength` ([`first_crossing`]), with the failure mode there; None when none
/// up to p_max.
pub fn first_failure_pressure(
    at_p: &Stress,
    rate: &Stress,
    p: f64,
    p_max: f64,
    strength: &Strength,
) -> Option<(f64, FailureMode)> {
    let stress = |q: f64| at_p.add(rate.scale(q - p));
    let q = first_crossing(p, p_max, |q| failure_index(&stress(q), strength) >= 1.0)?;
    let mode = match failure_mode(&stress(q), strength) {
        FailureMode::None => FailureMode::Tensile,
        m => m,
    };
    Some((q, mode))
}

/// The next events with `fracture.growth = "energy"`: the strength events `by_strength` (from
/// the equilibrium states `at_p` at pressure p and `probe` at `probe_pressure`) stand away from
/// crack fronts; a front particle fails at the first pressure at or after its strength event
/// at which its release rate reaches G_F ([`energy::release_rate`]). Front particles are
/// measured in the order of their strength events and only while that event is below the
/// earliest event found, which no later one can precede.
fn energy_events(
    at_p: &Simulation,
    probe: &Simulation,
    p: f64,
    probe_pressure: f64,
    p_max: f64,
    by_strength: Vec<(Failing, f64)>,
    kept: &mut energy::KeptPatches,
) -> Result<Vec<Event>, SolverError> {
    let front = energy::front(at_p);
    let (mut candidates, away): (Vec<_>, Vec<_>) = by_strength.into_iter().partition(|e| front[e.0.particle]);
    candidates.sort_by(|a, b| a.1.total_cmp(&b.1));
    let mut events: Vec<Event> = away.into_iter().map(|(failing, q)| (failing, q, None)).collect();
    let mut earliest = events.iter().map(|e| e.1).fold(f64::INFINITY, f64::min);
    let mut bases = None;
    kept.next_call(at_p);
    // the trials run a few at a time, one per thread; their results are taken in order as if
    // one by one, so a trial past the stop changes nothing
    for chunk in candidates.chunks(rayon::current_num_threads().max(1)) {
        if chunk[0].1 > earliest * (1.0 + TIE_TOLERANCE) {
            break;
        }
        let (at_base, probe_base) =
            bases.get_or_insert_with(|| rayon::join(|| energy::trial_base(at_p), || energy::trial_base(probe)));
        let rates: Vec<_> = chunk
            .par_iter()
            .map(|(failing, _)| {
                let c = failing.particle;
                energy::release_rate(at_base, probe_base, p, probe_pressure, c, kept.get(c))
            })
            .collect();
        for (&(failing, strength_event), rate) in chunk.iter().zip(rates) {
            if strength_event > earliest * (1.0 + TIE_TOLERANCE) {
                return Ok(events);
            }
            let (rate, factors) = rate?;
            kept.keep(failing.particle, factors);
            let g_f = energy::fracture_energy(at_p, failing.particle);
            let q = if rate.at(strength_event) >= g_f {
                Some((strength_event, Criterion::Strength))
            } else {
                first_crossing(strength_event, p_max, |q| rate.at(q) >= g_f).map(|q| (q, Criterion::Energy))
            };
            if let Some((q, criterion)) = q {
                earliest = earliest.min(q);
                let failing = Failing { criterion, release_rate: Some(rate.at(q)), ..failing };
                events.push((failing, q, Some(rate.displacement_at(q))));
            }
        }
    }
    Ok(events)
}

/// Inner / outer boundary flags of the particles that can fail: a face neighbour is
/// water (inner) or a solid that cannot fail (outer, the rock).
struct Lining {
    inner: Vec<bool>,
    outer: Vec<bool>,
}

/// Adjacent particles of particle i: on the lattice the 8 around it (`diagonal`) or the 4
/// sharing a face; on fitted layers the particles within 1.2 (face) or 1.6 (diagonal) times
/// the larger of the two particles' spacings √V (a layer's neighbours along and across it).
pub(super) fn adjacent(sim: &Simulation, i: usize, diagonal: bool) -> Vec<usize> {
    if sim.model.scene.domain.layout == Layout::Fitted {
        let p = &sim.model.particles;
        let reach = if diagonal { 1.6 } else { 1.2 };
        return sim
            .neighbours_of(i)
            .iter()
            .map(|&j| j as usize)
            .filter(|&j| {
                j < p.len() && {
                    let (a, b) = (p.reference[i], p.reference[j]);
                    (a[0] - b[0]).hypot(a[1] - b[1]) < reach * p.volume[i].max(p.volume[j]).sqrt()
                }
            })
            .collect();
    }
    let nx = sim.model.lattice.nx as i64;
    let ny = sim.model.lattice.ny as i64;
    let (ci, cj) = ((i as i64) % nx, (i as i64) / nx);
    (-1..=1)
        .flat_map(move |dj| (-1..=1).map(move |di| (di, dj)))
        .filter_map(move |(di, dj)| {
            let (a, b) = (ci + di, cj + dj);
            let wanted = (di, dj) != (0, 0) && (diagonal || di == 0 || dj == 0);
            (wanted && (0..nx).contains(&a) && (0..ny).contains(&b)).then_some((b * nx + a) as usize)
        })
        .collect()
}

fn lining(sim: &Simulation) -> Lining {
    let p = &sim.model.particles;
    let n = p.len();
    let (mut inner, mut outer) = (vec![false; n], vec![false; n]);
    for i in (0..n).filter(|&i| p.strength[i].is_some() && p.phase[i] == Phase::Solid) {
        for j in adjacent(sim, i, false) {
            inner[i] |= p.group[j] == Group::Water;
            outer[i] |= p.phase[j] == Phase::Solid && p.strength[j].is_none();
        }
    }
    Lining { inner, outer }
}

/// Whether failed particles, connected through their diagonal adjacency ([`adjacent`]: the 8
/// lattice neighbours, neighbour distance ≤ √2 dx), link an inner and an outer boundary
/// particle.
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
            for j in adjacent(sim, i, true) {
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

/// The scene's `fracture.growth` (strength where it has no `[fracture]`).
fn growth(sim: &Simulation) -> CrackGrowth {
    sim.model.scene.fracture.as_ref().map_or(CrackGrowth::Strength, |f| f.growth)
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

/// What governed a failure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Criterion {
    /// The strength criterion (paper eqs. 12–13): initiation, and growth with
    /// `fracture.growth = "strength"` or where the release already exceeded G_F.
    Strength,
    /// The fracture energy: the particle met its strength earlier, the release reached G_F
    /// at this pressure (`crate::protocol::energy`).
    Energy,
    /// Loose debris cut off by the failures beside it.
    Debris,
}

impl Criterion {
    /// The name in `summary.json`.
    pub fn name(self) -> &'static str {
        match self {
            Criterion::Strength => "strength",
            Criterion::Energy => "energy",
            Criterion::Debris => "debris",
        }
    }
}

/// A particle about to fail.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Failing {
    /// Particle index.
    pub particle: usize,
    /// Failure mode.
    pub mode: FailureMode,
    /// What governed it.
    pub criterion: Criterion,
    /// Energy release rate G of its failure (J/m²) where it was measured (a crack front).
    pub release_rate: Option<f64>,
}

/// A failure, the pressure of its event or its criticality, and where its trial measured it
/// (a crack front, [`energy`]) the displacement of its release.
pub type Event = (Failing, f64, Option<energy::Prediction>);

impl Failing {
    /// A failure by the strength criterion.
    pub fn by_strength(particle: usize, mode: FailureMode) -> Failing {
        Failing { particle, mode, criterion: Criterion::Strength, release_rate: None }
    }
}

/// The failures `failed` with the loose debris they leave: particles that can fail and are
/// left with at most two intact solid neighbours would be a near-mechanism the relaxation
/// cannot settle, so they go too (detached).
pub(super) fn with_debris(sim: &Simulation, mut failed: Vec<Failing>) -> Vec<Failing> {
    let p = &sim.model.particles;
    let mut gone = vec![false; p.len()];
    failed.iter().for_each(|f| gone[f.particle] = true);
    // a particle can be left loose only beside one gone in the last round (adjacency is
    // symmetric); the others' counts did not change
    let mut last: Vec<usize> = failed.iter().map(|f| f.particle).collect();
    loop {
        let mut beside: Vec<usize> = last.iter().flat_map(|&j| adjacent(sim, j, true)).collect();
        beside.sort_unstable();
        beside.dedup();
        let loose: Vec<usize> = beside
            .into_iter()
            .filter(|&i| p.phase[i] == Phase::Solid && !gone[i] && p.strength[i].is_some())
            .filter(|&i| {
                let around = adjacent(sim, i, true);
                let intact = around.iter().filter(|&&j| p.phase[j] == Phase::Solid && !gone[j]).count();
                intact <= 2 && around.iter().any(|&j| gone[j])
            })
            .collect();
        if loose.is_empty() {
            return failed;
        }
        for &i in &loose {
            gone[i] = true;
            failed.push(Failing {
                particle: i,
                mode: FailureMode::Detached,
                criterion: Criterion::Debris,
                release_rate: None,
            });
        }
        last = loose;
    }
}

/// Applies failures as a topology change: the particles become void fissures releasing the
/// stress they carried, and at a water pressure above zero water follows connected cracks at
/// once (flow is fast against the loading).
pub(super) fn apply_failures(sim: &mut Simulation, failed: &[Failing], pressure: f64) {
    let d_t = search_radius(sim);
    sim.change_topology(|model| fail(model, failed, pressure, d_t));
}

/// [`apply_failures`] on a rebased state (a trial failure, `crate::protocol::energy`), the
/// forces evaluated, at the cost of the failures' neighbourhood
/// ([`Simulation::change_topology_near`]); returns the particles recomputed.
pub(super) fn apply_failures_near(sim: &mut Simulation, failed: &[Failing], pressure: f64) -> Vec<bool> {
    let d_t = search_radius(sim);
    sim.change_topology_near(|model| fail(model, failed, pressure, d_t))
}

/// The water's search radius d_t of a fracturing run (m).
fn search_radius(sim: &Simulation) -> f64 {
    sim.model.scene.fracture.as_ref().map_or(0.0, |f| f.search_radius(sim.model.lattice.dx))
}

/// The change of the model that failures make (see [`apply_failures`]).
fn fail(model: &mut Model, failed: &[Failing], pressure: f64, d_t: f64) {
    let p = &mut model.particles;
    for f in failed {
        if f.criterion != Criterion::Debris {
            p.crack_normal[f.particle] = crack_normal(&p.stress[f.particle]);
        }
        p.failure[f.particle] = f.mode;
        p.group[f.particle] = Group::Fissure;
        p.make_void(f.particle, Stress::ZERO);
    }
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
}

/// The fracturing state carried through a run (the protocol of the module docs).
pub struct Fracturing {
    /// The result so far.
    pub result: FractureResult,
    pressure: f64,
    increment: u32,
    /// The displacement of the last failures' releases that their trials measured, from which
    /// the relaxation after them starts ([`Relaxer::predict`]).
    prediction: Option<Vec<[f64; 2]>>,
    /// The patch LUs of the last trials, for the next trials of the same candidates.
    kept_patches: energy::KeptPatches,
}

impl Fracturing {
    /// Starts with nothing failed.
    pub fn new(sim: &Simulation) -> Fracturing {
        let step = sim.model.scene.fracture.as_ref().map_or(0.0, |f| f.pressure_step);
        let result = FractureResult {
            protocol: "increments",
            growth: growth(sim).name(),
            pressure_step: step,
            ..Default::default()
        };
        Fracturing { result, pressure: 0.0, increment: 0, prediction: None, kept_patches: Default::default() }
    }

    /// The result's count of the patch trials so far.
    fn count_patch_trials(&mut self) {
        self.result.patch_trials = self.kept_patches.trials;
    }

    /// Sets the water pressure the records carry (paper-steps runs).
    pub fn set_pressure(&mut self, pressure: f64) {
        self.pressure = pressure;
    }

    /// After one step of a paper-steps run: the failures at the current state, and
    /// whether the lining has failed through (recorded once, with the water pressure).
    pub fn fail_and_record(&mut self, sim: &mut Simulation, stage: &str) -> Result<(), SolverError> {
        if self.fail(sim, stage, false)? > 0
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
        Ok(())
    }

    /// The result of a paper-steps run (no pressure search: initiation and failure are at
    /// the one water pressure applied).
    pub fn finish_paper_steps(mut self) -> FractureResult {
        self.result.pressure_step = 0.0;
        self.result.stopped_by = "paper step schedule completed".into();
        self.result
    }

    /// Marks the particles that fail at the current state — all of them, or with
    /// `most_critical` only the most critical one and its ties — lets water into the fissures
    /// it reaches, and returns how many failed. With `fracture.growth = "energy"` a particle at
    /// a crack front fails only where its release reaches G_F as well ([`energy::coupled`]); its
    /// criticality is then G/G_F, elsewhere the failure index.
    fn fail(&mut self, sim: &mut Simulation, stage: &str, most_critical: bool) -> Result<usize, SolverError> {
        let p = &sim.model.particles;
        let violators: Vec<(usize, FailureMode, f64)> = (0..p.len())
            .filter(|&i| p.phase[i] == Phase::Solid)
            .filter_map(|i| {
                let strength = p.strength[i].as_ref()?;
                let mode = failure_mode(&p.stress[i], strength);
                (mode != FailureMode::None).then(|| (i, mode, failure_index(&p.stress[i], strength)))
            })
            .collect();
        let mut failing = if growth(sim) == CrackGrowth::Energy && !violators.is_empty() {
            let events = energy::coupled(sim, self.pressure, violators, &mut self.kept_patches)?;
            self.count_patch_trials();
            events
        } else {
            violators.into_iter().map(|(i, mode, index)| (Failing::by_strength(i, mode), index, None)).collect()
        };
        if most_critical {
            let top = failing.iter().map(|f| f.1).fold(f64::NEG_INFINITY, f64::max);
            failing.retain(|f| f.1 >= top * (1.0 - TIE_TOLERANCE));
        }
        Ok(self.fail_events(sim, stage, failing))
    }

    /// [`Fracturing::fail_these`] of the failures of `events`; the sum of the displacements
    /// their trials measured predicts the relaxation after them (where none was measured,
    /// it starts from the state as it is).
    fn fail_events(&mut self, sim: &mut Simulation, stage: &str, events: Vec<Event>) -> usize {
        let mut predicted: Option<Vec<[f64; 2]>> = None;
        for (i, du) in events.iter().filter_map(|e| e.2.as_ref()).flatten() {
            let sum = predicted.get_or_insert_with(|| vec![[0.0; 2]; sim.model.particles.len()]);
            sum[*i] = [sum[*i][0] + du[0], sum[*i][1] + du[1]];
        }
        let failed = self.fail_these(sim, stage, events.into_iter().map(|e| e.0).collect());
        self.prediction = predicted;
        failed
    }

    /// Fails the particles `failed` and the loose debris they leave, records them, lets water
    /// into the fissures it reaches; returns how many failed.
    fn fail_these(&mut self, sim: &mut Simulation, stage: &str, failed: Vec<Failing>) -> usize {
        self.prediction = None;
        if failed.is_empty() {
            return 0;
        }
        let zone_centre = springline(sim);
        let failed = with_debris(sim, failed);
        let p = &sim.model.particles;
        for f in &failed {
            let record = FailureRecord {
                particle: f.particle,
                position: p.reference[f.particle],
                mode: match f.mode {
                    FailureMode::Tensile => "tensile",
                    FailureMode::Shear => "shear",
                    _ => "detached",
                },
                criterion: f.criterion.name(),
                release_rate: f.release_rate,
                stage: stage.to_string(),
                pressure: self.pressure,
                zone: zone_centre.map(|c| LiningZone::of_point(p.reference[f.particle], c)),
            };
            let counts = self.result.counts.entry(record.zone.map_or("all", |z| z.name()).to_string()).or_default();
            match f.mode {
                FailureMode::Tensile => counts.tensile += 1,
                FailureMode::Shear => counts.shear += 1,
                _ => counts.detached += 1,
            }
            if self.pressure > 0.0 && self.result.first_failure.is_none() {
                self.result.first_failure = Some(record.clone());
                self.result.initiation_pressure = Some(self.pressure);
                self.result.initiation_at_first_increment = self.increment == 1 && self.result.pressure_step > 0.0;
            }
            if self.pressure == 0.0 {
                self.result.failed_before_pressurization += 1;
            }
            self.result.failures.push(record);
        }
        apply_failures(sim, &failed, self.pressure);
        failed.len()
    }

    /// Relaxation rounds at the current load until nothing more fails (every violator per
    /// round, or with the event protocol the most critical one); true when the lining has
    /// failed through.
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
        let most_critical = spec.protocol == PressureProtocol::Events;
        let lining = lining(sim);
        for round in 1..=spec.max_rounds {
            // loose debris detached in the last round's relaxation may have closed the crack
            if failed_through(sim, &lining) {
                return Ok(true);
            }
            if self.fail(sim, stage, most_critical)? == 0 {
                return Ok(false);
            }
            if failed_through(sim, &lining) {
                return Ok(true);
            }
            if spec.max_failed > 0 && self.result.failures.len() >= spec.max_failed {
                return Ok(false);
            }
            let summary = self.relax_after_failures(sim, relaxer, stage_index, stage, round, observer)?;
            summaries.push(summary);
        }
        Ok(false)
    }

    /// Relaxation round `round` after failures at stage `stage`. Particles that the direct
    /// solve finds held by almost nothing ([`SolverError::Loose`]) are detached as debris and
    /// the round is solved again, at most [`MAX_DETACHMENTS`] times.
    fn relax_after_failures(
        &mut self,
        sim: &mut Simulation,
        relaxer: &mut Relaxer,
        stage_index: usize,
        stage: &str,
        round: usize,
        observer: &mut dyn Observer,
    ) -> Result<StageSummary, SolverError> {
        let name = format!("{stage} round {round}");
        if let Some(du) = self.prediction.take() {
            relaxer.predict(du);
        }
        for _ in 0..MAX_DETACHMENTS {
            match relaxer.relax(sim, stage_index, &name, Relaxation::AfterFailure, observer) {
                Err(SolverError::Loose { particles, .. }) => {
                    let loose = particles
                        .into_iter()
                        .map(|particle| Failing {
                            particle,
                            mode: FailureMode::Detached,
                            criterion: Criterion::Debris,
                            release_rate: None,
                        })
                        .collect();
                    self.fail_these(sim, stage, loose);
                }
                other => return other,
            }
        }
        relaxer.relax(sim, stage_index, &name, Relaxation::AfterFailure, observer)
    }

    /// The pressurization of the last stage (whose actions are applied), by events or by
    /// increments as `fracture.protocol` says.
    pub fn pressurize(
        &mut self,
        sim: &mut Simulation,
        relaxer: &mut Relaxer,
        stage_index: usize,
        observer: &mut dyn Observer,
        summaries: &mut Vec<StageSummary>,
    ) -> Result<(), SolverError> {
        match sim.model.scene.fracture.as_ref().map(|f| f.protocol) {
            Some(PressureProtocol::Events) => self.pressurize_by_events(sim, relaxer, stage_index, observer, summaries),
            _ => self.pressurize_by_increments(sim, relaxer, stage_index, observer, summaries),
        }
    }

    /// Event-driven pressurization: between topology changes the state is affine in the
    /// internal pressure p (all water loads scale with it), so from the settled state at p and
    /// one solve at p + Δp the stress of every intact particle is σ_i(q) = σ_i(p) + (q − p) s_i;
    /// the next event is the smallest q ≤ p_max at which a particle meets the criterion
    /// ([`first_failure_pressure`]). The model is solved at that q, the particles whose event
    /// lies within the tie tolerance fail, and the model settles at q one most critical
    /// particle at a time; then the next event. Initiation and failure pressures are exact for
    /// the discretisation (up to the tie and bisection tolerances), not ±Δp.
    fn pressurize_by_events(
        &mut self,
        sim: &mut Simulation,
        relaxer: &mut Relaxer,
        stage_index: usize,
        observer: &mut dyn Observer,
        summaries: &mut Vec<StageSummary>,
    ) -> Result<(), SolverError> {
        let spec = sim.model.scene.fracture.clone().unwrap_or_default();
        self.result.pressure_step = 0.0;
        self.result.protocol = "events";
        let name = sim.model.stages[stage_index].name.clone();
        let label = |p: f64| format!("{name} p = {:.4} MPa", p / 1e6);
        let lining = lining(sim);
        let mut p = spec.pressure_start;
        self.pressure = p;
        set_water_pressure(sim, p);
        summaries.push(relaxer.relax(sim, stage_index, &label(p), Relaxation::LoadCase, observer)?);
        if p > 0.0 && self.settle(sim, relaxer, stage_index, &label(p), observer, summaries)? {
            self.result.failure_pressure = Some(p);
            self.result.stopped_by = "the lining failed through".into();
            return Ok(());
        }
        // the displacement of the last response (p to p + Δp): it predicts the next, whose
        // topology differs only where the failures since were
        let mut response: Option<Vec<[f64; 2]>> = None;
        loop {
            // the response to the pressure: one more solve at p + Δp
            let probe = p + spec.pressure_step;
            let before = sim.model.particles.stress.clone();
            let position_at_p = sim.model.particles.position.clone();
            let at_p = (spec.growth == CrackGrowth::Energy).then(|| sim.clone());
            set_water_pressure(sim, probe);
            if let Some(du) = response.take() {
                relaxer.predict(du);
            }
            let probe_label = format!("{name} p = {:.4} MPa (response)", probe / 1e6);
            summaries.push(relaxer.relax(sim, stage_index, &probe_label, Relaxation::LoadCase, observer)?);
            let pts = &sim.model.particles;
            let du: Vec<[f64; 2]> = (0..pts.len())
                .map(|i| {
                    if pts.phase[i] != Phase::Solid {
                        return [0.0; 2];
                    }
                    [0, 1].map(|a| pts.position[i][a] - position_at_p[i][a])
                })
                .collect();
            // the state at pressure q is the affine one through p and the probe
            let affine = |q: f64| -> Vec<[f64; 2]> {
                let t = (q - probe) / spec.pressure_step;
                du.iter().map(|u| u.map(|x| t * x)).collect()
            };
            let by_strength = (0..pts.len())
                .filter(|&i| pts.phase[i] == Phase::Solid)
                .filter_map(|i| {
                    let strength = pts.strength[i].as_ref()?;
                    let rate = pts.stress[i].add(before[i].scale(-1.0)).scale(1.0 / spec.pressure_step);
                    first_failure_pressure(&before[i], &rate, p, spec.pressure_max, strength)
                        .map(|(q, mode)| (Failing::by_strength(i, mode), q))
                })
                .collect::<Vec<_>>();
            let next = match &at_p {
                Some(at_p) => {
                    let events =
                        energy_events(at_p, sim, p, probe, spec.pressure_max, by_strength, &mut self.kept_patches)?;
                    self.count_patch_trials();
                    events
                }
                None => by_strength.into_iter().map(|(failing, q)| (failing, q, None)).collect(),
            };
            let Some(event) = next.iter().map(|e| e.1).min_by(f64::total_cmp) else {
                self.pressure = spec.pressure_max;
                set_water_pressure(sim, spec.pressure_max);
                relaxer.predict(affine(spec.pressure_max));
                summaries.push(relaxer.relax(
                    sim,
                    stage_index,
                    &label(spec.pressure_max),
                    Relaxation::LoadCase,
                    observer,
                )?);
                self.result.curve.push((spec.pressure_max, self.result.failures.len()));
                self.result.stopped_by = format!("p_max = {:.3} MPa reached", spec.pressure_max / 1e6);
                return Ok(());
            };
            self.increment += 1;
            self.pressure = event;
            set_water_pressure(sim, event);
            relaxer.predict(affine(event));
            summaries.push(relaxer.relax(sim, stage_index, &label(event), Relaxation::LoadCase, observer)?);
            let failing = next.into_iter().filter(|e| e.1 <= event * (1.0 + TIE_TOLERANCE)).collect();
            self.fail_events(sim, &label(event), failing);
            let mut through = failed_through(sim, &lining);
            let limit = spec.max_failed > 0 && self.result.failures.len() >= spec.max_failed;
            if !through && !limit {
                let round = self.relax_after_failures(sim, relaxer, stage_index, &label(event), 0, observer)?;
                summaries.push(round);
                through = self.settle(sim, relaxer, stage_index, &label(event), observer, summaries)?;
            }
            if self.settled_at(event, through, spec.max_failed) {
                return Ok(());
            }
            response = Some(du);
            p = event;
        }
    }

    /// The pressure increments of the last stage (whose actions are applied): p = p_start + k Δp,
    /// k = 1, 2, …, each relaxed and settled.
    fn pressurize_by_increments(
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
            if self.settled_at(self.pressure, through, spec.max_failed) {
                return Ok(());
            }
            k += 1;
        }
    }

    /// Records the settled state at pressure p on the curve; true (with the reason) when the
    /// pressurization stops there: the lining failed `through`, or `max_failed` particles failed.
    fn settled_at(&mut self, p: f64, through: bool, max_failed: usize) -> bool {
        self.result.curve.push((p, self.result.failures.len()));
        if through {
            self.result.failure_pressure = Some(p);
            self.result.stopped_by = "the lining failed through".into();
        } else if max_failed > 0 && self.result.failures.len() >= max_failed {
            self.result.stopped_by = format!("fracture.max_failed = {max_failed} particles failed");
        } else {
            return false;
        }
        true
    }

    /// Records that the failed lining lost its equilibrium (`lost`, a
    /// [`SolverError::LostEquilibrium`]) at the internal water pressure `pressure` of that solve
    /// (Pa; that of the last event, or of the probe above it): the run ends there.
    pub fn lost_equilibrium(&mut self, lost: &SolverError, pressure: f64) {
        let SolverError::LostEquilibrium { stage, failed, .. } = lost else { return };
        self.result.stopped_by = if pressure > 0.0 {
            format!("the lining lost its equilibrium at p = {:.4} MPa (a collapse)", pressure / 1e6)
        } else {
            format!("the lining lost its equilibrium in stage {stage} before any water pressure (crushed)")
        };
        self.result.lost_equilibrium =
            Some(LostEquilibrium { stage: stage.clone(), pressure, failed: *failed, reason: lost.to_string() });
    }

    /// Records that the lining failed through in a stage before pressurization.
    pub fn failed_through_in(&mut self, stage: &str) {
        self.result.failed_through_before_pressurization = Some(stage.to_string());
        self.result.stopped_by = format!("the lining failed through in stage {stage} before any water pressure");
    }
}
