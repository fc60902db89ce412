//! Run output: VTU snapshots with a `.pvd` series, the CSV history and
//! `summary.json`; a progress bar on terminals.

use std::fs::File;
use std::io;
use std::path::{Path, PathBuf};

use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;

use crate::io::vtu::{PointArray, vec2_to_xyz, write_pvd, write_vtu};
use crate::protocol::FractureResult;
use crate::protocol::{Observer, StageSummary, StepReport};
use crate::report::plot::{MapOptions, PlotError, Series, category_map, scatter_map, xy_lines};
use crate::sph::Simulation;
use crate::sph::particles::{Particles, Phase};

/// Writes one particle snapshot with the arrays ParaView and the harness read:
/// displacement, velocity, density, stress (xx, yy, xy, zz), sigma1, sigma3,
/// von_mises, group, material, xi, failure_mode (0 intact, 1 tensile, 2 shear),
/// water_group (0 none, 1 water, 2 dry fissure).
pub fn write_snapshot(path: &Path, particles: &Particles) -> io::Result<()> {
    let n = particles.len();
    let displacement: Vec<[f64; 2]> = (0..n).map(|i| particles.displacement(i)).collect();
    let displacement = vec2_to_xyz(&displacement);
    let velocity = vec2_to_xyz(&particles.velocity);
    let mut stress = Vec::with_capacity(4 * n);
    let (mut s1, mut s3, mut vm) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
    for s in &particles.stress {
        stress.extend_from_slice(&[s.xx, s.yy, s.xy, s.zz]);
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
        PointArray::new("stress", 4, &stress[..]).with_component_names(&["xx", "yy", "xy", "zz"]),
        PointArray::new("sigma1", 1, &s1[..]),
        PointArray::new("sigma3", 1, &s3[..]),
        PointArray::new("von_mises", 1, &vm[..]),
        PointArray::new("group", 1, &group[..]),
        PointArray::new("material", 1, &material[..]),
        PointArray::new("xi", 1, &xi[..]),
        PointArray::new("failure_mode", 1, &failure[..]),
        PointArray::new("water_group", 1, &water[..]),
    ];
    write_vtu(path, &particles.position, &arrays)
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

/// Observer that writes the output directory of a run.
pub struct RunWriter {
    dir: PathBuf,
    name: String,
    history: csv::Writer<File>,
    history_every: u64,
    snapshot_every: u64,
    stage_snapshots: bool,
    snapshots: Vec<(f64, String)>,
    stage: String,
    checkpoint: Option<Particles>,
    progress: ProgressBar,
    /// First I/O error met while observing (reported after the run).
    pub error: Option<io::Error>,
}

/// Steps between checkpoints kept for a last-good snapshot after a blow-up.
const CHECKPOINT_EVERY: u64 = 200;

impl RunWriter {
    /// Creates the directory and the history file.
    pub fn create(dir: &Path, sim: &Simulation, quiet: bool) -> io::Result<RunWriter> {
        std::fs::create_dir_all(dir)?;
        let history = csv::Writer::from_path(dir.join("history.csv"))?;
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
            snapshots: Vec::new(),
            stage: String::new(),
            checkpoint: None,
            progress,
            error: None,
        })
    }

    fn snapshot(&mut self, sim: &Simulation, label: &str) {
        let file = format!("{}_{:03}_{label}.vtu", self.name, self.snapshots.len());
        let result = write_snapshot(&self.dir.join(&file), &sim.model.particles).and_then(|_| {
            self.snapshots.push((sim.time, file));
            write_pvd(&self.dir.join(format!("{}.pvd", self.name)), &self.snapshots)
        });
        if let Err(e) = result {
            self.error.get_or_insert(e);
        }
    }

    /// Writes the initial state.
    pub fn initial(&mut self, sim: &Simulation) {
        if self.stage_snapshots {
            self.snapshot(sim, "initial");
        }
    }

    /// After a blow-up: writes the last checkpoint as `last-good.vtu`.
    pub fn keep_last_good(&mut self) -> io::Result<Option<PathBuf>> {
        match &self.checkpoint {
            Some(p) => {
                let path = self.dir.join("last-good.vtu");
                write_snapshot(&path, p)?;
                Ok(Some(path))
            }
            None => Ok(None),
        }
    }

    /// Flushes the history and ends the progress bar.
    pub fn finish(&mut self) -> io::Result<()> {
        self.progress.finish_and_clear();
        self.history.flush()?;
        match self.error.take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

impl Observer for RunWriter {
    fn stage_started(&mut self, sim: &Simulation, stage: usize) {
        self.stage = sim.model.stages[stage].name.clone();
        self.progress.set_prefix(self.stage.clone());
    }

    fn step_done(&mut self, sim: &Simulation, r: &StepReport) {
        if r.step.is_multiple_of(self.history_every) {
            let row = HistoryRow {
                step: r.step,
                time: r.time,
                stage: &self.stage,
                kinetic_energy: r.kinetic_energy,
                residual: r.residual,
                load: r.load_factor,
            };
            if let Err(e) = self.history.serialize(row) {
                self.error.get_or_insert(e.into());
            }
        }
        if r.step.is_multiple_of(50) {
            self.progress.set_position(r.step);
            self.progress.set_message(format!("residual {:.2e}", r.residual));
        }
        if r.step.is_multiple_of(CHECKPOINT_EVERY) {
            self.checkpoint = Some(sim.model.particles.clone());
        }
        if self.snapshot_every > 0 && r.step.is_multiple_of(self.snapshot_every) {
            self.snapshot(sim, &format!("step{}", r.step));
        }
    }

    fn stage_finished(&mut self, sim: &Simulation, summary: &StageSummary) {
        if sim.model.scene.fracture.is_some() && sim.model.stages.iter().any(|s| s.name == summary.name) {
            let file = format!("sigma3-{}.png", summary.name);
            if let Err(e) = sigma3_map(
                &self.dir.join(file),
                &sim.model.particles,
                &format!("{}: sigma3 at the end of stage {}", self.name, summary.name),
            ) {
                self.error.get_or_insert(io::Error::other(e.to_string()));
            }
        }
        if self.stage_snapshots {
            let label = summary.name.replace(|c: char| !c.is_ascii_alphanumeric() && c != '-', "_");
            self.snapshot(sim, &label);
        }
        self.checkpoint = Some(sim.model.particles.clone());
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
    /// Error that stopped the run, if any.
    pub error: Option<String>,
    /// Failures and critical pressures (fracturing scenes).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fracture: Option<FractureResult>,
}

/// Map of σ3 (MPa) over the solid particles (paper Fig. 9 style).
pub fn sigma3_map(path: &Path, particles: &Particles, title: &str) -> Result<(), PlotError> {
    let solid: Vec<usize> = (0..particles.len()).filter(|&i| particles.phase[i] == Phase::Solid).collect();
    let points: Vec<[f64; 2]> = solid.iter().map(|&i| particles.reference[i]).collect();
    let values: Vec<f64> = solid.iter().map(|&i| particles.stress[i].principal_in_plane().1 / 1e6).collect();
    let opts = MapOptions { x_label: "x (m)", y_label: "y (m)", ..Default::default() };
    scatter_map(path, title, &points, &values, "sigma3 (MPa)", &opts)
}

/// The figures of a fracturing run: the failure-mode map of the particles that can
/// fail (paper Figs. 10/12/14) and the failed-particle count against the pressure.
pub fn write_fracture_figures(
    dir: &Path,
    particles: &Particles,
    result: &FractureResult,
    dx: f64,
) -> Result<(), PlotError> {
    let can_fail: Vec<usize> = (0..particles.len()).filter(|&i| particles.strength[i].is_some()).collect();
    let points: Vec<[f64; 2]> = can_fail.iter().map(|&i| particles.reference[i]).collect();
    let classes: Vec<u8> = can_fail.iter().map(|&i| particles.failure[i].code()).collect();
    let opts = MapOptions { x_label: "x (m)", y_label: "y (m)", marker_size: dx, ..Default::default() };
    let title = match result.failure_pressure {
        Some(p) => format!("failure modes at failure, p = {:.2} MPa", p / 1e6),
        None => format!("failure modes, {}", result.stopped_by),
    };
    category_map(
        &dir.join("failure-modes.png"),
        &title,
        &points,
        &classes,
        &["intact", "tensile", "shear", "detached"],
        &opts,
    )?;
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
        )?;
    }
    Ok(())
}

/// Writes `summary.json` atomically.
pub fn write_summary(dir: &Path, summary: &RunSummary) -> io::Result<()> {
    let text = serde_json::to_string_pretty(summary).map_err(io::Error::other)?;
    let tmp = dir.join("summary.json.tmp");
    std::fs::write(&tmp, text)?;
    std::fs::rename(tmp, dir.join("summary.json"))
}
