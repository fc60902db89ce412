//! The fitted particle layout (`domain.layout = "fitted"`, issue 11): particles in layers along
//! the curved outlines, blending into the lattice. Linear exactness on the new distribution
//! (a uniform stress with its tractions stays uniform in every particle; a linear displacement
//! gives its exact strain) and the geometry of the layers.

mod common;

use common::patch_deviation;
use iksph::config::{Scene, builtin};
use iksph::model::Model;
use iksph::model::layout::Family;
use iksph::protocol::{self, Silent};
use iksph::sph::Simulation;
use iksph::sph::particles::Phase;

/// The built-in patch test with a circular inclusion of the same material, so that the fitted
/// layers and their blend into the lattice lie inside the loaded block.
fn patch_with_inclusion(overrides: &[&str]) -> Simulation {
    let text = format!(
        "{}\n[[regions]]\nname = \"inclusion\"\nmaterial = \"block\"\nshape = {{ shape = \"circle\", centre = [0.0, 0.0], radius = 0.15 }}\n",
        builtin::scene_text("patch-test").expect("built-in scene")
    );
    let mut o: Vec<String> = vec!["domain.layout=\"fitted\"".into(), "domain.fitted_layers=3".into()];
    o.extend(overrides.iter().map(|s| s.to_string()));
    let scene = Scene::from_toml(&text, &o).expect("valid scene");
    Simulation::new(Model::build(&scene).expect("model"))
}

fn built(name: &str, overrides: &[&str]) -> Model {
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(builtin::scene_text(name).expect("built-in"), &overrides).expect("valid scene");
    Model::build(&scene).expect("model")
}

/// Whether a particle sits off the lattice (a layer particle).
fn off_lattice(model: &Model, x: [f64; 2]) -> bool {
    let l = &model.lattice;
    (0..2).any(|a| {
        let t = (x[a] - l.origin[a]) / l.dx - 0.5;
        (t - t.round()).abs() > 1e-6
    })
}

/// The inclusion's layers at the lattice spacing, and graded from 0.02 m at the circle to dx.
const LAYOUTS: [&[&str]; 2] = [&[], &["domain.near_dx=0.02", "domain.fitted_layers=1"]];

#[test]
fn patch_test_is_uniform_in_every_fitted_particle() {
    // measured 1.3e-9 (layers at dx) and 5.0e-9 (graded, 0.02 m at the circle) of |σ_yy|, dx
    // 0.05; the issue asks for 1e-6. Without the own-stress balance of the deficiency
    // (forces::carrier_load::balancing_stress) the ungraded layout gave 1.3e-1.
    for layout in LAYOUTS {
        let mut sim = patch_with_inclusion(layout);
        let layered = (0..sim.model.particles.len())
            .filter(|&i| off_lattice(&sim.model, sim.model.particles.reference[i]))
            .count();
        assert!(layered > 100, "the inclusion is laid in layers");
        protocol::run(&mut sim, &mut Silent).into_result().expect("converges");
        let worst = patch_deviation(&sim);
        println!("fitted patch test {layout:?}: {layered} layer particles, largest deviation {worst:.3e} of |σ_yy|");
        assert!(worst < 1e-6, "{layout:?}: {worst:.3e}");
    }
}

#[test]
fn a_crack_under_its_own_pressure_in_a_hydrostatic_field_is_invisible_on_fitted_crack_layers() {
    // the patch test loaded hydrostatically, σ = −2 MPa I, with a horizontal crack carrying 2 MPa
    // water: the uniform field is exact, and the water carrier −p I equals the stress, so the
    // stadium layers, the rings about the tips, the cut pairs and their carriers must leave it
    // uniform in every particle (issue 11 items 3 and 4); dx 0.025 m. Measured 2026-12-20: 1.2e-9 on the
    // lattice, 4.5e-9 graded from dx/5 at the faces, of |σ|. (Under the patch test's own
    // σ_xx = −1 MPa the carriers differ from the stress in σ_xx; their pairs at the tips then
    // miss it by 6 % of |σ_yy| on the lattice, a limit of the carrier approach at a tip.)
    let text = format!(
        "{}\n[[cracks]]\na = [-0.15, 0.0]\nb = [0.15, 0.0]\npressure = 2.0e6\n",
        builtin::scene_text("patch-test").expect("built-in scene")
    );
    let hydrostatic =
        ["domain.dx=0.025", "boundary.left.traction=[2.0e6, 0.0]", "boundary.right.traction=[-2.0e6, 0.0]"];
    let fitted = ["domain.layout=\"fitted\"", "domain.near_dx=0.005", "domain.fitted_layers=1"];
    for layout in [&["domain.layout=\"lattice\""][..], &fitted] {
        let o: Vec<String> = hydrostatic.iter().chain(layout).map(|s| s.to_string()).collect();
        let scene = Scene::from_toml(&text, &o).expect("valid scene");
        let mut sim = Simulation::new(Model::build(&scene).expect("model"));
        let layered = (0..sim.model.particles.len())
            .filter(|&i| off_lattice(&sim.model, sim.model.particles.reference[i]))
            .count();
        protocol::run(&mut sim, &mut Silent).into_result().expect("converges");
        let worst = sim
            .model
            .particles
            .stress
            .iter()
            .map(|s| (s.xx + 2e6).abs().max((s.yy + 2e6).abs()).max(s.xy.abs()) / 2e6)
            .fold(0.0, f64::max);
        println!(
            "pressurised crack in a hydrostatic field {layout:?}: {layered} layer particles, largest deviation {worst:.3e} of |σ|"
        );
        assert!(worst < 1e-6, "{layout:?}: {worst:.3e}");
    }
}

#[test]
fn a_linear_displacement_gives_its_exact_strain_on_fitted_particles() {
    // away from the edges (whose ghosts mirror the displacement) the corrected gradient is
    // exact for a linear field on any distribution: measured 1.2e-7 relative on both layouts,
    // the EOS's curvature at strains of 3e-6 (a linear EOS gives round-off)
    for layout in LAYOUTS {
        let mut o = vec!["solver.hourglass=0"];
        o.extend_from_slice(layout);
        let mut sim = patch_with_inclusion(&o);
        sim.evaluate();
        let p = &sim.model.particles;
        let grad = [[2.0e-6, -1.0e-6], [0.5e-6, -3.0e-6]];
        let du: Vec<[f64; 2]> = p
            .reference
            .iter()
            .map(|x| [grad[0][0] * x[0] + grad[0][1] * x[1], grad[1][0] * x[0] + grad[1][1] * x[1]])
            .collect();
        let before = p.stress.clone();
        let (g, k) = (p.shear_modulus[0], p.bulk_modulus[0]);
        sim.apply_displacement(&du).expect("finite");
        let p = &sim.model.particles;
        let (exx, eyy, exy) = (grad[0][0], grad[1][1], 0.5 * (grad[0][1] + grad[1][0]));
        let vol = exx + eyy;
        let expected = [k * vol + 2.0 * g * (exx - vol / 3.0), k * vol + 2.0 * g * (eyy - vol / 3.0), 2.0 * g * exy];
        let scale = expected.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let support = sim.model.kernel.support() * sim.model.smoothing_length;
        let mut worst = 0.0f64;
        let mut checked = 0;
        for (i, b) in before.iter().enumerate() {
            let x = p.reference[i];
            if p.phase[i] != Phase::Solid || x[0].abs().max(x[1].abs()) > 0.5 - support {
                continue;
            }
            let ds = [p.stress[i].xx - b.xx, p.stress[i].yy - b.yy, p.stress[i].xy - b.xy];
            worst = worst.max((0..3).map(|c| (ds[c] - expected[c]).abs()).fold(0.0, f64::max) / scale);
            checked += 1;
        }
        println!("linear field on fitted particles {layout:?}: {checked} particles, largest strain error {worst:.3e}");
        assert!(checked > 150 && worst < 1e-5, "{layout:?}: {worst:.3e}");
    }
}

#[test]
fn the_outlines_lie_midway_between_particle_layers() {
    // lined tunnel: the excavation outline (offset 0) and the lining's inner outline (offset
    // −0.6 m) must be particle boundaries, not staircases: no particle closer to either than
    // half a layer; across the lining two layers at dx 0.3 without grading, ten with the scene's
    // near_dx = 0.06
    let family = Family::Horseshoes { centre: [0.0, 0.0], span: 6.1, height: 7.8 };
    for (near, layers) in [(0.3, 2), (0.06, 10)] {
        let model = built("lined-tunnel", &["domain.dx=0.3", &format!("domain.near_dx={near}")]);
        assert_eq!(model.scene.domain.layout, iksph::config::Layout::Fitted);
        let p = &model.particles;
        let lining = model.regions.iter().position(|r| r.name == "lining").expect("lining region");
        let half = 0.3 / layers as f64;
        let mut offsets: Vec<f64> = Vec::new();
        for i in 0..p.len() {
            let c = family.offset_of(p.reference[i]);
            for outline in [0.0, -0.6] {
                assert!((c - outline).abs() > half - 1e-9, "particle {i} at offset {c} is on an outline");
            }
            if p.region[i] as usize == lining {
                assert!(c > -0.6 && c < 0.0, "lining particle {i} at offset {c}");
                offsets.push((c * 1e6).round() / 1e6);
            }
        }
        offsets.sort_by(f64::total_cmp);
        offsets.dedup();
        let expected: Vec<f64> =
            (0..layers).map(|k| ((-0.6 + (k as f64 + 0.5) * 2.0 * half) * 1e6).round() / 1e6).collect();
        assert_eq!(offsets, expected, "{layers} layers across the lining");
    }
}

#[test]
fn fitted_layers_are_mirror_symmetric_and_fill_the_domain() {
    // every particle has its mirror image about x = 0 (the horseshoe's axis), and the volumes
    // add up to the model area: measured |Σ V − W H| / (W H) = 7.9e-5 (the Shepard-normalised
    // blend)
    let model = built("lined-tunnel", &["domain.dx=0.5"]);
    let p = &model.particles;
    let mut keys: Vec<(i64, i64)> =
        p.reference.iter().map(|x| ((x[0] * 1e6).round() as i64, (x[1] * 1e6).round() as i64)).collect();
    keys.sort_unstable();
    for x in &p.reference {
        let mirror = ((-x[0] * 1e6).round() as i64, (x[1] * 1e6).round() as i64);
        assert!(keys.binary_search(&mirror).is_ok(), "no mirror image of {x:?}");
    }
    let area = model.scene.domain.width * model.scene.domain.height;
    let total: f64 = p.volume.iter().sum();
    println!("fitted lined tunnel dx 0.5: Σ V / (W H) − 1 = {:.3e}", total / area - 1.0);
    assert!((total / area - 1.0).abs() < 1e-3);
}

#[test]
fn the_crack_lies_between_particle_layers_and_its_tips_inside_rings() {
    // crack block, the scene's fitted layers and layers at dx: no particle within half the near
    // spacing of the crack line, the innermost layer at ±near/2 along the faces, the layout and
    // the volumes mirror-symmetric about both axes (layers at dx put a layer exactly 1.5 dx from
    // the band edge, where the blend's volume normalisation once decided mirror images apart by
    // rounding: a net force of 18 N that dynamic relaxation could not settle), and the volumes
    // fill the block
    for overrides in [&[][..], &["domain.dx=0.02", "domain.near_dx=0.02"]] {
        let model = built("crack-block", overrides);
        let (a, near) = (0.1, model.scene.domain.near_spacing());
        let family = Family::Segment { a: [-a, 0.0], b: [a, 0.0] };
        let p = &model.particles;
        let mut faces = 0;
        for x in &p.reference {
            let c = family.offset_of(*x);
            assert!(c > 0.5 * near - 1e-12, "particle at {x:?} lies {c} m from the crack");
            if (c - 0.5 * near).abs() < 1e-12 && x[0].abs() < a {
                faces += 1;
            }
        }
        assert!(faces as f64 > 0.9 * 4.0 * a / near, "{overrides:?}: {faces} particles on the faces' layers");
        let key = |x: f64, y: f64| ((x * 1e9).round() as i64, (y * 1e9).round() as i64);
        let index: std::collections::HashMap<(i64, i64), usize> =
            p.reference.iter().enumerate().map(|(i, x)| (key(x[0], x[1]), i)).collect();
        assert_eq!(index.len(), p.len(), "two particles at one place");
        for (i, x) in p.reference.iter().enumerate() {
            for m in [key(-x[0], x[1]), key(x[0], -x[1])] {
                let j = *index.get(&m).unwrap_or_else(|| panic!("{overrides:?}: no mirror image of {x:?}"));
                assert!((p.volume[i] - p.volume[j]).abs() < 1e-12 * p.volume[i], "{overrides:?}: volumes at {x:?}");
            }
        }
        let total: f64 = p.volume.iter().sum();
        println!("fitted crack block {overrides:?}: {} particles, Σ V − 1 = {:.3e}", p.len(), total - 1.0);
        assert!((total - 1.0).abs() < 1e-3);
    }
}
