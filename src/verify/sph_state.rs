//! The SPH side: the run to equilibrium ([`run_sph`]), its final particle state ([`SphState`]) and the
//! MLS interpolation of that state to the probes ([`SphInterpolator`]).

use std::collections::HashMap;
use std::time::Instant;

use super::error::VerifyError;
use super::metrics::FieldValues;
use super::mls::mls_linear;
use super::{MLS_RADIUS, MLS_RADIUS_WIDE};
use crate::config::{CrackSpec, Scene};
use crate::geometry::segments_cross;
use crate::model::Model;
use crate::protocol::{self, Silent, StageSummary};
use crate::sph::Simulation;
use crate::sph::neighbours::ProbeGrid;
use crate::sph::particles::Phase;
use crate::sph::stress::Stress;

/// The final SPH particle state the comparison needs.
#[derive(Debug, Clone)]
pub struct SphState {
    /// The scene as run.
    pub scene: Scene,
    /// Reference (birth) positions.
    pub reference: Vec<[f64; 2]>,
    /// Displacement since birth (m).
    pub displacement: Vec<[f64; 2]>,
    /// Stress (Pa).
    pub stress: Vec<Stress>,
    /// Solid (true) or void.
    pub solid: Vec<bool>,
    /// Region index.
    pub region: Vec<u16>,
    /// Region names by index.
    pub region_names: Vec<String>,
    /// Cracks (no fit across them).
    pub cracks: Vec<CrackSpec>,
    /// Particle spacing (m).
    pub dx: f64,
    /// Nominal spacing of each particle (dx on the lattice, finer on graded layers): the MLS
    /// radius at a probe scales with the spacing of the nearest particle.
    pub spacing: Vec<f64>,
    /// Stage summaries.
    pub stages: Vec<StageSummary>,
    /// Total steps.
    pub steps: u64,
    /// Wall time of the run (s), model building included.
    pub wall_s: f64,
    /// Particles (all) and solid particles at the end.
    pub particles: usize,
    /// Solid particles at the end.
    pub solid_particles: usize,
    /// Worker threads.
    pub threads: usize,
}

/// Progress on stderr: each stage's end, and the residual every ~20 s.
struct Progress {
    last: Instant,
    stage: String,
}

impl crate::protocol::Observer for Progress {
    fn stage_started(&mut self, sim: &Simulation, stage: usize) {
        self.stage = sim.model.stages[stage].name.clone();
    }
    fn step_done(&mut self, _sim: &Simulation, r: &crate::protocol::StepReport) {
        if self.last.elapsed().as_secs_f64() > 20.0 {
            eprintln!("  SPH stage {}: step {}, residual {:.2e}", self.stage, r.step, r.residual);
            self.last = Instant::now();
        }
    }
    fn stage_finished(&mut self, _sim: &Simulation, s: &StageSummary) {
        eprintln!("  SPH stage {}: {} steps, residual {:.2e}, {:.1} s", s.name, s.steps, s.residual, s.wall_time_s);
    }
}

/// Runs the SPH scene to equilibrium (all stages); `progress` prints on stderr.
pub fn run_sph(model: Model, progress: bool) -> Result<SphState, VerifyError> {
    let started = Instant::now();
    let scene = &model.scene;
    let (threads, warning) = scene.solver.worker_threads(std::thread::available_parallelism().map_or(1, |n| n.get()));
    if let (true, Some(w)) = (progress, warning) {
        eprintln!("warning: {w}");
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| VerifyError::Input(format!("solver.threads = {}: {e}", scene.solver.threads)))?;
    pool.install(|| {
        let mut sim = Simulation::new(model);
        let outcome = if progress {
            protocol::run(&mut sim, &mut Progress { last: Instant::now(), stage: String::new() })
        } else {
            protocol::run(&mut sim, &mut Silent)
        };
        let stages = outcome.into_result()?;
        let p = &sim.model.particles;
        let n = p.len();
        Ok(SphState {
            scene: sim.model.scene.clone(),
            reference: p.reference.clone(),
            displacement: (0..n).map(|i| p.displacement(i)).collect(),
            stress: p.stress.clone(),
            solid: p.phase.iter().map(|&ph| ph == Phase::Solid).collect(),
            region: p.region.clone(),
            region_names: sim.model.regions.iter().map(|r| r.name.clone()).collect(),
            cracks: sim.model.cracks.clone(),
            dx: sim.model.lattice.dx,
            spacing: (0..n).map(|i| sim.model.spacing(i)).collect(),
            stages,
            steps: sim.step,
            wall_s: started.elapsed().as_secs_f64(),
            particles: n,
            solid_particles: p.phase.iter().filter(|&&ph| ph == Phase::Solid).count(),
            threads: rayon::current_num_threads(),
        })
    })
}

/// The solid particles of one region: their indices, reference positions and search grid.
type RegionCloud = (Vec<usize>, Vec<[f64; 2]>, ProbeGrid);

/// SPH values at probes: linear MLS over the visible solid particles of the probe's region.
pub struct SphInterpolator<'a> {
    state: &'a SphState,
    by_region: HashMap<String, RegionCloud>,
    fields: Vec<Vec<f64>>,
}

impl<'a> SphInterpolator<'a> {
    /// Prepares the per-region search grids.
    pub fn new(state: &'a SphState) -> Self {
        let radius = MLS_RADIUS_WIDE * state.dx;
        let mut by_region = HashMap::new();
        for (r, name) in state.region_names.iter().enumerate() {
            let idx: Vec<usize> =
                (0..state.solid.len()).filter(|&i| state.solid[i] && state.region[i] as usize == r).collect();
            if idx.is_empty() {
                continue;
            }
            let pts: Vec<[f64; 2]> = idx.iter().map(|&i| state.reference[i]).collect();
            let grid = ProbeGrid::new(&pts, radius);
            by_region.insert(name.clone(), (idx, pts, grid));
        }
        let n = state.solid.len();
        let mut fields: Vec<Vec<f64>> = (0..6).map(|_| Vec::with_capacity(n)).collect();
        for i in 0..n {
            let s = state.stress[i];
            let u = state.displacement[i];
            for (k, v) in [s.xx, s.yy, s.xy, s.zz, u[0], u[1]].into_iter().enumerate() {
                fields[k].push(v);
            }
        }
        SphInterpolator { state, by_region, fields }
    }

    /// The nearest solid particle of `region` that sees `p`: its distance and values
    /// (a diagnostic beside the MLS value: no interpolation at all).
    pub fn nearest(&self, region: &str, p: [f64; 2]) -> Option<(f64, FieldValues)> {
        let (idx, pts, grid) = self.by_region.get(region)?;
        let k = nearest_of(pts, &self.visible(pts, grid, p), p)?;
        let i = idx[k as usize];
        let q = pts[k as usize];
        Some((
            (q[0] - p[0]).hypot(q[1] - p[1]),
            FieldValues::from_stress(self.state.stress[i], self.state.displacement[i]),
        ))
    }

    /// The particles of a region's cloud near `p` that no crack hides from it.
    fn visible(&self, pts: &[[f64; 2]], grid: &ProbeGrid, p: [f64; 2]) -> Vec<u32> {
        grid.near(p)
            .into_iter()
            .filter(|&k| !self.state.cracks.iter().any(|c| segments_cross(p, pts[k as usize], c.a, c.b)))
            .collect()
    }

    /// Values at `p` from region `region` and the number of particles in the fit
    /// (`None` where the region has no particles or too few see the probe).
    pub fn at(&self, region: &str, p: [f64; 2]) -> Option<(FieldValues, usize)> {
        let (idx, pts, grid) = self.by_region.get(region)?;
        let visible = self.visible(pts, grid, p);
        let local: Vec<Vec<f64>> =
            self.fields.iter().map(|f| visible.iter().map(|&k| f[idx[k as usize]]).collect()).collect();
        let local_pts: Vec<[f64; 2]> = visible.iter().map(|&k| pts[k as usize]).collect();
        let cand: Vec<u32> = (0..visible.len() as u32).collect();
        let refs: Vec<&[f64]> = local.iter().map(|v| v.as_slice()).collect();
        let spacing = nearest_of(pts, &visible, p).map_or(self.state.dx, |k| self.state.spacing[idx[k as usize]]);
        for factor in [MLS_RADIUS, MLS_RADIUS_WIDE] {
            let radius = factor * spacing;
            if let Some(v) = mls_linear(&local_pts, &cand, &refs, p, radius) {
                let used = local_pts.iter().filter(|q| (q[0] - p[0]).hypot(q[1] - p[1]) < radius).count();
                let s = Stress::new(v[0], v[1], v[2], v[3]);
                return Some((FieldValues::from_stress(s, [v[4], v[5]]), used));
            }
        }
        None
    }
}

/// The candidate nearest to `p`.
fn nearest_of(pts: &[[f64; 2]], candidates: &[u32], p: [f64; 2]) -> Option<u32> {
    let distance = |k: u32| (pts[k as usize][0] - p[0]).hypot(pts[k as usize][1] - p[1]);
    candidates.iter().copied().min_by(|&a, &b| distance(a).total_cmp(&distance(b)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::builtin;
    use crate::verify::probes;

    fn state_with(scene: &str, overrides: &[&str]) -> SphState {
        let s = Scene::from_toml(
            builtin::scene_text(scene).unwrap(),
            &overrides.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
        )
        .unwrap();
        let model = Model::build(&s).unwrap();
        let p = &model.particles;
        let n = p.len();
        SphState {
            scene: s.clone(),
            reference: p.reference.clone(),
            displacement: vec![[0.0; 2]; n],
            stress: p.stress.clone(),
            solid: p.phase.iter().map(|&ph| ph == Phase::Solid).collect(),
            region: p.region.clone(),
            region_names: model.regions.iter().map(|r| r.name.clone()).collect(),
            cracks: model.cracks.clone(),
            dx: model.lattice.dx,
            spacing: (0..model.particles.len()).map(|i| model.spacing(i)).collect(),
            stages: vec![],
            steps: 0,
            wall_s: 0.0,
            particles: n,
            solid_particles: 0,
            threads: 1,
        }
    }

    fn linear(p: [f64; 2]) -> Stress {
        Stress::new(1e6 + 3e6 * p[0] - 2e6 * p[1], -2e6 + 5e5 * p[0], 7e5 * p[1] - 1e5, 0.25e6 * p[0])
    }

    /// The interpolation is exact for a linear stress and displacement field on the
    /// real particle clouds: the cut cells at the hole, a lining band of 3 particles, both
    /// sides of the crack (and a crack is not fitted across).
    #[test]
    fn interpolation_is_exact_for_linear_fields_on_the_case_clouds() {
        for (scene, ov) in [
            ("kirsch", vec!["domain.dx=0.25"]),
            ("lined-circular", vec!["domain.dx=0.2"]),
            ("crack-block", vec!["domain.dx=0.02"]),
            ("lined-tunnel", vec!["domain.dx=0.5"]),
        ] {
            let mut st = state_with(scene, &ov);
            // lined tunnel: make the lining solid (as after stage 3) for the test
            for i in 0..st.solid.len() {
                let name = &st.region_names[st.region[i] as usize];
                st.solid[i] = name != "hole" && name != "water" && name != "core";
                let q = st.reference[i];
                st.stress[i] = linear(q);
                st.displacement[i] = [1e-3 * q[0] - 2e-4 * q[1], 3e-4 * q[1] + 1e-5];
            }
            let probes = probes::read_csv(&probes::reference_path(scene)).unwrap();
            let interp = SphInterpolator::new(&st);
            let mut checked = 0;
            for p in &probes {
                let q = [p.x, p.y];
                let Some((v, n)) = interp.at(&p.region, q) else { continue };
                assert!(n >= 3);
                let e = linear(q);
                for (got, want) in [(v.sxx, e.xx), (v.syy, e.yy), (v.sxy, e.xy), (v.szz, e.zz)] {
                    assert!((got - want).abs() < 1e-6, "{scene} {}: {got} vs {want}", p.id);
                }
                let (s1, _) = e.principal_in_plane();
                assert!((v.s1 - s1).abs() < 1e-6);
                assert!((v.ux - (1e-3 * q[0] - 2e-4 * q[1])).abs() < 1e-15, "{scene} {}", p.id);
                checked += 1;
            }
            assert!(
                checked as f64 > 0.97 * probes.len() as f64,
                "{scene}: only {checked} of {} probes have a value",
                probes.len()
            );
        }
    }

    #[test]
    fn no_fit_across_the_crack() {
        let mut st = state_with("crack-block", &["domain.dx=0.02"]);
        // a displacement jump across the crack: +1 above, −1 below
        for i in 0..st.solid.len() {
            let q = st.reference[i];
            st.displacement[i] = [0.0, if q[1] > 0.0 { 1.0 } else { -1.0 }];
        }
        let interp = SphInterpolator::new(&st);
        let up = interp.at("block", [0.0, 1e-9]).unwrap().0.uy;
        let down = interp.at("block", [0.0, -1e-9]).unwrap().0.uy;
        assert!((up - 1.0).abs() < 1e-12 && (down + 1.0).abs() < 1e-12, "{up} {down}");
        // beyond the tip the two sides mix (no crack there)
        let ahead = interp.at("block", [0.2, 1e-9]).unwrap().0.uy;
        assert!(ahead.abs() < 0.9, "{ahead}");
    }

    #[test]
    fn no_fit_across_the_lining_interface() {
        let mut st = state_with("lined-circular", &["domain.dx=0.1"]);
        for i in 0..st.solid.len() {
            let name = &st.region_names[st.region[i] as usize];
            st.stress[i] =
                if name == "lining" { Stress::new(5.0, 0.0, 0.0, 0.0) } else { Stress::new(-3.0, 0.0, 0.0, 0.0) };
        }
        let interp = SphInterpolator::new(&st);
        assert!((interp.at("lining", [3.05 - 1e-4, 0.0]).unwrap().0.sxx - 5.0).abs() < 1e-12);
        assert!((interp.at("rock", [3.05 + 1e-3, 0.0]).unwrap().0.sxx + 3.0).abs() < 1e-12);
        assert!(interp.at("water", [0.0, 0.0]).is_none(), "voids are never interpolated");
    }
}
