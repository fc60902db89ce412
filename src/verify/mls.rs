//! Field values at probe points from particle data.
//!
//! **Method: moving least squares (MLS) with a linear basis (1, x, y).** At a probe
//! x_p the fit f(x) ≈ a₀ + a·(x − x_p) minimises Σ_j w_j (f_j − f(x_j))², and the
//! interpolated value is a₀. Why this and not a plain SPH sum Σ V_j f_j W: the SPH
//! sum is biased wherever the kernel support is cut (free edges, crack faces,
//! probes beside the boundary) and is not exact even for constants on a disordered
//! cloud; linear MLS reproduces every field linear in x and y exactly, on any
//! cloud and on a one-sided neighbourhood, and needs no particle volumes.
//!
//! **Weight:** w(s) = (1 − s)⁴ (4s + 1) for s = |x_j − x_p| / radius < 1, else 0
//! (the Wendland C2 shape: smooth, positive, compact). **Radius:** the caller's
//! choice; 2–3 particle spacings (e.g. the kernel support, 2h) gives ~15–30
//! particles in the bulk, enough for a stable fit also at edges.
//!
//! **Rejection:** `None` when fewer than 3 particles lie within the radius, or when
//! the weighted covariance of their offsets, in units of radius², has its smallest
//! eigenvalue below [`MIN_RELATIVE_SPREAD`]² — the particles are (nearly) collinear
//! and the slope across them, hence the value off their line, is undetermined.

/// Smallest accepted weighted spread of the particles across their thinnest direction, as a fraction of the radius.
///
/// A spread below 1 % of the radius means near-collinear support: the fitted slope
/// across it would amplify particle noise by more than ~100 at the probe.
pub const MIN_RELATIVE_SPREAD: f64 = 1e-2;

/// MLS weight w(s), s = r / radius: the Wendland C2 shape (1 − s)⁴ (4s + 1) on s < 1.
fn weight(s: f64) -> f64 {
    if s < 1.0 {
        let t = 1.0 - s;
        let t2 = t * t;
        t2 * t2 * (4.0 * s + 1.0)
    } else {
        0.0
    }
}

/// Linear-MLS shape functions at `probe`: pairs (j, φ_j) with f(probe) ≈ Σ φ_j f_j.
///
/// Only candidates within `radius` appear; Σ φ_j = 1 and Σ φ_j x_j = probe.
/// Reuse the result to interpolate many fields or time steps at a fixed probe.
/// Returns `None` as [`mls_linear`] does (any candidate index out of range included).
pub fn mls_linear_weights(
    points: &[[f64; 2]],
    candidates: &[u32],
    probe: [f64; 2],
    radius: f64,
) -> Option<Vec<(u32, f64)>> {
    if !(radius > 0.0 && radius.is_finite() && probe[0].is_finite() && probe[1].is_finite()) {
        return None;
    }
    let mut support: Vec<(u32, f64, [f64; 2])> = Vec::with_capacity(candidates.len());
    for &j in candidates {
        let x = points.get(j as usize)?;
        let d = [(x[0] - probe[0]) / radius, (x[1] - probe[1]) / radius];
        let s = (d[0] * d[0] + d[1] * d[1]).sqrt();
        if s < 1.0 {
            support.push((j, weight(s), d));
        }
    }
    if support.len() < 3 {
        return None;
    }
    let total: f64 = support.iter().map(|(_, w, _)| w).sum();
    let mean = support.iter().fold([0.0, 0.0], |m, (_, w, d)| [m[0] + w * d[0], m[1] + w * d[1]]);
    let mean = [mean[0] / total, mean[1] / total];
    let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
    for (_, w, d) in &support {
        let (ex, ey) = (d[0] - mean[0], d[1] - mean[1]);
        cxx += w * ex * ex;
        cxy += w * ex * ey;
        cyy += w * ey * ey;
    }
    let (cxx, cxy, cyy) = (cxx / total, cxy / total, cyy / total);
    let half_trace = 0.5 * (cxx + cyy);
    let lambda_min = half_trace - (0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy).sqrt();
    if lambda_min.is_nan() || lambda_min < MIN_RELATIVE_SPREAD * MIN_RELATIVE_SPREAD {
        return None;
    }
    let det = cxx * cyy - cxy * cxy;
    // g = C⁻¹ d̄: the value at the probe is f̄ − d̄ᵀ C⁻¹ Σ (w/W)(d − d̄)(f − f̄).
    let g = [(cyy * mean[0] - cxy * mean[1]) / det, (cxx * mean[1] - cxy * mean[0]) / det];
    Some(
        support
            .into_iter()
            .map(|(j, w, d)| {
                let correction = g[0] * (d[0] - mean[0]) + g[1] * (d[1] - mean[1]);
                (j, w / total * (1.0 - correction))
            })
            .collect(),
    )
}

/// Moving-least-squares interpolation with a linear basis (1, x, y), weights from a kernel-like weight w(r/radius); exact for fields linear in x and y.
///
/// `values` holds one slice per field, indexed like `points`; the result has one
/// value per field. `candidates` are distinct indices of particles near the probe
/// (a superset is fine: those at r ≥ radius get zero weight), e.g. from
/// `ProbeGrid::near`. Returns `None` when fewer than 3 particles are within
/// `radius`, when they are (nearly) collinear (see [`MIN_RELATIVE_SPREAD`]), when
/// `radius` is not finite and > 0 or `probe` is not finite, or when a candidate
/// index is out of range for `points` or any field.
pub fn mls_linear(
    points: &[[f64; 2]],
    candidates: &[u32],
    values: &[&[f64]],
    probe: [f64; 2],
    radius: f64,
) -> Option<Vec<f64>> {
    let shape = mls_linear_weights(points, candidates, probe, radius)?;
    values
        .iter()
        .map(|field| shape.iter().try_fold(0.0, |acc, &(j, phi)| field.get(j as usize).map(|f| acc + phi * f)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64, a tiny deterministic generator for test data.
    struct SplitMix64(u64);

    impl SplitMix64 {
        fn uniform(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Square lattice of spacing dx covering [x0, x1] × [y0, y1].
    fn lattice(dx: f64, x: (f64, f64), y: (f64, f64)) -> Vec<[f64; 2]> {
        let nx = ((x.1 - x.0) / dx).round() as usize;
        let ny = ((y.1 - y.0) / dx).round() as usize;
        (0..=ny).flat_map(|b| (0..=nx).map(move |a| [x.0 + a as f64 * dx, y.0 + b as f64 * dx])).collect()
    }

    fn all(points: &[[f64; 2]]) -> Vec<u32> {
        (0..points.len() as u32).collect()
    }

    fn linear(p: [f64; 2]) -> f64 {
        3.0 + 2.0 * p[0] - 5.0 * p[1]
    }

    fn second_linear(p: [f64; 2]) -> f64 {
        -1e6 + 4e6 * p[0] + 7e5 * p[1]
    }

    /// Asserts both linear fields are reproduced at `probe`, relative to their magnitude near it.
    fn assert_exact_linear(points: &[[f64; 2]], probe: [f64; 2], radius: f64) {
        let f: Vec<f64> = points.iter().map(|p| linear(*p)).collect();
        let g: Vec<f64> = points.iter().map(|p| second_linear(*p)).collect();
        let got = mls_linear(points, &all(points), &[&f, &g], probe, radius)
            .unwrap_or_else(|| panic!("no value at {probe:?}"));
        assert!((got[0] - linear(probe)).abs() < 1e-12 * 10.0, "{probe:?}: {} vs {}", got[0], linear(probe));
        assert!(
            (got[1] - second_linear(probe)).abs() < 1e-12 * 5e6,
            "{probe:?}: {} vs {}",
            got[1],
            second_linear(probe)
        );
        let shape = mls_linear_weights(points, &all(points), probe, radius).expect("weights");
        let sum: f64 = shape.iter().map(|(_, phi)| phi).sum();
        assert!((sum - 1.0).abs() < 1e-13);
    }

    #[test]
    fn exact_for_linear_field_on_lattice() {
        let dx = 0.1;
        let points = lattice(dx, (-1.0, 1.0), (-1.0, 1.0));
        let mut rng = SplitMix64(11);
        for _ in 0..200 {
            let probe = [1.6 * rng.uniform() - 0.8, 1.6 * rng.uniform() - 0.8];
            assert_exact_linear(&points, probe, 2.5 * dx);
        }
        assert_exact_linear(&points, [0.0, 0.0], 2.0 * dx); // probe on a particle
    }

    #[test]
    fn exact_for_linear_field_on_random_cloud() {
        let mut rng = SplitMix64(12);
        let points: Vec<[f64; 2]> = (0..800).map(|_| [rng.uniform(), rng.uniform()]).collect();
        for _ in 0..200 {
            let probe = [0.1 + 0.8 * rng.uniform(), 0.1 + 0.8 * rng.uniform()];
            assert_exact_linear(&points, probe, 0.1);
        }
    }

    #[test]
    fn exact_beside_a_free_edge() {
        // Particles fill x ≤ 0 only; probes on the edge and just outside it see a one-sided neighbourhood.
        let dx = 0.05;
        let points = lattice(dx, (-1.0, 0.0), (-0.5, 0.5));
        for x in [-0.5 * dx, 0.0, 0.3 * dx, dx] {
            for y in [-0.013, 0.0, 0.021] {
                assert_exact_linear(&points, [x, y], 2.5 * dx);
            }
        }
        // Corner of the block: a quarter neighbourhood.
        let corner = lattice(dx, (-1.0, 0.0), (-1.0, 0.0));
        assert_exact_linear(&corner, [0.0, 0.0], 2.5 * dx);
        assert_exact_linear(&corner, [0.2 * dx, 0.2 * dx], 2.5 * dx);
    }

    #[test]
    fn quadratic_field_error_falls_with_spacing() {
        // f = x² + xy + 2y²; radius = 2.5 dx; max error over 100 random probes in [−0.5, 0.5]².
        // Measured: dx = 0.1 → 1.33e-2, 0.05 → 3.32e-3, 0.025 → 8.29e-4 (second order, ratio 4.0).
        let f = |p: [f64; 2]| p[0] * p[0] + p[0] * p[1] + 2.0 * p[1] * p[1];
        let mut rng = SplitMix64(13);
        let probes: Vec<[f64; 2]> = (0..100).map(|_| [rng.uniform() - 0.5, rng.uniform() - 0.5]).collect();
        let mut errors = Vec::new();
        for dx in [0.1, 0.05, 0.025] {
            let points = lattice(dx, (-1.0, 1.0), (-1.0, 1.0));
            let values: Vec<f64> = points.iter().map(|p| f(*p)).collect();
            let candidates = all(&points);
            let worst = probes
                .iter()
                .map(|&p| {
                    let got = mls_linear(&points, &candidates, &[&values], p, 2.5 * dx).expect("value");
                    (got[0] - f(p)).abs()
                })
                .fold(0.0, f64::max);
            println!("dx = {dx}: max error {worst:.3e}");
            errors.push(worst);
        }
        assert!(errors[0] < 0.016, "{errors:?}");
        for pair in errors.windows(2) {
            let ratio = pair[0] / pair[1];
            assert!(ratio > 3.5 && ratio < 4.5, "convergence ratio {ratio} ({errors:?})");
        }
    }

    #[test]
    fn none_when_support_is_insufficient() {
        let f = [1.0, 2.0, 3.0, 4.0];
        let two = [[0.0, 0.0], [0.1, 0.0]];
        assert_eq!(mls_linear(&two, &[0, 1], &[&f], [0.05, 0.0], 1.0), None);
        // Three in range but one more out of range: still only two usable.
        let spread = [[0.0, 0.0], [0.1, 0.0], [0.0, 0.1], [5.0, 5.0]];
        assert_eq!(mls_linear(&spread, &[0, 1, 3], &[&f], [0.0, 0.0], 1.0), None);
        assert!(mls_linear(&spread, &[0, 1, 2], &[&f], [0.0, 0.0], 1.0).is_some());
        assert_eq!(mls_linear(&spread, &[], &[&f], [0.0, 0.0], 1.0), None);
        // Collinear and nearly collinear (offset 1e-3 of the radius) triples.
        let collinear = [[0.0, 0.0], [0.1, 0.1], [0.2, 0.2]];
        assert_eq!(mls_linear(&collinear, &[0, 1, 2], &[&f], [0.1, 0.0], 0.5), None);
        let nearly = [[0.0, 0.0], [0.1, 0.0005], [0.2, 0.0]];
        assert_eq!(mls_linear(&nearly, &[0, 1, 2], &[&f], [0.1, 0.0], 0.5), None);
        // Bad radius or probe.
        for radius in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(mls_linear(&spread, &[0, 1, 2], &[&f], [0.0, 0.0], radius), None);
        }
        assert_eq!(mls_linear(&spread, &[0, 1, 2], &[&f], [f64::NAN, 0.0], 1.0), None);
        // Indices out of range for the points or for a field.
        assert_eq!(mls_linear(&spread, &[0, 1, 2, 9], &[&f], [0.0, 0.0], 1.0), None);
        assert_eq!(mls_linear(&spread, &[0, 1, 2], &[&f[..2]], [0.0, 0.0], 1.0), None);
        // No fields: an empty result, not None.
        assert_eq!(mls_linear(&spread, &[0, 1, 2], &[], [0.0, 0.0], 1.0), Some(vec![]));
    }
}
