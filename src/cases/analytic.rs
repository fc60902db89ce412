//! Exact infinite-plane elasticity solutions used as verification anchors
//! (cases.md 'Analytic anchors').
//!
//! Conventions: SI units; stresses tension positive; *pressures* (`internal_pressure`,
//! `pressure`, Lamé's `inner_pressure`/`outer_pressure`, the contact pressure q) are
//! positive magnitudes of a compressive load; plane strain (ε_zz = 0), with
//! σ_zz = ν(σ_xx + σ_yy) for a body that started stress-free ([`plane_strain_szz`]).
//! Polar angles θ are measured counter-clockwise from the +x axis about the
//! solution's centre.

use std::f64::consts::PI;

/// In-plane stress (sxx, syy, sxy) in Pa, tension positive; cases.md "Conventions".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlaneStress {
    pub sxx: f64,
    pub syy: f64,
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

/// Kirsch (1898) circular hole in an infinite plate under far field (far_sxx, far_syy), no far-field shear, plus internal pressure (Lamé term); cases.md 'Analytic anchors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kirsch {
    pub centre: [f64; 2],
    pub radius: f64,
    pub far_sxx: f64,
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

/// Lamé (1852) thick cylinder inner_radius a → outer_radius b, plane strain, compressive pressures on the inner and outer faces; cases.md 'Analytic anchors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lame {
    pub centre: [f64; 2],
    pub inner_radius: f64,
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
    pub centre: [f64; 2],
    pub inner_radius: f64,
    pub outer_radius: f64,
    pub lining_e: f64,
    pub lining_nu: f64,
    pub rock_e: f64,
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

/// Griffith crack on the x-axis through `centre`, half-length a, pressure p on both faces, remote (S_x, S_y); Westergaard (1939) potential Z = (p + S_y) z/√(z² − a²) − p, cases.md 'Analytic anchors'.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Griffith {
    pub centre: [f64; 2],
    pub half_length: f64,
    /// Pressure on the crack faces, positive = compressive on the faces (opens the crack).
    pub pressure: f64,
    pub remote_sxx: f64,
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

/// Plane-strain strains (ε_xx, ε_yy, γ_xy) of a stress for an isotropic body that started stress-free (ε_zz = 0).
fn plane_strain_strain(s: &PlaneStress, e: f64, nu: f64) -> [f64; 3] {
    let factor = (1.0 + nu) / e;
    [factor * ((1.0 - nu) * s.sxx - nu * s.syy), factor * ((1.0 - nu) * s.syy - nu * s.sxx), 2.0 * factor * s.sxy]
}

/// Whether r < radius beyond rounding: a point on a circle computed by cos/sin still counts as on the wall (relative tolerance 1e-12).
fn is_inside_radius(r: f64, radius: f64) -> bool {
    r < radius * (1.0 - 1e-12)
}

fn polar_coordinates(p: [f64; 2], centre: [f64; 2]) -> (f64, f64) {
    let (dx, dy) = (p[0] - centre[0], p[1] - centre[1]);
    (dx.hypot(dy), dy.atan2(dx))
}

fn polar_to_cartesian(u_r: f64, u_t: f64, theta: f64) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [u_r * c - u_t * s, u_r * s + u_t * c]
}

/// Minimal complex number for the Westergaard potential.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Complex {
    re: f64,
    im: f64,
}

impl Complex {
    fn real(re: f64) -> Self {
        Complex { re, im: 0.0 }
    }
    fn add(self, o: Self) -> Self {
        Complex { re: self.re + o.re, im: self.im + o.im }
    }
    fn sub(self, o: Self) -> Self {
        Complex { re: self.re - o.re, im: self.im - o.im }
    }
    fn scale(self, k: f64) -> Self {
        Complex { re: k * self.re, im: k * self.im }
    }
    fn mul(self, o: Self) -> Self {
        Complex { re: self.re * o.re - self.im * o.im, im: self.re * o.im + self.im * o.re }
    }
    fn div(self, o: Self) -> Self {
        let d = o.re * o.re + o.im * o.im;
        Complex { re: (self.re * o.re + self.im * o.im) / d, im: (self.im * o.re - self.re * o.im) / d }
    }
    /// Principal square root (Re ≥ 0); on the negative real axis an imaginary part of ±0 counts as the upper side (+i√|x|).
    fn sqrt(self) -> Self {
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Small deterministic generator (SplitMix64) for reproducible random points.
    struct Rng(u64);
    impl Rng {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^= z >> 31;
            (z >> 11) as f64 / (1u64 << 53) as f64
        }
        /// Point at radius in [r_min, r_max] about centre, uniform angle.
        fn point_in_ring(&mut self, centre: [f64; 2], r_min: f64, r_max: f64) -> [f64; 2] {
            let r = r_min + (r_max - r_min) * self.uniform();
            let t = 2.0 * PI * self.uniform();
            [centre[0] + r * t.cos(), centre[1] + r * t.sin()]
        }
    }

    const ROCK_E: f64 = 10.0e9;
    const ROCK_NU: f64 = 0.27;

    fn kirsch() -> Kirsch {
        Kirsch { centre: [0.5, -0.3], radius: 3.05, far_sxx: -1.0e6, far_syy: -2.0e6, internal_pressure: 0.4e6 }
    }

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

    fn griffith() -> Griffith {
        Griffith { centre: [0.2, 0.1], half_length: 0.1, pressure: 1.0e6, remote_sxx: -1.0e6, remote_syy: -0.3e6 }
    }

    /// Residuals (∂σxx/∂x + ∂σxy/∂y, ∂σxy/∂x + ∂σyy/∂y) by central differences.
    fn equilibrium_residual(stress: impl Fn([f64; 2]) -> PlaneStress, p: [f64; 2], h: f64) -> [f64; 2] {
        let dx =
            |f: &dyn Fn(PlaneStress) -> f64| (f(stress([p[0] + h, p[1]])) - f(stress([p[0] - h, p[1]]))) / (2.0 * h);
        let dy =
            |f: &dyn Fn(PlaneStress) -> f64| (f(stress([p[0], p[1] + h])) - f(stress([p[0], p[1] - h]))) / (2.0 * h);
        [dx(&|s| s.sxx) + dy(&|s| s.sxy), dx(&|s| s.sxy) + dy(&|s| s.syy)]
    }

    /// Strains (ε_xx, ε_yy, γ_xy) of a displacement field by central differences.
    fn strain_of(displacement: impl Fn([f64; 2]) -> [f64; 2], p: [f64; 2], h: f64) -> [f64; 3] {
        let ux = |q: [f64; 2]| displacement(q)[0];
        let uy = |q: [f64; 2]| displacement(q)[1];
        let d = |f: &dyn Fn([f64; 2]) -> f64, e: [f64; 2]| {
            (f([p[0] + h * e[0], p[1] + h * e[1]]) - f([p[0] - h * e[0], p[1] - h * e[1]])) / (2.0 * h)
        };
        [d(&ux, [1.0, 0.0]), d(&uy, [0.0, 1.0]), d(&ux, [0.0, 1.0]) + d(&uy, [1.0, 0.0])]
    }

    fn assert_strain_matches(fd: [f64; 3], hooke: [f64; 3], scale: f64, what: &str) {
        for k in 0..3 {
            assert!((fd[k] - hooke[k]).abs() < 1e-6 * scale, "{what}: component {k}: fd {fd:?} vs Hooke {hooke:?}");
        }
    }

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
