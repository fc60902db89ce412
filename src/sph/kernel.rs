//! 2D SPH smoothing kernels W(r, h) and their registry.
//!
//! Every kernel is radial, normalised so that ∫ W dA = 1 over the plane, and
//! vanishes for r ≥ `support() * h`. A new kernel is added by implementing
//! [`Kernel`] for a unit struct and listing it in [`KERNELS`].

use std::f64::consts::PI;

/// A 2D SPH smoothing kernel W(r, h), normalised so that ∫ W dA = 1.
///
/// `r ≥ 0` is the distance between two particles (a negative `r` is read as
/// `|r|`) and `h > 0` the smoothing length.
pub trait Kernel: Send + Sync + std::fmt::Debug {
    /// Registry name, e.g. `"cubic-spline"`.
    fn name(&self) -> &'static str;

    /// Support radius in units of h: W = 0 for r ≥ `support() * h`.
    fn support(&self) -> f64;

    /// Kernel value W(r, h), in 1/m².
    fn value(&self, r: f64, h: f64) -> f64;

    /// Radial derivative dW/dr (r, h), in 1/m³; zero at r = 0 and beyond the support.
    fn derivative(&self, r: f64, h: f64) -> f64;

    /// Gradient ∇_i W(|x_i − x_j|, h) with respect to x_i, for `rij = x_i − x_j`;
    /// zero at r = 0.
    fn gradient(&self, rij: [f64; 2], h: f64) -> [f64; 2] {
        let r = (rij[0] * rij[0] + rij[1] * rij[1]).sqrt();
        if r > 0.0 {
            let factor = self.derivative(r, h) / r;
            [factor * rij[0], factor * rij[1]]
        } else {
            [0.0, 0.0]
        }
    }
}

/// Cubic B-spline (Monaghan & Lattanzio 1985; paper eq. 2), 2D factor 10/(7πh²), support 2h.
///
/// W = 10/(7πh²) · {1 − 3/2 q² + 3/4 q³ (q < 1); 1/4 (2 − q)³ (1 ≤ q < 2); 0}, with q = r/h.
/// This is the paper's polynomial (2/3 − q² + q³/2, …) times 15/(7πh²).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CubicSpline;

/// Wendland C2 (Wendland 1995; Dehnen & Aly 2012), 2D: 7/(4πh²) (1 − q/2)⁴ (2q + 1), support 2h.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WendlandC2;

/// Quintic spline (Morris 1996), 2D: 7/(478πh²) [(3−q)⁵ − 6(2−q)⁵ + 15(1−q)⁵] (terms vanish past their knot), support 3h.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct QuinticSpline;

impl Kernel for CubicSpline {
    fn name(&self) -> &'static str {
        "cubic-spline"
    }

    fn support(&self) -> f64 {
        2.0
    }

    fn value(&self, r: f64, h: f64) -> f64 {
        let q = r.abs() / h;
        let sigma = 10.0 / (7.0 * PI * h * h);
        if q < 1.0 {
            sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q)
        } else if q < 2.0 {
            let t = 2.0 - q;
            sigma * 0.25 * t * t * t
        } else {
            0.0
        }
    }

    fn derivative(&self, r: f64, h: f64) -> f64 {
        let q = r.abs() / h;
        let sigma = 10.0 / (7.0 * PI * h * h * h);
        if q < 1.0 {
            sigma * (-3.0 * q + 2.25 * q * q)
        } else if q < 2.0 {
            let t = 2.0 - q;
            -sigma * 0.75 * t * t
        } else {
            0.0
        }
    }
}

impl Kernel for WendlandC2 {
    fn name(&self) -> &'static str {
        "wendland-c2"
    }

    fn support(&self) -> f64 {
        2.0
    }

    fn value(&self, r: f64, h: f64) -> f64 {
        let q = r.abs() / h;
        if q < 2.0 {
            let t = 1.0 - 0.5 * q;
            let t2 = t * t;
            7.0 / (4.0 * PI * h * h) * t2 * t2 * (2.0 * q + 1.0)
        } else {
            0.0
        }
    }

    fn derivative(&self, r: f64, h: f64) -> f64 {
        let q = r.abs() / h;
        if q < 2.0 {
            let t = 1.0 - 0.5 * q;
            -7.0 / (4.0 * PI * h * h * h) * 5.0 * q * t * t * t
        } else {
            0.0
        }
    }
}

impl Kernel for QuinticSpline {
    fn name(&self) -> &'static str {
        "quintic-spline"
    }

    fn support(&self) -> f64 {
        3.0
    }

    fn value(&self, r: f64, h: f64) -> f64 {
        let q = r.abs() / h;
        if q >= 3.0 {
            return 0.0;
        }
        let pow5 = |x: f64| {
            let x2 = x * x;
            x2 * x2 * x
        };
        let mut w = pow5(3.0 - q);
        if q < 2.0 {
            w -= 6.0 * pow5(2.0 - q);
        }
        if q < 1.0 {
            w += 15.0 * pow5(1.0 - q);
        }
        7.0 / (478.0 * PI * h * h) * w
    }

    fn derivative(&self, r: f64, h: f64) -> f64 {
        let q = r.abs() / h;
        if q >= 3.0 {
            return 0.0;
        }
        let pow4 = |x: f64| {
            let x2 = x * x;
            x2 * x2
        };
        let mut dw = -5.0 * pow4(3.0 - q);
        if q < 2.0 {
            dw += 30.0 * pow4(2.0 - q);
        }
        if q < 1.0 {
            dw -= 75.0 * pow4(1.0 - q);
        }
        7.0 / (478.0 * PI * h * h * h) * dw
    }
}

/// The kernel registry: every available kernel, looked up by [`Kernel::name`].
pub static KERNELS: &[&dyn Kernel] = &[&CubicSpline, &WendlandC2, &QuinticSpline];

/// The registered kernel called `name` (exact match), or `None`.
pub fn kernel_by_name(name: &str) -> Option<&'static dyn Kernel> {
    KERNELS.iter().copied().find(|k| k.name() == name)
}

/// Names of all registered kernels, in registry order.
pub fn kernel_names() -> Vec<&'static str> {
    KERNELS.iter().map(|k| k.name()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫₀^{support·h} W(r) 2πr dr by composite Simpson, panels aligned with the integer knots.
    fn polar_integral(k: &dyn Kernel, h: f64) -> f64 {
        let panels_per_knot = 2000;
        let knots = k.support().round() as usize;
        let n = panels_per_knot * knots;
        let dr = k.support() * h / n as f64;
        let f = |r: f64| k.value(r, h) * 2.0 * PI * r;
        let mut sum = f(0.0) + f(n as f64 * dr);
        for i in 1..n {
            let weight = if i % 2 == 1 { 4.0 } else { 2.0 };
            sum += weight * f(i as f64 * dr);
        }
        sum * dr / 3.0
    }

    /// Σ_j dx² W(|x − x_j|) over a square lattice of spacing dx with a node at the origin.
    fn lattice_sum(k: &dyn Kernel, dx: f64, h: f64, x: [f64; 2]) -> f64 {
        let reach = (k.support() * h / dx).ceil() as i64 + 2;
        let mut sum = 0.0;
        for a in -reach..=reach {
            for b in -reach..=reach {
                let d = [x[0] - a as f64 * dx, x[1] - b as f64 * dx];
                sum += dx * dx * k.value((d[0] * d[0] + d[1] * d[1]).sqrt(), h);
            }
        }
        sum
    }

    /// Largest |Σ_j V_j W − 1| over a 20×20 set of positions in one lattice cell.
    fn lattice_worst_off_node(k: &dyn Kernel, dx: f64, h: f64) -> f64 {
        let m = 20;
        let mut worst: f64 = 0.0;
        for a in 0..m {
            for b in 0..m {
                let x = [a as f64 * dx / m as f64, b as f64 * dx / m as f64];
                worst = worst.max((lattice_sum(k, dx, h, x) - 1.0).abs());
            }
        }
        worst
    }

    #[test]
    fn registry_names_are_unique_and_resolve() {
        let names = kernel_names();
        assert_eq!(names, vec!["cubic-spline", "wendland-c2", "quintic-spline"]);
        for name in &names {
            let k = kernel_by_name(name).expect("registered kernel");
            assert_eq!(k.name(), *name);
        }
        assert!(kernel_by_name("gaussian").is_none());
        assert!(kernel_by_name("").is_none());
    }

    #[test]
    fn normalisation_integral_is_one() {
        // Measured |∫W dA − 1| (Simpson, 2000 panels per knot), h = 1 and h = 0.037:
        //   cubic-spline 1.3e-14 / 8.0e-15, wendland-c2 2.1e-14 / 1.8e-14,
        //   quintic-spline 2.0e-15 / 3.8e-15 (round-off level).
        for k in KERNELS {
            for h in [1.0, 0.037] {
                let dev = (polar_integral(*k, h) - 1.0).abs();
                assert!(dev < 1e-12, "{} h={h}: |∫W − 1| = {dev:e}", k.name());
            }
        }
    }

    #[test]
    fn derivative_matches_finite_difference_of_value() {
        for k in KERNELS {
            let h = 0.7;
            let scale = k.value(0.0, h) / h;
            let n = 997;
            for i in 1..n {
                let r = k.support() * h * (i as f64 + 0.5) / n as f64;
                let eps = 1e-6 * h;
                let fd = (k.value(r + eps, h) - k.value(r - eps, h)) / (2.0 * eps);
                let d = k.derivative(r, h);
                assert!((fd - d).abs() <= 1e-7 * scale, "{} r={r}: dW/dr={d:e}, FD={fd:e}", k.name());
            }
        }
    }

    #[test]
    fn value_and_derivative_continuous_at_knots_and_zero_beyond_support() {
        for k in KERNELS {
            let h = 1.3;
            let scale_w = k.value(0.0, h);
            let scale_d = scale_w / h;
            let knots = k.support().round() as usize;
            for knot in 1..=knots {
                let r = knot as f64 * h;
                let (below, above) = (r * (1.0 - 1e-12), r * (1.0 + 1e-12));
                let dw = (k.value(below, h) - k.value(above, h)).abs();
                let dd = (k.derivative(below, h) - k.derivative(above, h)).abs();
                assert!(dw <= 1e-10 * scale_w, "{} W jumps at q={knot}", k.name());
                assert!(dd <= 1e-10 * scale_d, "{} dW/dr jumps at q={knot}", k.name());
            }
            let edge = k.support() * h;
            assert_eq!(k.value(edge, h), 0.0);
            assert_eq!(k.derivative(edge, h), 0.0);
            assert_eq!(k.value(2.0 * edge, h), 0.0);
            assert_eq!(k.derivative(0.0, h), 0.0);
        }
    }

    #[test]
    fn value_non_negative_and_non_increasing() {
        for k in KERNELS {
            let h = 0.9;
            let n = 10_000;
            let mut previous = f64::INFINITY;
            for i in 0..=n {
                let r = 1.1 * k.support() * h * i as f64 / n as f64;
                let w = k.value(r, h);
                assert!(w >= 0.0, "{} W({r}) = {w} < 0", k.name());
                assert!(w <= previous, "{} W increases at r={r}", k.name());
                assert!(k.derivative(r, h) <= 0.0, "{} dW/dr > 0 at r={r}", k.name());
                previous = w;
            }
            assert_eq!(k.value(-0.3, h), k.value(0.3, h));
        }
    }

    #[test]
    fn lattice_partition_of_unity_at_h_1_3_dx() {
        // Measured Σ_j V_j W_ij − 1 on a square lattice, h = 1.3 dx, V = dx²,
        // at a node / worst |·| over 400 positions in a cell:
        //   cubic-spline   −5.3e-5 / 1.07e-3
        //   wendland-c2    +1.05e-2 / 1.05e-2
        //   quintic-spline −4.5e-5 / 5.6e-5
        check_lattice_sums(
            1.3,
            &[("cubic-spline", 5.3e-5, 1.07e-3), ("wendland-c2", 1.05e-2, 1.05e-2), ("quintic-spline", 4.5e-5, 5.6e-5)],
        );
    }

    #[test]
    fn lattice_partition_of_unity_at_h_1_0_dx() {
        // Same at h = dx (the paper's choice), node / worst in a cell:
        //   cubic-spline   +8.6e-4 / 3.87e-3
        //   wendland-c2    +3.76e-2 / 3.76e-2
        //   quintic-spline +6.3e-5 / 1.45e-4
        check_lattice_sums(
            1.0,
            &[
                ("cubic-spline", 8.6e-4, 3.87e-3),
                ("wendland-c2", 3.76e-2, 3.76e-2),
                ("quintic-spline", 6.3e-5, 1.45e-4),
            ],
        );
    }

    /// Asserts node and off-node lattice deviations stay within 1.2× the measured ones.
    fn check_lattice_sums(h_over_dx: f64, measured: &[(&str, f64, f64)]) {
        let dx = 0.01;
        let h = h_over_dx * dx;
        for (name, node, off_node) in measured {
            let k = kernel_by_name(name).expect("registered kernel");
            let dev_node = (lattice_sum(k, dx, h, [0.0, 0.0]) - 1.0).abs();
            let dev_off = lattice_worst_off_node(k, dx, h);
            println!("{name} h={h_over_dx}dx: node {dev_node:.3e}, worst in cell {dev_off:.3e}");
            assert!(dev_node <= 1.2 * node, "{name}: node deviation {dev_node:e}");
            assert!(dev_off <= 1.2 * off_node, "{name}: off-node deviation {dev_off:e}");
        }
    }

    #[test]
    fn gradient_is_antisymmetric_and_radial() {
        let h = 0.02;
        for k in KERNELS {
            assert_eq!(k.gradient([0.0, 0.0], h), [0.0, 0.0]);
            for (i, rij) in [[0.011, -0.004], [-0.03, 0.017], [0.0, 0.025], [1e-9, 0.0]].iter().enumerate() {
                let g = k.gradient(*rij, h);
                let g_back = k.gradient([-rij[0], -rij[1]], h);
                assert_eq!(g, [-g_back[0], -g_back[1]], "{} case {i}", k.name());
                let cross = g[0] * rij[1] - g[1] * rij[0];
                let dot = g[0] * rij[0] + g[1] * rij[1];
                let scale = (g[0].abs() + g[1].abs()) * (rij[0].abs() + rij[1].abs());
                assert!(cross.abs() <= 1e-14 * scale, "{} gradient not radial", k.name());
                assert!(dot <= 0.0, "{} gradient points outward", k.name());
            }
        }
    }
}
