//! Verification against exact solutions (cases.md "Analytic anchors"): the patch
//! test, the lined circular tunnel and Kirsch. Measured errors and their bounds
//! (measured value + stated margin) are kept in `reference/analytic.toml`.

mod common;

use common::{patch_deviation, polar, polar_error};
use iksph::config::Scene;
use iksph::config::builtin;
use iksph::model::Model;
use iksph::protocol::{self, Silent};
use iksph::sph::Simulation;
use iksph::sph::particles::Phase;

fn run(name: &str, overrides: &[&str]) -> Simulation {
    let text = builtin::scene_text(name).expect("built-in scene");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(text, &overrides).expect("valid scene");
    let mut sim = Simulation::new(Model::build(&scene).expect("model"));
    protocol::run(&mut sim, &mut Silent).into_result().expect("converges");
    sim
}

fn reference() -> toml::Table {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/reference/analytic.toml"))
        .expect("reference/analytic.toml");
    toml::from_str(&text).expect("valid TOML")
}

fn bound(table: &toml::Table, path: &str) -> f64 {
    let mut v = table.get(path.split('.').next().unwrap()).expect(path);
    for part in path.split('.').skip(1) {
        let next = match part.parse::<usize>() {
            Ok(k) => v.get(k),
            Err(_) => v.get(part),
        };
        v = next.unwrap_or_else(|| panic!("reference/analytic.toml has no {path}"));
    }
    v.as_float().unwrap_or_else(|| panic!("{path} is not a number"))
}

#[test]
fn patch_test_is_uniform_in_every_particle() {
    let sim = run("patch-test", &[]);
    let worst = patch_deviation(&sim);
    println!("patch test: largest deviation {:.3e} of |σ_yy| (edges included)", worst);
    assert!(worst <= 0.005, "issue 2: uniform to within 0.5 % in every particle; got {worst:.3e}");
    assert!(worst <= bound(&reference(), "patch.max_relative_deviation_bound"));
}

#[test]
fn patch_test_without_correction_is_worse() {
    let sim = run("patch-test", &["solver.correction=false"]);
    let p = &sim.model.particles;
    let worst = (0..p.len())
        .map(|i| ((p.stress[i].yy + 2e6).abs()).max((p.stress[i].xx + 1e6).abs()) / 2e6)
        .fold(0.0, f64::max);
    println!("patch test without kernel-gradient correction: largest deviation {worst:.3e}");
    assert!(worst >= bound(&reference(), "patch.without_correction_lower_bound"));
}

/// Lined circular tunnel: lining a = 2.45, b = 3.05 m, rock III, p = 1 MPa, exact tractions on
/// the edges of a 12 m model. Errors over the lining (a < r < b) and the rock ring b < r < 2b,
/// on the regular lattice with its staircased interface.
#[test]
fn lined_circular_converges_to_the_exact_solution() {
    let reference = reference();
    let mut previous = f64::INFINITY;
    for (k, dx) in ["0.2", "0.1", "0.05"].iter().enumerate() {
        let sim = run("lined-circular", &[&format!("domain.dx={dx}"), "domain.layout=\"lattice\""]);
        let h = sim.model.smoothing_length;
        let all = polar_error(&sim, &|r| r > 2.45 && r < 6.1);
        let lining = polar_error(&sim, &|r| r > 2.45 && r < 3.05);
        let rock = polar_error(&sim, &|r| r > 3.05 && r < 6.1);
        let away = polar_error(&sim, &|r| r > 2.45 && r < 6.1 && (r - 3.05).abs() > h);
        println!(
            "lined-circular dx = {dx}: relative L2 error all {all:.4}, lining {lining:.4}, rock {rock:.4}, \
             beyond h = {h:.3} m of the rock-lining interface {away:.4}"
        );
        assert!(all < previous, "error must decrease with refinement");
        previous = all;
        assert!(all <= bound(&reference, &format!("lined_circular.all_bound.{k}")));
        assert!(away <= bound(&reference, &format!("lined_circular.away_from_interface_bound.{k}")));
        if k == 2 {
            assert!(all <= 0.05, "issue 2: at most 5 % at the finest CI resolution");
        }
    }
}

/// Kirsch: hole radius 3.05 m, far field σx = −1 MPa, σy = −2 MPa, exact edge tractions.
/// The hoop stress of the particles nearest the hole (the first solid ring, r < a + dx), on
/// the regular lattice and its cut cells at the hole.
#[test]
fn kirsch_hoop_stress_at_the_hole() {
    let reference = reference();
    for (k, dx) in ["0.1", "0.05"].iter().enumerate() {
        let sim = run("kirsch", &[&format!("domain.dx={dx}"), "domain.layout=\"lattice\""]);
        let exact = sim.model.exact.as_ref().unwrap();
        let p = &sim.model.particles;
        let d: f64 = dx.parse().unwrap();
        let (mut num, mut den, mut worst) = (0.0, 0.0, 0.0f64);
        let mut count = 0;
        for i in 0..p.len() {
            let x = p.reference[i];
            let r = x[0].hypot(x[1]);
            if p.phase[i] != Phase::Solid || r > 3.05 + d {
                continue;
            }
            let (_, t) = polar(&p.stress[i], x);
            let (_, et) = polar(&exact(x), x);
            num += (t - et).powi(2);
            den += et * et;
            worst = worst.max((t - et).abs() / 5e6);
            count += 1;
        }
        let rel = (num / den).sqrt();
        println!(
            "kirsch dx = {dx}: {count} particles nearest the hole, hoop stress relative L2 error {rel:.4}, \
             largest error {worst:.4} of the peak |σθ| = 5 MPa; field error (r < 6.1) {:.4}",
            polar_error(&sim, &|r| r < 6.1)
        );
        assert!(rel <= bound(&reference, &format!("kirsch.hoop_bound.{k}")));
        if k == 1 {
            assert!(rel <= 0.05, "issue 2: within 5 % at the finest CI resolution");
        }
    }
}

/// Fitted layers graded to dx/2 at the outlines (the scenes' grading: 0.05 m at their default
/// dx = 0.1 m) at dx = 0.2, 0.1, 0.05 m: Kirsch (hoop and radial stress of the field
/// a < r < 6.1 m and of the solid within dx/2 of the hole, the first layer) and the lined
/// circular tunnel (lining and rock ring 2.45 < r < 6.1 m, and the lining alone), against the
/// exact solutions, with the observed order. Measured values and bounds in
/// `reference/analytic.toml` `[fitted]`; the lattice's at the same dx are above (Kirsch field
/// 0.90 %, lined circular 5.1 % at dx 0.1). At the default resolution (the middle level) issue
/// 11 asks for the fields within 1 % and Kirsch's ring within 2 %.
#[test]
fn fitted_graded_layers_converge_to_the_exact_solutions() {
    let reference = reference();
    let mut previous = [f64::INFINITY; 4];
    let mut errors = Vec::new();
    for (k, dx) in [0.2, 0.1, 0.05].into_iter().enumerate() {
        let graded =
            [format!("domain.dx={dx}"), "domain.layout=\"fitted\"".into(), format!("domain.near_dx={}", dx / 2.0)];
        let graded: Vec<&str> = graded.iter().map(String::as_str).collect();
        let sim = run("kirsch", &graded);
        let field = polar_error(&sim, &|r| r > 3.05 && r < 6.1);
        let ring = polar_error(&sim, &|r| r > 3.05 && r < 3.05 + dx / 2.0);
        let sim = run("lined-circular", &graded);
        let all = polar_error(&sim, &|r| r > 2.45 && r < 6.1);
        let lining = polar_error(&sim, &|r| r > 2.45 && r < 3.05);
        println!(
            "fitted dx {dx}, graded to {}: kirsch field {field:.4}, ring {ring:.4}; lined-circular all {all:.4}, lining {lining:.4}",
            dx / 2.0
        );
        for (m, (name, e)) in [
            ("kirsch_field", field),
            ("kirsch_ring", ring),
            ("lined_circular_all", all),
            ("lined_circular_lining", lining),
        ]
        .into_iter()
        .enumerate()
        {
            assert!(e <= bound(&reference, &format!("fitted.{name}_bound.{k}")), "{name} at dx {dx}: {e}");
            // past dx 0.1 only Kirsch's field still converges: the ring and the lined circular
            // tunnel sit on the curved faces' floor of 0.7–1 % (reference/analytic.toml)
            if k == 1 || m == 0 {
                assert!(e < previous[m], "{name} must decrease with refinement: {e} at dx {dx} after {}", previous[m]);
            }
            previous[m] = e;
        }
        if k == 1 {
            assert!(field <= 0.01 && ring <= 0.02, "issue 11 at Kirsch's default resolution: {field}, {ring}");
            assert!(all <= 0.01, "issue 11 at the lined circular tunnel's default resolution: {all}");
        }
        errors.push([field, ring, all, lining]);
    }
    let order = |m: usize| (errors[0][m] / errors[2][m]).ln() / 4f64.ln();
    println!(
        "observed order (dx 0.2 to 0.05): kirsch field {:.2}, ring {:.2}; lined-circular all {:.2}, lining {:.2}",
        order(0),
        order(1),
        order(2),
        order(3)
    );
}
