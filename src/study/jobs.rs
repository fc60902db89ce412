//! The study's jobs: one fracturing run per (condition, Weibull seed), one with the homogeneous
//! lining, the same runs with the strength criterion alone where the scene grows cracks by
//! fracture energy, and the FEM first crack per condition; each an independent command whose
//! output is named by a hash of its scene.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::StudyError;
use super::conditions::{self, Condition};
use crate::config::{CrackGrowth, Scene, builtin};

/// The fracturing scene every job starts from.
pub const BASE_SCENE: &str = "lined-tunnel-fracture";

/// Overrides of every job: no VTU snapshots (a study keeps its summaries and failure maps; one
/// job's snapshots would take 200 MB).
const JOB_OUTPUT: &str = "output.stage_snapshots=false";

/// The override of a strength-only job, applied last: the paper's criterion everywhere.
const STRENGTH_ONLY: &str = "fracture.growth=\"strength\"";

/// What a study runs: its conditions, the Weibull seeds per condition and the overrides of every
/// job (e.g. the resolution). Kept as `study.toml` in the study's directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySpec {
    /// Condition ids, in report order.
    pub conditions: Vec<String>,
    /// Weibull seeds 1..=seeds per condition (besides the homogeneous lining).
    pub seeds: u64,
    /// `key=value` scene overrides of every job, applied after the condition's.
    pub overrides: Vec<String>,
    /// Whether every fracturing run whose scene grows cracks by fracture energy is also run with
    /// the strength criterion alone, so the report shows the two failure pressures side by side.
    #[serde(default = "strength_only_by_default")]
    pub strength_only: bool,
}

fn strength_only_by_default() -> bool {
    true
}

/// The file of a study's directory that holds its spec.
pub const SPEC_FILE: &str = "study.toml";

impl StudySpec {
    /// The spec of `--conditions`, `--seeds`, `--set` and (unless `--no-strength-only`) the
    /// strength-only runs.
    pub fn new(
        selection: &str,
        seeds: u64,
        overrides: &[String],
        strength_only: bool,
    ) -> Result<StudySpec, StudyError> {
        if seeds == 0 {
            return Err(StudyError::Input("--seeds = 0: a study needs at least one Weibull seed".into()));
        }
        let conditions = conditions::select(selection).map_err(StudyError::Input)?;
        let spec = StudySpec {
            conditions: conditions.iter().map(|c| c.id.to_string()).collect(),
            seeds,
            overrides: overrides.to_vec(),
            strength_only,
        };
        spec.jobs()?;
        Ok(spec)
    }

    /// The conditions of the spec.
    pub fn conditions(&self) -> Result<Vec<Condition>, StudyError> {
        conditions::select(&self.conditions.join(",")).map_err(StudyError::Input)
    }

    /// Every job, per condition: the FEM first crack, the homogeneous lining, the seeds, then
    /// the homogeneous lining and the seeds with the strength criterion alone (where the
    /// scene's criterion is the fracture energy and the spec asks for them).
    pub fn jobs(&self) -> Result<Vec<Job>, StudyError> {
        let mut jobs = Vec::new();
        for condition in self.conditions()? {
            let kinds = [JobKind::FemFirstCrack, JobKind::Homogeneous]
                .into_iter()
                .chain((1..=self.seeds).map(JobKind::Weibull));
            for kind in kinds {
                jobs.push(Job::new(&condition, kind, &self.overrides)?);
            }
            let by_energy =
                jobs.last().and_then(|j| j.scene.fracture.as_ref()).map(|f| f.growth) == Some(CrackGrowth::Energy);
            if self.strength_only && by_energy {
                let kinds = std::iter::once(JobKind::HomogeneousStrengthOnly)
                    .chain((1..=self.seeds).map(JobKind::WeibullStrengthOnly));
                for kind in kinds {
                    jobs.push(Job::new(&condition, kind, &self.overrides)?);
                }
            }
        }
        Ok(jobs)
    }

    /// Reads `DIR/study.toml`.
    pub fn read(dir: &Path) -> Result<StudySpec, StudyError> {
        let path = dir.join(SPEC_FILE);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            StudyError::Input(format!(
                "{}: {e} (no study here: `iksph study run --out {}` or `iksph study jobs --out {}` starts one)",
                path.display(),
                dir.display(),
                dir.display()
            ))
        })?;
        let spec: StudySpec = toml::from_str(&text)
            .map_err(|e| StudyError::Input(format!("{}: not a study spec: {e}", path.display())))?;
        spec.jobs().map_err(|e| StudyError::Input(format!("{}: {e}", path.display())))?;
        Ok(spec)
    }

    /// Writes `DIR/study.toml`, or checks that the one there is this spec: a directory holds one
    /// study, so a finished job is never mixed with another study's.
    pub fn claim(&self, dir: &Path) -> Result<(), StudyError> {
        let path = dir.join(SPEC_FILE);
        if path.exists() {
            let there = StudySpec::read(dir)?;
            if &there != self {
                return Err(StudyError::Input(format!(
                    "{} holds another study ({} seeds, conditions {}, overrides [{}]{}); choose another --out \
                     or repeat that study's options",
                    path.display(),
                    there.seeds,
                    there.conditions.join(","),
                    there.overrides.join(" "),
                    if there.strength_only { "" } else { ", --no-strength-only" }
                )));
            }
            return Ok(());
        }
        std::fs::create_dir_all(dir).map_err(|e| StudyError::io(dir, e))?;
        let text = toml::to_string(self).expect("a study spec serialises to TOML");
        crate::io::run::write_atomically(&path, &text).map_err(|e| StudyError::Io(e.to_string()))
    }
}

/// What a job computes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    /// The FEM first-crack pressure of the homogeneous lining (`iksph first-crack`).
    FemFirstCrack,
    /// The fracturing run with the homogeneous lining (m = inf).
    Homogeneous,
    /// The fracturing run with the Weibull lining of this seed.
    Weibull(u64),
    /// The homogeneous run with the strength criterion alone (`fracture.growth = "strength"`).
    HomogeneousStrengthOnly,
    /// The run of this Weibull seed with the strength criterion alone.
    WeibullStrengthOnly(u64),
}

impl JobKind {
    /// Its part of the job name.
    pub fn tag(self) -> String {
        match self {
            JobKind::FemFirstCrack => "fem".into(),
            JobKind::Homogeneous => "homogeneous".into(),
            JobKind::Weibull(seed) => format!("seed{seed}"),
            JobKind::HomogeneousStrengthOnly => "homogeneous-strength".into(),
            JobKind::WeibullStrengthOnly(seed) => format!("seed{seed}-strength"),
        }
    }

    /// Whether it runs the strength criterion alone in place of the scene's fracture energy.
    pub fn is_strength_only(self) -> bool {
        matches!(self, JobKind::HomogeneousStrengthOnly | JobKind::WeibullStrengthOnly(_))
    }
}

/// One job: a condition, what it computes, and its scene.
#[derive(Debug, Clone)]
pub struct Job {
    /// The condition's id.
    pub condition: &'static str,
    /// What it computes.
    pub kind: JobKind,
    /// The overrides of the base scene, in order.
    pub overrides: Vec<String>,
    /// The scene it runs.
    pub scene: Scene,
    /// `CONDITION-KIND-HASH`, HASH the scene's [`scene_hash`].
    pub name: String,
}

impl Job {
    fn new(condition: &Condition, kind: JobKind, overrides: &[String]) -> Result<Job, StudyError> {
        let mut all = condition.overrides.clone();
        match kind {
            JobKind::FemFirstCrack | JobKind::Homogeneous | JobKind::HomogeneousStrengthOnly => {
                all.push("materials.lining.weibull_shape=inf".into())
            }
            JobKind::Weibull(seed) | JobKind::WeibullStrengthOnly(seed) => all.push(format!("fracture.seed={seed}")),
        }
        all.push(JOB_OUTPUT.into());
        all.extend(overrides.iter().cloned());
        if kind.is_strength_only() {
            all.push(STRENGTH_ONLY.into());
        }
        let text = builtin::scene_text(BASE_SCENE).expect("the fracturing scene is built in");
        let scene = Scene::from_toml(text, &all)
            .map_err(|e| StudyError::Input(format!("condition {} ({}): {e}", condition.id, kind.tag())))?;
        let name = format!("{}-{}-{:016x}", condition.id, kind.tag(), scene_hash(&scene));
        Ok(Job { condition: condition.id, kind, overrides: all, scene, name })
    }

    /// Where its finished output lies in the study directory `dir`: `jobs/NAME/` (a run
    /// directory) or `fem/NAME.json`.
    pub fn output(&self, dir: &Path) -> PathBuf {
        match self.kind {
            JobKind::FemFirstCrack => dir.join("fem").join(format!("{}.json", self.name)),
            _ => dir.join("jobs").join(&self.name),
        }
    }

    /// The arguments of `iksph` that run it.
    pub fn args(&self, dir: &Path) -> Vec<String> {
        let mut args = vec![
            match self.kind {
                JobKind::FemFirstCrack => "first-crack",
                _ => "run",
            }
            .to_string(),
            BASE_SCENE.to_string(),
        ];
        for o in &self.overrides {
            args.push("--set".into());
            args.push(o.clone());
        }
        args.push("--out".into());
        args.push(self.output(dir).display().to_string());
        if self.kind != JobKind::FemFirstCrack {
            args.push("--quiet".into());
        }
        args.push("--skip-finished".into());
        args
    }

    /// The job as one self-contained shell command of the `iksph` binary `exe`.
    pub fn command(&self, exe: &Path, dir: &Path) -> String {
        let mut words = vec![shell_word(&exe.display().to_string())];
        words.extend(self.args(dir).iter().map(|a| shell_word(a)));
        words.join(" ")
    }
}

/// A word for a POSIX shell: as it is when it needs no quoting, else in single quotes.
fn shell_word(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "_-./=:,+@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', "'\\''"))
    }
}

/// The 64-bit FNV-1a hash of the scene's TOML (stable across builds and machines, unlike the
/// standard library's hasher): the same scene, the same job name.
pub fn scene_hash(scene: &Scene) -> u64 {
    scene.to_toml().bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// Whether a job output's JSON (`summary.json`, a first-crack file) records `scene` as its
/// `scene_toml`.
pub fn is_output_of(output: &serde_json::Value, scene: &Scene) -> bool {
    output["scene_toml"]
        .as_str()
        .and_then(|t| Scene::from_toml(t, &[]).ok())
        .is_some_and(|s| scene_hash(&s) == scene_hash(scene))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_condition_and_seed_is_one_job_with_its_own_scene() {
        let spec = StudySpec::new("A", 3, &["domain.dx=0.6".into()], true).unwrap();
        let jobs = spec.jobs().unwrap();
        // 4 conditions × (FEM, homogeneous, 3 seeds, and the last four by strength alone)
        assert_eq!(jobs.len(), 36);
        let mut names: Vec<&str> = jobs.iter().map(|j| j.name.as_str()).collect();
        names.sort();
        names.dedup();
        assert_eq!(names.len(), 36);
        let a1 = jobs.iter().find(|j| j.condition == "A1" && j.kind == JobKind::Weibull(2)).unwrap();
        assert!(a1.name.starts_with("A1-seed2-"), "{}", a1.name);
        match &a1.scene.case {
            Some(crate::config::CaseSpec::LinedTunnel { depth, .. }) => assert_eq!(*depth, 335.0),
            c => panic!("{c:?}"),
        }
        assert_eq!(a1.scene.domain.dx, 0.6);
        assert_eq!(a1.scene.fracture.as_ref().unwrap().seed, 2);
        assert!(!a1.scene.output.stage_snapshots);
        // the FEM and the homogeneous run share the scene, not the output
        let fem = jobs.iter().find(|j| j.condition == "A1" && j.kind == JobKind::FemFirstCrack).unwrap();
        let homogeneous = jobs.iter().find(|j| j.condition == "A1" && j.kind == JobKind::Homogeneous).unwrap();
        assert_eq!(scene_hash(&fem.scene), scene_hash(&homogeneous.scene));
        let dir = Path::new("study");
        assert_ne!(fem.output(dir), homogeneous.output(dir));
        // a strength-only twin differs from its seed's job in the criterion alone
        let twin = jobs.iter().find(|j| j.condition == "A1" && j.kind == JobKind::WeibullStrengthOnly(2)).unwrap();
        assert!(twin.name.starts_with("A1-seed2-strength-"), "{}", twin.name);
        assert_eq!(a1.scene.fracture.as_ref().unwrap().growth, CrackGrowth::Energy);
        let mut back = twin.scene.clone();
        back.fracture.as_mut().unwrap().growth = CrackGrowth::Energy;
        assert_eq!(scene_hash(&back), scene_hash(&a1.scene));
    }

    #[test]
    fn strength_only_twins_only_where_the_scene_grows_by_energy_and_the_spec_asks() {
        let count = |overrides: &[String], strength_only| {
            StudySpec::new("base", 2, overrides, strength_only).unwrap().jobs().unwrap().len()
        };
        assert_eq!(count(&[], true), 7);
        assert_eq!(count(&[], false), 4);
        assert_eq!(count(&["fracture.growth=\"strength\"".into()], true), 4);
    }

    #[test]
    fn the_command_runs_the_job_and_quotes_what_the_shell_would_split() {
        let spec = StudySpec::new("base", 1, &["domain.layout=\"lattice\"".into()], true).unwrap();
        let jobs = spec.jobs().unwrap();
        let cmd = jobs[2].command(Path::new("/opt/iksph dir/iksph"), Path::new("out"));
        assert!(cmd.starts_with("'/opt/iksph dir/iksph' run lined-tunnel-fracture --set fracture.seed=1 "), "{cmd}");
        assert!(cmd.contains("--set 'domain.layout=\"lattice\"'"), "{cmd}");
        assert!(cmd.ends_with(&format!("--out out/jobs/{} --quiet --skip-finished", jobs[2].name)), "{cmd}");
        assert_eq!(shell_word("it's"), "'it'\\''s'");
    }

    #[test]
    fn bad_specs_name_what_is_wrong() {
        let e = StudySpec::new("all", 0, &[], true).unwrap_err().to_string();
        assert!(e.contains("--seeds = 0"), "{e}");
        let e = StudySpec::new("A9", 1, &[], true).unwrap_err().to_string();
        assert!(e.contains("\"A9\""), "{e}");
        let e = StudySpec::new("base", 1, &["domain.dx=-1".into()], true).unwrap_err().to_string();
        assert!(e.contains("domain.dx = -1"), "{e}");
    }

    #[test]
    fn the_hash_changes_with_the_scene() {
        let jobs = StudySpec::new("base", 2, &[], true).unwrap().jobs().unwrap();
        assert_ne!(scene_hash(&jobs[2].scene), scene_hash(&jobs[3].scene));
        let again = StudySpec::new("base", 2, &[], true).unwrap().jobs().unwrap();
        assert_eq!(jobs[3].name, again[3].name);
    }
}
