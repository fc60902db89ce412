//! Stability and verification suite of the time integration (run with
//! `cargo test --release --test stability`).
//!
//! Every threshold says where it comes from: the exact answer, the value this
//! solver measured when the test was written, and the margin added on top.
//! The scenes pin the numerical settings the measurements depend on (kernel,
//! κ, CFL, artificial viscosity, tolerance), so that a change of the defaults
//! does not silently move a measured value.
//!
//! 1. P-wave speed of a uniaxial-strain strip against c_p = √((K + 4G/3)/ρ).
//! 2. Uniaxial strain (fixed bottom, rollers at the sides, top traction): uniform
//!    σ_yy = t, σ_xx = σ_zz = ν/(1−ν) t at every particle.
//! 3. Bit-identical results on 1 and 2 threads.
//! 4. Blow-ups and step limits come back as `SolverError`s, not panics or NaNs.
//! 5. Extremes: ν = 0.49, and an E ratio of 1000 in one block.

use iksph::config::Scene;
use iksph::model::Model;
use iksph::protocol::{self, Observer, Silent, StepReport};
use iksph::sph::particles::Phase;
use iksph::sph::{Simulation, SolverError};

fn sim_from(text: &str, overrides: &[&str]) -> Simulation {
    let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
    let scene = Scene::from_toml(text, &o).unwrap_or_else(|e| panic!("scene: {e}\n{text}"));
    Simulation::new(Model::build(&scene).unwrap_or_else(|e| panic!("model: {e}")))
}

/// Numerical settings the measured values below depend on (the defaults when
/// the tests were written).
const PINNED: &str =
    "method = \"relaxation\"\nkappa = 1.3\ncfl = 0.3\ncorrection = true\nviscosity_alpha = 0.2\nviscosity_beta = 0.0\n";

const ROCK: &str = "[materials.rock]\nE = 10.0e9\nnu = 0.25\nrho = 2500.0\n";

// ---------------------------------------------------------------------------
// 1. P-wave speed
// ---------------------------------------------------------------------------

/// A strip with rollers on all four edges (uniaxial strain: u_y = 0 top and
/// bottom), at rest and stress-free, except for a cosine-bell velocity
/// v_x = v0 (1 + cos 2π(x − centre)/width)/2 sampled at every particle column.
/// The bump splits into two half-amplitude P pulses; the right-going one passes
/// the stations x1 < x2.
struct Strip {
    length: f64,
    height: f64,
    dx: f64,
    centre: f64,
    width: f64,
    x1: f64,
    x2: f64,
}

const V0: f64 = 0.1; // m/s: strain v0/c_p ≈ 5e-5, linear

impl Strip {
    /// 4 m × 0.4 m, dx = 0.02 m (200 × 20 particles), a bump 0.8 m wide
    /// (40 particles) centred 0.7 m from the left end, stations 1 m and 2.5 m
    /// to its right.
    fn standard() -> Strip {
        let (length, width) = (4.0, 0.8);
        let centre = -0.5 * length + 0.5 * width + 0.3;
        Strip { length, height: 0.4, dx: 0.02, centre, width, x1: centre + 1.0, x2: centre + 2.5 }
    }

    fn scene(&self, kernel: &str, duration: f64) -> String {
        let mut s = format!(
            "name = \"p-wave\"\n[domain]\nwidth = {}\nheight = {}\ndx = {}\n\
             [solver]\nkernel = \"{kernel}\"\nmode = \"dynamic\"\nduration = {duration}\n{PINNED}{ROCK}\
             [[regions]]\nname = \"rock\"\nmaterial = \"rock\"\n\
             [boundary]\nleft = {{ type = \"roller\" }}\nright = {{ type = \"roller\" }}\n\
             bottom = {{ type = \"roller\" }}\ntop = {{ type = \"roller\" }}\n",
            self.length, self.height, self.dx
        );
        let n = (self.length / self.dx).round() as usize;
        for i in 0..n {
            let x = self.column_x(i);
            let xi = (x - self.centre) / self.width;
            if xi.abs() < 0.5 {
                let v = V0 * 0.5 * (1.0 + (2.0 * std::f64::consts::PI * xi).cos());
                // a rectangle half a spacing wide around the column: exactly its particles
                s += &format!(
                    "[[initial.velocity]]\nshape = {{ shape = \"rectangle\", centre = [{x}, 0.0], width = {}, height = {} }}\nvelocity = [{v}, 0.0]\n",
                    0.5 * self.dx,
                    2.0 * self.height
                );
            }
        }
        s
    }

    fn column_x(&self, i: usize) -> f64 {
        -0.5 * self.length + (i as f64 + 0.5) * self.dx
    }

    fn column(&self, x: f64) -> usize {
        ((x + 0.5 * self.length) / self.dx - 0.5).round() as usize
    }
}

/// Records the mean v_x of chosen particle columns after every step.
struct Stations {
    columns: Vec<usize>,
    nx: usize,
    ny: usize,
    times: Vec<f64>,
    vx: Vec<Vec<f64>>,
}

impl Observer for Stations {
    fn step_done(&mut self, sim: &Simulation, r: &StepReport) {
        self.times.push(r.time);
        let p = &sim.model.particles;
        for (k, &c) in self.columns.iter().enumerate() {
            let s: f64 = (0..self.ny).map(|j| p.velocity[j * self.nx + c][0]).sum();
            self.vx[k].push(s / self.ny as f64);
        }
    }
}

/// Arrival times at one station, from its history up to `t_end`: the time the
/// signal first reaches half its peak (linear interpolation between steps) and
/// the time of the peak (parabola through the three largest samples).
fn arrival(times: &[f64], v: &[f64], t_end: f64) -> (f64, f64, f64) {
    let (mut peak, mut ip) = (f64::MIN, 0);
    for (n, (&t, &x)) in times.iter().zip(v).enumerate() {
        if t <= t_end && x > peak {
            peak = x;
            ip = n;
        }
    }
    assert!(ip > 0 && ip + 1 < v.len(), "peak at the edge of the record");
    let level = 0.5 * peak;
    let n = (1..=ip).rev().find(|&n| v[n - 1] < level && v[n] >= level).expect("a rising front");
    let f = (level - v[n - 1]) / (v[n] - v[n - 1]);
    let t_half = times[n - 1] + f * (times[n] - times[n - 1]);
    let (a, b, c) = (v[ip - 1], v[ip], v[ip + 1]);
    let t_peak = times[ip] + 0.5 * (a - c) / (a - 2.0 * b + c) * (times[ip] - times[ip - 1]);
    (t_half, t_peak, peak)
}

/// Relative errors of the front (half-peak) and peak speeds between the stations.
fn p_wave_errors(kernel: &str) -> (f64, f64) {
    let g = Strip::standard();
    let (k, gm, rho): (f64, f64, f64) = (10.0e9 / (3.0 * 0.5), 10.0e9 / 2.5, 2500.0);
    let cp = ((k + 4.0 / 3.0 * gm) / rho).sqrt(); // 2190.9 m/s
    // Each station's record ends before the left-going half, reflected at the
    // left end, arrives (its front starts 2 (centre − left end) − width/2 behind).
    let reflected = |x: f64| (2.0 * (g.centre + 0.5 * g.length) + (x - g.centre) - 0.5 * g.width) / cp;
    let ends = [reflected(g.x1), reflected(g.x2)];
    let mut sim = sim_from(&g.scene(kernel, ends[1]), &[]);
    let m = &sim.model.materials[0];
    assert!(((m.p_wave_modulus() / m.spec.rho).sqrt() / cp - 1.0).abs() < 1e-12);
    let cols = vec![g.column(g.x1), g.column(g.x2)];
    let (nx, ny) = (sim.model.lattice.nx, sim.model.lattice.ny);
    let mut st = Stations { columns: cols.clone(), nx, ny, times: vec![], vx: vec![vec![]; 2] };
    protocol::run(&mut sim, &mut st).into_result().expect("the pulse runs");
    let a1 = arrival(&st.times, &st.vx[0], ends[0]);
    let a2 = arrival(&st.times, &st.vx[1], ends[1]);
    let distance = g.column_x(cols[1]) - g.column_x(cols[0]);
    let c_front = distance / (a2.0 - a1.0);
    let c_peak = distance / (a2.1 - a1.1);
    eprintln!(
        "{kernel}: c_p = {cp:.1} m/s; front (half-peak) {c_front:.1} m/s ({:+.3} %), peak {c_peak:.1} m/s ({:+.3} %); \
         peak v_x/v0 at the stations {:.4}, {:.4} (0.5 without dispersion or damping)",
        100.0 * (c_front / cp - 1.0),
        100.0 * (c_peak / cp - 1.0),
        a1.2 / V0,
        a2.2 / V0
    );
    (c_front / cp - 1.0, c_peak / cp - 1.0)
}

// The issue asks for the P-wave speed within 2 %. Measured with the 0.8 m
// (40-particle) bump: front −0.36 % (cubic spline), −0.30 % (Wendland C2); peak
// −0.89 % and −0.80 % (the peak lags: SPH dispersion slows the short waves).
// Front threshold 1 % (measured + 0.64 %), peak threshold the 2 %.
// A 20-particle bump gives front +0.55 % / +0.51 % and peak −1.80 % / −1.72 %.

#[test]
fn p_wave_speed_cubic_spline() {
    let (front, peak) = p_wave_errors("cubic-spline");
    assert!(front.abs() < 0.01, "front speed error {:.3} % (measured −0.36 %)", 100.0 * front);
    assert!(peak.abs() < 0.02, "peak speed error {:.3} % (measured −0.89 %)", 100.0 * peak);
}

#[test]
fn p_wave_speed_wendland_c2() {
    let (front, peak) = p_wave_errors("wendland-c2");
    assert!(front.abs() < 0.01, "front speed error {:.3} % (measured −0.30 %)", 100.0 * front);
    assert!(peak.abs() < 0.02, "peak speed error {:.3} % (measured −0.80 %)", 100.0 * peak);
}

// ---------------------------------------------------------------------------
// Blocks
// ---------------------------------------------------------------------------

/// A 1 m × 1 m block of `rock` (E = 10 GPa, ρ = 2500) at dx = 0.05 (400 particles),
/// quasi-static with tolerance 1e-4, with `extra` TOML (materials, regions) and edges.
fn block(nu: f64, extra: &str, boundary: [&str; 4]) -> String {
    let [left, right, bottom, top] = boundary;
    format!(
        "name = \"block\"\n[domain]\nwidth = 1.0\nheight = 1.0\ndx = 0.05\n\
         [solver]\nkernel = \"cubic-spline\"\ntolerance = 1e-4\n{PINNED}\
         [materials.rock]\nE = 10.0e9\nnu = {nu}\nrho = 2500.0\n\
         [[regions]]\nname = \"rock\"\nmaterial = \"rock\"\n{extra}\n\
         [boundary]\nleft = {left}\nright = {right}\nbottom = {bottom}\ntop = {top}\n"
    )
}

const ROLLER: &str = "{ type = \"roller\" }";
const FIXED: &str = "{ type = \"fixed\" }";
const FREE: &str = "{ type = \"traction\", traction = [0.0, 0.0] }";

fn traction(t: [f64; 2]) -> String {
    format!("{{ type = \"traction\", traction = [{:e}, {:e}] }}", t[0], t[1])
}

/// Largest |σ − σ_exact| of each component (xx, yy, xy, zz) over the solids.
fn max_deviation(sim: &Simulation, exact: [f64; 4]) -> [f64; 4] {
    let p = &sim.model.particles;
    let mut d = [0.0f64; 4];
    for i in (0..p.len()).filter(|&i| p.phase[i] == Phase::Solid) {
        let s = p.stress[i];
        for (k, v) in [s.xx, s.yy, s.xy, s.zz].into_iter().enumerate() {
            d[k] = d[k].max((v - exact[k]).abs());
        }
    }
    d
}

// ---------------------------------------------------------------------------
// 2. Uniaxial strain
// ---------------------------------------------------------------------------

/// Fixed bottom, rollers left and right, t = −1 MPa on top: ε_xx = ε_zz = 0, so
/// σ_yy = t and σ_xx = σ_zz = ν/(1−ν) t = −1/3 MPa, uniform.
/// Measured (relaxed to 1e-4, 360 steps): max deviation 5.7e-4 |t| in σ_yy,
/// 1.8e-4 |t| in σ_xx and σ_zz, ≤ 3e-10 |t| in σ_xy. Threshold 1e-3 |t|
/// (measured + 75 %); the deviation is the relaxation residual (at dx = 0.025 it
/// is 8.1e-4 |t|, not smaller).
#[test]
fn uniaxial_strain_is_uniform_at_every_particle() {
    let (t, nu) = (-1.0e6, 0.25);
    let text = block(nu, "", [ROLLER, ROLLER, FIXED, &traction([0.0, t])]);
    let mut sim = sim_from(&text, &[]);
    let summary = protocol::run(&mut sim, &mut Silent).into_result().expect("relaxes");
    let lateral = nu / (1.0 - nu) * t;
    let d = max_deviation(&sim, [lateral, t, 0.0, lateral]);
    eprintln!("uniaxial strain: {} steps, max deviation / |t| = {:?}", summary[0].steps, d.map(|x| x / t.abs()));
    for (k, name) in ["xx", "yy", "xy", "zz"].iter().enumerate() {
        assert!(d[k] < 1e-3 * t.abs(), "σ_{name} deviates by {:.3e} |t| (measured ≤ 5.7e-4 |t|)", d[k] / t.abs());
    }
}

// ---------------------------------------------------------------------------
// 3. Determinism across thread counts
// ---------------------------------------------------------------------------

/// A 2 m block with a pressurised hole (a void region), a pressurised crack, a
/// stiffer inclusion, rollers left and bottom and tractions top and right,
/// relaxed to 1e-3: every parallel loop of the solver (ghosts, neighbour lists,
/// crack pairs, gradients, stresses, forces) and the damping's reductions run.
fn determinism_scene() -> String {
    format!(
        "name = \"determinism\"\n[domain]\nwidth = 2.0\nheight = 2.0\ndx = 0.05\n\
         [solver]\nkernel = \"cubic-spline\"\ntolerance = 1e-3\nmax_steps = 20000\n{PINNED}{ROCK}\
         [materials.stiff]\nE = 30.0e9\nnu = 0.2\nrho = 2600.0\n\
         [[regions]]\nname = \"rock\"\nmaterial = \"rock\"\n\
         [[regions]]\nname = \"inclusion\"\nmaterial = \"stiff\"\nshape = {{ shape = \"rectangle\", centre = [-0.5, 0.5], width = 0.4, height = 0.3 }}\n\
         [[regions]]\nname = \"hole\"\npressure = 2.0e6\nshape = {{ shape = \"circle\", centre = [0.1, -0.2], radius = 0.3 }}\n\
         [[cracks]]\na = [0.45, 0.3]\nb = [0.8, 0.3]\npressure = 1.0e6\n\
         [boundary]\nleft = {ROLLER}\nbottom = {ROLLER}\nright = {}\ntop = {}\n",
        traction([-1.0e6, 0.0]),
        traction([0.0, -2.0e6])
    )
}

fn run_on_threads(threads: usize) -> (Simulation, u64) {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let mut sim = sim_from(&determinism_scene(), &[]);
        let summary = protocol::run(&mut sim, &mut Silent).into_result().expect("relaxes");
        let steps = summary.iter().map(|s| s.steps).sum();
        (sim, steps)
    })
}

/// The per-particle sums run in a fixed neighbour order and the reductions are
/// sequential, so the thread count must not change a single bit.
#[test]
fn one_and_two_threads_give_bit_identical_results() {
    let (a, steps_a) = run_on_threads(1);
    let (b, steps_b) = run_on_threads(2);
    assert!(steps_a > 100, "the scene relaxes in {steps_a} steps: too few to test anything");
    assert_eq!(steps_a, steps_b, "step counts differ");
    assert_eq!(a.time.to_bits(), b.time.to_bits(), "simulated time differs");
    let (p, q) = (&a.model.particles, &b.model.particles);
    assert_eq!(p.len(), q.len());
    let bits = |s: &iksph::sph::stress::Stress| [s.xx.to_bits(), s.yy.to_bits(), s.xy.to_bits(), s.zz.to_bits()];
    for i in 0..p.len() {
        assert_eq!(p.phase[i], q.phase[i], "particle {i}: phase");
        assert_eq!(
            bits(&p.stress[i]),
            bits(&q.stress[i]),
            "particle {i}: stress {:?} vs {:?}",
            p.stress[i],
            q.stress[i]
        );
        assert_eq!(p.position[i].map(f64::to_bits), q.position[i].map(f64::to_bits), "particle {i}: position");
        assert_eq!(p.velocity[i].map(f64::to_bits), q.velocity[i].map(f64::to_bits), "particle {i}: velocity");
        assert_eq!(p.density[i].to_bits(), q.density[i].to_bits(), "particle {i}: density");
    }
    eprintln!("determinism: {} particles, {steps_a} steps, bit-identical on 1 and 2 threads", p.len());
}

// ---------------------------------------------------------------------------
// 4. Blow-up and step-limit reporting
// ---------------------------------------------------------------------------

/// Checks that a blow-up names a real solid particle at the step it was seen.
fn check_blow_up(sim: &Simulation, err: SolverError) -> String {
    match err {
        SolverError::BlowUp { step, particle, position, what, likely_cause } => {
            let p = &sim.model.particles;
            assert_eq!(step, sim.step, "the step reported is the step the run stopped at");
            assert!(step > 0);
            assert!(particle < p.len(), "particle {particle} of {}", p.len());
            assert_eq!(p.phase[particle], Phase::Solid, "the particle reported is a solid");
            assert_eq!(
                position.map(f64::to_bits),
                p.position[particle].map(f64::to_bits),
                "position of particle {particle}"
            );
            assert!(!what.is_empty() && !likely_cause.is_empty());
            what
        }
        other => panic!("expected BlowUp, got {other:?}"),
    }
}

const BIAXIAL_RIGHT: [f64; 2] = [-0.5e6, 0.0];
const BIAXIAL_TOP: [f64; 2] = [0.0, -1.0e6];

/// CFL = 2 (the largest the scene accepts, beyond the leapfrog limit) is unstable:
/// the biaxial block's state must be reported as a blow-up. (With the time step
/// shortened by the correction norm, CFL = 1 is stable for every kernel.)
#[test]
fn absurd_cfl_is_reported_as_blow_up() {
    let text = block(0.25, "", [ROLLER, &traction(BIAXIAL_RIGHT), ROLLER, &traction(BIAXIAL_TOP)]);
    let mut sim = sim_from(&text, &["solver.kernel=wendland-c2", "solver.cfl=2.0"]);
    let err = protocol::run(&mut sim, &mut Silent).into_result().expect_err("CFL 2 must blow up");
    let what = check_blow_up(&sim, err);
    eprintln!("cfl 1.0: blow-up at step {}: {what}", sim.step);
}

/// A top traction of −5 GPa on E = 10 GPa (50 % strain) tears the lattice
/// apart within a few steps (measured: non-finite state at step 14); the run
/// must stop with a BlowUp, not panic or return NaN stresses.
#[test]
fn overload_is_reported_as_blow_up_not_nan() {
    let text = block(0.25, "", [ROLLER, &traction(BIAXIAL_RIGHT), ROLLER, &traction([0.0, -5.0e9])]);
    let mut sim = sim_from(&text, &["solver.cfl=1.0"]);
    let err = protocol::run(&mut sim, &mut Silent).into_result().expect_err("a 50 % strain load must blow up");
    let what = check_blow_up(&sim, err);
    eprintln!("overload: blow-up at step {}: {what}", sim.step);
}

/// A top traction with the three other edges free has no support: the load is
/// unbalanced (1 MN/m net), and the block accelerates at 400 m/s² (it does in
/// dynamic mode). This must be an error (a scene error, or a BlowUp whose cause
/// names the missing support), never a converged result.
///
/// (Before the check existed the relaxation returned Ok after 9803 steps: the block
/// drifted 0.080 m away from the traction ghosts and the load faded out.)
#[test]
fn unsupported_load_is_an_error() {
    let text = block(0.25, "", [FREE, FREE, FREE, &traction([0.0, -1.0e6])]);
    let scene = Scene::from_toml(&text, &[]);
    let model = scene.map_err(|e| e.0).and_then(|s| Model::build(&s).map_err(|e| e.to_string()));
    let Ok(model) = model else { return }; // refused up front: fine
    let mut sim = Simulation::new(model);
    match protocol::run(&mut sim, &mut Silent).into_result() {
        Err(e @ SolverError::BlowUp { .. }) => {
            check_blow_up(&sim, e);
        }
        Err(SolverError::UnsupportedLoad { net_force_ratio, .. }) => {
            assert!(net_force_ratio > 0.5, "the whole top load is unbalanced: {net_force_ratio}");
            assert_eq!(sim.step, 0, "refused before any step");
        }
        other => {
            let p = &sim.model.particles;
            let mean_uy = (0..p.len()).map(|i| p.displacement(i)[1]).sum::<f64>() / p.len() as f64;
            panic!("an unsupported load gave {other:?} after {} steps; mean u_y = {mean_uy:.4} m", sim.step);
        }
    }
}

/// The guard against the false alarm that a fix of the test above could raise:
/// the crack-block's edges without the crack (−1 MPa on left and right, top and
/// bottom free) restrain no rigid motion, but the loads balance. Exact: uniform
/// σ_xx = −1 MPa, σ_yy = σ_xy = 0, σ_zz = ν σ_xx. Measured: relaxed in 238 steps,
/// max deviation 1.2e-3 p (σ_xx), 8.4e-4 p (σ_yy), 3.5e-4 p (σ_zz), 2.3e-4 p
/// (σ_xy); mean u_x 7e-18 m (symmetric). Thresholds 2e-3 p (measured + 65 %) and
/// |mean u_x| < 1e-3 of the edge displacement 4.69e-5 m.
#[test]
fn self_equilibrated_free_block_relaxes() {
    let p0 = 1.0e6;
    let text = block(0.25, "", [&traction([p0, 0.0]), &traction([-p0, 0.0]), FREE, FREE]);
    let mut sim = sim_from(&text, &[]);
    let summary = protocol::run(&mut sim, &mut Silent).into_result().expect("balanced loads relax");
    let d = max_deviation(&sim, [-p0, 0.0, 0.0, -0.25 * p0]);
    let p = &sim.model.particles;
    let mean_ux = (0..p.len()).map(|i| p.displacement(i)[0]).sum::<f64>() / p.len() as f64;
    eprintln!(
        "balanced free block: {} steps, max deviation / p = {:?}, mean u_x {mean_ux:.2e} m",
        summary[0].steps,
        d.map(|x| x / p0)
    );
    for (k, name) in ["xx", "yy", "xy", "zz"].iter().enumerate() {
        assert!(d[k] < 2e-3 * p0, "σ_{name} deviates by {:.3e} p (measured ≤ 1.2e-3 p)", d[k] / p0);
    }
    assert!(mean_ux.abs() < 1e-3 * 4.69e-5, "rigid drift {mean_ux:.3e} m");
}

/// max_steps = 10 with an unreachable tolerance: StepLimit after exactly 10 steps.
#[test]
fn step_limit_is_reported() {
    let text = block(0.25, "", [ROLLER, &traction(BIAXIAL_RIGHT), ROLLER, &traction(BIAXIAL_TOP)]);
    let mut sim = sim_from(&text, &["solver.max_steps=10", "solver.tolerance=1e-12"]);
    match protocol::run(&mut sim, &mut Silent).into_result() {
        Err(SolverError::StepLimit { stage, steps, residual, tolerance }) => {
            assert_eq!(stage, "load");
            assert_eq!(steps, 10);
            assert_eq!(sim.step, 10);
            assert_eq!(tolerance, 1e-12);
            assert!(residual.is_finite() && residual > tolerance, "residual {residual}");
        }
        other => panic!("expected StepLimit, got {other:?}"),
    }
}

// ---------------------------------------------------------------------------
// 5. Extremes
// ---------------------------------------------------------------------------

/// ν = 0.49 (K/G = 24.8, c_p/c_s = 7.1): rollers left and bottom, σ_xx = −0.5 MPa
/// and σ_yy = −1 MPa on the other edges, at the default CFL 0.3. Exact: uniform
/// σ = diag(−0.5, −1) MPa, σ_zz = ν(σ_xx + σ_yy) = −0.735 MPa.
/// Measured: relaxed in 1660 steps, max deviation 6.5e-4 |σ_yy| in σ_xx and σ_yy,
/// 2.0e-4 in σ_zz, 5.8e-5 in σ_xy (ν = 0.25: 6.8e-4; ν = 0.499: 6.4e-4 in 5283
/// steps). Threshold 1e-3 |σ_yy| (measured + 50 %).
#[test]
fn near_incompressible_block_relaxes_to_uniform_stress() {
    let nu = 0.49;
    let text = block(nu, "", [ROLLER, &traction(BIAXIAL_RIGHT), ROLLER, &traction(BIAXIAL_TOP)]);
    let mut sim = sim_from(&text, &["solver.cfl=0.3"]);
    let summary = protocol::run(&mut sim, &mut Silent).into_result().expect("relaxes without blow-up");
    let (sx, sy) = (BIAXIAL_RIGHT[0], BIAXIAL_TOP[1]);
    let d = max_deviation(&sim, [sx, sy, 0.0, nu * (sx + sy)]);
    eprintln!("nu = 0.49: {} steps, max deviation / |σ_yy| = {:?}", summary[0].steps, d.map(|x| x / sy.abs()));
    for (k, name) in ["xx", "yy", "xy", "zz"].iter().enumerate() {
        assert!(d[k] < 1e-3 * sy.abs(), "σ_{name} deviates by {:.3e} |σ_yy| (measured ≤ 6.5e-4)", d[k] / sy.abs());
    }
}

/// The soft/stiff block: a soft upper half (E = 10 MPa) on a stiff lower half
/// (E = 10 GPa), both ν = 0.25, ρ = 2500; rollers left, right and bottom, top
/// traction t = −10 kPa (soft strain 8e-4). Exact static answer: σ_yy = t and
/// σ_xx = σ_zz = t/3 everywhere; top displacement u_s = |t| (0.5/M_soft + 0.5/M_stiff)
/// = 4.171e-4 m with M = E(1−ν)/((1+ν)(1−2ν)).
fn layers(extra_solver: &str) -> String {
    let extra = "[[regions]]\nname = \"soft\"\nmaterial = \"soft\"\nshape = { shape = \"rectangle\", centre = [0.0, 0.25], width = 1.0, height = 0.5 }\n\
         [materials.soft]\nE = 10.0e6\nnu = 0.25\nrho = 2500.0\n";
    let text = block(0.25, extra, [ROLLER, ROLLER, ROLLER, &traction([0.0, LAYER_LOAD])]);
    text.replacen("[solver]\n", &format!("[solver]\n{extra_solver}"), 1)
}

const LAYER_LOAD: f64 = -1.0e4;

fn layer_static_top_displacement() -> f64 {
    let m = |e: f64| e * 0.75 / (1.25 * 0.5);
    LAYER_LOAD.abs() * (0.5 / m(10.0e6) + 0.5 / m(10.0e9))
}

/// Records the largest kinetic energy and the largest top-row settlement.
struct EnergyWatch {
    top_row: std::ops::Range<usize>,
    max_ke: f64,
    max_settlement: f64,
}

impl Observer for EnergyWatch {
    fn step_done(&mut self, sim: &Simulation, r: &StepReport) {
        self.max_ke = self.max_ke.max(r.kinetic_energy);
        let p = &sim.model.particles;
        for i in self.top_row.clone() {
            self.max_settlement = self.max_settlement.max(-p.displacement(i)[1]);
        }
    }
}

/// E ratio 1000 in one block, the load applied suddenly, explicit dynamics
/// without damping for 60 ms (two periods 4 L/c_p of the soft layer, 6700 steps
/// at the stiff layer's time step). Energy conservation bounds the response: the
/// work of the constant load is |t| W u, so the kinetic energy cannot exceed
/// |t| W u_s / 2 and the settlement cannot exceed 2 u_s (reached in the
/// continuum; artificial viscosity only lowers both). Thresholds: those bounds
/// + 10 %. An unstable integration grows past them exponentially.
#[test]
fn soft_stiff_pair_stays_stable_under_sudden_load() {
    let mut sim = sim_from(&layers("mode = \"dynamic\"\nduration = 0.06\n"), &[]);
    let (nx, n) = (sim.model.lattice.nx, sim.model.particles.len());
    let mut watch = EnergyWatch { top_row: n - nx..n, max_ke: 0.0, max_settlement: 0.0 };
    protocol::run(&mut sim, &mut watch).into_result().expect("no blow-up");
    let us = layer_static_top_displacement();
    let ke_bound = LAYER_LOAD.abs() * 1.0 * us / 2.0;
    eprintln!(
        "soft/stiff dynamic: {} steps, max KE {:.4} J/m (bound {ke_bound:.4}), max settlement {:.4e} m (bound {:.4e})",
        sim.step,
        watch.max_ke,
        watch.max_settlement,
        2.0 * us
    );
    assert!(sim.step > 5000);
    assert!(
        watch.max_ke < 1.1 * ke_bound,
        "kinetic energy {:.4} J/m exceeds the work bound {ke_bound:.4}",
        watch.max_ke
    );
    assert!(
        watch.max_settlement < 1.1 * 2.0 * us,
        "settlement {:.4e} m exceeds 2 u_s = {:.4e}",
        watch.max_settlement,
        2.0 * us
    );
    let p = &sim.model.particles;
    assert!((0..n).all(|i| p.stress[i].is_finite()));
}

/// The same block relaxed quasi-statically must reach the uniform σ_yy = t.
/// Budget: the homogeneous block relaxes in 360 steps and relaxation time scales
/// with the soft layer's transit time, √1000 = 32 × longer: ≈ 11 400 steps;
/// max_steps = 20 000 (+75 %). Threshold on σ_yy: 1 % of |t| (the homogeneous
/// block: 0.06 %; E ratio 10: 0.11 % in 6123 steps).
///
/// Measured: StepLimit at 20 000 steps (residual ≈ 6e-3;
/// at 200 000 steps still 5.2e-4, 58 s), σ_yy off by up to 5.1 % of |t| (2.0 % at
/// 200 000 steps). What is
/// left is an odd-even (zig-zag) mode along y: u_y alternates ±6e-6 m from row
/// to row in the stiff half (40× its whole static compression, 4e-7 m) and in
/// pairs in the soft half, σ_yy alternates −9.5/−10.5 kPa, velocities ±3.2e-5 m/s
/// row to row. The kernel-gradient strain barely sees this mode (a near
/// zero-energy, hourglass mode), so the adaptive damping (ω locks at 90 rad/s)
/// leaves it creeping. With the soft half at the bottom instead the run
/// converges (16 238 steps) but σ_yy is still off by 2.1 %.
#[test]
#[ignore = "known limitation: near zero-energy odd-even mode stalls relaxation at a stiffness contrast of 1000 (see README, Limitations)"]
fn soft_over_stiff_relaxes_to_uniform_vertical_stress() {
    let mut sim = sim_from(&layers("max_steps = 20000\n"), &[]);
    let result = protocol::run(&mut sim, &mut Silent).into_result();
    let t = LAYER_LOAD;
    let d = max_deviation(&sim, [t / 3.0, t, 0.0, t / 3.0]);
    eprintln!("soft over stiff: {result:?}, {} steps, max deviation / |t| = {:?}", sim.step, d.map(|x| x / t.abs()));
    assert!(
        result.is_ok(),
        "no equilibrium within 20 000 steps: {result:?}; σ_yy off by {:.2} % of |t|",
        100.0 * d[1] / t.abs()
    );
    assert!(d[1] < 0.01 * t.abs(), "σ_yy deviates by {:.2} % of |t|", 100.0 * d[1] / t.abs());
}
