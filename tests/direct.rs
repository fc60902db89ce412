//! The direct solve against dynamic relaxation (issue 10): on every built-in elastic case the
//! equilibrium of `solver.method = "direct"` and of relaxation at a tight tolerance (1e-7) agree
//! in stress to 1e-4 relative L2; the direct solve reaches round-off in a few iterations.

mod common;

use iksph::config::{Scene, builtin};
use iksph::model::Model;
use iksph::protocol::{self, Silent};
use iksph::sph::Simulation;
use iksph::sph::particles::Phase;

fn run(name: &str, overrides: &[&str]) -> Simulation {
    let text = builtin::scene_text(name).expect("built-in scene");
    let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(text, &overrides).expect("valid scene");
    let mut sim = Simulation::new(Model::build(&scene).expect("model"));
    let stages = protocol::run(&mut sim, &mut Silent).into_result().expect("converges");
    for s in &stages {
        if s.method == "direct" && s.direct.is_some() {
            // round-off in a few Newton iterations (measured: 3 on every case)
            assert!(
                s.residual < 1e-9 && s.steps <= 6,
                "{name} {}: {} iterations to {:.2e}",
                s.name,
                s.steps,
                s.residual
            );
        }
        println!(
            "  {name} {}: {} {} steps, residual {:.2e}, {:.2} s",
            s.name, s.method, s.steps, s.residual, s.wall_time_s
        );
    }
    sim
}

/// Relative L2 difference of the in-plane stress over the solids.
fn stress_difference(a: &Simulation, b: &Simulation) -> f64 {
    let (pa, pb) = (&a.model.particles, &b.model.particles);
    let (mut num, mut den) = (0.0, 0.0);
    for i in (0..pa.len()).filter(|&i| pa.phase[i] == Phase::Solid) {
        let (s, t) = (pa.stress[i], pb.stress[i]);
        num += (s.xx - t.xx).powi(2) + (s.yy - t.yy).powi(2) + 2.0 * (s.xy - t.xy).powi(2);
        den += t.xx.powi(2) + t.yy.powi(2) + 2.0 * t.xy.powi(2);
    }
    (num / den).sqrt()
}

#[test]
fn direct_and_tight_relaxation_agree_on_the_elastic_cases() {
    // the lined tunnel on the lattice (graded layers make relaxation's time step 8× smaller);
    // fitted, graded layers on kirsch and the crack block (graded to dx/2 only, for the same
    // reason)
    let cases: [(&str, &[&str]); 6] = [
        ("patch-test", &["domain.dx = 0.1"]),
        ("kirsch", &["domain.dx = 0.2", "domain.layout = \"lattice\""]),
        (
            "kirsch",
            &["domain.dx = 0.4", "domain.layout = \"fitted\"", "domain.near_dx = 0.2", "domain.fitted_layers = 1"],
        ),
        ("lined-circular", &["domain.dx = 0.2", "domain.layout = \"lattice\""]),
        ("crack-block", &["domain.dx = 0.02", "domain.near_dx = 0.01"]),
        (
            "lined-tunnel",
            &["domain.width = 30.0", "domain.height = 30.0", "domain.dx = 0.5", "domain.layout = \"lattice\""],
        ),
    ];
    for (name, overrides) in cases {
        let direct = run(name, overrides);
        let tight = [overrides, &["solver.method = \"relaxation\"", "solver.tolerance = 1e-7"]].concat();
        let relaxed = run(name, &tight);
        let d = stress_difference(&direct, &relaxed);
        println!("{name}: direct vs relaxation (1e-7) stress relative L2 {d:.3e}");
        // measured 2.0e-7 (crack block, fitted) to 8.4e-7 (kirsch): the relaxation's own tolerance
        assert!(d < 1e-4, "{name}: {d:.3e}");
    }
}

#[test]
fn a_body_that_nothing_holds_is_reported_with_its_particles() {
    // the patch test held by rollers, with a disc cut free by a void moat wider than the kernel
    let regions = "regions=[{name=\"block\",material=\"block\"},\
        {name=\"moat\",shape={shape=\"annulus\",centre=[0.0,0.0],inner_radius=0.12,outer_radius=0.3}},\
        {name=\"island\",material=\"block\",shape={shape=\"circle\",centre=[0.0,0.0],radius=0.12}}]";
    let overrides: Vec<String> =
        [regions, "boundary.left={type=\"roller\"}", "boundary.bottom={type=\"roller\"}"].map(String::from).to_vec();
    let scene = Scene::from_toml(builtin::scene_text("patch-test").unwrap(), &overrides).expect("valid scene");
    let mut sim = Simulation::new(Model::build(&scene).expect("model"));
    let island: Vec<usize> = (0..sim.model.particles.len())
        .filter(|&i| {
            sim.model.particles.phase[i] == Phase::Solid
                && sim.model.particles.reference[i][0].hypot(sim.model.particles.reference[i][1]) < 0.12
        })
        .collect();
    let outcome = protocol::run(&mut sim, &mut Silent);
    match outcome.error {
        Some(iksph::sph::SolverError::Singular { stage, particles, count, centroid, .. }) => {
            assert_eq!(stage, "load");
            assert_eq!(count, island.len());
            assert!(particles.iter().all(|i| island.contains(i)));
            assert!(centroid[0].abs() < 1e-9 && centroid[1].abs() < 1e-9, "{centroid:?}");
        }
        other => panic!("expected a singular stiffness, got {other:?}"),
    }
    assert!(sim.model.particles.stress.iter().all(|s| s.is_finite()), "never a NaN field");
}

#[test]
fn the_direct_solve_gives_the_same_numbers_on_one_and_two_threads() {
    let overrides = ["domain.width = 30.0", "domain.height = 30.0", "domain.dx = 0.5"];
    let on = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run("lined-tunnel", &overrides))
    };
    let (one, two) = (on(1), on(2));
    assert_eq!(one.model.particles.stress, two.model.particles.stress);
    assert_eq!(one.model.particles.position, two.model.particles.position);
}

/// `solver.factor_reuse`: after failures the factor of an earlier topology preconditions GMRES
/// on the new K; the fracturing run gives the same failures at the same pressures as one that
/// factorises every topology anew (the 30 m homogeneous lining, its first six failures).
#[test]
fn a_kept_factor_gives_the_failures_of_a_fresh_one() {
    let fracture = |reuse: bool| {
        let mut o: Vec<String> = common::HOMOGENEOUS_LINING_30M.iter().map(|s| s.to_string()).collect();
        o.retain(|s| !s.starts_with("fracture.max_failed"));
        o.push("fracture.max_failed=6".into());
        o.push(format!("solver.factor_reuse={reuse}"));
        let scene = Scene::from_toml(builtin::scene_text("lined-tunnel-fracture").unwrap(), &o).expect("valid scene");
        let mut sim = Simulation::new(Model::build(&scene).expect("model"));
        let outcome = protocol::run(&mut sim, &mut Silent);
        assert!(outcome.error.is_none(), "{:?}", outcome.error);
        (outcome.stages, outcome.fracture.expect("a fracture result"))
    };
    let (kept_stages, kept) = fracture(true);
    let (fresh_stages, fresh) = fracture(false);
    let ages = |stages: &[protocol::StageSummary]| -> Vec<u64> {
        stages.iter().filter_map(|s| Some(s.direct.as_ref()?.factor_age)).collect()
    };
    println!("factor ages: kept {:?}, fresh {:?}", ages(&kept_stages), ages(&fresh_stages));
    assert!(ages(&kept_stages).iter().any(|&a| a > 0), "no solve kept a factor");
    assert!(ages(&fresh_stages).iter().all(|&a| a == 0));
    assert_eq!(kept.failures.len(), fresh.failures.len());
    let most = kept.failures.iter().zip(&fresh.failures).map(|(a, b)| (a.pressure / b.pressure - 1.0).abs());
    println!("largest relative difference of a failure pressure: {:.1e}", most.fold(0.0, f64::max));
    for (a, b) in kept.failures.iter().zip(&fresh.failures) {
        // the same particle, the pressure within GMRES's linear tolerance 1e-6 (Newton takes both
        // to round-off; measured: 1.6e-11 here, the same to the last digit on the 60 m model)
        assert_eq!(a.particle, b.particle);
        assert!((a.pressure - b.pressure).abs() <= 1e-6 * b.pressure, "{} against {}", a.pressure, b.pressure);
    }
}

/// A particle that the increment moves away from its neighbourhood by 10 % of its spacing is
/// loose; its neighbours, a rigid translation and a smooth strain field are not.
#[test]
fn a_loose_particle_is_told_from_its_neighbours_and_from_smooth_motion() {
    let scene = Scene::from_toml(builtin::scene_text("crack-block-fracture").unwrap(), &["domain.dx=0.02".into()])
        .expect("valid scene");
    let sim = Simulation::new(Model::build(&scene).expect("model"));
    let p = &sim.model.particles;
    let n = p.len();
    // a large rigid translation and a strain of 1e-3: nothing is loose
    let smooth: Vec<[f64; 2]> =
        p.reference.iter().map(|x| [1.0 + 1e-3 * x[0] + 2e-4 * x[1], -0.5 + 2e-4 * x[0] - 1e-3 * x[1]]).collect();
    assert_eq!(protocol::direct::loose_particles(&sim, &smooth).0, Vec::<usize>::new());
    // one interior particle that can fail, moved by a tenth of its spacing
    let centre = (0..n)
        .filter(|&i| p.phase[i] == Phase::Solid && p.strength[i].is_some())
        .min_by(|&a, &b| {
            let r = |i: usize| (p.reference[i][0] - 0.3).hypot(p.reference[i][1] - 0.3);
            r(a).total_cmp(&r(b))
        })
        .unwrap();
    let mut kicked = smooth.clone();
    kicked[centre][0] += 0.1 * p.volume[centre].sqrt();
    let (loose, strain) = protocol::direct::loose_particles(&sim, &kicked);
    assert_eq!(loose, vec![centre]);
    assert!((strain - 0.1).abs() < 0.01, "strain {strain}");
}

/// Where the compact symmetric part of K is not positive definite — rock V (E = 1 GPa,
/// ν = 0.38) beside the 30 GPa lining, from the lining stage on — its Cholesky factor shifted
/// by `INDEFINITE_SHIFT`, with K solved exactly on sectors of the material interfaces' band
/// (`interface_corrections`), preconditions GMRES as the compact part does elsewhere.
/// Measured on this homogeneous lining (30 m model, dx 0.3 m, to the third failure): 5–23
/// GMRES iterations per solve, one factorisation from the lining stage to the end. On its
/// Weibull lining (seed 1): 8–18, where the shifted factor without the corrections took 72–79
/// and the energy Hessian the solve fell back to before 52–57 with a factorisation at every
/// topology change (6.4 s each against 1 s), with the same failures at the same pressures
/// (the initiation 583 036.016 Pa in both, to 2e-12). The bound 35 is the worst plus half;
/// the corrections lost, it fails.
#[test]
fn an_indefinite_compact_part_is_shifted_and_corrected_at_the_interfaces() {
    let mut o: Vec<String> = common::HOMOGENEOUS_LINING_30M.iter().map(|s| s.to_string()).collect();
    o.retain(|s| !s.starts_with("fracture.max_failed") && !s.starts_with("fracture.pressure_start"));
    o.extend(["materials.rock.E=1.0e9", "materials.rock.nu=0.38", "materials.rock.rho=2150.0"].map(String::from));
    o.push("fracture.max_failed=3".into());
    let scene = Scene::from_toml(builtin::scene_text("lined-tunnel-fracture").unwrap(), &o).expect("valid scene");
    let mut sim = Simulation::new(Model::build(&scene).expect("model"));
    let outcome = protocol::run(&mut sim, &mut Silent);
    assert!(outcome.error.is_none(), "{:?}", outcome.error);
    let from_lining = outcome.stages.iter().skip_while(|s| s.name != "lining");
    let mut solves = 0;
    for s in from_lining {
        let Some(d) = &s.direct else { continue };
        println!("{}: {}, {} GMRES, factor age {}", s.name, d.factorization, d.linear_iterations, d.factor_age);
        assert_eq!(d.factorization, iksph::protocol::direct::SHIFTED, "{}", s.name);
        assert!(d.interface_unknowns > 0, "{}: no interface corrections", s.name);
        assert!(d.linear_iterations <= 35, "{}: {} GMRES iterations", s.name, d.linear_iterations);
        assert!(s.residual < 1e-9, "{}: residual {:.1e}", s.name, s.residual);
        solves += 1;
    }
    assert!(solves >= 3, "{solves} solves from the lining stage on");
}
