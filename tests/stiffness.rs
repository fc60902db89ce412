//! The assembled stiffness K = −∂f/∂u of the SPH force operator (issue 10): symmetric, zero on
//! rigid motions of a model without supports, and equal to the force operator's directional
//! derivative, on every built-in elastic case at coarse resolution and after topology changes.

use iksph::config::{Scene, builtin};
use iksph::model::Model;
use iksph::sph::Simulation;
use iksph::sph::particles::Phase;

/// The simulation of a built-in scene at the start of its first stage, then with stage k's
/// topology (births and deaths, unrelaxed).
fn at_stage(name: &str, overrides: &[&str], stage: usize) -> Simulation {
    let text = builtin::scene_text(name).expect("built-in scene");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(text, &overrides).expect("valid scene");
    let mut sim = Simulation::new(Model::build(&scene).expect("model"));
    let stages = sim.model.stages.clone();
    sim.model.apply_stage(&stages[0]);
    for s in &stages[1..=stage] {
        sim.change_topology(|m| m.apply_stage(s));
    }
    sim.start_stage();
    sim
}

/// A deterministic pseudo-random displacement of amplitude `amp` on the solids.
fn random_displacement(sim: &Simulation, amp: f64, seed: u64) -> Vec<[f64; 2]> {
    let p = &sim.model.particles;
    let mut state = seed;
    let mut next = || {
        state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    (0..p.len()).map(|i| if p.phase[i] == Phase::Solid { [amp * next(), amp * next()] } else { [0.0; 2] }).collect()
}

fn norm(v: &[[f64; 2]]) -> f64 {
    v.iter().map(|a| a[0] * a[0] + a[1] * a[1]).sum::<f64>().sqrt()
}

/// (scene, overrides, stage). The lined tunnel's, Kirsch's, the lined circular tunnel's and
/// the crack block's scenes lay fitted, graded layers (the lined circular tunnel's K with the
/// interface strain's map; the crack block's in rings about the tips); Kirsch, the crack block
/// and the lined tunnel are also run on the lattice.
const CASES: [(&str, &[&str], usize); 10] = [
    ("patch-test", &["domain.dx = 0.1"], 0),
    ("kirsch", &["domain.dx = 0.4", "domain.layout = \"lattice\""], 0),
    (
        "kirsch",
        &["domain.dx = 0.4", "domain.layout = \"fitted\"", "domain.near_dx = 0.2", "domain.fitted_layers = 1"],
        0,
    ),
    ("lined-circular", &["domain.dx = 0.2"], 0),
    ("crack-block", &["domain.dx = 0.02", "domain.near_dx = 0.005"], 0),
    ("crack-block", &["domain.dx = 0.02", "domain.layout = \"lattice\""], 0),
    ("lined-tunnel", &["domain.dx = 0.5"], 1),
    ("lined-tunnel", &["domain.dx = 0.5"], 2),
    ("lined-tunnel", &["domain.dx = 0.5", "domain.layout = \"lattice\""], 1),
    ("lined-tunnel", &["domain.dx = 0.5", "domain.layout = \"lattice\""], 2),
];

#[test]
fn stiffness_is_the_directional_derivative_of_the_force() {
    // measured ‖f(0) − f(u) − K u‖ / ‖K u‖ = 1.5e-8 – 1.2e-7 (the graded lined tunnel) at
    // |u| = 1e-7 dx (the EOS's curvature); the issue asks for 1e-6
    for (name, overrides, stage) in CASES {
        let mut sim = at_stage(name, overrides, stage);
        let k = sim.stiffness();
        let f0 = sim.force.clone();
        let u = random_displacement(&sim, 1e-7 * sim.model.lattice.dx, 7);
        let ku = k.apply(&u);
        sim.apply_displacement(&u).expect("finite");
        let df: Vec<[f64; 2]> =
            f0.iter().zip(&sim.force).zip(&ku).map(|((a, b), c)| [a[0] - b[0] - c[0], a[1] - b[1] - c[1]]).collect();
        let rel = norm(&df) / norm(&ku);
        println!("{name} stage {stage}: ‖f(0) − f(u) − K u‖/‖K u‖ = {rel:.3e}");
        assert!(rel < 1e-6, "{name} stage {stage}: {rel:.3e}");
    }
}

#[test]
fn the_energy_hessian_is_symmetric_and_only_the_named_terms_are_not() {
    // K less its three unsymmetric terms (the traction ghosts' coupling, the own-stress balance
    // of the deficiency, the interface particles' own-side strain) is the Hessian of the elastic and hourglass energy: measured asymmetry
    // 1.4e-16 – 3.6e-16. K itself: 8.3e-2 with traction edges (their corners), 3.1e-5 on kirsch's
    // lattice (the cut cells at the hole are irregular), 2e-2 on fitted layers.
    for (name, overrides, stage) in CASES {
        let sim = at_stage(name, overrides, stage);
        let (full, energy) = (sim.stiffness().asymmetry(), sim.preconditioner_stiffness(false).asymmetry());
        println!("{name} {overrides:?} stage {stage}: asymmetry of K {full:.3e}, of the energy Hessian {energy:.3e}");
        assert!(energy < 1e-12, "{name} {overrides:?} stage {stage}: {energy:.3e}");
    }
}

#[test]
fn rigid_motions_cost_nothing_on_a_model_without_supports() {
    // the crack block has traction edges only: translations and the rotation about any point
    // (in the kernel configuration) leave every force unchanged
    let sim = at_stage("crack-block", &["domain.dx = 0.02"], 0);
    assert!(!sim.model.boundary.restrains_rigid_motion());
    let k = sim.stiffness();
    let x = sim.kernel_configuration();
    let p = &sim.model.particles;
    let solid = |i: usize| p.phase[i] == Phase::Solid;
    let scale = (0..p.len()).filter_map(|i| k.block(i, i)).map(|b| b[0][0].abs()).fold(0.0, f64::max);
    let modes: [Box<dyn Fn(usize) -> [f64; 2]>; 3] =
        [Box::new(|_| [1.0, 0.0]), Box::new(|_| [0.0, 1.0]), Box::new(|i| [-(x[i][1] - 0.1), x[i][0] + 0.3])];
    for (k_mode, mode) in modes.iter().enumerate() {
        let u: Vec<[f64; 2]> = (0..p.len()).map(|i| if solid(i) { mode(i) } else { [0.0; 2] }).collect();
        let rel = norm(&k.apply(&u)) / (scale * norm(&u));
        println!("rigid mode {k_mode}: ‖K φ‖ / (max K_ii ‖φ‖) = {rel:.3e}");
        assert!(rel < 1e-12, "mode {k_mode}: {rel:.3e}");
    }
    // and a stretch does cost something
    let u: Vec<[f64; 2]> = (0..p.len()).map(|i| if solid(i) { [x[i][0], 0.0] } else { [0.0; 2] }).collect();
    assert!(norm(&k.apply(&u)) > 1e-3 * scale * norm(&u));
}

/// The rows of a patch (`Simulation::stiffness_rows`, the release of a trial failure) are the
/// rows of the whole K, with only the intermediate rows the patch reaches computed; the rows
/// outside it are empty.
#[test]
fn patch_rows_are_the_rows_of_the_whole_stiffness() {
    for (name, overrides, stage) in CASES {
        let sim = at_stage(name, overrides, stage);
        let p = &sim.model.particles;
        let whole = sim.stiffness();
        // patches about the first, the last and two solids between (by index: at the model's
        // edges, its supports, its interfaces and inside)
        let solids: Vec<usize> = (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid).collect();
        for k in [0, solids.len() / 3, 2 * solids.len() / 3, solids.len() - 1] {
            let centre = p.reference[solids[k]];
            let reach = 6.0 * sim.model.spacing(solids[k]);
            let rows: Vec<bool> = (0..p.len())
                .map(|i| {
                    let x = p.reference[i];
                    p.phase[i] == Phase::Solid && (x[0] - centre[0]).hypot(x[1] - centre[1]) <= reach
                })
                .collect();
            let patch = sim.stiffness_rows(&rows);
            for (i, &in_patch) in rows.iter().enumerate() {
                let got: Vec<_> = patch.row(i).collect();
                if in_patch {
                    assert_eq!(got, whole.row(i).collect::<Vec<_>>(), "{name} {overrides:?}: row {i}");
                } else {
                    assert!(got.is_empty(), "{name}: row {i} outside the patch");
                }
            }
        }
    }
}

/// K u without assembling K (`Simulation::stiffness_product`, the refinement of a trial's kept
/// patch LUs) is the assembled K's product, on every row and on a patch's rows, to round-off.
#[test]
fn the_product_without_assembly_is_the_assembled_product() {
    let mut worst = 0.0f64;
    for (name, overrides, stage) in CASES {
        let sim = at_stage(name, overrides, stage);
        let p = &sim.model.particles;
        let u = random_displacement(&sim, 1e-3 * sim.model.lattice.dx, 11);
        let whole = sim.stiffness().apply(&u);
        let scale = norm(&whole);
        let error = |a: &[[f64; 2]], b: &[[f64; 2]]| {
            a.iter().zip(b).map(|(x, y)| (x[0] - y[0]).hypot(x[1] - y[1])).fold(0.0, f64::max) / scale
        };
        let all = error(&sim.stiffness_product(&sim.stiffness_product_plan(None), &u), &whole);
        // a patch about a solid a third of the way through: u on the patch only, as a trial's
        let solids: Vec<usize> = (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid).collect();
        let c = solids[solids.len() / 3];
        let (centre, reach) = (p.reference[c], 6.0 * sim.model.spacing(c));
        let rows: Vec<bool> = (0..p.len())
            .map(|i| {
                let x = p.reference[i];
                p.phase[i] == Phase::Solid && (x[0] - centre[0]).hypot(x[1] - centre[1]) <= reach
            })
            .collect();
        let on_patch: Vec<[f64; 2]> = (0..p.len()).map(|i| if rows[i] { u[i] } else { [0.0; 2] }).collect();
        let plan = sim.stiffness_product_plan(Some(&rows));
        let patch = error(&sim.stiffness_product(&plan, &on_patch), &sim.stiffness_rows(&rows).apply(&on_patch));
        println!(
            "{name} {overrides:?} stage {stage}: max |Δ(K u)| / ‖K u‖ = {all:.2e} (all rows), {patch:.2e} (patch)"
        );
        worst = worst.max(all).max(patch);
    }
    // measured 5.7e-18 – 8.3e-17 (the sums' order) on these cases; a wrong or missing term
    // leaves an entry of its own size, above 1e-3 of the norm at these sizes
    assert!(worst < 1e-13, "{worst:.3e}");
}
