//! Output formats read back by independent readers from the project's virtual
//! environment: the VTU snapshots with meshio and with VTK itself, the `.pvd` series.

use std::path::{Path, PathBuf};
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

/// Runs the patch test at dx 0.1 into `tmp/run`; the output directory.
fn run_patch_test(tmp: &Path) -> PathBuf {
    let dir = tmp.join("run");
    let status = Command::new(env!("CARGO_BIN_EXE_iksph"))
        .args(["run", "patch-test", "--quiet", "--set", "domain.dx=0.1", "--out"])
        .arg(&dir)
        .status()
        .unwrap();
    assert!(status.success());
    dir
}

#[test]
fn meshio_reads_every_snapshot_array() {
    let Some(python) = python() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let dir = run_patch_test(tmp.path());
    let vtu = dir.join("patch-test_001_load.vtu");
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
        ("stress", 6),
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

/// Runs `tests/SCRIPT FILE --values` with the venv python; its JSON report.
fn read_with(python: &Path, script: &str, file: &Path) -> serde_json::Value {
    let out = Command::new(python)
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests").join(script))
        .arg(file)
        .arg("--values")
        .env_remove("DISPLAY")
        .output()
        .unwrap();
    assert!(out.status.success(), "{script} failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The `timestep` values of a `.pvd`, in file order.
fn pvd_timesteps(path: &Path) -> Vec<(f64, String)> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .filter(|l| l.contains("<DataSet "))
        .map(|l| {
            let attr = |k: &str| l.split(&format!("{k}=\"")).nth(1).unwrap().split('"').next().unwrap().to_string();
            (attr("timestep").parse().unwrap(), attr("file"))
        })
        .collect()
}

#[test]
fn vtk_reads_the_stress_tensor_and_the_stage_field_data() {
    let Some(python) = python() else { return };
    let tmp = tempfile::tempdir().unwrap();
    let dir = run_patch_test(tmp.path());
    let series = pvd_timesteps(&dir.join("patch-test.pvd"));
    assert_eq!(series, [(0.0, "patch-test_000_initial.vtu".into()), (1.0, "patch-test_001_load.vtu".into())]);

    let vtu = dir.join("patch-test_001_load.vtu");
    let vtk = read_with(&python, "read_with_vtk.py", &vtu);
    let meshio = read_with(&python, "read_with_meshio.py", &vtu);
    assert_eq!(vtk["n_points"], 100);
    assert_eq!(vtk["n_cells"], 100);
    let pd = &vtk["point_data"];
    let names: Vec<&str> = pd.as_object().unwrap().keys().map(|k| k.as_str()).collect();
    for name in ["displacement", "velocity", "density", "stress", "sigma1", "sigma3", "von_mises", "failure_mode"] {
        assert!(names.contains(&name), "{name} missing: {names:?}");
    }
    let stress = &pd["stress"];
    assert_eq!(stress["components"], 6);
    assert_eq!(stress["type"], "double");
    assert_eq!(stress["component_names"], serde_json::json!(["XX", "YY", "ZZ", "XY", "YZ", "XZ"]));
    assert_eq!(pd["displacement"]["components"], 3);
    assert!(pd["sigma1"]["component_names"].is_null());
    // VTK and meshio read the same values, bit for bit
    for name in ["stress", "displacement", "sigma1", "sigma3"] {
        let a = pd[name]["values"].as_array().unwrap();
        let b = meshio["point_data"][name]["values"].as_array().unwrap();
        assert_eq!(a.len(), 100, "{name}");
        for (x, y) in a.iter().zip(b) {
            let y = if y.is_array() { y.clone() } else { serde_json::json!([y]) };
            assert_eq!(x, &y, "{name}");
        }
    }
    // the patch test's uniform load (σxx = −1, σyy = −2 MPa), YZ = XZ = 0; σ3 = σyy
    for t in stress["values"].as_array().unwrap() {
        let t: Vec<f64> = t.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert!((t[0] + 1e6).abs() < 1e6 * 5e-3 && (t[1] + 2e6).abs() < 2e6 * 5e-3, "{t:?}");
        assert_eq!([t[4], t[5]], [0.0, 0.0]);
    }
    let s3 = pd["sigma3"]["sum"][0].as_f64().unwrap();
    assert!((s3 - stress["sum"][1].as_f64().unwrap()).abs() < 1e-6 * s3.abs());

    let fd = &vtk["field_data"];
    let one = |k: &str| fd[k].as_array().map(|a| a.iter().map(|v| v.as_f64().unwrap()).collect::<Vec<_>>());
    assert_eq!(one("stage_index"), Some(vec![0.0]));
    assert_eq!(one("stage_ordinal"), Some(vec![1.0]));
    assert_eq!(one("load_case"), Some(vec![1.0]));
    assert_eq!(one("round"), Some(vec![0.0]));
    assert_eq!(one("water_pressure_MPa"), Some(vec![0.0]));
    assert_eq!(one("load_factor"), Some(vec![1.0]));
    let name: Vec<u8> = one("stage_name").unwrap().iter().map(|&c| c as u8).collect();
    assert_eq!(String::from_utf8(name).unwrap(), "load");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(one("step"), Some(vec![summary["steps"].as_f64().unwrap()]));
    let initial = read_with(&python, "read_with_vtk.py", &dir.join("patch-test_000_initial.vtu"));
    let fd0 = &initial["field_data"];
    assert_eq!(fd0["stage_index"][0].as_f64(), Some(-1.0));
    assert_eq!(fd0["stage_ordinal"][0].as_f64(), Some(0.0));
}
