//! Fracture suite (run with `cargo test --release --test fracture`): brittle failure,
//! water following the cracks, heterogeneity and the quasi-static pressurization of
//! paper §3–§4 on the built-in fracturing scenes.
//!
//! 1. The pressurized crack block: nothing fails below the initiation pressure; above
//!    it the crack grows from both tips along the crack line, in tension, and the
//!    failed particles connected to the crack are wet.
//! 2. Weibull heterogeneity: same seed → the same result on 1 and 2 threads; another
//!    seed → another field with the same statistics.
//! 3. The homogeneous lining's initiation pressure against the FEM first-crack pressure.

mod common;

use iksph::config::Scene;
use iksph::config::builtin::scene_text;
use iksph::model::Model;
use iksph::protocol::FractureResult;
use iksph::protocol::{self, Silent, StageSummary};
use iksph::sph::Simulation;
use iksph::sph::particles::Group;
use iksph::sph::particles::{FailureMode, Phase};

fn scene(name: &str, overrides: &[&str]) -> Scene {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::from_toml(scene_text(name).expect("built-in scene"), &o).unwrap_or_else(|e| panic!("{e}"))
}

/// A finished fracturing run: the simulation, its stage summaries and its fracture result.
struct Finished {
    sim: Simulation,
    stages: Vec<StageSummary>,
    fracture: FractureResult,
}

/// Runs a scene on its `solver.threads`.
fn run_scene(scene: &Scene) -> Finished {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(scene.solver.threads).build().unwrap();
    pool.install(|| {
        let mut sim = Simulation::new(Model::build(scene).unwrap());
        let outcome = protocol::run(&mut sim, &mut Silent);
        if let Some(e) = &outcome.error {
            panic!("{e}");
        }
        let stages = outcome.stages;
        let fracture = outcome.fracture.expect("a fracturing scene has a fracture result");
        Finished { sim, stages, fracture }
    })
}

fn run(name: &str, overrides: &[&str]) -> Finished {
    run_scene(&scene(name, overrides))
}

fn result(run: &Finished) -> &FractureResult {
    &run.fracture
}

/// The crack block at dx = 0.02 m (a = 5 dx), residual 1e-3: 2500 particles, with the paper's
/// strength criterion alone (the fracture energy has its own suite, `tests/fracture_energy.rs`).
const CRACK_BLOCK: [&str; 3] = ["domain.dx=0.02", "solver.tolerance=1e-3", "fracture.growth=\"strength\""];

/// The crack-growth checks of one run of the pressurized crack block: the first failure at a
/// tip, every failure tensile, outside the tips, on the crack line, as many left as right,
/// every failed particle wet.
fn check_crack_growth(finished: &Finished) {
    let (sim, r) = (&finished.sim, result(finished));
    let a = 0.1;
    let first = r.first_failure.as_ref().unwrap();
    assert!(
        (first.position[0].abs() - a).abs() < 2.0 * 0.02 && first.position[1].abs() < 0.02,
        "first failure at a tip: {first:?}"
    );
    let (mut left, mut right) = (0, 0);
    for f in &r.failures {
        assert_eq!(f.mode, "tensile", "{f:?}");
        assert!(f.position[0].abs() > a, "failure between the tips: {f:?}");
        // the crack line: within a few particle rows of y = 0, and nearer it than to its tip's x
        assert!(f.position[1].abs() <= 0.1, "off the crack line: {f:?}");
        if f.position[0] < 0.0 { left += 1 } else { right += 1 }
    }
    assert_eq!(left, right, "symmetric growth");
    // water follows: every failed particle of this connected crack is wet
    let p = &sim.model.particles;
    for i in (0..p.len()).filter(|&i| p.failure[i] != FailureMode::None) {
        assert_eq!(p.group[i], Group::Water, "failed particle {i} at {:?} is dry", p.reference[i]);
        assert_eq!(p.phase[i], Phase::Void);
        assert_eq!(p.xi(i), 0.0);
    }
}

#[test]
fn pressurized_crack_grows_from_both_tips_in_tension() {
    // the event protocol (default) and the increments of the scene (Δp = 0.1 MPa)
    let events = run("crack-block-fracture", &CRACK_BLOCK);
    let increments = run("crack-block-fracture", &[&CRACK_BLOCK[..], &["fracture.protocol=\"increments\""]].concat());
    let p_event = result(&events).initiation_pressure.expect("the crack must start to grow below p_max");
    let r = result(&increments);
    let p_inc = r.initiation_pressure.expect("the crack must start to grow below p_max");
    // measured at dx 0.02 (σ_t = 3 MPa): events 1.444 MPa, increments (1.4, 1.5] MPa
    println!(
        "initiation: events {:.4} MPa, increments ({:.2}, {:.2}] MPa",
        p_event / 1e6,
        (p_inc - r.pressure_step) / 1e6,
        p_inc / 1e6
    );
    assert!(p_inc - r.pressure_step < p_event && p_event <= p_inc, "the event lies outside the increment");
    assert!(result(&events).failures.iter().all(|f| f.pressure >= p_event), "a failure below the initiation");
    for &(p, failed) in &r.curve {
        if p < p_inc {
            assert_eq!(failed, 0, "a failure at {p} Pa, below the initiation pressure {p_inc} Pa");
        }
    }
    assert!(r.curve.iter().any(|&(p, _)| p < p_inc), "at least one increment below initiation");
    check_crack_growth(&events);
    check_crack_growth(&increments);
}

fn moduli_statistics(sim: &Simulation) -> (f64, f64) {
    let p = &sim.model.particles;
    let g: Vec<f64> = (0..p.len())
        .filter(|&i| p.phase[i] == Phase::Solid || p.failure[i] != FailureMode::None)
        .map(|i| p.shear_modulus[i])
        .collect();
    let mean = g.iter().sum::<f64>() / g.len() as f64;
    let sd = (g.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / g.len() as f64).sqrt();
    (mean, sd / mean)
}

#[test]
fn heterogeneous_block_is_reproducible_and_seed_dependent() {
    let het = ["materials.block.weibull_shape=5.0", "fracture.max_failed=10"];
    let with = |extra: &[&str]| {
        let mut o: Vec<&str> = CRACK_BLOCK.to_vec();
        o.extend_from_slice(&het);
        o.extend_from_slice(extra);
        run("crack-block-fracture", &o)
    };
    let one = with(&["solver.threads=1", "fracture.seed=11"]);
    let two = with(&["solver.threads=2", "fracture.seed=11"]);
    let other = with(&["solver.threads=2", "fracture.seed=12"]);
    assert_eq!(one.sim.model.particles.stress, two.sim.model.particles.stress, "1 and 2 threads differ");
    assert_eq!(result(&one), result(&two));
    assert_ne!(one.sim.model.particles.shear_modulus, other.sim.model.particles.shear_modulus);
    // both fields have the Weibull(m = 5) statistics of G = E/(2(1+ν)): mean G of the table
    // within 4 standard errors (cv/√2500 = 0.46 %), cv 0.229 within 10 % (2500 samples)
    let g_table = 10.0e9 / 2.5;
    for sim in [&one, &other] {
        let (mean, cv) = moduli_statistics(&sim.sim);
        assert!((mean / g_table - 1.0).abs() < 4.0 * 0.229 / 50.0, "mean G {mean}");
        assert!((cv / 0.229 - 1.0).abs() < 0.1, "cv {cv}");
    }
}

/// Case JSON and `fenics_ref first-crack` for a scene: (pressure Pa, zone, mode).
fn fem_first_crack(scene: &Scene) -> Option<(f64, String, String)> {
    let in_ci = std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "0" && v.to_lowercase() != "false");
    let py = match iksph::verify::python() {
        Ok(p) => p,
        Err(e) if in_ci => panic!("CI is set and the FEM venv is missing: {e}"),
        Err(e) => {
            eprintln!("SKIPPED the FEM first-crack check: {e} (set CI=true to make this a failure)");
            return None;
        }
    };
    let dir = tempfile::tempdir().unwrap();
    let case = dir.path().join("case.json");
    iksph::io::case_json::write_case_json(scene, None, &case).unwrap();
    let out = std::process::Command::new(py)
        .args(["-m", "fenics_ref", "first-crack", "--case"])
        .arg(&case)
        .current_dir(iksph::verify::repo_root())
        .output()
        .unwrap();
    assert!(out.status.success(), "first-crack: {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    Some((
        v["pressure"].as_f64().unwrap(),
        v["zone"].as_str().unwrap().replace('_', "-"),
        v["mode"].as_str().unwrap().to_string(),
    ))
}

/// The homogeneous lining (m = inf) of the lined tunnel on the 30 m model, dx = 0.3 m in the
/// rock with the scene's fitted layers graded to 0.06 m at the outlines (ten layers across the
/// 0.6 m lining): SPH initiation pressure against the FEM first-crack pressure of the same
/// model, by the event protocol from 1.0 MPa (the elastic design pressure) to the first
/// failure; and the same with layers graded only to 0.1 m, which must lie farther from the FEM
/// (convergence with the near spacing).
///
/// Measured 2026-12-17 (direct solve, events): FEM 1.940 MPa, tensile, invert inner face
/// (0.147, −3.295); SPH 1.9912 MPa, tensile, invert (±0.120, −3.327), 0.03 m inside the inner
/// face: |1.9912 − 1.94|/1.94 = 2.6 % (the issue asks for 3 %); graded only to 0.1 m 2.0193 MPa
/// (4.1 %). Bound: the measured difference plus 25 %: 3.3 %. On the lattice (`domain.layout = "lattice"`, two particles across the
/// lining) it was 1.748 MPa at (0.75, −3.45), 9.9 % low. On the 60 m model the initiation
/// pressure falls 2.046 / 2.023 / 2.016 / 2.011 MPa at near_dx 0.1 / 0.075 / 0.06 / 0.05 m
/// against the FEM's 1.965 MPa (the criterion is evaluated at particle centres, half a layer
/// inside the inner face, where the hoop tension is smaller: first order in near_dx).
#[test]
fn homogeneous_lining_initiation_pressure_against_the_fem_first_crack() {
    let scene_at = |near: &str| {
        let mut o = common::HOMOGENEOUS_LINING_30M.to_vec();
        o.push(near);
        scene("lined-tunnel-fracture", &o)
    };
    let scene = scene_at("domain.near_dx=0.06");
    let Some((p_fem, zone_fem, mode_fem)) = fem_first_crack(&scene) else { return };
    let initiation = |scene: &Scene| {
        let finished = run_scene(scene);
        let r = result(&finished);
        let p_sph = r.initiation_pressure.expect("the homogeneous lining must crack below p_max");
        assert!(!r.initiation_at_first_increment, "initiation at the first increment: lower fracture.pressure_start");
        assert_eq!(r.failed_before_pressurization, 0);
        let at_initiation: Vec<_> = r.failures.iter().filter(|f| f.pressure == p_sph).cloned().collect();
        (p_sph, at_initiation)
    };
    let (p_sph, at_initiation) = initiation(&scene);
    println!(
        "FEM first crack {:.3} MPa {mode_fem} at the {zone_fem}; SPH initiation {:.4} MPa: {:?}",
        p_fem / 1e6,
        p_sph / 1e6,
        at_initiation.iter().map(|f| (f.position, f.mode, f.zone)).collect::<Vec<_>>()
    );
    let difference = (p_sph - p_fem).abs() / p_fem;
    assert!(difference <= 0.033, "SPH {p_sph} Pa against FEM {p_fem} Pa: {difference:.3}");
    assert!(at_initiation.iter().all(|f| f.mode == mode_fem), "mode differs from the FEM's {mode_fem}");
    assert!(
        at_initiation.iter().any(|f| f.zone.map(|z| z.name()) == Some(zone_fem.as_str())),
        "the FEM's first-crack zone {zone_fem} is not among SPH's first failures"
    );
    let (p_coarse, _) = initiation(&scene_at("domain.near_dx=0.1"));
    println!("SPH initiation with layers graded to 0.1 m: {:.4} MPa", p_coarse / 1e6);
    assert!((p_coarse - p_fem).abs() > (p_sph - p_fem).abs(), "no convergence with the near spacing");
}

/// The paper's step schedule (§5.3) as an option: each stage runs exactly its steps
/// (balance 4000, excavation at 4000, lining at 5000, water at 6000), failures are
/// checked after every step and recorded with the full water pressure. On the paper's
/// regular lattice: graded layers shorten the stable time step, so the same step counts
/// would cover a shorter transient.
#[test]
fn paper_step_schedule_runs_fixed_stage_lengths() {
    let overrides = [
        "domain.width=30.0",
        "domain.height=30.0",
        "domain.dx=0.4",
        "domain.layout=\"lattice\"",
        "solver.mode=paper-steps",
        "fracture.growth=\"strength\"",
        "materials.lining.weibull_shape=inf",
        "case.internal_pressure=3.0e6",
    ];
    let finished = run_scene(&scene("lined-tunnel-fracture", &overrides));
    let (sim, stages) = (&finished.sim, &finished.stages);
    let steps: Vec<u64> = stages.iter().map(|s| s.steps).collect();
    assert_eq!(steps, vec![4000, 1000, 1000, 4000]);
    assert_eq!(sim.step, 10_000);
    let r = result(&finished);
    assert_eq!(r.failed_before_pressurization, 0, "the homogeneous lining holds before the water");
    // 3 MPa is far above the quasi-static initiation pressure (1.7 MPa at dx 0.3)
    assert!(!r.failures.is_empty(), "nothing failed at 3 MPa");
    assert!(r.failures.iter().all(|f| f.pressure == 3.0e6 && f.stage == "operation"));
}

/// Mass-weighted mean displacement (m) and mean rotation (rad) of the solids about their
/// centroid: the rigid part of the displacement field.
fn rigid_part(sim: &Simulation) -> ([f64; 2], f64) {
    let p = &sim.model.particles;
    let solid: Vec<usize> = (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid).collect();
    let m: f64 = solid.iter().map(|&i| p.mass[i]).sum();
    let mean = [0, 1].map(|a| solid.iter().map(|&i| p.mass[i] * p.displacement(i)[a]).sum::<f64>() / m);
    let c = [0, 1].map(|a| solid.iter().map(|&i| p.mass[i] * p.reference[i][a]).sum::<f64>() / m);
    let (mut num, mut den) = (0.0, 0.0);
    for &i in &solid {
        let r = [p.reference[i][0] - c[0], p.reference[i][1] - c[1]];
        let u = p.displacement(i);
        num += p.mass[i] * (r[0] * (u[1] - mean[1]) - r[1] * (u[0] - mean[0]));
        den += p.mass[i] * (r[0] * r[0] + r[1] * r[1]);
    }
    (mean, num / den)
}

/// Issue 13, item 7: a model loaded only by tractions (the crack block: confining traction on
/// every edge, water in the crack, no support) has free rigid modes; dynamic relaxation must
/// not let the net force and moment that round-off and failures leave drive it rigidly (it ran
/// into the 200 000-step limit at p = 1 MPa with a drift of 0.63 mm), in the load cases as in the
/// rounds after failures. The direct solve removes the rigid part exactly; relaxation removes
/// the net force and moment after failures. 16 failures at dx 0.05 (just before the crack
/// reaches both edges, see the next test).
#[test]
fn a_model_loaded_only_by_tractions_does_not_drift() {
    let mut means = Vec::new();
    for method in ["direct", "relaxation"] {
        let set = [
            format!("solver.method=\"{method}\""),
            "domain.dx=0.05".into(),
            "fracture.max_failed=16".into(),
            "fracture.growth=\"strength\"".into(),
        ];
        let set: Vec<&str> = set.iter().map(String::as_str).collect();
        let done = run_scene(&scene("crack-block-fracture", &set));
        let (mean, rotation) = rigid_part(&done.sim);
        let steps: u64 = done.stages.iter().map(|s| s.steps).sum();
        let peak = (0..done.sim.model.particles.len())
            .map(|i| done.sim.model.particles.displacement(i))
            .map(|u| u[0].hypot(u[1]))
            .fold(0.0, f64::max);
        println!(
            "crack block {method}: {} stages, {steps} steps, {} failed, mean displacement ({:.3e}, {:.3e}) m, rotation {rotation:.3e} rad, largest displacement {peak:.3e} m",
            done.stages.len(),
            done.fracture.failures.len(),
            mean[0],
            mean[1]
        );
        assert_eq!(done.fracture.failures.len(), 16);
        // measured 2026-12-17: mean displacement 1.56e-5 m (direct) and 1.55e-5 m (relaxation),
        // the mean of the asymmetric crack opening (largest displacement 6.9e-3 m), not a drift;
        // rotation 1.3e-5 rad. Bounds ×2: 3e-5 m, 3e-5 rad (the drift of issue 13 was 6.3e-4 m)
        assert!(mean[0].hypot(mean[1]) <= 3e-5, "{method}: mean displacement {mean:?}");
        assert!(rotation.abs() <= 3e-5, "{method}: rotation {rotation:.3e}");
        // measured: 105 Newton iterations, 20 271 relaxation steps over 18 stages; bounds ×2
        let budget = if method == "direct" { 210 } else { 40_000 };
        assert!(steps <= budget, "{method}: {steps} steps");
        means.push(mean);
    }
    // measured: the two methods' mean displacements differ by 1.2e-7 m; bound 1e-6 m (×8)
    let d = (means[0][0] - means[1][0]).hypot(means[0][1] - means[1][1]);
    assert!(d <= 1e-6, "relaxation drifts from the direct solve's state by {d:.3e} m");
}

/// When the crack reaches both edges of the unsupported block (dx 0.05: the 17th failure), its
/// halves are cut loose: both methods stop (the relaxation with a blow-up; the direct solve
/// finds the piece as a body of its own that nothing holds, since pairs through the crack tips
/// are cut alike on both sides, and before that stalled in its Newton iterations), and the
/// message names the failures in a model without support rather than the time step.
#[test]
fn a_block_cut_loose_by_its_crack_names_the_missing_support() {
    for method in ["direct", "relaxation"] {
        let set =
            [format!("solver.method=\"{method}\""), "domain.dx=0.05".into(), "fracture.growth=\"strength\"".into()];
        let set: Vec<&str> = set.iter().map(String::as_str).collect();
        let mut sim = Simulation::new(Model::build(&scene("crack-block-fracture", &set)).unwrap());
        let outcome = protocol::run(&mut sim, &mut Silent);
        let e = outcome.error.expect("the cut block cannot be solved").to_string();
        println!("crack block {method}: {e}");
        let names_the_piece =
            e.contains("failed particles may have cut a piece loose") || e.contains("a piece cut off by failures");
        assert!(names_the_piece && e.contains("no support"), "{method}: {e}");
        assert!(!e.contains("solver.cfl"), "{method}: {e}");
    }
}

/// The homogeneous lining's initiation pressure against the FEM first crack across the study's
/// conditions that the fitted-layer issue names (60 m model, the scene's default layout): base,
/// depth 335 and 760 m, rock II and V (cases.md). A measurement, not a gate (minutes):
/// `cargo test --release --test fracture -- --ignored across_conditions --nocapture`.
#[test]
#[ignore = "measures five conditions on the 60 m model (minutes)"]
fn homogeneous_initiation_across_conditions() {
    let homogeneous = ["materials.lining.weibull_shape=inf", "fracture.max_failed=1"];
    let conditions: [(&str, &[&str]); 5] = [
        ("base (490 m, rock III)", &[]),
        ("depth 335 m", &["case.depth=335.0"]),
        ("depth 760 m", &["case.depth=760.0"]),
        ("rock II", &["materials.rock.E=20.0e9", "materials.rock.nu=0.22", "materials.rock.rho=2700.0"]),
        ("rock V", &["materials.rock.E=1.0e9", "materials.rock.nu=0.38", "materials.rock.rho=2150.0"]),
    ];
    for (label, extra) in conditions {
        let o: Vec<&str> = homogeneous.iter().chain(extra.iter()).copied().collect();
        let scene = scene("lined-tunnel-fracture", &o);
        let Some((p_fem, zone_fem, mode_fem)) = fem_first_crack(&scene) else { return };
        let finished = run_scene(&scene);
        let r = result(&finished);
        let first = r.failures.first();
        println!(
            "{label}: FEM {:.3} MPa {mode_fem} {zone_fem}; SPH {} {:?} {:?} at {:?}",
            p_fem / 1e6,
            r.initiation_pressure.map_or("none".to_string(), |p| format!(
                "{:.4} MPa ({:+.1} %)",
                p / 1e6,
                100.0 * (p - p_fem) / p_fem
            )),
            first.map(|f| f.mode),
            first.and_then(|f| f.zone),
            first.map(|f| f.position)
        );
    }
}
