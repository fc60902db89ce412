//! The Guzeng study (cases.md 'The Guzeng study'; the paper's Table 1, Figs. 10–15): its
//! conditions, one independent job per (condition, Weibull seed) plus the homogeneous lining and
//! the FEM first crack, a local runner that resumes where a study stopped, and the merge of
//! whatever has finished into the study report.
//!
//! A study directory holds `study.toml` (the spec), `jobs/NAME/` (the fracturing runs, each an
//! `iksph run` output directory), `fem/NAME.json` (the FEM first cracks), `logs/` (the local
//! runner's job logs) and the report (`index.html`, `study.md`, `study.json`, `study.csv`, PNGs).
//! NAME is `CONDITION-KIND-HASH`, HASH the FNV-1a hash of the job's scene.

use std::path::Path;

pub mod conditions;
pub mod jobs;
pub mod merge;
pub mod report;
pub mod runner;

pub use jobs::{Job, JobKind, StudySpec};

/// Why a study command failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Bad input: options, a spec, or a corrupt or mismatched job output (named).
    #[error("{0}")]
    Input(String),
    /// A file could not be written or read (named).
    #[error("{0}")]
    Io(String),
}

impl StudyError {
    fn io(path: &Path, e: std::io::Error) -> StudyError {
        StudyError::Io(format!("{}: {e}", path.display()))
    }
}

/// What a merge found: the report and the jobs still missing (name and why).
#[derive(Debug)]
pub struct Merged {
    /// The report as written.
    pub report: report::StudyReport,
    /// (job, reason) of every job without output.
    pub missing: Vec<(String, String)>,
}

/// `iksph study merge DIR`: reads the spec and every finished job of the study directory `dir`,
/// checks them, and writes the report there. Nothing is written when an output is corrupt or
/// mismatched.
pub fn merge(dir: &Path) -> Result<Merged, StudyError> {
    let spec = StudySpec::read(dir)?;
    let states = merge::read_jobs(&spec, dir)?;
    let conditions = merge::gather(&spec, &states)?;
    let missing = states.iter().filter_map(|s| Some((s.job.name.clone(), s.missing.clone()?))).collect::<Vec<_>>();
    let report = report::write(dir, &spec, &states, conditions)?;
    Ok(Merged { report, missing })
}
