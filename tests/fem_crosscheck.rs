//! The CI gates of the FEM cross-check (issue 4):
//! - the case JSON written by `iksph` passes the Python side's validator and reads back the same;
//! - the FEM reference values kept in `reference/fem/<case>.csv` still come out of a fresh solve;
//! - the SPH against the FEM at a CI-sized resolution stays within the bounds of
//!   `reference/crosscheck.toml` (bound = measured + margin, both written there).
//!
//! The FEM needs the Python venv (`scripts/setup-python.sh`). Without it these tests
//! print why and pass, unless the environment variable CI is set (then a missing
//! venv is a failure).
//!
//! Regenerate the reference files (after a deliberate change) with
//! `cargo test --release --test fem_crosscheck -- --ignored write_`.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::Command;

use iksph::config::Scene;
use iksph::config::builtin;
use iksph::io::case_json;
use iksph::verify::probes;
use iksph::verify::{self, FieldValues, VerifyOptions, verdict};

/// The design cases gated in CI.
const CI_CASES: &[&str] = &["crack-block", "lined-tunnel"];

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v.to_lowercase() != "false")
}

/// The venv's python, or None (after saying why) when it is missing outside CI.
fn python_or_skip(test: &str) -> Option<PathBuf> {
    match verify::python() {
        Ok(p) => Some(p),
        Err(e) if in_ci() => panic!("{test}: CI is set and the FEM venv is missing: {e}"),
        Err(e) => {
            eprintln!("SKIPPED {test}: {e} (set CI=true to make this a failure)");
            None
        }
    }
}

fn scene(case: &str) -> Scene {
    Scene::from_toml(builtin::scene_text(case).unwrap(), &[]).unwrap()
}

fn tmpdir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("iksph-{tag}-")).tempdir().unwrap()
}

#[test]
fn case_json_passes_the_python_validator() {
    let Some(py) = python_or_skip("case_json_passes_the_python_validator") else { return };
    let dir = tmpdir("casejson");
    for case in verify::ALL_CASES {
        let s = scene(case);
        let path = dir.path().join(format!("{case}.json"));
        case_json::write_case_json(&s, None, &path).unwrap();
        let script = "import json, sys\n\
from fenics_ref.case import load_case\n\
c = load_case(sys.argv[1])\n\
print(json.dumps({'case': c.case, 'width': c.width, 'height': c.height, 'boundary': c.boundary,\n\
  'materials': {k: vars(m) for k, m in c.materials.items()}, 'geometry': c.geometry, 'loads': c.loads}))\n";
        let out = Command::new(&py).arg("-c").arg(script).arg(&path).current_dir(verify::repo_root()).output().unwrap();
        assert!(
            out.status.success(),
            "{case}: the validator rejected the case JSON: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let back: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let ours = case_json::case_json(&s, None).unwrap();
        assert_eq!(back["case"], ours["case"]);
        assert_eq!(back["width"], ours["domain"]["width"]);
        assert_eq!(back["height"], ours["domain"]["height"]);
        assert_eq!(back["boundary"], ours["boundary"]);
        assert_eq!(back["geometry"], ours["geometry"], "{case}");
        assert_eq!(back["loads"], ours["loads"], "{case}");
        for (name, m) in ours["materials"].as_object().unwrap() {
            for (k, v) in m.as_object().unwrap() {
                assert_eq!(&back["materials"][name][k], v, "{case}: materials.{name}.{k}");
            }
        }
    }
}

/// Relative tolerance of the FEM regression check: |Δ| ≤ FEM_TOL × (the largest |σ| (or |u|)
/// of the case's probes) per value. The FEM is deterministic for a fixed gmsh / dolfinx
/// (fenics_ref/requirements.txt pins them); 1e-6 leaves room for the LU's rounding on
/// another BLAS, and catches any change of mesh, case JSON or formulation.
const FEM_TOL: f64 = 1e-6;

fn reference_fem_path(case: &str) -> PathBuf {
    verify::repo_root().join("reference").join("fem").join(format!("{case}.csv"))
}

fn fem_at_reference_probes(case: &str, dir: &Path) -> (verify::FemSolution, Vec<probes::Probe>) {
    let s = scene(case);
    let p = probes::read_csv(&probes::reference_path(case)).unwrap();
    let pts: Vec<(String, [f64; 2])> = p.iter().map(|q| (q.id.clone(), [q.x, q.y])).collect();
    let fem = verify::solve_fem(&s, &pts, dir).unwrap_or_else(|e| panic!("{case}: {e}"));
    (fem, p)
}

#[test]
#[ignore = "rewrites reference/fem/*.csv from a fresh FEM solve"]
fn write_fem_reference_values() {
    let Some(_) = python_or_skip("write_fem_reference_values") else { return };
    for case in CI_CASES {
        let dir = tmpdir("fem-ref");
        let (_, _) = fem_at_reference_probes(case, dir.path());
        let target = reference_fem_path(case);
        std::fs::create_dir_all(target.parent().unwrap()).unwrap();
        std::fs::copy(dir.path().join("fem.csv"), &target).unwrap();
        println!("wrote {}", target.display());
    }
}

#[test]
fn fem_reference_values_still_agree() {
    let Some(_) = python_or_skip("fem_reference_values_still_agree") else { return };
    for case in CI_CASES {
        let stored = verify::read_fem_csv(&reference_fem_path(case))
            .unwrap_or_else(|e| panic!("{e}; write it with `-- --ignored write_fem_reference_values`"));
        let dir = tmpdir("fem-check");
        let (fem, p) = fem_at_reference_probes(case, dir.path());
        assert_eq!(stored.len(), p.len(), "{case}: reference/fem has {} rows for {} probes", stored.len(), p.len());
        let scale = |f: &dyn Fn(&FieldValues) -> f64| {
            stored.values().filter_map(|v| v.1.as_ref()).map(|v| f(v).abs()).fold(0.0, f64::max)
        };
        let s_scale = scale(&|v| v.sxx.abs().max(v.syy.abs()).max(v.sxy.abs()));
        let u_scale = scale(&|v| v.ux.abs().max(v.uy.abs()));
        let mut worst: HashMap<&str, f64> = HashMap::new();
        for q in &p {
            let (r0, v0) = &stored[&q.id];
            let (r1, v1) = &fem.values[&q.id];
            assert_eq!(r0, r1, "{case} {}: region {r0} stored, {r1} now", q.id);
            assert_eq!(r0, &q.region, "{case} {}: the FEM region differs from the probe file", q.id);
            let (Some(a), Some(b)) = (v0, v1) else {
                assert_eq!(v0.is_some(), v1.is_some(), "{case} {}", q.id);
                continue;
            };
            for c in ["sxx", "syy", "sxy", "szz", "s1", "s3", "ux", "uy"] {
                let sc = if c.starts_with('u') { u_scale } else { s_scale };
                let d = (a.get(c) - b.get(c)).abs() / sc;
                let w = worst.entry(c).or_default();
                *w = w.max(d);
                assert!(
                    d <= FEM_TOL,
                    "{case} {}: {c} = {} stored, {} now (rel. {d:.2e} > {FEM_TOL:e})",
                    q.id,
                    a.get(c),
                    b.get(c)
                );
            }
        }
        println!("{case}: FEM re-solve agrees with reference/fem/{case}.csv; worst relative change {worst:?}");
    }
}

// ---------------------------------------------------------------------------
// SPH against FEM at the CI resolution
// ---------------------------------------------------------------------------

fn gates() -> BTreeMap<String, verdict::CaseGates> {
    verdict::read_crosscheck(&verdict::crosscheck_path()).unwrap_or_else(|e| panic!("{e}"))
}

fn run_ci_case(case: &str, overrides: &[String]) -> verify::CaseResult {
    let dir = tmpdir(&format!("xcheck-{case}"));
    let keep = std::env::var_os("IKSPH_CROSSCHECK_OUT").map(PathBuf::from);
    let out = keep.as_ref().map_or(dir.path().to_path_buf(), |k| k.join(case));
    let opts =
        VerifyOptions { overrides: overrides.to_vec(), quiet: false, plots: keep.is_some(), ..Default::default() };
    verify::run_case(case, &opts, &out).unwrap_or_else(|e| panic!("{case}: {e}"))
}

fn check_case(case: &str) {
    let Some(_) = python_or_skip(&format!("crosscheck {case}")) else { return };
    let all = gates();
    let g = all.get(case).unwrap_or_else(|| panic!("reference/crosscheck.toml has no [{case}]"));
    let r = run_ci_case(case, &g.overrides);
    let m = &r.metrics;
    println!(
        "{case}: dx = {}, {} particles, {} steps, SPH {:.1} s, FEM {:.1} s",
        m.dx, m.particles, m.steps, m.sph_wall_s, m.fem_wall_s
    );
    let mut failed = Vec::new();
    for (name, value) in verify::gated_values(m) {
        let gate =
            g.gates.get(&name).unwrap_or_else(|| panic!("reference/crosscheck.toml: [{case}.gates.{name}] missing"));
        assert!(
            (gate.bound - (gate.measured + gate.margin)).abs() <= 1e-9 * gate.bound.abs().max(1.0),
            "[{case}.gates.{name}]: bound {} is not measured {} + margin {}",
            gate.bound,
            gate.measured,
            gate.margin
        );
        println!("  {name:32} {value:.5} (recorded {:.5}, bound {:.5})", gate.measured, gate.bound);
        if value.is_nan() || value > gate.bound {
            failed.push(format!(
                "{name} = {value:.5} > bound {:.5} (recorded {:.5} + margin {:.5})",
                gate.bound, gate.measured, gate.margin
            ));
        }
    }
    // the report's verdict covers this run's gates and judges them as this test does
    let v = verdict::verdict_of_reference(&[(&r.sph.scene, m)]);
    let covered: Vec<&verdict::CoveredGate> = v.covered.iter().filter(|c| c.case == case).collect();
    assert_eq!(covered.len(), g.gates.len(), "{case}: the verdict covers {covered:?}");
    for c in covered {
        assert_eq!(c.pass, !failed.iter().any(|f| f.starts_with(&format!("{} =", c.gate))), "{case}: verdict {c:?}");
    }
    assert!(m.region_mismatches.is_empty(), "{case}: {:?}", m.region_mismatches);
    assert!(failed.is_empty(), "{case}: {}", failed.join("; "));
}

#[test]
fn crack_block_sph_matches_fem_within_the_bounds() {
    check_case("crack-block");
}

#[test]
fn lined_tunnel_sph_matches_fem_within_the_bounds() {
    check_case("lined-tunnel");
}

/// Runs the CI cases and prints the measured gated values (to update crosscheck.toml by hand:
/// bound = measured + margin). `IKSPH_CROSSCHECK_OUT=DIR` keeps the outputs and figures.
#[test]
#[ignore = "measures the gated metrics at the CI resolution (minutes)"]
fn write_measure_crosscheck_metrics() {
    let Some(_) = python_or_skip("measure") else { return };
    let all = gates();
    for case in CI_CASES {
        let overrides = all.get(*case).map(|g| g.overrides.clone()).unwrap_or_default();
        let r = run_ci_case(case, &overrides);
        let m = &r.metrics;
        println!(
            "[{case}] dx = {}, particles {}, steps {}, SPH {:.1} s, FEM {:.1} s",
            m.dx, m.particles, m.steps, m.sph_wall_s, m.fem_wall_s
        );
        for (k, v) in verify::gated_values(m) {
            println!("  {k} = {v:.6}");
        }
    }
}
