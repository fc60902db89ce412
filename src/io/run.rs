//! Run output: VTU snapshots with their `.pvd` series, the CSV history and
//! `summary.json`; a progress bar on terminals.
//!
//! # Time axes of the `.pvd` series
//!
//! * `NAME.pvd`, the stage snapshots (`output.stage_snapshots`): the timestep is
//!   the *stage ordinal*. The initial state is 0; the end of stage k (0-based, the
//!   k-th `[[stage]]` of the scene) is k + 1; the relaxation round r after failures
//!   at the same load (fracturing scenes, r = 1..R with R = `fracture.max_rounds`) is
//!   k + 1 + r / (R + 1). In the pressurization stage K of a quasi-static fracturing
//!   run, with N pressure increments up to `fracture.pressure_max`, increment
//!   i = 1..N is at K + 1 + (i − 1) / N and its rounds at
//!   K + 1 + (i − 1 + r / (R + 1)) / N. So the integer part is the stage's 1-based
//!   number, each stage's snapshots lie in [k + 1, k + 2), and the values are
//!   distinct and increasing in the order the snapshots are written.
//! * `NAME-pressure.pvd`, fracturing scenes only: one dataset per pressure level of
//!   the pressurization stage (each increment's settled state, i.e. its last
//!   relaxation round), timestep = the water pressure in MPa.
//! * `NAME-steps.pvd`, the periodic snapshots (`output.snapshot_every`): timestep =
//!   the global step number.
//!
//! Every snapshot also carries its stage and load as `<FieldData>` (see
//! [`SnapshotInfo::field_arrays`]).

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::config::Mode;
use crate::io::vtu::{FieldArray, PointArray, vec2_to_xyz, write_pvd, write_vtu_with_fields};
use crate::protocol::{FractureResult, water_pressure};
use crate::protocol::{Observer, StageSummary, StepReport};
use crate::report::plot::{MapOptions, PlotError, Series, category_map, scatter_map, xy_lines};
use crate::sph::Simulation;
use crate::sph::particles::{Particles, Phase};

/// VTK's component order and names of a symmetric tensor.
pub const TENSOR_COMPONENTS: [&str; 6] = ["XX", "YY", "ZZ", "XY", "YZ", "XZ"];

/// Where a snapshot stands in the run: written into the `.vtu` as `<FieldData>`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SnapshotInfo {
    /// 0-based stage index; −1 for the initial state.
    pub stage_index: i32,
    /// Stage label as in `summary.json` (e.g. `operation p = 1.050 MPa round 2`),
    /// `initial` for the initial state.
    pub stage_name: String,
    /// Load case within the stage: the pressure increment (1, 2, ...) in the
    /// pressurization stage, 1 in other stages, 0 for the initial state.
    pub load_case: i32,
    /// Relaxation round after failures at the same load (0 = the load case itself).
    pub round: i32,
    /// Timestep of the snapshot in `NAME.pvd` (module docs); −1 for the periodic
    /// snapshots and `last-good.vtu`, which are not stage snapshots.
    pub stage_ordinal: f64,
    /// Largest water pressure of the model (Pa).
    pub water_pressure: f64,
    /// Load factor of ramped loads.
    pub load_factor: f64,
    /// Global step number.
    pub step: u64,
    /// Simulation time (s; a pseudo-time in dynamic relaxation).
    pub time: f64,
}

impl SnapshotInfo {
    /// The state of `sim` labelled as stage `stage_index`, `stage_name`.
    pub fn of(sim: &Simulation, stage_index: i32, stage_name: &str) -> SnapshotInfo {
        SnapshotInfo {
            stage_index,
            stage_name: stage_name.to_string(),
            load_case: 0,
            round: 0,
            stage_ordinal: -1.0,
            water_pressure: water_pressure(&sim.model),
            load_factor: sim.load_factor(),
            step: sim.step,
            time: sim.time,
        }
    }

    /// Calls `f` with the field arrays of the snapshot: `stage_index`, `load_case`,
    /// `round` (Int32), `stage_ordinal`, `water_pressure_MPa`, `load_factor`,
    /// `time` (Float64), `step` (Int64), and `stage_name` (UInt8, the UTF-8 bytes
    /// of the label: meshio cannot read VTK string arrays).
    pub fn field_arrays<R>(&self, f: impl FnOnce(&[FieldArray]) -> R) -> R {
        let ints = [self.stage_index, self.load_case, self.round];
        let floats = [self.stage_ordinal, self.water_pressure / 1e6, self.load_factor, self.time];
        let step = [i64::try_from(self.step).unwrap_or(i64::MAX)];
        let name = if self.stage_name.is_empty() { "unnamed" } else { self.stage_name.as_str() };
        f(&[
            FieldArray::new("stage_index", &ints[0..1]),
            FieldArray::new("stage_name", name.as_bytes()),
            FieldArray::new("load_case", &ints[1..2]),
            FieldArray::new("round", &ints[2..3]),
            FieldArray::new("stage_ordinal", &floats[0..1]),
            FieldArray::new("water_pressure_MPa", &floats[1..2]),
            FieldArray::new("load_factor", &floats[2..3]),
            FieldArray::new("time", &floats[3..4]),
            FieldArray::new("step", &step[..]),
        ])
    }
}

/// Writes one particle snapshot with the arrays ParaView and the harness read:
/// displacement (m), velocity (m/s), density (kg/m³), stress (Pa, 6 components in
/// VTK's order XX, YY, ZZ, XY, YZ, XZ with YZ = XZ = 0, named by
/// `ComponentName0..5`), sigma1, sigma3, von_mises (Pa), group, material, xi,
/// failure_mode (0 intact, 1 tensile, 2 shear, 3 detached), water_group (0 none,
/// 1 water, 2 dry fissure); `info` as field data.
pub fn write_snapshot(path: &Path, particles: &Particles, info: &SnapshotInfo) -> io::Result<()> {
    let n = particles.len();
    let displacement: Vec<[f64; 2]> = (0..n).map(|i| particles.displacement(i)).collect();
    let displacement = vec2_to_xyz(&displacement);
    let velocity = vec2_to_xyz(&particles.velocity);
    let mut stress = Vec::with_capacity(6 * n);
    let (mut s1, mut s3, mut vm) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for s in &particles.stress {
        stress.extend_from_slice(&[s.xx, s.yy, s.zz, s.xy, 0.0, 0.0]);
        let (a, b) = s.principal_in_plane();
        s1.push(a);
        s3.push(b);
        vm.push(s.von_mises());
    }
    let group: Vec<i32> = particles.region.iter().map(|&r| r as i32).collect();
    let material: Vec<i32> =
        (0..n).map(|i| if particles.phase[i] == Phase::Solid { particles.material[i] as i32 } else { -1 }).collect();
    let xi: Vec<f64> = (0..n).map(|i| particles.xi(i)).collect();
    let failure: Vec<u8> = particles.failure.iter().map(|f| f.code()).collect();
    let water: Vec<u8> = particles.group.iter().map(|g| g.code()).collect();
    let arrays = [
        PointArray::new("displacement", 3, &displacement[..]),
        PointArray::new("velocity", 3, &velocity[..]),
        PointArray::new("density", 1, &particles.density[..]),
        PointArray::new("stress", 6, &stress[..]).with_component_names(&TENSOR_COMPONENTS),
        PointArray::new("sigma1", 1, &s1[..]),
        PointArray::new("sigma3", 1, &s3[..]),
        PointArray::new("von_mises", 1, &vm[..]),
        PointArray::new("group", 1, &group[..]),
        PointArray::new("material", 1, &material[..]),
        PointArray::new("xi", 1, &xi[..]),
        PointArray::new("failure_mode", 1, &failure[..]),
        PointArray::new("water_group", 1, &water[..]),
    ];
    info.field_arrays(|fields| write_vtu_with_fields(path, &particles.position, fields, &arrays))
}

/// Timestep of a stage snapshot in `NAME.pvd` (module docs): stage `stage`
/// (0-based), load case `case` of `cases` in the stage (1-based), relaxation round
/// `round` of at most `max_rounds`.
pub fn stage_ordinal(stage: usize, case: u32, cases: u32, round: usize, max_rounds: usize) -> f64 {
    let cases = cases.max(1) as f64;
    let within = (case.max(1) - 1) as f64 + round as f64 / (max_rounds as f64 + 1.0);
    (stage + 1) as f64 + within / cases
}

/// Pressure increments of a fracturing scene's pressurization: the largest k with
/// p_start + k Δp ≤ p_max (the protocol's own test), at least 1.
fn pressure_increments(start: f64, step: f64, max: f64) -> u32 {
    let limit = max * (1.0 + 1e-9);
    let within = |k: u32| start + step * k as f64 <= limit;
    let mut k = ((limit - start) / step).floor().clamp(1.0, u32::MAX as f64 - 1.0) as u32;
    while within(k + 1) {
        k += 1;
    }
    while k > 1 && !within(k) {
        k -= 1;
    }
    k
}

/// The label of a stage snapshot's file: `summary.name` with every character other
/// than ASCII alphanumerics and `-` replaced by `_`.
fn file_label(name: &str) -> String {
    name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "_")
}

/// The relaxation round of a stage summary (`... round r`), 0 for a load case.
fn round_of(name: &str) -> usize {
    name.rsplit_once(" round ").and_then(|(_, r)| r.parse().ok()).unwrap_or(0)
}

/// One row of `history.csv`.
#[derive(Debug, Serialize)]
struct HistoryRow<'a> {
    step: u64,
    time: f64,
    stage: &'a str,
    kinetic_energy: f64,
    residual: f64,
    load: f64,
}

/// The columns of `history.csv`, in the order of [`HistoryRow`]'s fields.
const HISTORY_COLUMNS: [&str; 6] = ["step", "time", "stage", "kinetic_energy", "residual", "load"];

/// Observer that writes the output directory of a run.
pub struct RunWriter {
    dir: PathBuf,
    name: String,
    history: csv::Writer<File>,
    history_every: u64,
    snapshot_every: u64,
    stage_snapshots: bool,
    /// Files written so far (numbers the next file).
    files: usize,
    /// `NAME.pvd`: (stage ordinal, file).
    stage_series: Vec<(f64, String)>,
    /// `NAME-pressure.pvd`: (water pressure in MPa, file); fracturing scenes.
    pressure_series: Vec<(f64, String)>,
    /// `NAME-steps.pvd`: (global step, file).
    step_series: Vec<(f64, String)>,
    stage: String,
    stage_index: usize,
    /// Load cases finished in the current stage.
    cases: u32,
    /// Load cases of the current stage (the pressure increments of a pressurization).
    stage_cases: u32,
    max_rounds: usize,
    checkpoint: Option<(Particles, SnapshotInfo)>,
    progress: ProgressBar,
    /// First I/O error met while observing (reported after the run).
    pub error: Option<io::Error>,
}

/// Steps between checkpoints kept for a last-good snapshot after a blow-up.
const CHECKPOINT_EVERY: u64 = 200;

impl RunWriter {
    /// Creates the directory and the history file.
    pub fn create(dir: &Path, sim: &Simulation, quiet: bool) -> io::Result<RunWriter> {
        std::fs::create_dir_all(dir).map_err(cannot_write(dir))?;
        // the header at once, so that a run stopped before its first row still has a readable history
        let path = dir.join("history.csv");
        let mut history = csv::WriterBuilder::new()
            .has_headers(false)
            .from_path(&path)
            .map_err(io::Error::from)
            .map_err(cannot_write(&path))?;
        history.write_record(HISTORY_COLUMNS).map_err(io::Error::from).map_err(cannot_write(&path))?;
        history.flush().map_err(cannot_write(&path))?;
        let out = &sim.model.scene.output;
        let progress = if quiet { ProgressBar::hidden() } else { ProgressBar::new_spinner() };
        progress.set_style(
            ProgressStyle::with_template("{spinner} {elapsed} stage {prefix}: step {pos} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        Ok(RunWriter {
            dir: dir.to_path_buf(),
            name: sim.model.scene.name.clone(),
            history,
            history_every: out.history_every.max(1),
            snapshot_every: out.snapshot_every,
            stage_snapshots: out.stage_snapshots,
            files: 0,
            stage_series: Vec::new(),
            pressure_series: Vec::new(),
            step_series: Vec::new(),
            stage: String::new(),
            stage_index: 0,
            cases: 0,
            stage_cases: 1,
            max_rounds: sim.model.scene.fracture.as_ref().map_or(1, |f| f.max_rounds),
            checkpoint: None,
            progress,
            error: None,
        })
    }

    /// Writes the next numbered snapshot file and returns its name.
    fn snapshot(&mut self, sim: &Simulation, label: &str, info: &SnapshotInfo) -> io::Result<String> {
        let file = format!("{}_{:03}_{label}.vtu", self.name, self.files);
        let path = self.dir.join(&file);
        write_snapshot(&path, &sim.model.particles, info).map_err(cannot_write(&path))?;
        self.files += 1;
        Ok(file)
    }

    fn write_series(&self, suffix: &str, entries: &[(f64, String)]) -> io::Result<()> {
        let path = self.dir.join(format!("{}{suffix}.pvd", self.name));
        write_pvd(&path, entries).map_err(cannot_write(&path))
    }

    fn keep_error(&mut self, result: io::Result<()>) {
        if let Err(e) = result {
            self.error.get_or_insert(e);
        }
    }

    /// Whether stage `k` is the pressurization of a quasi-static fracturing run.
    fn is_pressurization(sim: &Simulation, k: usize) -> bool {
        sim.model.scene.fracture.is_some()
            && sim.model.scene.solver.mode != Mode::PaperSteps
            && k + 1 == sim.model.stages.len()
    }

    /// Writes the initial state.
    pub fn initial(&mut self, sim: &Simulation) {
        let info = SnapshotInfo { stage_ordinal: 0.0, ..SnapshotInfo::of(sim, -1, "initial") };
        // a stop before the first periodic checkpoint still has a last good state
        self.checkpoint = Some((sim.model.particles.clone(), info.clone()));
        if self.stage_snapshots {
            let result = self.snapshot(sim, "initial", &info).and_then(|file| {
                self.stage_series.push((0.0, file));
                self.write_series("", &self.stage_series)
            });
            self.keep_error(result);
        }
    }

    /// Keeps the current state as the checkpoint that [`RunWriter::keep_last_good`] writes.
    pub fn checkpoint(&mut self, sim: &Simulation) {
        let info = SnapshotInfo {
            load_case: self.cases as i32,
            ..SnapshotInfo::of(sim, self.stage_index as i32, &self.stage)
        };
        self.checkpoint = Some((sim.model.particles.clone(), info));
    }

    /// After a solver stop: writes the last checkpoint as `last-good.vtu`.
    pub fn keep_last_good(&mut self) -> io::Result<Option<PathBuf>> {
        match &self.checkpoint {
            Some((p, info)) => {
                let path = self.dir.join("last-good.vtu");
                write_snapshot(&path, p, info).map_err(cannot_write(&path))?;
                Ok(Some(path))
            }
            None => Ok(None),
        }
    }

    /// Flushes the history and ends the progress bar.
    pub fn finish(&mut self) -> io::Result<()> {
        self.progress.finish_and_clear();
        self.history.flush().map_err(cannot_write(&self.dir.join("history.csv")))?;
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Observer for RunWriter {
    fn stage_started(&mut self, sim: &Simulation, stage: usize) {
        self.stage = sim.model.stages[stage].name.clone();
        self.stage_index = stage;
        self.cases = 0;
        self.stage_cases = match &sim.model.scene.fracture {
            Some(f) if Self::is_pressurization(sim, stage) => {
                pressure_increments(f.pressure_start, f.pressure_step, f.pressure_max)
            }
            _ => 1,
        };
        self.progress.set_prefix(self.stage.clone());
    }

    fn step_done(&mut self, sim: &Simulation, r: &StepReport) {
        if r.iteration || r.step.is_multiple_of(self.history_every) {
            let row = HistoryRow {
                step: r.step,
                time: r.time,
                stage: &self.stage,
                kinetic_energy: r.kinetic_energy,
                residual: r.residual,
                load: r.load_factor,
            };
            if let Err(e) = self.history.serialize(row) {
                self.error.get_or_insert(cannot_write(&self.dir.join("history.csv"))(e.into()));
            }
        }
        if r.step.is_multiple_of(50) {
            self.progress.set_position(r.step);
            self.progress.set_message(format!("residual {:.2e}", r.residual));
        }
        let info = || SnapshotInfo {
            load_case: self.cases as i32,
            ..SnapshotInfo::of(sim, self.stage_index as i32, &self.stage)
        };
        if r.step.is_multiple_of(CHECKPOINT_EVERY) {
            self.checkpoint = Some((sim.model.particles.clone(), info()));
        }
        if self.snapshot_every > 0 && r.step.is_multiple_of(self.snapshot_every) {
            let info = info();
            let result = self.snapshot(sim, &format!("step{}", r.step), &info).and_then(|file| {
                self.step_series.push((r.step as f64, file));
                self.write_series("-steps", &self.step_series)
            });
            self.keep_error(result);
        }
    }

    fn stage_finished(&mut self, sim: &Simulation, summary: &StageSummary) {
        if sim.model.scene.fracture.is_some() && sim.model.stages.iter().any(|s| s.name == summary.name) {
            let path = self.dir.join(format!("sigma3-{}.png", summary.name));
            if let Err(e) = sigma3_map(
                &path,
                &sim.model.particles,
                &format!("{}: sigma3 at the end of stage {}", self.name, summary.name),
            ) {
                self.error.get_or_insert(cannot_write(&path)(io::Error::other(e.to_string())));
            }
        }
        let round = round_of(&summary.name);
        if round == 0 {
            self.cases += 1;
        }
        let ordinal = stage_ordinal(self.stage_index, self.cases, self.stage_cases, round, self.max_rounds);
        let info = SnapshotInfo {
            load_case: self.cases as i32,
            round: round as i32,
            stage_ordinal: ordinal,
            ..SnapshotInfo::of(sim, self.stage_index as i32, &summary.name)
        };
        if self.stage_snapshots {
            let result = self.snapshot(sim, &file_label(&summary.name), &info).and_then(|file| {
                self.stage_series.push((ordinal, file.clone()));
                self.write_series("", &self.stage_series)?;
                if sim.model.scene.fracture.is_some() && self.stage_index + 1 == sim.model.stages.len() {
                    let p = info.water_pressure / 1e6;
                    match self.pressure_series.last_mut() {
                        Some(last) if last.0 == p => last.1 = file,
                        _ => self.pressure_series.push((p, file)),
                    }
                    self.write_series("-pressure", &self.pressure_series)?;
                }
                Ok(())
            });
            self.keep_error(result);
        }
        self.checkpoint = Some((sim.model.particles.clone(), info));
    }
}

/// `summary.json` of a run.
#[derive(Debug, Serialize)]
pub struct RunSummary {
    /// Scene name.
    pub scene: String,
    /// The scene as run, in TOML.
    pub scene_toml: String,
    /// Particles in the model.
    pub particles: usize,
    /// Solid particles at the end.
    pub solid_particles: usize,
    /// Ghost particles.
    pub ghost_particles: usize,
    /// Neighbour pairs.
    pub neighbour_pairs: usize,
    /// Worker threads.
    pub threads: usize,
    /// Physics modules that were active.
    pub modules_active: Vec<String>,
    /// How the in-situ stress was set up (or "none").
    pub in_situ: String,
    /// Stages.
    pub stages: Vec<StageSummary>,
    /// Total steps.
    pub steps: u64,
    /// Relative residual at the end of the last stage.
    pub residual: f64,
    /// Wall time of the whole run (s).
    pub wall_time_s: f64,
    /// "complete", "failed" (the solver stopped) or "interrupted" (SIGINT, SIGTERM).
    pub status: &'static str,
    /// The stage in which a failed or interrupted run stopped, and why.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stopped_in: Option<StoppedStage>,
    /// Error that stopped the run, if any.
    pub error: Option<String>,
    /// Failures and critical pressures (fracturing scenes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fracture: Option<FractureResult>,
    /// What the run adjusted and the user should know (e.g. threads capped at the cores).
    pub warnings: Vec<String>,
}

/// Where and why a run stopped early.
#[derive(Debug, Clone, Serialize)]
pub struct StoppedStage {
    /// The stage's name.
    pub name: String,
    /// Why it stopped.
    pub reason: String,
}

/// The output directory of a run, written so that a finished result is never mixed with
/// or lost to another run: the run writes into the sibling `<out>.incomplete`, which is
/// renamed to `<out>` when the run finishes; a failed or interrupted run leaves its own
/// `<out>.incomplete` (its `summary.json` says why) and never touches `<out>`. A non-empty
/// `<out>` is refused unless `force`, which replaces it only once the new run has finished.
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    work: PathBuf,
}

/// Why an output directory cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum OutputDirError {
    /// The target holds an earlier result.
    #[error("--out {} is not empty (an earlier result); choose another directory or pass --force to replace it", .0.display())]
    NotEmpty(PathBuf),
    /// The target has no directory name (e.g. `.` or `/`).
    #[error("--out {} names no directory; give a directory name", .0.display())]
    NoName(PathBuf),
    /// A file-system error, with the path.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// The error.
        source: io::Error,
    },
}

impl OutputDir {
    /// Checks `target` and creates the empty work directory beside it.
    pub fn prepare(target: &Path, force: bool) -> Result<OutputDir, OutputDirError> {
        let name = target
            .file_name()
            .filter(|n| *n != "." && *n != "..")
            .ok_or_else(|| OutputDirError::NoName(target.to_path_buf()))?;
        let occupied = match std::fs::read_dir(target) {
            Ok(mut entries) => entries.next().is_some(),
            Err(e) if e.kind() == io::ErrorKind::NotFound => false,
            Err(_) => target.exists(),
        };
        if occupied && !force {
            return Err(OutputDirError::NotEmpty(target.to_path_buf()));
        }
        let mut work_name = name.to_os_string();
        work_name.push(".incomplete");
        let work = target.with_file_name(work_name);
        let io_err = |path: &Path| {
            let path = path.to_path_buf();
            move |source| OutputDirError::Io { path, source }
        };
        if work.exists() {
            std::fs::remove_dir_all(&work).map_err(io_err(&work))?;
        }
        std::fs::create_dir_all(&work).map_err(io_err(&work))?;
        Ok(OutputDir { target: target.to_path_buf(), work })
    }

    /// Where the run writes while it runs.
    pub fn work(&self) -> &Path {
        &self.work
    }

    /// The finished run: replaces the target by the work directory; returns the target.
    pub fn finish(self) -> io::Result<PathBuf> {
        let replace = |e: io::Error| io::Error::new(e.kind(), format!("cannot replace {}: {e}", self.target.display()));
        if self.target.is_dir() {
            std::fs::remove_dir_all(&self.target).map_err(replace)?;
        } else if self.target.exists() {
            std::fs::remove_file(&self.target).map_err(replace)?;
        }
        std::fs::rename(&self.work, &self.target).map_err(|e| {
            io::Error::new(e.kind(), format!("cannot move {} to {}: {e}", self.work.display(), self.target.display()))
        })?;
        Ok(self.target)
    }
}

/// Map of σ3 (MPa) over the solid particles (paper Fig. 9 style).
pub fn sigma3_map(path: &Path, particles: &Particles, title: &str) -> Result<(), PlotError> {
    let solid: Vec<usize> = (0..particles.len()).filter(|&i| particles.phase[i] == Phase::Solid).collect();
    let points: Vec<[f64; 2]> = solid.iter().map(|&i| particles.reference[i]).collect();
    let values: Vec<f64> = solid.iter().map(|&i| particles.stress[i].principal_in_plane().1 / 1e6).collect();
    let opts = MapOptions { x_label: "x (m)", y_label: "y (m)", ..Default::default() };
    scatter_map(path, title, &points, &values, "sigma3 (MPa)", &opts)
}

/// The failure modes' names by [`crate::sph::particles::FailureMode::code`].
pub const FAILURE_MODE_NAMES: [&str; 4] = ["intact", "tensile", "shear", "detached"];

/// `failure-modes.csv` of a fracturing run: `x,y,spacing,mode` (reference position and spacing
/// in m, the mode code of [`FAILURE_MODE_NAMES`]) of every particle that can fail, the data of
/// the failure-mode map.
pub fn write_failure_modes(dir: &Path, particles: &Particles, spacing: &dyn Fn(usize) -> f64) -> io::Result<()> {
    let path = dir.join("failure-modes.csv");
    let mut text = String::from("x,y,spacing,mode\n");
    for i in (0..particles.len()).filter(|&i| particles.strength[i].is_some()) {
        let [x, y] = particles.reference[i];
        text.push_str(&format!("{x:?},{y:?},{:?},{}\n", spacing(i), particles.failure[i].code()));
    }
    std::fs::write(&path, text).map_err(cannot_write(&path))
}

/// The figures of a fracturing run: the failure-mode map of the particles that can
/// fail (paper Figs. 10/12/14), drawn as squares of side `spacing` (m), and the
/// failed-particle count against the pressure.
pub fn write_fracture_figures(
    dir: &Path,
    particles: &Particles,
    result: &FractureResult,
    spacing: f64,
) -> Result<(), PlotError> {
    let can_fail: Vec<usize> = (0..particles.len()).filter(|&i| particles.strength[i].is_some()).collect();
    let points: Vec<[f64; 2]> = can_fail.iter().map(|&i| particles.reference[i]).collect();
    let classes: Vec<u8> = can_fail.iter().map(|&i| particles.failure[i].code()).collect();
    let opts = MapOptions { x_label: "x (m)", y_label: "y (m)", marker_size: spacing, ..Default::default() };
    let title = match result.failure_pressure {
        Some(p) => format!("failure modes at failure, p = {:.2} MPa", p / 1e6),
        None => format!("failure modes, {}", result.stopped_by),
    };
    let named = |path: PathBuf| move |e: PlotError| PlotError::new(format!("cannot write {}: {e}", path.display()));
    category_map(&dir.join("failure-modes.png"), &title, &points, &classes, &FAILURE_MODE_NAMES, &opts)
        .map_err(named(dir.join("failure-modes.png")))?;
    if !result.curve.is_empty() {
        let xs: Vec<f64> = result.curve.iter().map(|c| c.0 / 1e6).collect();
        let ys: Vec<f64> = result.curve.iter().map(|c| c.1 as f64).collect();
        let series = [Series::line_points("failed particles", &xs, &ys)];
        xy_lines(
            &dir.join("pressure-failures.png"),
            "failed particles against internal pressure",
            "internal pressure p (MPa)",
            "failed particles",
            &series,
        )
        .map_err(named(dir.join("pressure-failures.png")))?;
    }
    Ok(())
}

/// Writes `text` to `path` atomically: through `PATH.tmp`, renamed when written and removed on a
/// failure, so `path` holds the old or the new text, never a part; the error names `path`.
pub fn write_atomically(path: &Path, text: &str) -> io::Result<()> {
    let mut tmp = path.as_os_str().to_os_string();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let result = std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(cannot_write(path))
}

/// Writes `summary.json` atomically ([`write_atomically`]); the error names `summary.json`.
pub fn write_summary(dir: &Path, summary: &RunSummary) -> io::Result<()> {
    let path = dir.join("summary.json");
    let text = serde_json::to_string_pretty(summary).map_err(io::Error::other).map_err(cannot_write(&path))?;
    write_atomically(&path, &text)
}

/// The error of writing the file `path`, naming it: "cannot write PATH: REASON" (same kind).
pub fn cannot_write(path: &Path) -> impl FnOnce(io::Error) -> io::Error + use<> {
    let path = path.to_path_buf();
    move |e| io::Error::new(e.kind(), format!("cannot write {}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage_ordinals_are_distinct_and_increasing() {
        let r = 3;
        let mut t = vec![0.0];
        // stages 0 and 1 with two rounds each, then a pressurization with 4 increments
        for k in 0..2 {
            for round in 0..=2 {
                t.push(stage_ordinal(k, 1, 1, round, r));
            }
        }
        for i in 1..=4 {
            for round in 0..=r {
                t.push(stage_ordinal(2, i, 4, round, r));
            }
        }
        assert!(t.windows(2).all(|w| w[0] < w[1]), "{t:?}");
        assert_eq!(t[1], 1.0);
        assert_eq!(t[2], 1.25);
        assert_eq!(t[4], 2.0);
        assert_eq!(t[7], 3.0);
        assert_eq!(stage_ordinal(2, 3, 4, 0, r), 3.5);
        assert!(*t.last().unwrap() < 4.0);
    }

    #[test]
    fn increments_match_the_protocol() {
        assert_eq!(pressure_increments(0.0, 0.05e6, 10.0e6), 200);
        assert_eq!(pressure_increments(0.0, 0.1e6, 5.0e6), 50);
        assert_eq!(pressure_increments(1.0e6, 0.3e6, 2.0e6), 3);
        assert_eq!(pressure_increments(0.0, 1.0, 1.0), 1);
    }

    #[test]
    fn rounds_and_labels() {
        assert_eq!(round_of("operation p = 1.050 MPa round 12"), 12);
        assert_eq!(round_of("operation p = 1.050 MPa"), 0);
        assert_eq!(round_of("lining round x"), 0);
        assert_eq!(file_label("operation p = 1.050 MPa"), "operation_p___1_050_MPa");
    }
}
