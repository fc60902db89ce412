//! Merging a study: the finished jobs' outputs read and checked against the spec, and their
//! numbers gathered per condition.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Serialize;
use serde_json::Value;

use super::StudyError;
use super::jobs::{Job, JobKind, StudySpec, scene_hash};

/// What one fracturing job found (from its `summary.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunResult {
    /// Initiation pressure (Pa): the first lining particle failing during pressurization.
    pub initiation: Option<f64>,
    /// Zone and mode of that first failure.
    pub initiation_zone: Option<String>,
    /// Its mode.
    pub initiation_mode: Option<String>,
    /// Failure pressure (Pa): failed particles first link the inner and outer boundary, or,
    /// where that came first, the failed lining lost its equilibrium (`lost_equilibrium`).
    pub failure: Option<f64>,
    /// The pressure (Pa; 0 before any water) at which the failed lining lost its equilibrium
    /// (a collapse; crushed before pressurization at 0), if the run ended so.
    pub lost_equilibrium: Option<f64>,
    /// Particles that failed before pressurization.
    pub failed_before_pressurization: usize,
    /// The stage in which the lining failed through before any water pressure, if it did.
    pub failed_through_before_pressurization: Option<String>,
    /// Failed particles per zone and mode ("tensile", "shear", "detached").
    pub counts: BTreeMap<String, BTreeMap<String, usize>>,
    /// Failures per criterion that governed them ("strength", "energy", "debris").
    pub criteria: BTreeMap<String, usize>,
    /// Why the pressurization stopped.
    pub stopped_by: String,
    /// Wall time of the job (s).
    pub wall_time_s: f64,
    /// Worker threads it ran on.
    pub threads: usize,
    /// Particles of its model.
    pub particles: usize,
}

/// The FEM first crack of one condition (from `fenics_ref first-crack`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FemResult {
    /// First-crack pressure (Pa); None where no lining point fails up to p_max.
    pub pressure: Option<f64>,
    /// Its zone.
    pub zone: Option<String>,
    /// Its mode.
    pub mode: Option<String>,
    /// Whether the lining already fails at p = 0.
    pub fails_at_zero: bool,
    /// First-crack pressure per zone (Pa).
    pub zones: BTreeMap<String, Option<f64>>,
    /// fenics_ref's one-line summary.
    pub message: String,
    /// Wall time of the FEM job (s).
    pub wall_time_s: f64,
}

/// A finished job's output.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// A fracturing run.
    Run(RunResult),
    /// The FEM first crack.
    Fem(FemResult),
}

/// A job as the merge found it.
#[derive(Debug, Clone)]
pub struct JobState {
    /// The job.
    pub job: Job,
    /// Its output when it has finished.
    pub outcome: Option<Outcome>,
    /// Why it has no output (not run yet, or stopped: its summary's reason).
    pub missing: Option<String>,
}

/// Reads every job of `spec` in the study directory `dir`. A job without output is missing; an
/// output that cannot be read, or belongs to another scene, is an error naming its file.
pub fn read_jobs(spec: &StudySpec, dir: &Path) -> Result<Vec<JobState>, StudyError> {
    spec.jobs()?
        .into_iter()
        .map(|job| {
            let path = job.output(dir);
            if !path.exists() {
                let log = dir.join("logs").join(format!("{}.log", job.name));
                let missing = Some(stopped_reason(&path).unwrap_or_else(|| {
                    if log.exists() {
                        format!("not finished: running, or stopped (see {})", log.display())
                    } else {
                        "not run".to_string()
                    }
                }));
                return Ok(JobState { job, outcome: None, missing });
            }
            let outcome = Some(read_output(&job, &path)?);
            Ok(JobState { job, outcome, missing: None })
        })
        .collect()
}

/// The reason a stopped run gave in `<out>.incomplete/summary.json`, if there is one.
fn stopped_reason(path: &Path) -> Option<String> {
    let mut name = path.file_name()?.to_os_string();
    name.push(".incomplete");
    let summary = read_json(&path.with_file_name(name).join("summary.json")).ok()?;
    let reason = summary["error"].as_str().unwrap_or("no reason recorded");
    Some(format!("stopped ({}): {reason}", summary["status"].as_str().unwrap_or("?")))
}

fn read_json(path: &Path) -> Result<Value, StudyError> {
    let text = std::fs::read_to_string(path).map_err(|e| StudyError::Input(format!("{}: {e}", path.display())))?;
    serde_json::from_str(&text).map_err(|e| StudyError::Input(format!("{}: corrupt job output: {e}", path.display())))
}

/// The output of `job` at `path`, checked to be of its scene.
fn read_output(job: &Job, path: &Path) -> Result<Outcome, StudyError> {
    let file: PathBuf = match job.kind {
        JobKind::FemFirstCrack => path.to_path_buf(),
        _ => path.join("summary.json"),
    };
    let v = read_json(&file)?;
    let bad = |what: &str| StudyError::Input(format!("{}: corrupt job output: {what}", file.display()));
    let scene_toml = v["scene_toml"].as_str().ok_or_else(|| bad("no scene_toml"))?;
    let scene = crate::config::Scene::from_toml(scene_toml, &[]).map_err(|e| bad(&format!("scene_toml: {e}")))?;
    if scene_hash(&scene) != scene_hash(&job.scene) {
        return Err(StudyError::Input(format!(
            "{}: the output of another scene (hash {:016x}, the job's is {:016x}): a mismatched job output; \
             remove it and run the job again",
            file.display(),
            scene_hash(&scene),
            scene_hash(&job.scene)
        )));
    }
    let number = |v: &Value, key: &str| -> Result<Option<f64>, StudyError> {
        match &v[key] {
            Value::Null => Ok(None),
            x => x.as_f64().map(Some).ok_or_else(|| bad(&format!("{key} = {x} is not a number"))),
        }
    };
    let text = |v: &Value| v.as_str().map(|s| s.replace('_', "-"));
    match job.kind {
        JobKind::FemFirstCrack => {
            let fc = &v["first_crack"];
            if !fc.is_object() {
                return Err(bad("no first_crack"));
            }
            let mut zones = BTreeMap::new();
            for (zone, z) in fc["zones"].as_object().ok_or_else(|| bad("first_crack.zones missing"))? {
                zones.insert(zone.replace('_', "-"), number(z, "pressure")?);
            }
            Ok(Outcome::Fem(FemResult {
                pressure: number(fc, "pressure")?,
                zone: text(&fc["zone"]),
                mode: text(&fc["mode"]),
                fails_at_zero: fc["fails_at_zero"].as_bool().ok_or_else(|| bad("first_crack.fails_at_zero missing"))?,
                zones,
                message: fc["message"].as_str().unwrap_or_default().to_string(),
                wall_time_s: number(&v, "wall_time_s")?.unwrap_or(f64::NAN),
            }))
        }
        _ => {
            if v["status"] != "complete" {
                return Err(bad(&format!("status {} (a finished run is \"complete\")", v["status"])));
            }
            let f = &v["fracture"];
            if !f.is_object() {
                return Err(bad("no fracture result"));
            }
            let count = |v: &Value, key: &str| {
                v[key].as_u64().map(|n| n as usize).ok_or_else(|| bad(&format!("{key} missing")))
            };
            let mut counts = BTreeMap::new();
            for (zone, modes) in f["counts"].as_object().ok_or_else(|| bad("fracture.counts missing"))? {
                let mut per = BTreeMap::new();
                for mode in ["tensile", "shear", "detached"] {
                    per.insert(mode.to_string(), count(modes, mode)?);
                }
                counts.insert(zone.replace('_', "-"), per);
            }
            let mut criteria = BTreeMap::new();
            for failure in f["failures"].as_array().ok_or_else(|| bad("fracture.failures missing"))? {
                let criterion = failure["criterion"].as_str().ok_or_else(|| bad("a failure without its criterion"))?;
                *criteria.entry(criterion.to_string()).or_insert(0) += 1;
            }
            let first = &f["first_failure"];
            let lost = &f["lost_equilibrium"];
            let lost_equilibrium = if lost.is_object() {
                Some(number(lost, "pressure")?.ok_or_else(|| bad("fracture.lost_equilibrium.pressure missing"))?)
            } else {
                None
            };
            let through = number(f, "failure_pressure")?;
            Ok(Outcome::Run(RunResult {
                initiation: number(f, "initiation_pressure")?,
                initiation_zone: text(&first["zone"]),
                initiation_mode: text(&first["mode"]),
                failure: failure_pressure(through, lost_equilibrium),
                lost_equilibrium,
                failed_before_pressurization: count(f, "failed_before_pressurization")?,
                failed_through_before_pressurization: text(&f["failed_through_before_pressurization"]),
                counts,
                criteria,
                stopped_by: f["stopped_by"].as_str().unwrap_or_default().to_string(),
                wall_time_s: number(&v, "wall_time_s")?.ok_or_else(|| bad("wall_time_s missing"))?,
                threads: count(&v, "threads")?,
                particles: count(&v, "particles")?,
            }))
        }
    }
}

/// Mean, standard deviation (n − 1), minimum and maximum of a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Sample size.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Standard deviation with n − 1 (0 for one value).
    pub sd: f64,
    /// Minimum.
    pub min: f64,
    /// Maximum.
    pub max: f64,
}

impl Stats {
    /// The statistics of `values`; None when empty.
    pub fn of(values: &[f64]) -> Option<Stats> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let sd =
            if n > 1 { (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { 0.0 };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Stats { n, mean, sd, min, max })
    }
}

/// The numbers of one condition.
#[derive(Debug, Clone, Serialize)]
pub struct ConditionResult {
    /// Condition id.
    pub id: String,
    /// What it is.
    pub label: String,
    /// Depth (m), lining thickness (m), rock E (Pa), β, λ of its scene.
    pub parameters: Parameters,
    /// Weibull seeds finished / asked for.
    pub seeds_finished: usize,
    /// Seeds asked for.
    pub seeds: usize,
    /// Initiation pressure over the seeds (Pa).
    pub initiation: Option<Stats>,
    /// Failure pressure over the seeds that failed through during pressurization (Pa).
    pub failure: Option<Stats>,
    /// Failure − initiation pressure per seed (Pa).
    pub gap: Option<Stats>,
    /// Seeds whose first failure during pressurization was in each zone.
    pub initiation_zones: BTreeMap<String, usize>,
    /// Failed particles per zone and mode, summed over the seeds.
    pub counts: BTreeMap<String, BTreeMap<String, usize>>,
    /// Particles failed before pressurization, over the seeds.
    pub failed_before_pressurization: Option<Stats>,
    /// Seeds whose lining failed through before any water pressure.
    pub failed_through_before_pressurization: usize,
    /// Seeds whose failed lining lost its equilibrium before any water pressure (crushed).
    pub crushed_before_pressurization: usize,
    /// Seeds whose failure pressure is a loss of equilibrium during pressurization (a collapse
    /// before any through-crack).
    pub collapsed: usize,
    /// The homogeneous lining's run.
    pub homogeneous: Option<RunResult>,
    /// The FEM first crack.
    pub fem: Option<FemResult>,
    /// (SPH homogeneous initiation − FEM first crack) / FEM first crack.
    pub homogeneous_vs_fem: Option<f64>,
    /// Every finished seed's run.
    pub runs: Vec<SeedRun>,
    /// The same runs with the strength criterion alone, where the study ran them (its scene
    /// grows cracks by fracture energy).
    pub strength_only: Option<StrengthOnly>,
}

/// A condition's runs with the strength criterion alone (the paper's), beside its runs by
/// fracture energy.
#[derive(Debug, Clone, Serialize)]
pub struct StrengthOnly {
    /// Weibull seeds finished this way.
    pub seeds_finished: usize,
    /// Initiation pressure over the seeds (Pa).
    pub initiation: Option<Stats>,
    /// Failure pressure over the seeds that failed through during pressurization (Pa).
    pub failure: Option<Stats>,
    /// Failure − initiation pressure per seed (Pa).
    pub gap: Option<Stats>,
    /// Failure pressure by energy − by strength alone, over the seeds that failed through both
    /// ways (Pa).
    pub failure_change: Option<Stats>,
    /// The homogeneous lining's run.
    pub homogeneous: Option<RunResult>,
    /// Every finished seed's run.
    pub runs: Vec<SeedRun>,
}

/// A run's failure pressure: its first through-crack, or where it lost its equilibrium during
/// pressurization first (a collapse), that pressure; a lining crushed before any water has none.
fn failure_pressure(through: Option<f64>, lost_equilibrium: Option<f64>) -> Option<f64> {
    through.or(lost_equilibrium.filter(|&p| p > 0.0))
}

/// The failure pressure of a run that failed through during pressurization.
fn failure_in_pressurization(r: &RunResult) -> Option<f64> {
    r.failure.filter(|_| r.initiation.is_some())
}

/// Initiation, failure and gap statistics of a condition's finished seeds.
fn pressures(runs: &[SeedRun]) -> (Option<Stats>, Option<Stats>, Option<Stats>) {
    let seeds = runs.iter().map(|r| &r.result);
    let initiation: Vec<f64> = seeds.clone().filter_map(|r| r.initiation).collect();
    let failure: Vec<f64> = seeds.clone().filter_map(failure_in_pressurization).collect();
    let gap: Vec<f64> = seeds.filter_map(|r| Some(failure_in_pressurization(r)? - r.initiation?)).collect();
    (Stats::of(&initiation), Stats::of(&failure), Stats::of(&gap))
}

/// One finished Weibull seed of a condition.
#[derive(Debug, Clone, Serialize)]
pub struct SeedRun {
    /// The seed.
    pub seed: u64,
    /// Its job (directory under `jobs/`).
    pub job: String,
    /// What it found.
    pub result: RunResult,
}

/// The scene parameters a condition varies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Parameters {
    /// Depth d (m).
    pub depth: f64,
    /// Lining thickness t (m).
    pub lining_thickness: f64,
    /// Rock Young's modulus (Pa).
    pub rock_e: f64,
    /// Stress release ratio β.
    pub stress_release_ratio: f64,
    /// Lateral pressure ratio λ.
    pub lateral_ratio: f64,
    /// Weibull shape m of the seeds' lining.
    pub weibull_shape: f64,
}

impl Parameters {
    fn of(job: &Job) -> Parameters {
        let s = &job.scene;
        let (depth, lining_thickness, stress_release_ratio, lateral_ratio) = match &s.case {
            Some(crate::config::CaseSpec::LinedTunnel {
                depth,
                lining_thickness,
                stress_release_ratio,
                lateral_ratio,
                ..
            }) => (*depth, *lining_thickness, *stress_release_ratio, *lateral_ratio),
            _ => (f64::NAN, f64::NAN, f64::NAN, f64::NAN),
        };
        let material = |name: &str| s.materials.get(name);
        Parameters {
            depth,
            lining_thickness,
            rock_e: material("rock").map_or(f64::NAN, |m| m.youngs_modulus),
            stress_release_ratio,
            lateral_ratio,
            weibull_shape: material("lining").and_then(|m| m.weibull_shape).unwrap_or(f64::INFINITY),
        }
    }
}

/// Gathers the finished jobs per condition, in the spec's order.
pub fn gather(spec: &StudySpec, states: &[JobState]) -> Result<Vec<ConditionResult>, StudyError> {
    let mut out = Vec::new();
    for condition in spec.conditions()? {
        let of = |kind: JobKind| states.iter().find(|s| s.job.condition == condition.id && s.job.kind == kind);
        let run = |kind| match of(kind).and_then(|s| s.outcome.as_ref()) {
            Some(Outcome::Run(r)) => Some(r.clone()),
            _ => None,
        };
        let seed_runs = |kind: fn(u64) -> JobKind| -> Vec<SeedRun> {
            (1..=spec.seeds)
                .filter_map(|seed| {
                    let job = of(kind(seed))?.job.name.clone();
                    Some(SeedRun { seed, job, result: run(kind(seed))? })
                })
                .collect()
        };
        let runs = seed_runs(JobKind::Weibull);
        let seeds: Vec<&RunResult> = runs.iter().map(|r| &r.result).collect();
        let (initiation, failure, gap) = pressures(&runs);
        let mut initiation_zones = BTreeMap::new();
        let mut counts: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
        for r in seeds.iter() {
            if let Some(z) = &r.initiation_zone {
                *initiation_zones.entry(z.clone()).or_insert(0) += 1;
            }
            for (zone, modes) in &r.counts {
                for (mode, n) in modes {
                    *counts.entry(zone.clone()).or_default().entry(mode.clone()).or_insert(0) += n;
                }
            }
        }
        let before: Vec<f64> = seeds.iter().map(|r| r.failed_before_pressurization as f64).collect();
        let homogeneous = run(JobKind::Homogeneous);
        let fem = match of(JobKind::FemFirstCrack).and_then(|s| s.outcome.as_ref()) {
            Some(Outcome::Fem(f)) => Some(f.clone()),
            _ => None,
        };
        let homogeneous_vs_fem =
            match (homogeneous.as_ref().and_then(|h| h.initiation), fem.as_ref().and_then(|f| f.pressure)) {
                (Some(p), Some(q)) if q > 0.0 => Some((p - q) / q),
                _ => None,
            };
        let strength_only = of(JobKind::HomogeneousStrengthOnly).map(|_| {
            let strength_runs = seed_runs(JobKind::WeibullStrengthOnly);
            let (initiation, failure, gap) = pressures(&strength_runs);
            let change: Vec<f64> = runs
                .iter()
                .filter_map(|r| {
                    let twin = strength_runs.iter().find(|s| s.seed == r.seed)?;
                    Some(failure_in_pressurization(&r.result)? - failure_in_pressurization(&twin.result)?)
                })
                .collect();
            StrengthOnly {
                seeds_finished: strength_runs.len(),
                initiation,
                failure,
                gap,
                failure_change: Stats::of(&change),
                homogeneous: run(JobKind::HomogeneousStrengthOnly),
                runs: strength_runs,
            }
        });
        let seed_one = of(JobKind::Weibull(1)).expect("every condition has a first seed");
        out.push(ConditionResult {
            id: condition.id.to_string(),
            label: condition.label.clone(),
            parameters: Parameters::of(&seed_one.job),
            seeds_finished: seeds.len(),
            seeds: spec.seeds as usize,
            initiation,
            failure,
            gap,
            initiation_zones,
            counts,
            failed_before_pressurization: Stats::of(&before),
            failed_through_before_pressurization: seeds
                .iter()
                .filter(|r| r.failed_through_before_pressurization.is_some())
                .count(),
            crushed_before_pressurization: seeds.iter().filter(|r| r.lost_equilibrium == Some(0.0)).count(),
            collapsed: seeds.iter().filter(|r| r.lost_equilibrium.is_some_and(|p| p > 0.0)).count(),
            homogeneous,
            fem,
            homogeneous_vs_fem,
            runs,
            strength_only,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A seed whose lining collapsed counts with the pressure of its collapse, a crushed one
    /// (no equilibrium before any water) with none.
    #[test]
    fn a_collapse_is_a_failure_pressure_and_a_crushed_lining_has_none() {
        let run = |seed: u64, initiation: Option<f64>, through: Option<f64>, lost: Option<f64>| SeedRun {
            seed,
            job: format!("seed{seed}"),
            result: RunResult {
                initiation,
                initiation_zone: None,
                initiation_mode: None,
                failure: failure_pressure(through, lost),
                lost_equilibrium: lost,
                failed_before_pressurization: 0,
                failed_through_before_pressurization: None,
                counts: BTreeMap::new(),
                criteria: BTreeMap::new(),
                stopped_by: String::new(),
                wall_time_s: 1.0,
                threads: 1,
                particles: 1,
            },
        };
        let runs = [
            run(1, Some(1.0e6), Some(1.2e6), None),
            run(2, Some(0.9e6), None, Some(1.1e6)),
            run(3, None, None, Some(0.0)),
        ];
        let (initiation, failure, gap) = pressures(&runs);
        assert_eq!(initiation.unwrap().n, 2);
        let failure = failure.unwrap();
        assert_eq!((failure.n, failure.min, failure.max), (2, 1.1e6, 1.2e6));
        let gap = gap.unwrap();
        assert_eq!(gap.n, 2);
        assert!((gap.mean - 0.2e6).abs() < 1e-6);
    }

    #[test]
    fn statistics_of_a_sample() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 6.0]).unwrap();
        assert_eq!((s.n, s.mean, s.min, s.max), (4, 3.0, 1.0, 6.0));
        assert!((s.sd - (14.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(Stats::of(&[2.5]).unwrap().sd, 0.0);
        assert!(Stats::of(&[]).is_none());
    }
}
