//! Case `kirsch` (cases.md): a pressurised circular hole in a plate under a far field; setup, Kirsch's exact solution and probe sets.

use super::exact::{PlaneStress, is_inside_radius, plane_strain_strain, polar_coordinates, polar_to_cartesian};
use super::probes::{ProbeBuilder, polar};
use super::{CaseSetup, ExactStress, single_stage, solid, void};
use crate::config::{BoundarySpec, EdgeCondition, Scene};
use crate::geometry::Shape;
use crate::sph::stress::Stress;

/// Kirsch (1898) circular hole in an infinite plate under far field (far_sxx, far_syy), no far-field shear, plus internal pressure (Lamé term); cases.md 'Analytic anchors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kirsch {
    /// Hole centre (m).
    pub centre: [f64; 2],
    /// Hole radius a (m).
    pub radius: f64,
    /// Far-field σ_xx (Pa).
    pub far_sxx: f64,
    /// Far-field σ_yy (Pa).
    pub far_syy: f64,
    /// Pressure on the hole wall, positive = compressive (σ_rr = −p at r = a).
    pub internal_pressure: f64,
}

impl Kirsch {
    /// Total stress (far field + hole perturbation); Kirsch (1898). Inside the hole (r < radius, beyond a relative 1e-12) there is no material: every component is NaN.
    pub fn stress(&self, p: [f64; 2]) -> PlaneStress {
        let (r, theta) = polar_coordinates(p, self.centre);
        if is_inside_radius(r, self.radius) {
            return PlaneStress { sxx: f64::NAN, syy: f64::NAN, sxy: f64::NAN };
        }
        let mean = 0.5 * (self.far_sxx + self.far_syy);
        let deviator = 0.5 * (self.far_sxx - self.far_syy);
        let a2 = (self.radius / r).powi(2);
        let a4 = a2 * a2;
        let (sin2, cos2) = (2.0 * theta).sin_cos();
        let pressure = self.internal_pressure * a2;
        let s_rr = mean * (1.0 - a2) + deviator * (1.0 - 4.0 * a2 + 3.0 * a4) * cos2 - pressure;
        let s_tt = mean * (1.0 + a2) - deviator * (1.0 + 3.0 * a4) * cos2 + pressure;
        let s_rt = -deviator * (1.0 + 2.0 * a2 - 3.0 * a4) * sin2;
        PlaneStress::from_polar(s_rr, s_tt, s_rt, theta)
    }

    /// Plane-strain displacement caused by the hole and its pressure, relative to the far-field-loaded intact plate (the excavation-induced displacement: zero at infinity); Kirsch (1898), e.g. Brady & Brown eq. 7.11. Add [`Kirsch::far_field_displacement`] for the displacement from a stress-free plate. NaN inside the hole.
    pub fn displacement(&self, p: [f64; 2], e: f64, nu: f64) -> [f64; 2] {
        let (r, theta) = polar_coordinates(p, self.centre);
        if is_inside_radius(r, self.radius) {
            return [f64::NAN, f64::NAN];
        }
        let shear_modulus = e / (2.0 * (1.0 + nu));
        let mean = 0.5 * (self.far_sxx + self.far_syy);
        let deviator = 0.5 * (self.far_sxx - self.far_syy);
        let a2 = (self.radius / r).powi(2);
        let scale = self.radius * self.radius / (2.0 * shear_modulus * r);
        let (sin2, cos2) = (2.0 * theta).sin_cos();
        let u_r = scale * (mean + self.internal_pressure + deviator * (4.0 * (1.0 - nu) - a2) * cos2);
        let u_t = -scale * deviator * (2.0 * (1.0 - 2.0 * nu) + a2) * sin2;
        polar_to_cartesian(u_r, u_t, theta)
    }

    /// Plane-strain displacement of the intact plate under the uniform far field, zero at `centre` and without rotation: u = ε0·(p − centre); Hooke's law.
    pub fn far_field_displacement(&self, p: [f64; 2], e: f64, nu: f64) -> [f64; 2] {
        let strain = plane_strain_strain(&PlaneStress { sxx: self.far_sxx, syy: self.far_syy, sxy: 0.0 }, e, nu);
        [strain[0] * (p[0] - self.centre[0]), strain[1] * (p[1] - self.centre[1])]
    }
}

/// Rock with the hole, exact edges, the far field as initial stress, one stage "excavated".
pub fn setup(radius: f64, far_field: [f64; 2], internal_pressure: f64) -> CaseSetup {
    CaseSetup {
        regions: vec![
            solid("rock", "rock", None),
            void("hole", Shape::Circle { centre: [0.0, 0.0], radius }, internal_pressure),
        ],
        boundary: BoundarySpec::all(EdgeCondition::Exact),
        cracks: vec![],
        initial_stress: Some([far_field[0], far_field[1], 0.0]),
        stages: single_stage("excavated"),
    }
}

/// Kirsch's stress with the plane-strain σ_zz of the rock.
pub fn exact_stress(scene: &Scene, radius: f64, far_field: [f64; 2], internal_pressure: f64) -> ExactStress {
    let solution =
        Kirsch { centre: [0.0, 0.0], radius, far_sxx: far_field[0], far_syy: far_field[1], internal_pressure };
    let nu = scene.materials["rock"].nu;
    std::sync::Arc::new(move |p: [f64; 2]| {
        let s = solution.stress(p);
        Stress::new(s.sxx, s.syy, s.sxy, nu * (s.sxx + s.syy))
    })
}

/// Radial lines at 0°, 45°, 90°, the hole edge, an arc at 1.5 a, the grid and the named points.
pub fn probes(b: &mut ProbeBuilder, scene: &Scene, radius: f64) {
    let ra = radius;
    let half = 0.5 * scene.domain.width.min(scene.domain.height);
    let radii: Vec<f64> = [1e-3, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 2.75]
        .iter()
        .map(|d| ra + d)
        .filter(|&r| r < half - 0.2)
        .collect();
    for th in [0.0, 45.0, 90.0] {
        b.line(&format!("radial-{th:.0}"), "r (m)", radii.iter().map(|&r| (r, polar(r, th))));
    }
    let th5: Vec<f64> = (0..72).map(|k| 5.0 * k as f64).collect();
    b.line("hole-edge", "theta (deg), r = a + 1 mm", th5.iter().map(|&th| (th, polar(ra + 1e-3, th))));
    let th10: Vec<f64> = (0..36).map(|k| 10.0 * k as f64).collect();
    b.line("rock-arc", "theta (deg), r = 1.5 a", th10.iter().map(|&th| (th, polar(1.5 * ra, th))));
    let g = (half - 0.5).floor() + 0.5;
    b.grid(g, 1.0);
    b.named("hole-edge-0", [ra + 1e-3, 0.0]);
    b.named("hole-edge-90", [0.0, ra + 1e-3]);
    b.named("r-1.5a-0", [1.5 * ra, 0.0]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::exact::testing::{ROCK_E, ROCK_NU, Rng, assert_strain_matches, equilibrium_residual, strain_of};
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    fn kirsch() -> Kirsch {
        Kirsch { centre: [0.5, -0.3], radius: 3.05, far_sxx: -1.0e6, far_syy: -2.0e6, internal_pressure: 0.4e6 }
    }

    #[test]
    fn kirsch_boundary_conditions_and_far_field() {
        let k = kirsch();
        for i in 0..36 {
            let theta = i as f64 * PI / 18.0;
            let at = |r: f64| [k.centre[0] + r * theta.cos(), k.centre[1] + r * theta.sin()];
            let (rr, tt, rt) = k.stress(at(k.radius)).polar(at(k.radius), k.centre);
            assert_relative_eq!(rr, -k.internal_pressure, epsilon = 1e-6);
            assert!(rt.abs() < 1e-6);
            let hoop =
                k.far_sxx + k.far_syy - 2.0 * (k.far_sxx - k.far_syy) * (2.0 * theta).cos() + k.internal_pressure;
            assert_relative_eq!(tt, hoop, epsilon = 1e-6);
            let far = k.stress(at(100.0 * k.radius));
            assert!((far.sxx - k.far_sxx).abs() < 1e-3 * 2.0e6);
            assert!((far.syy - k.far_syy).abs() < 1e-3 * 2.0e6);
            assert!(far.sxy.abs() < 1e-3 * 2.0e6);
        }
        // Classic hole values without pressure: σθ = 3σy − σx at θ = 0 and 3σx − σy at θ = 90°.
        let plain = Kirsch { internal_pressure: 0.0, ..k };
        let side = plain.stress([k.centre[0] + k.radius, k.centre[1]]);
        assert_relative_eq!(side.syy, 3.0 * k.far_syy - k.far_sxx, epsilon = 1e-6);
        let top = plain.stress([k.centre[0], k.centre[1] + k.radius]);
        assert_relative_eq!(top.sxx, 3.0 * k.far_sxx - k.far_syy, epsilon = 1e-6);
        assert!(k.stress(k.centre).sxx.is_nan());
        assert!(k.displacement([k.centre[0] + 1.0, k.centre[1]], ROCK_E, ROCK_NU)[0].is_nan());
    }

    #[test]
    fn kirsch_equilibrium_and_compatibility() {
        let k = kirsch();
        let mut rng = Rng(11);
        for _ in 0..200 {
            let p = rng.point_in_ring(k.centre, 1.05 * k.radius, 6.0 * k.radius);
            let res = equilibrium_residual(|q| k.stress(q), p, 1e-4);
            assert!(res[0].abs() < 1e-6 * 2.0e6 / k.radius && res[1].abs() < 1e-6 * 2.0e6 / k.radius, "{p:?}: {res:?}");
            // The hole-induced displacement carries the stress change from the far field.
            let fd = strain_of(|q| k.displacement(q, ROCK_E, ROCK_NU), p, 1e-3);
            let s = k.stress(p);
            let change = PlaneStress { sxx: s.sxx - k.far_sxx, syy: s.syy - k.far_syy, sxy: s.sxy };
            assert_strain_matches(fd, plane_strain_strain(&change, ROCK_E, ROCK_NU), 2.0e6 / ROCK_E, "perturbation");
            // The total displacement carries the total stress.
            let total = |q: [f64; 2]| {
                let (u, v) = (k.displacement(q, ROCK_E, ROCK_NU), k.far_field_displacement(q, ROCK_E, ROCK_NU));
                [u[0] + v[0], u[1] + v[1]]
            };
            assert_strain_matches(
                strain_of(total, p, 1e-3),
                plane_strain_strain(&s, ROCK_E, ROCK_NU),
                2.0e6 / ROCK_E,
                "total",
            );
        }
        // The hole-induced displacement decays like 1/r.
        let magnitude = |r: f64| {
            let u = k.displacement([k.centre[0] + r * 0.6, k.centre[1] + r * 0.8], ROCK_E, ROCK_NU);
            u[0].hypot(u[1])
        };
        assert_relative_eq!(magnitude(2.0e3 * k.radius) / magnitude(1.0e3 * k.radius), 0.5, max_relative = 1e-6);
    }

    #[test]
    fn kirsch_convergence_sign() {
        // Compressive far field, no pressure: the wall moves inwards.
        let k = Kirsch { internal_pressure: 0.0, ..kirsch() };
        for theta in [0.0f64, 0.7, PI / 2.0, 2.5] {
            let p = [k.centre[0] + k.radius * theta.cos(), k.centre[1] + k.radius * theta.sin()];
            let u = k.displacement(p, ROCK_E, ROCK_NU);
            assert!(u[0] * theta.cos() + u[1] * theta.sin() < 0.0);
        }
    }
}
