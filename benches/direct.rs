//! The direct solve against dynamic relaxation (`cargo bench --bench direct`; issue 10):
//!
//! - the staged lined tunnel of the main job (60 m, dx 0.3 m, four stages) solved by
//!   relaxation at the default tolerance 1e-4 and by the direct solve, one after the other in
//!   this process: wall and CPU time of each and their ratio, on the lattice (and on the
//!   scene's fitted layers with `IKSPH_BENCH_FITTED_RELAXATION=1`: relaxation there takes more
//!   than 30 CPU minutes);
//! - how assembly and factorisation scale with the particle count: the same scene at three
//!   spacings (largest last, so the process's peak RSS after each is that size's peak);
//!
//! printed and written to `reports/bench/direct.json`, with the log–log plot of the scaling
//! (`reports/bench/direct-scaling.png`, each time's fitted order in the legend). Timings are
//! ratios within one run: the machine is shared.

use std::time::Instant;

use iksph::config::{Scene, builtin};
use iksph::model::Model;
use iksph::protocol::{self, Silent, StageSummary};
use iksph::report::plot::{self, Series};
use iksph::sph::Simulation;
use iksph::verify::timing::process_cpu_s;
use serde_json::json;

/// Runs the lined tunnel with `overrides`; the stages, wall and CPU seconds.
fn run(overrides: &[String]) -> (Vec<StageSummary>, f64, f64, usize) {
    let scene = Scene::from_toml(builtin::scene_text("lined-tunnel").unwrap(), overrides).expect("scene");
    let mut sim = Simulation::new(Model::build(&scene).expect("model"));
    let n = sim.model.particles.len();
    let (wall, cpu) = (Instant::now(), process_cpu_s());
    let stages = protocol::run(&mut sim, &mut Silent).into_result().expect("converges");
    (stages, wall.elapsed().as_secs_f64(), process_cpu_s() - cpu, n)
}

/// Peak resident set size of this process so far (MiB).
fn peak_rss_mib() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let mut scaling = Vec::new();
    println!("assembly and factorisation against particle count (direct, lined tunnel 60 m)");
    println!(
        "{:>6} {:>9} {:>9} {:>11} {:>10} {:>10} {:>10} {:>9}",
        "dx", "particles", "unknowns", "non-zeros", "assembly", "factor", "solve", "peak MiB"
    );
    for dx in [0.6, 0.4, 0.3] {
        let (stages, wall, _, n) = run(&[format!("domain.dx={dx}")]);
        let d: Vec<_> = stages.iter().filter_map(|s| s.direct.clone()).collect();
        let sum = |f: &dyn Fn(&iksph::protocol::direct::DirectReport) -> f64| d.iter().map(f).sum::<f64>();
        let (assembly, factor, solve) = (sum(&|r| r.assembly_s), sum(&|r| r.factorization_s), sum(&|r| r.solve_s));
        let last = d.last().expect("a direct stage");
        let rss = peak_rss_mib();
        println!(
            "{dx:>6} {n:>9} {:>9} {:>11} {assembly:>9.2}s {factor:>9.2}s {solve:>9.2}s {rss:>9.0}",
            last.unknowns, last.non_zeros
        );
        scaling.push(json!({"dx": dx, "particles": n, "unknowns": last.unknowns, "non_zeros": last.non_zeros,
            "factorization": last.factorization, "assembly_s": assembly, "factorization_s": factor, "solve_s": solve,
            "wall_s": wall, "peak_rss_mib": rss, "stages": d.len()}));
    }
    // relaxation on the fitted, graded layers takes its time step from the finest layer (more
    // than 30 CPU minutes for the staged tunnel): only on request
    let layouts: &[&str] =
        if std::env::var_os("IKSPH_BENCH_FITTED_RELAXATION").is_some() { &["lattice", "fitted"] } else { &["lattice"] };
    let mut ratios = Vec::new();
    for layout in layouts {
        let set = |method: &str| {
            vec![
                "domain.dx=0.3".to_string(),
                format!("domain.layout=\"{layout}\""),
                format!("solver.method=\"{method}\""),
            ]
        };
        let (_, direct_wall, direct_cpu, n) = run(&set("direct"));
        let (relaxed, relax_wall, relax_cpu, _) = run(&set("relaxation"));
        let steps: u64 = relaxed.iter().map(|s| s.steps).sum();
        println!(
            "staged lined tunnel, 60 m, dx 0.3, {layout} ({n} particles), relaxation at tolerance 1e-4 ({steps} steps):"
        );
        println!("  relaxation {relax_wall:.1} s wall, {relax_cpu:.1} s CPU");
        println!("  direct     {direct_wall:.2} s wall, {direct_cpu:.2} s CPU");
        println!("  ratio      {:.0}x wall, {:.0}x CPU", relax_wall / direct_wall, relax_cpu / direct_cpu);
        ratios.push(json!({"layout": layout, "particles": n, "relaxation_steps": steps,
            "relaxation_wall_s": relax_wall, "relaxation_cpu_s": relax_cpu,
            "direct_wall_s": direct_wall, "direct_cpu_s": direct_cpu,
            "speedup_wall": relax_wall / direct_wall, "speedup_cpu": relax_cpu / direct_cpu}));
    }
    let out = json!({"scaling": scaling, "lined_tunnel_dx_0.3": ratios});
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/bench");
    std::fs::create_dir_all(&dir).expect("reports/bench");
    std::fs::write(dir.join("direct.json"), serde_json::to_string_pretty(&out).unwrap()).expect("direct.json");
    scaling_figure(&dir, &scaling);
    println!("written: {} and direct-scaling.png", dir.join("direct.json").display());
}

/// The log–log plot of assembly, factorisation and solve time against the particle count,
/// each with its fitted order.
fn scaling_figure(dir: &std::path::Path, scaling: &[serde_json::Value]) {
    let column = |key: &str| scaling.iter().map(|r| r[key].as_f64().unwrap_or(f64::NAN)).collect::<Vec<f64>>();
    let particles = column("particles");
    let (assembly, factor, solve) = (column("assembly_s"), column("factorization_s"), column("solve_s"));
    let series = [
        Series::points("assembly", &particles, &assembly),
        Series::points("factorisation", &particles, &factor),
        Series::points("solve", &particles, &solve),
    ];
    plot::loglog(
        &dir.join("direct-scaling.png"),
        "Direct solve of the staged lined tunnel (60 m, three solved stages)",
        "particles",
        "time summed over the stages (s)",
        &series,
        true,
    )
    .expect("direct-scaling.png");
}
