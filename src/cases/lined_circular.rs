//! Case `lined-circular` (cases.md): a circular lining bonded to rock under internal water pressure; setup, the Lamé-based exact solution and probe sets.

use super::exact::{PlaneStress, is_inside_radius, polar_coordinates, polar_to_cartesian};
use super::probes::{FACE_OFFSET, ProbeBuilder, polar};
use super::{CaseSetup, ExactStress, single_stage, solid, void};
use crate::config::{BoundarySpec, EdgeCondition, Scene};
use crate::geometry::Shape;
use crate::sph::stress::Stress;

/// Lamé (1852) thick cylinder inner_radius a → outer_radius b, plane strain, compressive pressures on the inner and outer faces; cases.md 'Analytic anchors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lame {
    /// Centre (m).
    pub centre: [f64; 2],
    /// Inner radius a (m).
    pub inner_radius: f64,
    /// Outer radius b (m).
    pub outer_radius: f64,
    /// Pressure p on r = a, positive = compressive (σ_rr(a) = −p).
    pub inner_pressure: f64,
    /// Pressure q on r = b, positive = compressive (σ_rr(b) = −q).
    pub outer_pressure: f64,
}

impl Lame {
    /// σ_r,θ = (p a² − q b²)/(b² − a²) ∓ (p − q) a² b²/((b² − a²) r²) for a ≤ r ≤ b, `None` outside the wall; Lamé (1852), cases.md.
    pub fn stress(&self, p: [f64; 2]) -> Option<PlaneStress> {
        let (r, theta) = polar_coordinates(p, self.centre);
        if !self.is_in_wall(r) {
            return None;
        }
        let (mean, c) = self.coefficients();
        let s_rr = mean - c / (r * r);
        let s_tt = mean + c / (r * r);
        Some(PlaneStress::from_polar(s_rr, s_tt, 0.0, theta))
    }

    /// Plane-strain radial displacement u_r = r/(2G)[(1 − 2ν)A + C/r²] from the stress-free state (A, C the Lamé constants of `stress`), `None` outside the wall; Lamé (1852).
    pub fn displacement(&self, p: [f64; 2], e: f64, nu: f64) -> Option<[f64; 2]> {
        let (r, theta) = polar_coordinates(p, self.centre);
        if !self.is_in_wall(r) {
            return None;
        }
        Some(polar_to_cartesian(self.radial_displacement(r, e, nu), 0.0, theta))
    }

    fn is_in_wall(&self, r: f64) -> bool {
        !is_inside_radius(r, self.inner_radius) && !is_inside_radius(self.outer_radius, r)
    }

    /// The constants (A, C) with σ_rr = A − C/r², σ_θθ = A + C/r².
    fn coefficients(&self) -> (f64, f64) {
        let (a2, b2) = (self.inner_radius.powi(2), self.outer_radius.powi(2));
        let (p, q) = (self.inner_pressure, self.outer_pressure);
        ((p * a2 - q * b2) / (b2 - a2), (p - q) * a2 * b2 / (b2 - a2))
    }

    fn radial_displacement(&self, r: f64, e: f64, nu: f64) -> f64 {
        let (mean, c) = self.coefficients();
        let shear_modulus = e / (2.0 * (1.0 + nu));
        r / (2.0 * shear_modulus) * ((1.0 - 2.0 * nu) * mean + c / (r * r))
    }
}

/// Lined circular tunnel: lining a→b (E_c, ν_c) bonded to infinite rock (E_r, ν_r), internal pressure p, no in-situ stress, plane strain; cases.md 'Analytic anchors' (k, contact pressure q).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinedCircular {
    /// Centre (m).
    pub centre: [f64; 2],
    /// Inner radius a (m).
    pub inner_radius: f64,
    /// Outer radius b (m).
    pub outer_radius: f64,
    /// Lining Young's modulus E_c (Pa).
    pub lining_e: f64,
    /// Lining Poisson ratio ν_c.
    pub lining_nu: f64,
    /// Rock Young's modulus E_r (Pa).
    pub rock_e: f64,
    /// Rock Poisson ratio ν_r.
    pub rock_nu: f64,
    /// Water pressure p on the lining's inner face, positive = compressive.
    pub internal_pressure: f64,
}

impl LinedCircular {
    /// Contact pressure q = 2(1 − ν_c) p a²/((1 − 2ν_c) b² + a² + k(b² − a²)), k = E_c(1 + ν_r)/(E_r(1 + ν_c)) (compression positive); cases.md.
    pub fn contact_pressure(&self) -> f64 {
        let (a2, b2) = (self.inner_radius.powi(2), self.outer_radius.powi(2));
        let k = self.lining_e * (1.0 + self.rock_nu) / (self.rock_e * (1.0 + self.lining_nu));
        2.0 * (1.0 - self.lining_nu) * self.internal_pressure * a2
            / ((1.0 - 2.0 * self.lining_nu) * b2 + a2 + k * (b2 - a2))
    }

    /// Lining (a ≤ r ≤ b, r = b counts as lining) Lamé stress with pressures p, q; rock (r > b) σ_r = −q b²/r², σ_θ = q b²/r²; `None` in the opening r < a; cases.md.
    pub fn stress(&self, p: [f64; 2]) -> Option<PlaneStress> {
        let (r, theta) = polar_coordinates(p, self.centre);
        if is_inside_radius(r, self.inner_radius) {
            return None;
        }
        if r <= self.outer_radius {
            return self.lining().stress(p);
        }
        let decay = self.contact_pressure() * (self.outer_radius / r).powi(2);
        Some(PlaneStress::from_polar(-decay, decay, 0.0, theta))
    }

    /// Plane-strain displacement from the unloaded state (lining Lamé u_r, rock u_r = q b²/(2G_r r)), continuous at r = b; `None` in the opening r < a; cases.md.
    pub fn displacement(&self, p: [f64; 2]) -> Option<[f64; 2]> {
        let (r, theta) = polar_coordinates(p, self.centre);
        if is_inside_radius(r, self.inner_radius) {
            return None;
        }
        if r <= self.outer_radius {
            return self.lining().displacement(p, self.lining_e, self.lining_nu);
        }
        let rock_shear_modulus = self.rock_e / (2.0 * (1.0 + self.rock_nu));
        let u_r = self.contact_pressure() * self.outer_radius.powi(2) / (2.0 * rock_shear_modulus * r);
        Some(polar_to_cartesian(u_r, 0.0, theta))
    }

    fn lining(&self) -> Lame {
        Lame {
            centre: self.centre,
            inner_radius: self.inner_radius,
            outer_radius: self.outer_radius,
            inner_pressure: self.internal_pressure,
            outer_pressure: self.contact_pressure(),
        }
    }
}

/// Rock, the lining annulus and the water disc at the internal pressure, exact edges, one stage "operation".
pub fn setup(excavation_radius: f64, lining_thickness: f64, internal_pressure: f64) -> CaseSetup {
    let origin = [0.0, 0.0];
    let inner = excavation_radius - lining_thickness;
    CaseSetup {
        regions: vec![
            solid("rock", "rock", None),
            solid(
                "lining",
                "lining",
                Some(Shape::Annulus { centre: origin, inner_radius: inner, outer_radius: excavation_radius }),
            ),
            void("water", Shape::Circle { centre: origin, radius: inner }, internal_pressure),
        ],
        boundary: BoundarySpec::all(EdgeCondition::Exact),
        cracks: vec![],
        initial_stress: None,
        stages: single_stage("operation"),
    }
}

/// The lined-circular stress with the plane-strain σ_zz of lining or rock; the water pressure in the opening.
pub fn exact_stress(
    scene: &Scene,
    excavation_radius: f64,
    lining_thickness: f64,
    internal_pressure: f64,
) -> ExactStress {
    let rock = &scene.materials["rock"];
    let lining = &scene.materials["lining"];
    let solution = LinedCircular {
        centre: [0.0, 0.0],
        inner_radius: excavation_radius - lining_thickness,
        outer_radius: excavation_radius,
        lining_e: lining.youngs_modulus,
        lining_nu: lining.nu,
        rock_e: rock.youngs_modulus,
        rock_nu: rock.nu,
        internal_pressure,
    };
    let (nu_r, nu_c, b) = (rock.nu, lining.nu, excavation_radius);
    std::sync::Arc::new(move |p: [f64; 2]| {
        let nu = if p[0].hypot(p[1]) < b { nu_c } else { nu_r };
        match solution.stress(p) {
            Some(s) => Stress::new(s.sxx, s.syy, s.sxy, nu * (s.sxx + s.syy)),
            None => Stress::pressure(internal_pressure),
        }
    })
}

/// Radial lines at 0°, 45°, 90° through lining and rock, the lining mid-surface, a rock arc at 1.5 b, the grid and the named points.
pub fn probes(b: &mut ProbeBuilder, scene: &Scene, excavation_radius: f64, lining_thickness: f64) {
    let (rb, t, f) = (excavation_radius, lining_thickness, FACE_OFFSET);
    let ra = rb - t;
    let half = 0.5 * scene.domain.width.min(scene.domain.height);
    let mut radii: Vec<f64> = (0..=6).map(|k| ra + k as f64 * t / 6.0).collect();
    radii[0] = ra + f;
    radii[6] = rb - f;
    radii.extend([1e-3, 0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 2.75].iter().map(|d| rb + d).filter(|&r| r < half - 0.2));
    for th in [0.0, 45.0, 90.0] {
        b.line(&format!("radial-{th:.0}"), "r (m)", radii.iter().map(|&r| (r, polar(r, th))));
    }
    let th5: Vec<f64> = (0..72).map(|k| 5.0 * k as f64).collect();
    b.line("lining-mid", "theta (deg)", th5.iter().map(|&th| (th, polar(rb - 0.5 * t, th))));
    let th10: Vec<f64> = (0..36).map(|k| 10.0 * k as f64).collect();
    b.line("rock-arc", "theta (deg), r = 1.5 b", th10.iter().map(|&th| (th, polar(1.5 * rb, th))));
    let g = (half - 0.5).floor() + 0.5;
    b.grid(g, 1.0);
    b.named("inner-face-0", [ra + f, 0.0]);
    b.named("inner-face-90", [0.0, ra + f]);
    b.named("lining-outer-0", [rb - f, 0.0]);
    b.named("rock-interface-0", [rb + 1e-3, 0.0]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::exact::plane_strain_strain;
    use crate::cases::exact::testing::{ROCK_E, ROCK_NU, Rng, assert_strain_matches, equilibrium_residual, strain_of};
    use approx::assert_relative_eq;

    fn lined() -> LinedCircular {
        LinedCircular {
            centre: [0.0, 0.0],
            inner_radius: 2.45,
            outer_radius: 3.05,
            lining_e: 28.0e9,
            lining_nu: 0.20,
            rock_e: ROCK_E,
            rock_nu: ROCK_NU,
            internal_pressure: 1.0e6,
        }
    }

    #[test]
    fn lame_boundary_conditions_and_compatibility() {
        let lame = Lame {
            centre: [1.0, 1.0],
            inner_radius: 2.0,
            outer_radius: 3.0,
            inner_pressure: 2.0e6,
            outer_pressure: 0.5e6,
        };
        let (e, nu) = (28.0e9, 0.2);
        for theta in [0.0, 1.0, 2.0, 4.0] {
            let at = |r: f64| [1.0 + r * f64::cos(theta), 1.0 + r * f64::sin(theta)];
            let (rr_a, _, rt_a) = lame.stress(at(2.0)).expect("wall").polar(at(2.0), lame.centre);
            let (rr_b, _, rt_b) = lame.stress(at(3.0)).expect("wall").polar(at(3.0), lame.centre);
            assert_relative_eq!(rr_a, -2.0e6, epsilon = 1e-6);
            assert_relative_eq!(rr_b, -0.5e6, epsilon = 1e-6);
            assert!(rt_a.abs() < 1e-6 && rt_b.abs() < 1e-6);
            assert!(lame.stress(at(1.9)).is_none() && lame.stress(at(3.1)).is_none());
            assert!(lame.displacement(at(1.9), e, nu).is_none());
        }
        let mut rng = Rng(5);
        for _ in 0..100 {
            let p = rng.point_in_ring(lame.centre, 2.01, 2.99);
            let res = equilibrium_residual(|q| lame.stress(q).expect("wall"), p, 1e-4);
            assert!(res[0].abs() < 1.0 && res[1].abs() < 1.0, "{res:?}");
            let fd = strain_of(|q| lame.displacement(q, e, nu).expect("wall"), p, 1e-3);
            let hooke = plane_strain_strain(&lame.stress(p).expect("wall"), e, nu);
            assert_strain_matches(fd, hooke, 2.0e6 / e, "lame");
        }
    }

    #[test]
    fn lined_circular_boundary_and_interface_conditions() {
        let l = lined();
        let q = l.contact_pressure();
        // cases.md numbers: a = 2.45, b = 3.05, C25 in rock III, p = 1 MPa.
        let k = 28.0e9 * 1.27 / (10.0e9 * 1.2);
        let (a2, b2) = (2.45f64.powi(2), 3.05f64.powi(2));
        assert_relative_eq!(q, 2.0 * 0.8 * 1.0e6 * a2 / (0.6 * b2 + a2 + k * (b2 - a2)), max_relative = 1e-14);
        assert!(q > 0.0 && q < l.internal_pressure);
        for theta in [0.0, 0.4, 1.9, 3.5, 5.0] {
            let at = |r: f64| [r * f64::cos(theta), r * f64::sin(theta)];
            let (rr, _, rt) = l.stress(at(2.45)).expect("lining").polar(at(2.45), l.centre);
            assert_relative_eq!(rr, -1.0e6, epsilon = 1e-6);
            assert!(rt.abs() < 1e-6);
            let eps = 1e-9;
            let inside = l.stress(at(3.05 - eps)).expect("lining").polar(at(3.05 - eps), l.centre);
            let outside = l.stress(at(3.05 + eps)).expect("rock").polar(at(3.05 + eps), l.centre);
            assert_relative_eq!(inside.0, -q, epsilon = 1e-2);
            assert_relative_eq!(outside.0, -q, epsilon = 1e-2);
            let (u_in, u_out) =
                (l.displacement(at(3.05 - eps)).expect("lining"), l.displacement(at(3.05 + eps)).expect("rock"));
            assert!((u_in[0] - u_out[0]).abs() < 1e-12 && (u_in[1] - u_out[1]).abs() < 1e-12, "{u_in:?} {u_out:?}");
            let ratio = l.stress(at(6.1)).expect("rock").polar(at(6.1), l.centre).0 / outside.0;
            assert_relative_eq!(ratio, 0.25, max_relative = 1e-6);
            let (_, tt_rock, _) = l.stress(at(6.1)).expect("rock").polar(at(6.1), l.centre);
            assert_relative_eq!(tt_rock, q / 4.0, max_relative = 1e-9);
            assert!(l.stress(at(2.4)).is_none() && l.displacement(at(2.4)).is_none());
        }
        // With the rock as stiff as the lining material, the answer is an unlined hole in one elastic plane: q = p a²/b² (Lamé, infinite plane).
        let uniform = LinedCircular { rock_e: l.lining_e, rock_nu: l.lining_nu, ..l };
        assert_relative_eq!(uniform.contact_pressure(), 1.0e6 * a2 / b2, max_relative = 1e-12);
    }

    #[test]
    fn lined_circular_equilibrium_and_compatibility() {
        let l = lined();
        let mut rng = Rng(21);
        for _ in 0..200 {
            let lining_point = rng.point_in_ring(l.centre, 2.46, 3.04);
            let rock_point = rng.point_in_ring(l.centre, 3.06, 20.0);
            for (p, e, nu) in [(lining_point, l.lining_e, l.lining_nu), (rock_point, l.rock_e, l.rock_nu)] {
                let res = equilibrium_residual(|q| l.stress(q).expect("material"), p, 1e-4);
                assert!(res[0].abs() < 1.0 && res[1].abs() < 1.0, "{p:?}: {res:?}");
                let fd = strain_of(|q| l.displacement(q).expect("material"), p, 1e-3);
                let hooke = plane_strain_strain(&l.stress(p).expect("material"), e, nu);
                assert_strain_matches(fd, hooke, 1.0e6 / e, "lined");
            }
        }
    }
}
