//! Measures shared by the verification suites (each suite uses some of them).
#![allow(dead_code)]

use iksph::sph::Simulation;
use iksph::sph::particles::Phase;
use iksph::sph::stress::Stress;

/// Polar components (σ_rr, σ_θθ) of a stress about the origin at point x.
pub fn polar(s: &Stress, x: [f64; 2]) -> (f64, f64) {
    let r = x[0].hypot(x[1]);
    let (c, sn) = (x[0] / r, x[1] / r);
    (c * c * s.xx + 2.0 * c * sn * s.xy + sn * sn * s.yy, sn * sn * s.xx - 2.0 * c * sn * s.xy + c * c * s.yy)
}

/// Relative L2 error of (σ_rr, σ_θθ) against the scene's exact solution over the solid
/// particles selected by `keep(r)`.
pub fn polar_error(sim: &Simulation, keep: &dyn Fn(f64) -> bool) -> f64 {
    let exact = sim.model.exact.as_ref().expect("exact solution");
    let p = &sim.model.particles;
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..p.len() {
        let x = p.reference[i];
        if p.phase[i] != Phase::Solid || !keep(x[0].hypot(x[1])) {
            continue;
        }
        let (a, b) = polar(&p.stress[i], x);
        let (ea, eb) = polar(&exact(x), x);
        num += (a - ea).powi(2) + (b - eb).powi(2);
        den += ea * ea + eb * eb;
    }
    (num / den).sqrt()
}

/// Largest deviation of the patch test's stress from the applied (σx, σy) = (−1, −2) MPa, over
/// |σy| = 2 MPa, in any particle (edges included).
pub fn patch_deviation(sim: &Simulation) -> f64 {
    let p = &sim.model.particles;
    (0..p.len())
        .map(|i| {
            let s = p.stress[i];
            (s.xx + 1e6).abs().max((s.yy + 2e6).abs()).max(s.xy.abs()) / 2e6
        })
        .fold(0.0, f64::max)
}

/// The homogeneous lining's first failure on the 30 m lined tunnel (dx 0.3 m in the rock, the
/// scene's fitted layers): `lined-tunnel-fracture` overrides, pressurized by events from the
/// elastic design pressure 1.0 MPa to the first failure.
pub const HOMOGENEOUS_LINING_30M: [&str; 6] = [
    "domain.width=30.0",
    "domain.height=30.0",
    "domain.dx=0.3",
    "materials.lining.weibull_shape=inf",
    "fracture.pressure_start=1.0e6",
    "fracture.max_failed=1",
];
