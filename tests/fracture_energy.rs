//! Fracture-energy suite (run with `cargo test --release --test fracture_energy`): crack growth
//! by the fracture energy (`fracture.growth = "energy"`, cases.md 'Fracture energy') against
//! linear elastic fracture mechanics.
//!
//! 1. Griffith: the pressurized crack block (a = 0.1 m, G_F = 66.27 N/m) starts to grow at
//!    p_c = K_Ic/√(πa) = 1.500 MPa at two resolutions, which agree with each other.
//! 2. The size effect: a crack twice as long in a block twice as large starts at p_c/√2.
//! 3. Growth runs along the crack line from both tips, symmetric, every failure releasing G_F.
//! 4. The release solved on patches agrees with the release solved on the whole model.
//! 5. Initiation from a smooth field (the lining) stays with the strength criterion.
//! 6. A trial failure changed near it gives the numbers of the change of the whole model.

mod common;

use iksph::config::Scene;
use iksph::config::builtin::scene_text;
use iksph::model::Model;
use iksph::protocol::direct::CHANGED_ROWS_REACH;
use iksph::protocol::{self, FractureResult, Silent, energy};
use iksph::sph::Simulation;
use iksph::sph::failure::crack_normal;
use iksph::sph::particles::{FailureMode, Group, Phase};
use iksph::sph::stress::Stress;

fn scene(name: &str, overrides: &[&str]) -> Scene {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    Scene::from_toml(scene_text(name).expect("built-in scene"), &o).unwrap_or_else(|e| panic!("{e}"))
}

/// A finished fracturing run: the simulation and its fracture result.
fn run(name: &str, overrides: &[&str]) -> (Simulation, FractureResult) {
    let mut sim = Simulation::new(Model::build(&scene(name, overrides)).unwrap());
    let outcome = protocol::run(&mut sim, &mut Silent);
    if let Some(e) = &outcome.error {
        panic!("{overrides:?}: {e}");
    }
    (sim, outcome.fracture.expect("a fracturing scene has a fracture result"))
}

/// The Griffith propagation pressure of cases.md: K_Ic/√(πa) with a = 0.1 m.
const GRIFFITH: f64 = 1.5e6;

/// Where the crack block's crack starts to grow at spacing `dx` (half-length a in a block of
/// side `size`), with the failures of that event: the 4 tip particles (two per tip, mirror
/// images) fail together.
fn growth_onset(dx: f64, a: f64, size: f64) -> (f64, FractureResult) {
    let set = [
        format!("domain.dx={dx}"),
        format!("domain.width={size}"),
        format!("domain.height={size}"),
        format!("case.crack_half_length={a}"),
        "fracture.max_failed=4".into(),
    ];
    let set: Vec<&str> = set.iter().map(String::as_str).collect();
    let (_, r) = run("crack-block-fracture", &set);
    let p = r.initiation_pressure.expect("the crack must grow below p_max");
    let first: Vec<_> = r.failures.iter().filter(|f| f.pressure == p).collect();
    assert_eq!(first.len(), 4, "dx {dx}: {first:?}");
    for f in &first {
        assert_eq!((f.mode, f.criterion), ("tensile", "energy"), "dx {dx}: {f:?}");
        // at a tip: the first column beyond x = a, the two rows beside the crack line
        assert!((f.position[0].abs() - a - 0.5 * dx).abs() < 1e-9 && f.position[1].abs() < dx, "dx {dx}: {f:?}");
        // the event is where the release rate reaches G_F
        let g = f.release_rate.expect("a front failure carries its release rate");
        assert!((g - 66.27).abs() <= 1e-6 * 66.27, "dx {dx}: G = {g}");
    }
    (p, r)
}

/// Griffith propagation at dx = 0.01 and 0.005 m (a/dx = 10 and 20; release solved on
/// patches of 10 and 20 spacings, extrapolated).
///
/// Measured 2026-12-18: 1.4416 MPa (−3.9 %) at dx 0.01, 1.4467 MPa (−3.6 %) at dx 0.005;
/// they differ by 0.35 %. The bounds: 5 % from 1.500 MPa, 3 % between the two. Of the
/// difference from 1.500, about 2.5 % is the block's finite width (the centre crack in a plate
/// of width 2b: K_I ≈ p √(πa) √(sec(πa/2b)) = 1.025 p √(πa) at a/b = 0.2, so LEFM for this
/// block gives 1.46 MPa); the patches' extrapolation adds −1.5 % (see
/// `release_on_patches_agrees_with_the_whole_model`).
#[test]
fn griffith_crack_starts_to_grow_at_the_lefm_pressure() {
    let (coarse, _) = growth_onset(0.01, 0.1, 1.0);
    let (fine, _) = growth_onset(0.005, 0.1, 1.0);
    println!(
        "growth onset: {:.4} MPa at dx 0.01, {:.4} MPa at dx 0.005 (Griffith 1.500 MPa)",
        coarse / 1e6,
        fine / 1e6
    );
    for (dx, p) in [(0.01, coarse), (0.005, fine)] {
        let error = (p - GRIFFITH).abs() / GRIFFITH;
        assert!(error <= 0.05, "dx {dx}: {p} Pa is {:.2} % from Griffith's {GRIFFITH} Pa", 100.0 * error);
    }
    let spread = (coarse - fine).abs() / fine;
    assert!(spread <= 0.03, "the two resolutions differ by {:.2} %", 100.0 * spread);
}

/// The size effect of LEFM: a = 0.2 m starts at 1.500/√2 = 1.061 MPa. The block grows with the
/// crack (2 m, so a/W = 0.1 as in the base case; in the 1 m block the finite width alone would
/// lower p_c by another ~9 %), the spacing stays 0.01 m (a/dx = 20).
///
/// Measured 2026-12-18: 1.0300 MPa (−2.9 %). The spacing relative to the crack is that of
/// dx 0.005 in the base case (1.4467 MPa): not exactly 1/√2 of it, since the confining stress
/// does not scale with p and enters G(p). Bound: the 5 %.
#[test]
fn a_longer_crack_starts_at_the_lefm_size_effect() {
    let (p, _) = growth_onset(0.01, 0.2, 2.0);
    let expected = GRIFFITH / 2f64.sqrt();
    println!("a = 0.2 m: growth onset {:.4} MPa (LEFM {:.4} MPa)", p / 1e6, expected / 1e6);
    let error = (p - expected).abs() / expected;
    assert!(error <= 0.05, "{p} Pa is {:.2} % from {expected} Pa", 100.0 * error);
}

/// Beyond the onset the crack runs along its line from both tips, one particle column at a
/// time and mirror-symmetric; every failure at a front released at least G_F, and the water
/// follows into every failed particle.
#[test]
fn energy_growth_runs_along_the_crack_line_from_both_tips() {
    let dx = 0.01;
    let (sim, r) = run("crack-block-fracture", &["domain.dx=0.01", "fracture.max_failed=16"]);
    println!(
        "{} failures: {:?}",
        r.failures.len(),
        r.failures.iter().map(|f| (f.position, f.criterion, f.release_rate, f.pressure)).collect::<Vec<_>>()
    );
    assert!(r.failures.len() >= 16, "{}", r.stopped_by);
    let (mut left, mut right) = (0, 0);
    for f in &r.failures {
        assert_eq!(f.mode, "tensile", "{f:?}");
        assert!(f.position[0].abs() > 0.1 && f.position[1].abs() < dx, "off the crack line ahead of a tip: {f:?}");
        if let Some(g) = f.release_rate {
            assert!(g >= 66.27 * (1.0 - 1e-9), "{f:?}");
        }
        if f.position[0] < 0.0 { left += 1 } else { right += 1 }
    }
    assert_eq!(left, right, "symmetric growth");
    // mirror images about both axes fail alike
    let key = |x: [f64; 2]| ((x[0].abs() * 1e6).round() as i64, (x[1].abs() * 1e6).round() as i64);
    let mut seen: std::collections::BTreeMap<(i64, i64), usize> = Default::default();
    r.failures.iter().for_each(|f| *seen.entry(key(f.position)).or_default() += 1);
    assert!(seen.values().all(|&n| n % 4 == 0), "not mirror-symmetric: {seen:?}");
    let p = &sim.model.particles;
    for i in (0..p.len()).filter(|&i| p.failure[i] != FailureMode::None) {
        assert_eq!(p.group[i], Group::Water, "failed particle {i} at {:?} is dry", p.reference[i]);
    }
}

/// The release of a trial failure solved on patches (held at 10 and 20 spacings, extrapolated
/// as 1/R) against the release solved on the whole model by the direct solve, at dx 0.01 m
/// (at dx 0.02 the strength event comes last and governs the onset).
///
/// Measured 2026-12-18 at dx 0.01: whole model 1.4642 MPa, patches 1.4416 MPa (−1.54 %). One
/// patch alone lies above the whole model's onset by about 0.5/R of it (R in spacings), the
/// 1/R that the extrapolation removes; the rest comes from the traction edges, whose
/// unsymmetric carrier terms the patches leave out until they reach them. Bound: the
/// measured difference plus 30 %, 2 %.
#[test]
fn release_on_patches_agrees_with_the_whole_model() {
    let onset = |radius: &str| {
        let (_, r) = run("crack-block-fracture", &["domain.dx=0.01", "fracture.max_failed=4", radius]);
        assert_eq!(r.first_failure.as_ref().unwrap().criterion, "energy");
        r.initiation_pressure.expect("the crack must grow below p_max")
    };
    let whole = onset("fracture.release_radius=0");
    let patches = onset("fracture.release_radius=20");
    println!("growth onset: whole model {:.5} MPa, patches {:.5} MPa", whole / 1e6, patches / 1e6);
    assert!((patches - whole).abs() <= 0.02 * whole, "patches {patches} Pa, whole model {whole} Pa");
}

/// Initiation from a smooth field is not touched by the fracture energy: on the 30 m lined
/// tunnel (homogeneous lining) the first failure is the same particle at the same pressure
/// with either growth criterion, by strength.
#[test]
fn lining_initiation_stays_with_the_strength_criterion() {
    let with = |growth: &str| {
        let mut o = common::HOMOGENEOUS_LINING_30M.to_vec();
        o.push(growth);
        run("lined-tunnel-fracture", &o).1
    };
    let strength = with("fracture.growth=\"strength\"");
    let energy = with("fracture.growth=\"energy\"");
    let (a, b) = (strength.first_failure.unwrap(), energy.first_failure.unwrap());
    println!(
        "initiation: strength {:.4} MPa at {:?}, energy {:.4} MPa at {:?}",
        a.pressure / 1e6,
        a.position,
        b.pressure / 1e6,
        b.position
    );
    assert_eq!((a.particle, a.pressure), (b.particle, b.pressure));
    assert_eq!(b.criterion, "strength");
}

/// The 30 m lined tunnel (homogeneous lining) after its first three failures (water in the
/// crack, cut pairs, the fitted layers' interface maps), with the water pressure of the last.
fn after_three_failures() -> (Simulation, f64) {
    let mut o = common::HOMOGENEOUS_LINING_30M.to_vec();
    o.retain(|s| !s.starts_with("fracture.max_failed"));
    o.push("fracture.max_failed=3");
    let (sim, r) = run("lined-tunnel-fracture", &o);
    assert!(r.failures.len() >= 3, "{}", r.stopped_by);
    (sim, r.failures.last().unwrap().pressure)
}

/// Fails particle c in tension with water at `pressure` in it (a wet crack).
fn fail_wet(c: usize, pressure: f64) -> impl Fn(&mut Model) {
    move |m: &mut Model| {
        let p = &mut m.particles;
        p.crack_normal[c] = crack_normal(&p.stress[c]);
        p.failure[c] = FailureMode::Tensile;
        p.group[c] = Group::Water;
        p.make_void(c, Stress::pressure(pressure));
    }
}

/// A trial failure changes its neighbourhood only (`Simulation::change_topology_near` on the
/// state's rebased copy, the energy trials' topology change) and gives the numbers of the
/// change of the whole model: on the 30 m lined tunnel after its first failures (water in
/// the crack, cut pairs, the fitted layers' interface maps), failing each front particle wet
/// leaves every force, load, correction matrix and stress, and the stiffness rows of the
/// patch around it, the same to the bit; and K with its rows within `CHANGED_ROWS_REACH` of
/// the change assembled anew (and its row asymmetries updated there) is the whole K after
/// it. Measured: identical, with the change recomputing about 1 % of the particles.
#[test]
fn a_trial_failure_changed_near_it_is_the_change_of_the_whole_model() {
    let (sim, pressure) = after_three_failures();
    let base = sim.rebased();
    let stiffness_before = base.stiffness();
    let front: Vec<usize> = (0..sim.model.particles.len()).filter(|&i| energy::front(&sim)[i]).collect();
    assert!(!front.is_empty());
    for &c in front.iter().step_by(front.len().div_ceil(6)) {
        let fail = fail_wet(c, pressure);
        let mut whole = sim.clone();
        whole.change_topology(&fail);
        whole.continue_stage();
        let mut near = base.clone();
        let changed = near.change_topology_near(&fail);
        let share = changed.iter().filter(|&&r| r).count() as f64 / changed.len() as f64;
        println!("particle {c}: {:.2} % of the particles recomputed", 100.0 * share);
        assert!(share < 0.1, "particle {c}: the change reached {:.1} % of the model", 100.0 * share);
        assert_eq!(whole.force, near.force, "particle {c}: forces");
        assert_eq!(whole.load, near.load, "particle {c}: loads");
        assert_eq!(whole.correction, near.correction, "particle {c}: corrections");
        assert_eq!(whole.model.particles.stress, near.model.particles.stress, "particle {c}: stresses");
        // what the change refreshed of the points is what a refresh of every point gives
        let mut refreshed = near.clone();
        refreshed.evaluate();
        assert_eq!(refreshed.force, near.force, "particle {c}: forces after a whole evaluation");
        assert_eq!(refreshed.load, near.load, "particle {c}: loads after a whole evaluation");
        let x = sim.model.particles.reference[c];
        let reach = 10.0 * sim.model.spacing(c);
        let rows: Vec<bool> = (0..changed.len())
            .map(|i| {
                let y = sim.model.particles.reference[i];
                near.model.particles.phase[i] == Phase::Solid && (x[0] - y[0]).hypot(x[1] - y[1]) <= reach
            })
            .collect();
        let (a, b) = (whole.stiffness_rows(&rows), near.stiffness_rows(&rows));
        for i in (0..rows.len()).filter(|&i| rows[i]) {
            assert_eq!(a.row(i).collect::<Vec<_>>(), b.row(i).collect::<Vec<_>>(), "particle {c}: stiffness row {i}");
        }
        // the direct solve's K after failures: the rows near the change assembled into the K
        // before it are, in one kernel configuration, the whole K after it
        let rows = near.near_last_change(CHANGED_ROWS_REACH).expect("a failure, no birth");
        let spliced = stiffness_before.with_rows(&near.stiffness_rows(&rows), &rows);
        assert!(spliced == near.stiffness(), "particle {c}: K with the rows near the change");
        // and its asymmetry, updated where the splice changed rows, is the whole K's
        let updated = spliced.spliced_asymmetries(&stiffness_before.row_asymmetries(), &rows);
        assert!(updated == spliced.row_asymmetries(), "particle {c}: the spliced K's row asymmetries");
    }
}

/// The displacement a trial measures for its release (on the patch of R spacings, held
/// outside it) predicts the equilibrium after the same failure of the whole model: the solve
/// after a failure starts from it (`Relaxer::predict`). On the 30 m lined tunnel after its
/// first failures, each of six front particles failed wet on a whole copy: displaced by its
/// trial's prediction, the out-of-balance force falls to a small part of the release's.
/// Measured: 0.044 – 0.238 of it (about 560 particles predicted each); the bound 0.35 is the
/// worst plus half of it (no prediction leaves 1).
#[test]
fn a_trial_predicts_the_displacement_after_its_failure() {
    let (sim, pressure) = after_three_failures();
    let base = energy::trial_base(&sim);
    let n = sim.model.particles.len();
    let front: Vec<usize> = (0..n).filter(|&i| energy::front(&sim)[i]).collect();
    let mut worst: f64 = 0.0;
    for &c in front.iter().step_by(front.len().div_ceil(6)) {
        let (_, prediction, _) = energy::release_rate_now(&base, pressure, c, None).unwrap();
        let mut whole = sim.clone();
        whole.change_topology(fail_wet(c, pressure));
        whole.continue_stage();
        let release = whole.force_norm();
        let mut du = vec![[0.0; 2]; n];
        prediction.iter().for_each(|&(i, u)| du[i] = u);
        whole.apply_displacement(&du).unwrap();
        let ratio = whole.force_norm() / release;
        println!("particle {c}: {} particles predicted, force left {ratio:.3} of the release", prediction.len());
        worst = worst.max(ratio);
    }
    assert!(worst < 0.35, "the prediction left {worst:.3} of the release's force");
}

/// A candidate tried again (the next settle round or event search) solves its patches with the
/// LUs kept from its trial before, refined on its new stiffness (`energy::KeptPatches`); only
/// the trials whose results are taken keep theirs, so the run is the same on one and two
/// threads. On the 30 m lined tunnel with its Weibull lining (m = 5, seed 1), to the 10th
/// failure (damage at several places, so most candidates are tried again with their patches
/// unchanged): measured 131 of 181 patch trials with kept LUs, the same result and stresses
/// on both thread counts to the bit.
#[test]
fn kept_patch_lus_give_the_same_run_on_one_and_two_threads() {
    let on = |threads: usize| {
        let mut o = common::HOMOGENEOUS_LINING_30M.to_vec();
        o.retain(|s| !s.starts_with("fracture.max_failed") && !s.starts_with("materials.lining.weibull_shape"));
        o.push("fracture.max_failed=10");
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| run("lined-tunnel-fracture", &o))
    };
    let (one, two) = (on(1), on(2));
    let trials = two.1.patch_trials;
    println!("{} failures, patch trials {trials:?}", two.1.failures.len());
    assert!(trials.refined > 0, "no trial used kept LUs: {trials:?}");
    assert_eq!(one.1, two.1, "the fracture results differ on one and two threads");
    assert_eq!(one.0.model.particles.stress, two.0.model.particles.stress, "1 and 2 threads differ");
}
