//! Performance of the time integration (`cargo bench --bench step`).
//!
//! - `step/{1,2} threads`: one leapfrog step (`Simulation::advance(0.0)`: neighbour
//!   check, velocity gradients, stress update, forces, health check) of the paper's
//!   300 × 300 particle model: a 60 m × 60 m rock III block at dx = 0.2 (90 000
//!   particles), rollers left and bottom, the in-situ stress σ_v = σ_h = −12.3 MPa
//!   (490 m depth) as tractions on top and right and as the initial state.
//!   Criterion's throughput is in particles, so `elem/s` is particle-steps per second.
//! - `relaxation/kirsch 12 m dx 0.1/{1,2} threads`: a whole quasi-static run by dynamic
//!   relaxation (`solver.method = "relaxation"`; `benches/direct.rs` times the direct solve) to the
//!   default tolerance of the `kirsch` case in a 12 m model at dx = 0.1 (14 400
//!   particles, the hole's among them as voids), timed once per thread count
//!   outside criterion (one run takes tens of seconds; criterion wants ≥ 10);
//!   printed: steps, wall time, particle-steps per second (and per CPU-second,
//!   which a machine shared with other work distorts less).
//!
//! Thread counts are set with rayon pools built here (`solver.threads` is not used).
//! Samples are few and short so that the whole bench takes a few minutes.

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, SamplingMode, Throughput};
use iksph::config::Scene;
use iksph::model::Model;
use iksph::protocol::{self, Silent};
use iksph::sph::Simulation;

const BLOCK_300: &str = r#"
name = "block-300"
[domain]
width = 60.0
height = 60.0
dx = 0.2
[materials.rock]
E = 10.0e9
nu = 0.27
rho = 2550.0
[[regions]]
name = "rock"
material = "rock"
[initial]
stress = [-12.26e6, -12.26e6, 0.0]
[boundary]
left = { type = "roller" }
bottom = { type = "roller" }
right = { type = "traction", traction = [-12.26e6, 0.0] }
top = { type = "traction", traction = [0.0, -12.26e6] }
"#;

const KIRSCH_12: &str = r#"
name = "kirsch-12"
[domain]
width = 12.0
height = 12.0
dx = 0.1
[solver]
method = "relaxation"
[case]
kind = "kirsch"
radius = 3.05
far_field = [-1.0e6, -2.0e6]
[materials.rock]
E = 10.0e9
nu = 0.27
rho = 2550.0
"#;

fn simulation(text: &str) -> Simulation {
    let scene = Scene::from_toml(text, &[]).expect("bench scene parses");
    Simulation::new(Model::build(&scene).expect("bench model builds"))
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("rayon pool")
}

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(6));
    group.sampling_mode(SamplingMode::Flat);
    for threads in [1, 2] {
        let pool = pool(threads);
        let mut sim = pool.install(|| {
            let mut sim = simulation(BLOCK_300);
            sim.evaluate();
            sim
        });
        let n = sim.model.particles.len();
        assert_eq!(n, 300 * 300);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("{threads} threads"), |b| {
            b.iter(|| pool.install(|| black_box(sim.advance(0.0).expect("no blow-up"))))
        });
    }
    group.finish();
}

/// CPU time of this process so far (user + system, s), from /proc/self/stat
/// (Linux, 100 ticks per second); None elsewhere.
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = after.split_whitespace().collect();
    let (utime, stime): (f64, f64) = (f.get(11)?.parse().ok()?, f.get(12)?.parse().ok()?);
    Some((utime + stime) / 100.0)
}

/// One whole relaxation per thread count, timed directly: a run takes tens of
/// seconds, and criterion would insist on at least 10 of them.
fn relaxation_report() {
    const ID: &str = "relaxation/kirsch 12 m dx 0.1";
    for threads in [1, 2] {
        let pool = pool(threads);
        let mut sim = pool.install(|| simulation(KIRSCH_12));
        let n = sim.model.particles.len();
        let (cpu0, t0) = (process_cpu_seconds(), Instant::now());
        let summary =
            pool.install(|| protocol::run(&mut sim, &mut Silent).into_result()).expect("the kirsch model relaxes");
        let wall = t0.elapsed().as_secs_f64();
        let cpu = process_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
        let steps: u64 = summary.iter().map(|s| s.steps).sum();
        let work = n as f64 * steps as f64;
        println!(
            "{ID}/{threads} threads: {n} particles, {steps} steps to residual {:.1e}: wall {wall:.2} s, \
             {:.3e} particle-steps/s{}",
            summary.last().map_or(f64::NAN, |s| s.residual),
            work / wall,
            cpu.map_or(String::new(), |c| format!(" (CPU {c:.2} s, {:.3e} particle-steps per CPU-second)", work / c))
        );
    }
}

/// CPU time per step of the 300 × 300 model on one thread (10 steps): a check on
/// criterion's wall-clock figure when other work shares the machine.
fn step_cpu_report() {
    let pool = pool(1);
    let mut sim = pool.install(|| {
        let mut sim = simulation(BLOCK_300);
        sim.evaluate();
        sim
    });
    let n = sim.model.particles.len();
    let steps = 10;
    let (cpu0, t0) = (process_cpu_seconds(), Instant::now());
    pool.install(|| {
        for _ in 0..steps {
            black_box(sim.advance(0.0).expect("no blow-up"));
        }
    });
    let wall = t0.elapsed().as_secs_f64() / steps as f64;
    if let Some(cpu) = process_cpu_seconds().zip(cpu0).map(|(b, a)| (b - a) / steps as f64) {
        println!(
            "step/1 threads, CPU time: {:.1} ms per step ({:.3e} particle-steps per CPU-second; wall {:.1} ms)",
            1e3 * cpu,
            n as f64 / cpu,
            1e3 * wall
        );
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut c = Criterion::default().configure_from_args();
    bench_step(&mut c);
    c.final_summary();
    // as criterion: benchmarks only under `cargo bench` (--bench), not `cargo test --benches`
    let flag = |f: &str| args.iter().any(|a| a == f);
    let filter = args.iter().find(|a| !a.starts_with('-'));
    let benchmarking = flag("--bench") && !flag("--test") && !flag("--list");
    if benchmarking && filter.is_none_or(|f| "step/1 threads, CPU time".contains(f.as_str())) {
        step_cpu_report();
    }
    if benchmarking && filter.is_none_or(|f| "relaxation/kirsch 12 m dx 0.1".contains(f.as_str())) {
        relaxation_report();
    }
}
