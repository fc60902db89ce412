//! Output formats read back by an independent reader: the VTU snapshots with
//! meshio (from the project's virtual environment).

use std::path::PathBuf;
use std::process::Command;

/// The venv python, or None outside CI when it has not been set up (CI must have it).
fn python() -> Option<PathBuf> {
    let path = std::env::var_os("IKSPH_PYTHON_VENV")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/.venv/bin/python")));
    if path.exists() {
        return Some(path);
    }
    assert!(std::env::var_os("CI").is_none(), "CI: {} missing; scripts/setup-python.sh must run first", path.display());
    println!("skipped: {} missing (run scripts/setup-python.sh)", path.display());
    None
}

#[test]
fn meshio_reads_every_snapshot_array() {
    let Some(python) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_iksph"))
        .args(["run", "patch-test", "--quiet", "--set", "domain.dx=0.1", "--out"])
        .arg(dir.path())
        .status()
        .unwrap();
    assert!(status.success());
    let vtu = dir.path().join("patch-test_001_load.vtu");
    let out = Command::new(python)
        .arg(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/read_with_meshio.py"))
        .arg(&vtu)
        .output()
        .unwrap();
    assert!(out.status.success(), "meshio failed: {}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["n_points"], 100);
    let arrays = &report["point_data"];
    let expect = [
        ("displacement", 3),
        ("velocity", 3),
        ("density", 1),
        ("stress", 4),
        ("sigma1", 1),
        ("sigma3", 1),
        ("von_mises", 1),
        ("group", 1),
        ("material", 1),
        ("xi", 1),
        ("failure_mode", 1),
    ];
    for (name, comps) in expect {
        let a = &arrays[name];
        assert!(!a.is_null(), "array {name} missing: {report}");
        let shape = a["shape"].as_array().unwrap();
        assert_eq!(shape[0], 100, "{name}");
        if comps > 1 {
            assert_eq!(shape[1], comps, "{name}");
        }
    }
    // the stress sums to 100 particles × (−1 − 2 + 0 + σzz) MPa: check σ_yy's share via sigma3
    let sigma3_sum = arrays["sigma3"]["sum"].as_f64().unwrap();
    assert!((sigma3_sum / 100.0 + 2e6).abs() < 2e6 * 5e-3, "mean σ3 {sigma3_sum}");
}
