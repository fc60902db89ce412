//! Degenerate and extreme scenes (run with `cargo test --release --test extremes`). The
//! degenerate ones are refused with a message that names the key, the value and why (the CLI
//! turns these into exit code 2 with nothing written), in milliseconds, before any step. The
//! extremes that are supported run at a coarse dx in seconds and assert their documented
//! outcome (README, "Supported extremes"): converged within a bound that is the measured value
//! plus the margin stated beside it, or stopped with exit code 3 and a kept snapshot.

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
    assert_refused("lined-circular", &["case.lining_thickness=0.01"], &["case.lining_thickness = 0.01", "domain.dx"]);
}

#[test]
fn a_hole_smaller_than_the_spacing_paints_nothing_and_is_refused() {
    assert_refused("kirsch", &["case.radius=1e-9"], &["region \"hole\"", "paints no particle"]);
}

#[test]
fn a_hole_that_leaves_less_than_a_kernel_support_to_the_edge_is_refused() {
    assert_refused("kirsch", &["case.radius=5.99"], &["region \"hole\"", "kernel support"]);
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

/// Largest deviation of the patch test's stress from the applied (σx, σy) = (−1, −2) MPa, over
/// |σy| = 2 MPa, in any particle (edges included).
fn patch_deviation(sim: &Simulation) -> f64 {
    let p = &sim.model.particles;
    (0..p.len())
        .map(|i| {
            let s = p.stress[i];
            (s.xx + 1e6).abs().max((s.yy + 2e6).abs()).max(s.xy.abs()) / 2e6
        })
        .fold(0.0, f64::max)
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
