//! Case `crack-block` (cases.md): a pressurised Griffith crack in a confined block; setup, the Westergaard exact solution and probe sets.

use std::f64::consts::PI;

use super::exact::{Complex, PlaneStress, plane_strain_strain};
use super::probes::{ProbeBuilder, polar};
use super::{CaseSetup, single_stage, solid};
use crate::config::{BoundarySpec, CrackSpec, EdgeCondition, Scene};

/// Exclusion radius around a crack tip, in units of the crack half-length a:
/// probes closer than 0.5 a to a tip are `singular`. The FEM reference is validated
/// from 0.5 a on (fenics_ref/README.md: no quarter-point elements), and at the CI
/// spacing (dx = a/5) the SPH kernel support (2.6 dx) reaches the tip from there.
pub const TIP_EXCLUSION: f64 = 0.5;

/// Griffith crack on the x-axis through `centre`, half-length a, pressure p on both faces, remote (S_x, S_y); Westergaard (1939) potential Z = (p + S_y) z/√(z² − a²) − p, cases.md 'Analytic anchors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Griffith {
    /// Crack centre (m).
    pub centre: [f64; 2],
    /// Half-length a (m).
    pub half_length: f64,
    /// Pressure on the crack faces, positive = compressive on the faces (opens the crack).
    pub pressure: f64,
    /// Remote σ_xx, S_x (Pa).
    pub remote_sxx: f64,
    /// Remote σ_yy, S_y (Pa).
    pub remote_syy: f64,
}

impl Griffith {
    /// σ_xx = Re Z − y Im Z′ + (S_x − S_y), σ_yy = Re Z + y Im Z′, σ_xy = −y Re Z′ (Westergaard 1939; cases.md). On the crack line |x| < a, y = 0 is the upper face (y → 0+); the tips x = ±a are singular.
    pub fn stress(&self, p: [f64; 2]) -> PlaneStress {
        let z = self.local(p);
        let root = self.root(z);
        let load = self.pressure + self.remote_syy;
        let potential = z.div(root).scale(load).sub(Complex::real(self.pressure));
        let derivative = Complex::real(-load * self.half_length.powi(2)).div(root.mul(root).mul(root));
        let y = z.im;
        PlaneStress {
            sxx: potential.re - y * derivative.im + (self.remote_sxx - self.remote_syy),
            syy: potential.re + y * derivative.im,
            sxy: -y * derivative.re,
        }
    }

    /// Plane-strain displacement from the stress-free state with the symmetric reference (u_x = 0 on x = 0; u_y = 0 on y = 0 outside the crack): 2G u_x = (1 − 2ν) Re Ẑ − y Im Z, 2G u_y = 2(1 − ν) Im Ẑ − y Re Z, Ẑ = (p + S_y)√(z² − a²) − p z, plus the uniform S_x − S_y part; Westergaard (1939). y = 0 on the crack is the upper face.
    pub fn displacement(&self, p: [f64; 2], e: f64, nu: f64) -> [f64; 2] {
        let z = self.local(p);
        let root = self.root(z);
        let load = self.pressure + self.remote_syy;
        let potential = z.div(root).scale(load).sub(Complex::real(self.pressure));
        let integral = root.scale(load).sub(z.scale(self.pressure));
        let shear_modulus = e / (2.0 * (1.0 + nu));
        let y = z.im;
        let extra = PlaneStress { sxx: self.remote_sxx - self.remote_syy, syy: 0.0, sxy: 0.0 };
        let strain = plane_strain_strain(&extra, e, nu);
        [
            ((1.0 - 2.0 * nu) * integral.re - y * potential.im) / (2.0 * shear_modulus) + strain[0] * z.re,
            (2.0 * (1.0 - nu) * integral.im - y * potential.re) / (2.0 * shear_modulus) + strain[1] * y,
        ]
    }

    /// Plane-strain opening (u_y jump) 4(1 − ν²)(p + S_y)√(a² − x²)/E at local abscissa x = p.x − centre.x, zero for |x| ≥ a; Sneddon (1946), cases.md.
    pub fn opening(&self, x: f64, e: f64, nu: f64) -> f64 {
        let a = self.half_length;
        if x.abs() >= a {
            return 0.0;
        }
        4.0 * (1.0 - nu * nu) * (self.pressure + self.remote_syy) * (a * a - x * x).sqrt() / e
    }

    /// Mode-I stress intensity factor K_I = (p + S_y)√(πa) (Pa·√m); cases.md.
    pub fn stress_intensity(&self) -> f64 {
        (self.pressure + self.remote_syy) * (PI * self.half_length).sqrt()
    }

    fn local(&self, p: [f64; 2]) -> Complex {
        Complex { re: p[0] - self.centre[0], im: p[1] - self.centre[1] }
    }

    /// √(z² − a²) as √(z − a)·√(z + a) with principal roots: ~z at infinity, cut on [−a, a].
    fn root(&self, z: Complex) -> Complex {
        let a = Complex::real(self.half_length);
        z.sub(a).sqrt().mul(z.add(a).sqrt())
    }
}

/// The block under confining tractions on its left and right edges, free top and bottom, the pressurised crack, one stage "pressurized".
pub fn setup(crack_half_length: f64, crack_pressure: f64, confining_pressure: f64) -> CaseSetup {
    CaseSetup {
        regions: vec![solid("block", "block", None)],
        boundary: BoundarySpec {
            left: EdgeCondition::Traction { traction: [confining_pressure, 0.0] },
            right: EdgeCondition::Traction { traction: [-confining_pressure, 0.0] },
            bottom: EdgeCondition::Traction { traction: [0.0, 0.0] },
            top: EdgeCondition::Traction { traction: [0.0, 0.0] },
        },
        cracks: vec![CrackSpec { a: [-crack_half_length, 0.0], b: [crack_half_length, 0.0], pressure: crack_pressure }],
        initial_stress: Some([-confining_pressure, 0.0, 0.0]),
        stages: single_stage("pressurized"),
    }
}

/// The two crack tips and the exclusion radius [`TIP_EXCLUSION`] · a around them.
pub fn singular_points(crack_half_length: f64) -> (Vec<[f64; 2]>, f64) {
    let a = crack_half_length;
    (vec![[-a, 0.0], [a, 0.0]], TIP_EXCLUSION * a)
}

/// Lines ahead of and through the tip, along the crack face and up the centre line, an arc about the tip, the grid and the named points.
pub fn probes(b: &mut ProbeBuilder, scene: &Scene, crack_half_length: f64) {
    let a = crack_half_length;
    let half = 0.5 * scene.domain.width.min(scene.domain.height);
    let edge = half - 0.001;
    let ahead = [0.025, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0];
    let mut pts: Vec<(f64, [f64; 2])> =
        ahead.iter().map(|r| a + r * a).filter(|&x| x < edge).map(|x| (x, [x, 0.0])).collect();
    pts.push((edge, [edge, 0.0]));
    b.line("ahead-of-tip", "x (m), y = 0", pts);
    let ys = [0.025, 0.05, 0.1, 0.2, 0.3, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 4.0];
    let mut through: Vec<f64> = ys.iter().map(|r| r * a).filter(|&y| y < edge).collect();
    through.push(edge);
    let mut both: Vec<f64> = through.iter().rev().map(|y| -y).chain(through.iter().copied()).collect();
    both.dedup();
    b.line("through-tip", "y (m), x = a", both.iter().map(|&y| (y, [a, y])));
    let face = 0.01 * a;
    let xs = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99];
    b.line("along-crack", "x (m), y = 0.01 a above the crack face", xs.iter().map(|r| (r * a, [r * a, face])));
    let mut up: Vec<f64> = [0.01, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0, 1.5, 2.0, 3.0, 4.0]
        .iter()
        .map(|r| r * a)
        .filter(|&y| y < edge)
        .collect();
    up.push(edge);
    b.line("centre-line", "y (m), x = 0", up.iter().map(|&y| (y, [0.0, y])));
    let rr = 0.75 * a;
    let thetas: Vec<f64> = (-17..=17).map(|k| 10.0 * k as f64).collect();
    b.line(
        "tip-arc",
        "angle about the tip (deg), r = 0.75 a",
        thetas.iter().map(|&t| {
            let q = polar(rr, t);
            (t, [a + q[0], q[1]])
        }),
    );
    let step = 0.05 * 2.0 * half;
    b.grid(half - 0.5 * step, step);
    b.named("crack-centre-face", [0.0, face]);
    b.named("ahead-1.5a", [1.5 * a, 0.0]);
    b.named("ahead-2a", [2.0 * a, 0.0]);
    b.named("above-centre-a", [0.0, a]);
    b.named("right-edge-mid", [edge, 0.0]);
    b.named("top-edge-mid", [0.0, edge]);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::exact::testing::{Rng, assert_strain_matches, equilibrium_residual, strain_of};
    use approx::assert_relative_eq;

    fn griffith() -> Griffith {
        Griffith { centre: [0.2, 0.1], half_length: 0.1, pressure: 1.0e6, remote_sxx: -1.0e6, remote_syy: -0.3e6 }
    }

    #[test]
    fn griffith_crack_faces_are_pressurised_and_shear_free() {
        let g = griffith();
        let a = g.half_length;
        for i in 1..20 {
            let x = a * (-1.0 + 2.0 * i as f64 / 20.0);
            for y in [1e-9 * a, 0.0, -1e-9 * a] {
                let s = g.stress([g.centre[0] + x, g.centre[1] + y]);
                assert!((s.syy + g.pressure).abs() < 1e-3 * g.pressure, "x = {x}, y = {y}: {s:?}");
                assert!(s.sxy.abs() < 1e-3 * g.pressure, "x = {x}, y = {y}: {s:?}");
                assert!((s.sxx - (-g.pressure + g.remote_sxx - g.remote_syy)).abs() < 1e-3 * g.pressure);
            }
        }
    }

    #[test]
    fn griffith_remote_field_and_symmetry() {
        let g = griffith();
        for theta in [0.1, 1.0, 2.0, 3.0, 4.5] {
            let r = 1.0e4 * g.half_length;
            let s = g.stress([g.centre[0] + r * f64::cos(theta), g.centre[1] + r * f64::sin(theta)]);
            assert!((s.sxx - g.remote_sxx).abs() < 1e-6 * 1.0e6);
            assert!((s.syy - g.remote_syy).abs() < 1e-6 * 1.0e6);
            assert!(s.sxy.abs() < 1e-6 * 1.0e6);
        }
        let mut rng = Rng(4);
        for _ in 0..200 {
            let p = rng.point_in_ring([0.0, 0.0], 0.01, 0.5);
            let at = |sx: f64, sy: f64| g.stress([g.centre[0] + sx * p[0], g.centre[1] + sy * p[1]]);
            let s = at(1.0, 1.0);
            for (mirror, shear_sign) in [(at(-1.0, 1.0), -1.0), (at(1.0, -1.0), -1.0), (at(-1.0, -1.0), 1.0)] {
                assert_relative_eq!(mirror.sxx, s.sxx, epsilon = 1e-6, max_relative = 1e-9);
                assert_relative_eq!(mirror.syy, s.syy, epsilon = 1e-6, max_relative = 1e-9);
                assert_relative_eq!(mirror.sxy, shear_sign * s.sxy, epsilon = 1e-6, max_relative = 1e-9);
            }
        }
    }

    #[test]
    fn griffith_stress_intensity_from_the_tip_field() {
        let g = griffith();
        let k_i = g.stress_intensity();
        assert_relative_eq!(k_i, 0.7e6 * (PI * 0.1f64).sqrt(), max_relative = 1e-14);
        let mut previous = f64::INFINITY;
        for r_over_a in [1e-2, 1e-4, 1e-6, 1e-8, 1e-10] {
            for side in [1.0, -1.0] {
                let x = g.centre[0] + side * g.half_length * (1.0 + r_over_a);
                let r = (x - g.centre[0]).abs() - g.half_length;
                let estimate = g.stress([x, g.centre[1]]).syy * (2.0 * PI * r).sqrt();
                let error = (estimate / k_i - 1.0).abs();
                assert!(error < 3.0 * r_over_a.sqrt(), "r/a = {r_over_a}: {estimate} vs {k_i}");
                if side > 0.0 {
                    assert!(error < previous);
                    previous = error;
                }
            }
        }
        assert!(previous < 1e-4);
    }

    #[test]
    fn griffith_equilibrium_and_compatibility() {
        let g = griffith();
        let (e, nu) = (10.0e9, 0.25);
        let mut rng = Rng(8);
        let mut checked = 0;
        for _ in 0..400 {
            let p = rng.point_in_ring(g.centre, 0.02, 1.0);
            let local = [p[0] - g.centre[0], p[1] - g.centre[1]];
            let tip_distance = (local[0] - 0.1).hypot(local[1]).min((local[0] + 0.1).hypot(local[1]));
            if tip_distance < 0.02 || local[1].abs() < 2e-3 {
                continue;
            }
            checked += 1;
            let h = 1e-5;
            let res = equilibrium_residual(|q| g.stress(q), p, h);
            let scale = 1.0e6 / g.half_length;
            assert!(res[0].abs() < 1e-5 * scale && res[1].abs() < 1e-5 * scale, "{p:?}: {res:?}");
            let fd = strain_of(|q| g.displacement(q, e, nu), p, h);
            assert_strain_matches(fd, plane_strain_strain(&g.stress(p), e, nu), 10.0 * 1.0e6 / e, "griffith");
        }
        assert!(checked > 200);
    }

    #[test]
    fn griffith_opening_matches_the_displacement_jump() {
        let g = griffith();
        let (e, nu) = (10.0e9, 0.25);
        let centre_opening = g.opening(0.0, e, nu);
        assert_relative_eq!(centre_opening, 4.0 * (1.0 - nu * nu) * 0.7e6 * 0.1 / e, max_relative = 1e-14);
        for i in 1..20 {
            let x = g.half_length * (-1.0 + 2.0 * i as f64 / 20.0);
            let above = g.displacement([g.centre[0] + x, g.centre[1] + 1e-12], e, nu);
            let below = g.displacement([g.centre[0] + x, g.centre[1] - 1e-12], e, nu);
            assert!((above[1] - below[1] - g.opening(x, e, nu)).abs() < 1e-6 * centre_opening, "x = {x}");
            assert!((above[0] - below[0]).abs() < 1e-6 * centre_opening);
        }
        assert_eq!(g.opening(0.2, e, nu), 0.0);
        // Symmetric reference: u_y = 0 on the ligament, u_x = 0 on the y-axis.
        let ligament = g.displacement([g.centre[0] + 0.3, g.centre[1]], e, nu);
        assert!(ligament[1].abs() < 1e-18);
        let axis = g.displacement([g.centre[0], g.centre[1] + 0.4], e, nu);
        assert!(axis[0].abs() < 1e-18);
    }

    #[test]
    fn complex_square_root_branches() {
        let s = Complex { re: -4.0, im: 0.0 }.sqrt();
        assert_eq!(s, Complex { re: 0.0, im: 2.0 });
        let s = Complex { re: -4.0, im: -1e-300 }.sqrt();
        assert_relative_eq!(s.im, -2.0);
        let z = Complex { re: 3.0, im: -4.0 };
        let r = z.sqrt();
        assert!(r.re >= 0.0);
        let back = r.mul(r);
        assert_relative_eq!(back.re, z.re, epsilon = 1e-14);
        assert_relative_eq!(back.im, z.im, epsilon = 1e-14);
        let g = griffith();
        // √(z² − a²) ~ z at infinity in every direction.
        for theta in [0.0, 1.0, 2.0, PI, 4.0, 5.5] {
            let z = Complex { re: 1e6 * f64::cos(theta), im: 1e6 * f64::sin(theta) };
            let w = g.root(z);
            assert_relative_eq!(w.re, z.re, epsilon = 1e-3);
            assert_relative_eq!(w.im, z.im, epsilon = 1e-3);
        }
        // Continuous across the real axis outside the cut, also left of −a.
        for x in [-5.0, -0.2, 0.2, 5.0] {
            let up = g.root(Complex { re: x, im: 1e-12 });
            let down = g.root(Complex { re: x, im: -1e-12 });
            assert!((up.re - down.re).abs() < 1e-9 && (up.im - down.im).abs() < 1e-9, "{x}");
        }
    }
}
