//! Shared maths of the exact solutions (cases.md 'Analytic anchors'): plane stress, polar helpers, plane strain, complex numbers.
//!
//! Conventions: SI units; stresses tension positive; *pressures* (`internal_pressure`,
//! `pressure`, Lamé's `inner_pressure`/`outer_pressure`, the contact pressure q) are
//! positive magnitudes of a compressive load; plane strain (ε_zz = 0), with
//! σ_zz = ν(σ_xx + σ_yy) for a body that started stress-free ([`plane_strain_szz`]).
//! Polar angles θ are measured counter-clockwise from the +x axis about the
//! solution's centre.

/// In-plane stress (sxx, syy, sxy) in Pa, tension positive; cases.md "Conventions".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneStress {
    /// σ_xx (Pa).
    pub sxx: f64,
    /// σ_yy (Pa).
    pub syy: f64,
    /// σ_xy (Pa).
    pub sxy: f64,
}

impl PlaneStress {
    /// Cartesian stress from polar components (s_rr, s_tt, s_rt) at polar angle `theta` (standard tensor rotation).
    pub fn from_polar(s_rr: f64, s_tt: f64, s_rt: f64, theta: f64) -> Self {
        let (s, c) = theta.sin_cos();
        PlaneStress {
            sxx: s_rr * c * c + s_tt * s * s - 2.0 * s_rt * s * c,
            syy: s_rr * s * s + s_tt * c * c + 2.0 * s_rt * s * c,
            sxy: (s_rr - s_tt) * s * c + s_rt * (c * c - s * s),
        }
    }

    /// In-plane principal stresses (s1, s3) with s1 ≥ s3 (Mohr's circle).
    pub fn principal(&self) -> (f64, f64) {
        let mean = 0.5 * (self.sxx + self.syy);
        let radius = (0.5 * (self.sxx - self.syy)).hypot(self.sxy);
        (mean + radius, mean - radius)
    }

    /// Polar components (s_rr, s_tt, s_rt) at point `p` about `centre` (standard tensor rotation; θ = 0 at p = centre).
    pub fn polar(&self, p: [f64; 2], centre: [f64; 2]) -> (f64, f64, f64) {
        let theta = (p[1] - centre[1]).atan2(p[0] - centre[0]);
        let (s, c) = theta.sin_cos();
        let s_rr = self.sxx * c * c + self.syy * s * s + 2.0 * self.sxy * s * c;
        let s_tt = self.sxx * s * s + self.syy * c * c - 2.0 * self.sxy * s * c;
        let s_rt = (self.syy - self.sxx) * s * c + self.sxy * (c * c - s * s);
        (s_rr, s_tt, s_rt)
    }
}

/// Out-of-plane stress σ_zz = ν(σ_xx + σ_yy) of plane strain for an elastic body that started stress-free; cases.md 'Conventions'.
pub fn plane_strain_szz(s: &PlaneStress, nu: f64) -> f64 {
    nu * (s.sxx + s.syy)
}

/// Plane-strain strains (ε_xx, ε_yy, γ_xy) of a stress for an isotropic body that started stress-free (ε_zz = 0).
pub(crate) fn plane_strain_strain(s: &PlaneStress, e: f64, nu: f64) -> [f64; 3] {
    let factor = (1.0 + nu) / e;
    [factor * ((1.0 - nu) * s.sxx - nu * s.syy), factor * ((1.0 - nu) * s.syy - nu * s.sxx), 2.0 * factor * s.sxy]
}

/// Whether r < radius beyond rounding: a point on a circle computed by cos/sin still counts as on the wall (relative tolerance 1e-12).
pub(crate) fn is_inside_radius(r: f64, radius: f64) -> bool {
    r < radius * (1.0 - 1e-12)
}

/// Polar coordinates (r, θ) of `p` about `centre`.
pub(crate) fn polar_coordinates(p: [f64; 2], centre: [f64; 2]) -> (f64, f64) {
    let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
    (dx.hypot(dy), dy.atan2(dx))
}

/// Cartesian vector of polar components (u_r, u_θ) at angle `theta`.
pub(crate) fn polar_to_cartesian(u_r: f64, u_t: f64, theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [u_r * c - u_t * s, u_r * s + u_t * c]
}

/// Minimal complex number for the Westergaard potential.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Complex {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Complex {
    pub(crate) fn real(re: f64) -> Self {
        Complex { re, im: 0.0 }
    }
    pub(crate) fn add(self, o: Self) -> Self {
        Complex { re: self.re + o.re, im: self.im + o.im }
    }
    pub(crate) fn sub(self, o: Self) -> Self {
        Complex { re: self.re - o.re, im: self.im - o.im }
    }
    pub(crate) fn scale(self, k: f64) -> Self {
        Complex { re: k * self.re, im: k * self.im }
    }
    pub(crate) fn mul(self, o: Self) -> Self {
        Complex { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
    pub(crate) fn div(self, o: Self) -> Self {
        let d = o.re * o.re + o.im * o.im;
        Complex { re: (self.re * o.re + self.im * o.im) / d, im: (self.im * o.re - self.re * o.im) / d }
    }
    /// Principal square root (Re ≥ 0); on the negative real axis an imaginary part of ±0 counts as the upper side (+i√|x|).
    pub(crate) fn sqrt(self) -> Self {
        let m = self.re.hypot(self.im);
        if m == 0.0 {
            return Complex::real(0.0);
        }
        if self.re >= 0.0 {
            let t = (0.5 * (m + self.re)).sqrt();
            Complex { re: t, im: self.im / (2.0 * t) }
        } else {
            let t = (0.5 * (m - self.re)).sqrt();
            let t_signed = if self.im >= 0.0 { t } else { -t };
            Complex { re: self.im.abs() / (2.0 * t), im: t_signed }
        }
    }
}

/// Shared fixtures of the exact-solution tests.
#[cfg(test)]
pub(crate) mod testing {
    use super::PlaneStress;
    pub use crate::test_support::Rng;

    /// Rock Young's modulus (Pa) of the fixtures.
    pub const ROCK_E: f64 = 10.0e9;
    /// Rock Poisson ratio of the fixtures.
    pub const ROCK_NU: f64 = 0.27;

    /// Residuals (∂σxx/∂x + ∂σxy/∂y, ∂σxy/∂x + ∂σyy/∂y) by central differences.
    pub fn equilibrium_residual(stress: impl Fn([f64; 2]) -> PlaneStress, p: [f64; 2], h: f64) -> [f64; 2] {
        let dx =
            |f: &dyn Fn(PlaneStress) -> f64| (f(stress([p[0] + h, p[1]])) - f(stress([p[0] - h, p[1]]))) / (2.0 * h);
        let dy =
            |f: &dyn Fn(PlaneStress) -> f64| (f(stress([p[0], p[1] + h])) - f(stress([p[0], p[1] - h]))) / (2.0 * h);
        [dx(&|s| s.sxx) + dy(&|s| s.sxy), dx(&|s| s.sxy) + dy(&|s| s.syy)]
    }

    /// Strains (ε_xx, ε_yy, γ_xy) of a displacement field by central differences.
    pub fn strain_of(displacement: impl Fn([f64; 2]) -> [f64; 2], p: [f64; 2], h: f64) -> [f64; 3] {
        let ux = |q: [f64; 2]| displacement(q)[0];
        let uy = |q: [f64; 2]| displacement(q)[1];
        let d = |f: &dyn Fn([f64; 2]) -> f64, e: [f64; 2]| {
            (f([p[0] + h * e[0], p[1] + h * e[1]]) - f([p[0] - h * e[0], p[1] - h * e[1]])) / (2.0 * h)
        };
        [d(&ux, [1.0, 0.0]), d(&uy, [0.0, 1.0]), d(&ux, [0.0, 1.0]) + d(&uy, [1.0, 0.0])]
    }

    pub fn assert_strain_matches(fd: [f64; 3], hooke: [f64; 3], scale: f64, what: &str) {
        for k in 0..3 {
            assert!((fd[k] - hooke[k]).abs() < 1e-6 * scale, "{what}: component {k}: fd {fd:?} vs Hooke {hooke:?}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn principal_and_polar_rotations() {
        let s = PlaneStress { sxx: -1.0e6, syy: 3.0e6, sxy: 1.5e6 };
        let (s1, s3) = s.principal();
        assert_relative_eq!(s1, 1.0e6 + 2.5e6, max_relative = 1e-14);
        assert_relative_eq!(s3, 1.0e6 - 2.5e6, max_relative = 1e-14);
        assert!(s1 >= s3);
        assert_relative_eq!(s1 + s3, s.sxx + s.syy, max_relative = 1e-14);
        for theta in [0.0f64, 0.3, 1.2, 2.9, -2.0] {
            let p = [2.0 + theta.cos(), -1.0 + theta.sin()];
            let (rr, tt, rt) = s.polar(p, [2.0, -1.0]);
            assert_relative_eq!(rr + tt, s.sxx + s.syy, max_relative = 1e-12);
            let back = PlaneStress::from_polar(rr, tt, rt, theta);
            assert_relative_eq!(back.sxx, s.sxx, epsilon = 1e-6);
            assert_relative_eq!(back.syy, s.syy, epsilon = 1e-6);
            assert_relative_eq!(back.sxy, s.sxy, epsilon = 1e-6);
        }
        let (rr, tt, rt) = s.polar([0.0, 5.0], [0.0, 0.0]);
        assert_relative_eq!(rr, s.syy, epsilon = 1e-6);
        assert_relative_eq!(tt, s.sxx, epsilon = 1e-6);
        assert_relative_eq!(rt, -s.sxy, epsilon = 1e-6);
        assert_relative_eq!(plane_strain_szz(&s, 0.25), 0.5e6, max_relative = 1e-14);
    }
}
