//! Degenerate and extreme scenes (run with `cargo test --release --test extremes`). The
//! degenerate ones are refused with a message that names the key, the value and why (the CLI
//! turns these into exit code 2 with nothing written), in milliseconds, before any step. The
//! extremes that are supported run at a coarse dx in seconds and assert their documented
//! outcome (README, "Supported extremes"): converged within a bound that is the measured value
//! plus the margin stated beside it, or stopped with exit code 3 and a kept snapshot.

mod common;

use common::{patch_deviation, polar_error};
use iksph::config::Scene;
use iksph::config::builtin::{SCENES, scene_text};
use iksph::model::Model;
use iksph::protocol::{self, RunOutcome, Silent};
use iksph::sph::Simulation;

/// The scene's own validation (`Scene::from_toml`) or the model build refuses it; the message.
fn refusal(name: &str, overrides: &[&str]) -> String {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    match Scene::from_toml(scene_text(name).expect("built-in scene"), &o) {
        Err(e) => e.to_string(),
        Ok(scene) => match Model::build(&scene) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{name} {overrides:?} was accepted"),
        },
    }
}

fn assert_refused(name: &str, overrides: &[&str], needles: &[&str]) {
    let m = refusal(name, overrides);
    for n in needles {
        assert!(m.contains(n), "{name} {overrides:?}: message {m:?} lacks {n:?}");
    }
}

#[test]
fn every_built_in_scene_builds() {
    for (name, text) in SCENES {
        let scene = Scene::from_toml(text, &[]).unwrap_or_else(|e| panic!("{name}: {e}"));
        Model::build(&scene).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[test]
fn a_scene_name_must_be_a_plain_file_name() {
    assert_refused("patch-test", &["name=\"../../x\""], &["name = \"../../x\"", "plain file name"]);
    assert_refused("patch-test", &["name=\"a/b\""], &["plain file name"]);
    assert_refused("patch-test", &["name=\"a\\u0007b\""], &["control characters"]);
    let long = format!("name=\"{}\"", "n".repeat(101));
    assert_refused("patch-test", &[&long], &["longer than 100"]);
}

#[test]
fn a_lining_thinner_than_one_particle_is_refused() {
    // on the lattice; the fitted layout (the scene's default) lays layers across any thickness
    assert_refused(
        "lined-circular",
        &["case.lining_thickness=0.01", "domain.layout=\"lattice\""],
        &["case.lining_thickness = 0.01", "domain.dx"],
    );
}

#[test]
fn a_hole_smaller_than_the_spacing_paints_nothing_and_is_refused() {
    assert_refused("kirsch", &["case.radius=1e-9"], &["region \"hole\"", "paints no particle"]);
}

#[test]
fn a_hole_that_leaves_less_than_a_kernel_support_to_the_edge_is_refused() {
    assert_refused(
        "kirsch",
        &["case.radius=5.99", "domain.layout=\"lattice\""],
        &["region \"hole\"", "kernel support"],
    );
    // the scene's fitted layers refuse it before: their outermost layer reaches the edge
    assert_refused("kirsch", &["case.radius=5.99"], &["domain.layout = \"fitted\"", "kernel support", "model edge"]);
}

#[test]
fn a_region_outside_the_domain_is_refused() {
    let shape = "regions=[{name=\"block\",material=\"block\"},{name=\"away\",shape={shape=\"rectangle\",centre=[50.0,50.0],width=1.0,height=1.0}}]";
    assert_refused("patch-test", &[shape], &["regions[1]", "\"away\"", "paints no particle"]);
}

#[test]
fn duplicate_region_names_are_refused() {
    let twice = "regions=[{name=\"block\",material=\"block\"},{name=\"block\",material=\"block\"}]";
    assert_refused("patch-test", &[twice], &["regions[1].name = \"block\""]);
}

#[test]
fn a_scene_without_solid_is_refused() {
    assert_refused("patch-test", &["regions=[{name=\"air\"}]"], &["no region paints a solid particle"]);
}

#[test]
fn a_tolerance_of_one_or_more_is_refused() {
    assert_refused("kirsch", &["solver.tolerance=1"], &["solver.tolerance = 1", "below 1"]);
}

#[test]
fn non_positive_gravity_is_refused() {
    assert_refused("lined-tunnel", &["case.gravity=-9.81"], &["case.gravity = -9.81"]);
    assert_refused("lined-tunnel", &["case.gravity=0"], &["case.gravity = 0"]);
}

#[test]
fn a_pressure_step_that_needs_too_many_increments_is_refused() {
    assert_refused(
        "lined-tunnel-fracture",
        &["fracture.pressure_step=100"],
        &["fracture.pressure_step = 100", "10000"],
    );
}

#[test]
fn energy_growth_without_its_requirements_is_refused() {
    let fracture = "crack-block-fracture";
    assert_refused(
        fracture,
        &["materials.block.fracture_energy=0"],
        &["materials.block.fracture_energy = 0", "positive"],
    );
    assert_refused(fracture, &["materials.block.fracture_energy=-1"], &["materials.block.fracture_energy = -1"]);
    assert_refused(fracture, &["solver.method=\"relaxation\""], &["fracture.growth = \"energy\"", "solver.method"]);
    assert_refused(fracture, &["fracture.protocol=\"increments\""], &["fracture.growth = \"energy\"", "events"]);
    assert_refused(fracture, &["fracture.release_radius=2"], &["fracture.release_radius = 2", "at least 3"]);
    assert_refused(fracture, &["fracture.growth=\"fast\""], &["fracture.growth", "fast"]);
}

#[test]
fn messages_name_the_key_path_the_value_and_the_line() {
    assert_refused("patch-test", &["materials.block.E=abc"], &["materials.block.E (from --set)", "\"abc\""]);
    assert_refused("patch-test", &["materials.block.E=1e400"], &["materials.block.E = 1e400", "not a finite number"]);
    assert_refused("patch-test", &["materials.new.E=1"], &["materials.new (from --set)", "missing field `nu`"]);
    assert_refused("patch-test", &["solver.kapa=1"], &["solver.kapa (from --set)", "unknown field `kapa`"]);
    let text = "name = \"f\"\n[domain]\nwidth = 1.0\nheight = 1.0\ndx = 0.05\n[solver]\nkapa = 1.0\n";
    let e = Scene::from_toml(text, &[]).expect_err("kapa is no key").to_string();
    assert!(e.contains("solver.kapa (line 7)"), "{e}");
}

/// Runs a built-in scene with overrides in-process (no output): the simulation and the outcome.
fn run(name: &str, overrides: &[&str]) -> (Simulation, RunOutcome) {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(scene_text(name).expect("built-in scene"), &o)
        .unwrap_or_else(|e| panic!("{name} {overrides:?}: {e}"));
    let mut sim = Simulation::new(Model::build(&scene).unwrap_or_else(|e| panic!("{name} {overrides:?}: {e}")));
    let outcome = protocol::run(&mut sim, &mut Silent);
    (sim, outcome)
}

/// κ = h/dx from 1.0 (the paper's choice) to 2.0, both methods: the patch test converges and
/// stays uniform. At κ = 1, 1.5 and 2 lattice neighbours lie exactly on the support's edge;
/// before the pair kernel treated them as outside, round-off made a carrier with W ≈ 1e-48 load
/// one side only ("the loads do not balance … add a support" at dx 0.1) and a 0/0 carrier weight
/// made the direct solve's stiffness NaN ("singular stiffness" at dx 0.05).
#[test]
fn kappa_from_1_to_2_keeps_the_patch_test_uniform() {
    for method in ["direct", "relaxation"] {
        for dx in ["0.1", "0.05"] {
            for kappa in ["1.0", "1.25", "1.5", "1.75", "2.0"] {
                let set =
                    [format!("solver.method=\"{method}\""), format!("domain.dx={dx}"), format!("solver.kappa={kappa}")];
                let set: Vec<&str> = set.iter().map(String::as_str).collect();
                let (sim, outcome) = run("patch-test", &set);
                if let Some(e) = outcome.error {
                    panic!("patch test {set:?}: {e}");
                }
                let worst = patch_deviation(&sim);
                println!("patch test {method} dx {dx} kappa {kappa}: largest deviation {worst:.3e}");
                // measured 2026-12-17: at most 8.9e-9 (direct, round-off of the Newton solve) and
                // 4.9e-6 (relaxation to the scene's tolerance 1e-6); bounds 1e-7 (×11) and 1e-5 (×2)
                let bound = if method == "direct" { 1e-7 } else { 1e-5 };
                assert!(worst <= bound, "{set:?}: largest deviation {worst:.3e} > {bound:e}");
            }
        }
    }
}

/// Runs and expects convergence; the simulation, the stage count and the total steps.
fn converged(name: &str, overrides: &[&str]) -> (Simulation, usize, u64) {
    let started = std::time::Instant::now();
    let (sim, outcome) = run(name, overrides);
    if let Some(e) = &outcome.error {
        panic!("{name} {overrides:?}: {e}");
    }
    let steps = outcome.stages.iter().map(|s| s.steps).sum();
    println!(
        "{name} {overrides:?}: {} stages, {steps} steps, {:.2} s",
        outcome.stages.len(),
        started.elapsed().as_secs_f64()
    );
    (sim, outcome.stages.len(), steps)
}

/// The lined-circular case on the lattice at dx 0.2 (direct): relative L2 error of (σ_rr, σ_θθ) over the
/// lining and the rock ring 2.45 < r < 6.1 m. The defaults give 0.0711 (reference/analytic.toml).
fn lined_circular_error(overrides: &[&str]) -> f64 {
    let set = [&["domain.dx=0.2", "domain.layout=\"lattice\""], overrides].concat();
    let (sim, _, _) = converged("lined-circular", &set);
    let e = polar_error(&sim, &|r| r > 2.45 && r < 6.1);
    println!("  lined-circular {set:?}: relative L2 error {e:.4}");
    e
}

/// ν = 0.4999 (K/G = 5000): the patch test stays exact; on the lined-circular case (rock at
/// ν → 0.5) the direct solve converges but the error grows (volumetric locking of the
/// particle discretisation): it falls with refinement (ν 0.4999: 0.73 at dx 0.2, 0.46 at dx 0.1;
/// ν 0.49: 0.21, 0.15), so a near-incompressible rock needs a fine dx.
#[test]
fn nu_0_4999_converges() {
    let (sim, _, _) = converged("patch-test", &["domain.dx=0.1", "materials.block.nu=0.4999"]);
    let worst = patch_deviation(&sim);
    // measured 2.2e-9 (6 Newton iterations); bound 1e-7
    assert!(worst <= 1e-7, "patch test at nu 0.4999: {worst:.3e}");
    // measured 0.2121 (ν 0.49) and 0.7309 (ν 0.4999); bounds +5 %
    assert!(lined_circular_error(&["materials.rock.nu=0.49"]) <= 0.223);
    assert!(lined_circular_error(&["materials.rock.nu=0.4999"]) <= 0.768);
}

/// Lining/rock stiffness contrast 100 and 10 000 (lining E = 1e12 and 1e14 Pa on rock E = 1e10):
/// the direct solve converges in 2 and 6 Newton iterations (dynamic relaxation needed more than
/// 120 s at 10 000). Measured errors 0.1314 and 0.2370 (0.1113 and 0.1744 at dx 0.1); bounds +5 %.
#[test]
fn stiffness_contrast_100_and_10000_converge() {
    assert!(lined_circular_error(&["materials.lining.E=1.0e12"]) <= 0.138);
    assert!(lined_circular_error(&["materials.lining.E=1.0e14"]) <= 0.249);
}

/// Internal pressure 1 000 MPa (a strain of 3.6 % in the lining): converges (12 Newton
/// iterations, the EOS's curvature); the error against the linear exact solution is 0.1633
/// (1 MPa: 0.0711), from the Mie–Grüneisen EOS's nonlinearity at that compression. Bound +5 %.
#[test]
fn internal_pressure_1000_mpa_converges() {
    assert!(lined_circular_error(&["case.internal_pressure=1.0e9"]) <= 0.172);
}

/// One particle layer of lining (thickness = dx = 0.2 m): converges; measured error 0.0901
/// (the default 0.6 m lining at dx 0.2: 0.0711); bound +5 %. Thinner is refused (see above).
#[test]
fn one_particle_layer_of_lining_converges() {
    assert!(lined_circular_error(&["case.lining_thickness=0.2"]) <= 0.095);
}

/// Depth 10 000 m (σ_v = ρ g d = 250 MPa) on the lined tunnel (30 m model, dx 0.5, all four
/// stages): converges, and the largest stress scales with the in-situ stress as at the
/// scene's 490 m (measured ratios 2.274 and 2.296, 1 % apart; bound 5 %).
#[test]
fn depth_10000_m_converges_and_scales() {
    let ratio = |depth: f64| {
        let d = format!("case.depth={depth:?}");
        let (sim, stages, _) =
            converged("lined-tunnel", &["domain.width=30.0", "domain.height=30.0", "domain.dx=0.5", &d]);
        assert_eq!(stages, 4);
        let rock = &sim.model.scene.materials["rock"];
        let sv = rock.rho * 9.81 * depth;
        let r = sim.largest_stress() / sv;
        println!("  lined tunnel at {depth} m: largest stress {:.4e} Pa = {r:.4} σ_v", sim.largest_stress());
        r
    };
    let (shallow, deep) = (ratio(490.0), ratio(10_000.0));
    assert!((deep / shallow - 1.0).abs() <= 0.05, "ratio {deep:.4} at 10 km, {shallow:.4} at 490 m");
}

/// A crack one spacing long (half-length 0.025 m at dx 0.05 on the lattice): converges, and the pressure it
/// carries still loads the block: largest stress 1.2845e6 Pa (the 0.2 m crack: 1.758e6) against
/// the crack pressure and confinement of 1 MPa. Bounds: at least the 1 MPa applied, at most +5 %.
#[test]
fn a_crack_one_spacing_long_converges() {
    let (sim, _, _) =
        converged("crack-block", &["domain.layout=\"lattice\"", "domain.dx=0.05", "case.crack_half_length=0.025"]);
    let s = sim.largest_stress();
    println!("  crack one spacing long: largest stress {s:.4e} Pa");
    assert!((1.0e6..=1.349e6).contains(&s), "largest stress {s:.4e}");
}

/// Weibull m = 1 (an exponential strength scatter): the fracturing run completes at its
/// `fracture.max_failed`; the weakest particles fail under the confinement alone, so the
/// initiation pressure is 0 (measured; m = 5: 0.875 MPa). Bound: one pressure step, 0.1 MPa.
#[test]
fn weibull_m_1_runs_to_its_failure_limit() {
    let set = ["domain.dx=0.05", "materials.block.weibull_shape=1.0", "fracture.max_failed=6"];
    let (_, outcome) = run("crack-block-fracture", &set);
    if let Some(e) = &outcome.error {
        panic!("{set:?}: {e}");
    }
    let f = outcome.fracture.expect("a fracturing scene");
    let initiation = f.initiation_pressure.expect("a particle failed");
    println!("  Weibull m = 1: initiation {initiation:.3e} Pa, {} failed, {}", f.failures.len(), f.stopped_by);
    // measured: 7 failures (the round that reached the limit failed two), stopped by the limit
    assert!((6..=7).contains(&f.failures.len()), "{} failures", f.failures.len());
    assert!(f.stopped_by.contains("fracture.max_failed"), "{}", f.stopped_by);
    assert!(initiation <= 0.1e6, "initiation {initiation:.3e} Pa");
}

/// Runs `iksph run patch-test` (dx 0.1, relaxation) with `solver.cfl = cfl` into a temporary
/// directory: the exit code, stderr and whether `last-good.vtu` was kept.
fn patch_test_at_cfl(cfl: &str) -> (Option<i32>, String, bool, bool) {
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_iksph"))
        .args(["run", "patch-test", "--quiet", "--set", "domain.dx=0.1", "--set", "solver.method=\"relaxation\""])
        .args(["--set", &format!("solver.cfl={cfl}"), "--out"])
        .arg(dir.path().join("r"))
        .output()
        .unwrap();
    let kept = dir.path().join("r.incomplete/last-good.vtu").is_file();
    let anything = dir.path().read_dir().unwrap().next().is_some();
    (out.status.code(), String::from_utf8_lossy(&out.stderr).into_owned(), kept, anything)
}

/// CFL at the stability limit, dynamic relaxation on the patch test at dx 0.1: 1.8 converges
/// (measured 88 steps, 65 at 1.6; 1.9 crawls through 29 876), 2.0, the largest accepted,
/// blows up (step 47): exit 3 with last-good.vtu and the message naming solver.cfl; above 2 is
/// refused with exit 2 and nothing written.
#[test]
fn cfl_at_the_stability_limit() {
    let (sim, _, steps) = converged("patch-test", &["domain.dx=0.1", "solver.method=\"relaxation\"", "solver.cfl=1.8"]);
    // bound ×2 on the measured 88 steps
    assert!(steps <= 176, "{steps} steps at CFL 1.8");
    let worst = patch_deviation(&sim);
    println!("  CFL 1.8: {steps} steps, largest deviation {worst:.3e}");
    // measured 2.9e-4 of |σ_yy| (CFL 0.3: 3.4e-6; the scene's tolerance 1e-6 bounds the residual
    // force, and the step this large leaves more in the slow modes); bound ×2, 6e-4
    assert!(worst <= 6e-4, "CFL 1.8: largest deviation {worst:.3e}");
    let (code, err, kept, _) = patch_test_at_cfl("2.0");
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("likely cause: energy growth: solver.cfl = 2 too large"), "{err}");
    assert!(kept, "a blown-up run keeps its last good state");
    let (code, err, _, anything) = patch_test_at_cfl("2.01");
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("solver.cfl = 2.01 must not exceed 2"), "{err}");
    assert!(!anything, "nothing written after bad input");
}
