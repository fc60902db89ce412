//! Degenerate and extreme scenes (run with `cargo test --release --test extremes`): each is
//! refused with a message that names the key, the value and why (the CLI turns these into
//! exit code 2 with nothing written), in milliseconds, before any step.

use iksph::config::Scene;
use iksph::config::builtin::{SCENES, scene_text};
use iksph::model::Model;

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
