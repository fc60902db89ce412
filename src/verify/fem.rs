//! The FEniCSx reference: its Python interpreter, the `fenics_ref solve` subprocess and its CSV output.

use std::collections::HashMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use serde_json::Value;

use super::error::{VerifyError, csv_err, io_err};
use super::metrics::FieldValues;
use crate::config::Scene;
use crate::io::case_json;

/// The repository root (where `reference/`, `fenics_ref/` and `.venv/` are).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The Python interpreter of the FEM reference: `$IKSPH_PYTHON_VENV/bin/python`
/// (or `$IKSPH_PYTHON_VENV` itself when it names a file), else `<repo>/.venv/bin/python`.
pub fn python() -> Result<PathBuf, VerifyError> {
    let (candidate, from) = match std::env::var_os("IKSPH_PYTHON_VENV") {
        Some(v) => {
            let p = PathBuf::from(v);
            (if p.is_file() { p } else { p.join("bin").join("python") }, "IKSPH_PYTHON_VENV")
        }
        None => (repo_root().join(".venv").join("bin").join("python"), "the repository"),
    };
    if candidate.exists() {
        Ok(candidate)
    } else {
        Err(VerifyError::NoVenv(format!(
            "the FEniCSx reference needs its Python venv, and {} (from {from}) does not exist; \
             run scripts/setup-python.sh (creates {}/.venv), or point IKSPH_PYTHON_VENV at a venv",
            candidate.display(),
            repo_root().display()
        )))
    }
}

/// The FEM solution at a list of points.
#[derive(Debug, Clone)]
pub struct FemSolution {
    /// Region and values by probe id (`None`: outside the FEM solid).
    pub values: HashMap<String, (String, Option<FieldValues>)>,
    /// fenics_ref's OUT.json.
    pub meta: Value,
    /// Wall time of the `python -m fenics_ref solve` process (s).
    pub wall_s: f64,
}

/// Reads fenics_ref's `id,x,y,region,ux,uy,sxx,syy,sxy,szz,s1,s3` CSV.
pub fn read_fem_csv(path: &Path) -> Result<HashMap<String, (String, Option<FieldValues>)>, String> {
    let mut r = csv::Reader::from_path(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let header: Vec<String> = r.headers().map_err(|e| e.to_string())?.iter().map(String::from).collect();
    let want = ["id", "x", "y", "region", "ux", "uy", "sxx", "syy", "sxy", "szz", "s1", "s3"];
    if header != want {
        return Err(format!("{}: unexpected header {}", path.display(), header.join(",")));
    }
    let mut out = HashMap::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        let n = |i: usize| rec[i].trim().parse::<f64>().unwrap_or(f64::NAN);
        let v = FieldValues { ux: n(4), uy: n(5), sxx: n(6), syy: n(7), sxy: n(8), szz: n(9), s1: n(10), s3: n(11) };
        let region = rec[3].to_string();
        let v = if region == "outside" || !v.finite() { None } else { Some(v) };
        out.insert(rec[0].to_string(), (region, v));
    }
    Ok(out)
}

/// Runs the FEM reference of `scene` at `points` (id, position) in `dir`
/// (writes `case.json`, `fem_probes.csv`, `fem.csv`, `fem.json`, `fem.vtu`).
pub fn solve_fem(scene: &Scene, points: &[(String, [f64; 2])], dir: &Path) -> Result<FemSolution, VerifyError> {
    let py = python()?;
    std::fs::create_dir_all(dir).map_err(io_err(dir))?;
    let case_path = dir.join("case.json");
    case_json::write_case_json(scene, None, &case_path).map_err(VerifyError::Input)?;
    let probe_path = dir.join("fem_probes.csv");
    write_points(&probe_path, points).map_err(csv_err(&probe_path))?;
    let out = dir.join("fem.csv");
    let started = Instant::now();
    let args = [
        OsStr::new("--case"),
        case_path.as_os_str(),
        OsStr::new("--probes"),
        probe_path.as_os_str(),
        OsStr::new("--out"),
        out.as_os_str(),
    ];
    fenics_ref(&py, "solve", &args)?;
    let wall_s = started.elapsed().as_secs_f64();
    let values = read_fem_csv(&out).map_err(VerifyError::Fem)?;
    let meta_path = out.with_extension("json");
    let meta: Value =
        std::fs::read_to_string(&meta_path).ok().and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null);
    Ok(FemSolution { values, meta, wall_s })
}

/// The FEM first crack of the homogeneous lining of `scene` (`python -m fenics_ref first-crack`):
/// its JSON report (cases.md: the smallest p at which a lining point meets the criterion).
pub fn first_crack(scene: &Scene) -> Result<Value, VerifyError> {
    let py = python()?;
    let dir = std::env::temp_dir().join(format!("iksph-first-crack-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(io_err(&dir))?;
    let case_path = dir.join("case.json");
    let written = case_json::write_case_json(scene, None, &case_path).map_err(VerifyError::Input);
    let stdout = written.and_then(|_| fenics_ref(&py, "first-crack", &["--case".as_ref(), case_path.as_os_str()]));
    let _ = std::fs::remove_dir_all(&dir);
    serde_json::from_slice(&stdout?)
        .map_err(|e| VerifyError::Fem(format!("fenics_ref first-crack printed no JSON report: {e}")))
}

/// Runs `python -m fenics_ref SUBCOMMAND ARGS` in the repository root; its stdout, or the error
/// with its stderr.
fn fenics_ref(py: &Path, subcommand: &str, args: &[&OsStr]) -> Result<Vec<u8>, VerifyError> {
    let result = Command::new(py)
        .args(["-m", "fenics_ref", subcommand])
        .args(args)
        .current_dir(repo_root())
        .output()
        .map_err(|e| VerifyError::Fem(format!("cannot start {}: {e}", py.display())))?;
    if !result.status.success() {
        return Err(VerifyError::Fem(format!(
            "{} -m fenics_ref {subcommand} failed ({}): {}",
            py.display(),
            result.status,
            String::from_utf8_lossy(&result.stderr).trim()
        )));
    }
    Ok(result.stdout)
}

/// Writes the `id,x,y` point file the FEM reads (coordinates in Rust's shortest round-trip form).
fn write_points(path: &Path, points: &[(String, [f64; 2])]) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_path(path)?;
    w.write_record(["id", "x", "y"])?;
    for (id, p) in points {
        w.write_record([id.as_str(), &format!("{:?}", p[0]), &format!("{:?}", p[1])])?;
    }
    w.flush()?;
    Ok(())
}
