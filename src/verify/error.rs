//! Why a verification or a convergence sweep failed.

use std::path::{Path, PathBuf};

use crate::config::SceneError;
use crate::model::BuildError;
use crate::report::plot::PlotError;
use crate::sph::SolverError;

/// Why a case could not be verified (the command line maps each kind to its exit code).
#[derive(Debug, thiserror::Error)]
pub enum VerifyError {
    /// Bad input: unknown case, bad override, missing probes, bad options.
    #[error("{0}")]
    Input(String),
    /// The scene with its overrides does not parse or validate.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The scene does not build into a model.
    #[error(transparent)]
    Build(#[from] BuildError),
    /// The Python venv of the FEM reference is missing.
    #[error("{0}")]
    NoVenv(String),
    /// The FEM reference failed.
    #[error("FEM reference: {0}")]
    Fem(String),
    /// The SPH run stopped (blow-up, step limit).
    #[error("SPH: {0}")]
    Solver(#[from] SolverError),
    /// Writing (or reading) a file failed.
    #[error("output: {}: {source}", path.display())]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error("output: {0}")]
    Plot(#[from] PlotError),
}

/// The [`VerifyError::Io`] of `path`, for `map_err`.
pub(crate) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> VerifyError + '_ {
    move |source| VerifyError::Io { path: path.to_path_buf(), source }
}

/// The [`VerifyError::Io`] of a CSV file at `path`, for `map_err`.
pub(crate) fn csv_err(path: &Path) -> impl Fn(csv::Error) -> VerifyError + '_ {
    move |e| VerifyError::Io { path: path.to_path_buf(), source: e.into() }
}
