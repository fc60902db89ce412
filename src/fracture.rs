//! Brittle failure of solid particles (paper §3.2, eqs. 12–14), the Weibull
//! heterogeneity of the lining (paper eq. 16) and the water group that follows the
//! cracks (paper §4.3, group discrimination).
//!
//! A failed particle gets ξ = 0 (eq. 14). The paper applies ξ_i to particle i's own
//! kernel derivatives only, so an intact neighbour j would still read the failed
//! particle's stress and velocity: the pair forces would no longer be equal and
//! opposite and the discrete stiffness would lose its symmetry. Here ξ is symmetric:
//! a failed particle leaves every pair it belongs to and becomes a stress carrier —
//! a dry fissure carries zero stress (a traction-free crack face), a wet one carries
//! the water pressure −p_w I. That is the brittle limit the paper's ξ expresses, with
//! action and reaction kept.

use serde::Serialize;

use crate::particles::FailureMode;
use crate::stress::Stress;

/// Strength of one particle (Pa, degrees); cases.md 'Failure criterion'.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Strength {
    /// Tensile strength σ_t (tension cut-off).
    pub tensile: f64,
    /// Cohesion c of the Mohr–Coulomb line.
    pub cohesion: f64,
    /// Friction angle φ (degrees).
    pub friction_angle_deg: f64,
}

/// Failure mode of a stress under a strength: tension cut-off first (σ1 ≥ σ_t), then
/// Mohr–Coulomb with compression positive s_1 = −σ3 ≥ s_3 (1+sin φ)/(1−sin φ) + 2c cos φ/(1−sin φ),
/// s_3 = −σ1, on the principal stresses of the full plane-strain tensor (σ_zz included);
/// paper eqs. 12–13 as cases.md states them.
pub fn failure_mode(stress: &Stress, strength: &Strength) -> FailureMode {
    let [s1, _, s3] = stress.principal_3d();
    if s1 >= strength.tensile {
        return FailureMode::Tensile;
    }
    let phi = strength.friction_angle_deg.to_radians();
    let (sin, cos) = phi.sin_cos();
    let (major, minor) = (-s3, -s1);
    if major >= minor * (1.0 + sin) / (1.0 - sin) + 2.0 * strength.cohesion * cos / (1.0 - sin) {
        return FailureMode::Shear;
    }
    FailureMode::None
}

/// How close a stress is to failure: the larger of σ1/σ_t and the Mohr–Coulomb
/// ratio (s_1 − s_3 N_φ)/(2c √N_φ); failure at ≥ 1 in either (for reports and for
/// choosing the first particle to fail).
pub fn failure_index(stress: &Stress, strength: &Strength) -> f64 {
    let [s1, _, s3] = stress.principal_3d();
    let phi = strength.friction_angle_deg.to_radians();
    let n_phi = (1.0 + phi.sin()) / (1.0 - phi.sin());
    let tensile = if strength.tensile > 0.0 { s1 / strength.tensile } else { f64::INFINITY };
    let shear = if strength.cohesion > 0.0 {
        (-s3 + s1 * n_phi) / (2.0 * strength.cohesion * n_phi.sqrt())
    } else {
        f64::INFINITY
    };
    tensile.max(shear)
}

/// How water acts on the solid particles next to it (paper §3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WaterForm {
    /// A water particle carries −p_w I: the full pressure on every face it touches.
    #[default]
    Isotropic,
    /// Paper eq. 11: water particle j acts on solid i with σp = −p_w n_ij ⊗ n_ij,
    /// n_ij the unit vector from j to i (eqs. 8–10).
    Directional,
}

/// Group of a particle in the group discrimination of paper §4.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Group {
    /// Intact solid, excavated or free void: neither water nor fissure.
    #[default]
    None,
    /// Water group W: carries the water pressure.
    Water,
    /// Fissure group F: failed, dry (traction-free).
    Fissure,
}

impl Group {
    /// Code written to the `water_group` output array: 0 none, 1 water, 2 dry fissure.
    pub fn code(self) -> u8 {
        match self {
            Group::None => 0,
            Group::Water => 1,
            Group::Fissure => 2,
        }
    }
}

/// One hop of the group discrimination (paper §4.3 steps 2–3): every fissure particle
/// within `search_radius` (d_t) of a water particle, or of a pressurised crack segment,
/// joins the water group. Returns the particles that became wet (ascending), so that
/// water moves one d_t per call and follows connected cracks only.
pub fn wet_fissures(
    positions: &[[f64; 2]],
    groups: &[Group],
    cracks: &[([f64; 2], [f64; 2])],
    search_radius: f64,
) -> Vec<usize> {
    let water: Vec<[f64; 2]> =
        positions.iter().zip(groups).filter(|(_, g)| **g == Group::Water).map(|(x, _)| *x).collect();
    let radius = search_radius * (1.0 + 1e-9);
    let grid = crate::neighbours::ProbeGrid::new(&water, radius);
    (0..positions.len())
        .filter(|&i| groups[i] == Group::Fissure)
        .filter(|&i| {
            let x = positions[i];
            !grid.near(x).is_empty()
                || cracks.iter().any(|(a, b)| crate::model::distance_to_segment(x, *a, *b) <= radius)
        })
        .collect()
}

/// Gamma function Γ(x) for x > 0 (Lanczos, g = 7, 9 terms; relative error < 1e-13).
pub fn gamma(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    if x < 0.5 {
        return std::f64::consts::PI / ((std::f64::consts::PI * x).sin() * gamma(1.0 - x));
    }
    let x = x - 1.0;
    let mut a = C[0];
    let t = x + G + 0.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (x + k as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(x + 0.5) * (-t).exp() * a
}

/// SplitMix64: the 64-bit mixing function of a counter-based generator, so that a
/// particle's draw depends only on (seed, particle, quantity) and not on thread order.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform number in (0, 1) for (seed, particle, quantity).
pub fn uniform(seed: u64, particle: usize, quantity: u64) -> f64 {
    let h = splitmix64(splitmix64(splitmix64(seed) ^ particle as u64) ^ quantity);
    ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// Weibull draw (paper eq. 16) with shape m and the scale x0 = mean / Γ(1 + 1/m) that
/// makes the distribution's mean equal `mean` (cases.md 'Heterogeneity'); m = ∞ gives `mean`.
pub fn weibull(mean: f64, shape: f64, u: f64) -> f64 {
    if shape.is_infinite() {
        return mean;
    }
    let scale = mean / gamma(1.0 + 1.0 / shape);
    scale * (-(1.0 - u).ln()).powf(1.0 / shape)
}

/// The quantities drawn per particle (the `quantity` of [`uniform`]).
pub mod quantity {
    /// Young's modulus.
    pub const YOUNGS_MODULUS: u64 = 1;
    /// Cohesion.
    pub const COHESION: u64 = 2;
    /// Tensile strength.
    pub const TENSILE_STRENGTH: u64 = 3;
}

#[cfg(test)]
mod tests {
    use super::*;

    const C25: Strength = Strength { tensile: 1.78e6, cohesion: 4.16e6, friction_angle_deg: 37.0 };

    #[test]
    fn tension_cut_off_comes_first() {
        let s = Stress::new(1.79e6, -0.5e6, 0.0, 0.2 * 1.29e6);
        assert_eq!(failure_mode(&s, &C25), FailureMode::Tensile);
        let s = Stress::new(1.77e6, 0.0, 0.0, 0.0);
        assert_eq!(failure_mode(&s, &C25), FailureMode::None);
        assert!((failure_index(&s, &C25) - 1.77 / 1.78).abs() < 1e-12);
    }

    #[test]
    fn mohr_coulomb_passes_through_the_uniaxial_compressive_strength() {
        // cases.md: c = f_c (1 − sin φ)/(2 cos φ) puts the line through f_ck = 16.7 MPa
        let phi = 37f64.to_radians();
        let fc = 2.0 * C25.cohesion * phi.cos() / (1.0 - phi.sin());
        assert!((fc - 16.7e6).abs() < 0.05e6, "{fc}");
        assert_eq!(failure_mode(&Stress::new(-1.001 * fc, 0.0, 0.0, 0.0), &C25), FailureMode::Shear);
        assert_eq!(failure_mode(&Stress::new(-0.999 * fc, 0.0, 0.0, 0.0), &C25), FailureMode::None);
        assert!((failure_index(&Stress::new(-fc, 0.0, 0.0, 0.0), &C25) - 1.0).abs() < 1e-9);
        // confinement raises the strength by N_phi per unit of minor stress
        let n_phi = (1.0 + phi.sin()) / (1.0 - phi.sin());
        let confined = Stress::new(-(fc + n_phi * 2e6) * 0.999, -2e6, 0.0, -2e6);
        assert_eq!(failure_mode(&confined, &C25), FailureMode::None);
    }

    #[test]
    fn out_of_plane_stress_counts() {
        // in-plane σ1 below σ_t, but σ_zz above it
        let s = Stress::new(1.0e6, 0.5e6, 0.0, 1.8e6);
        assert_eq!(failure_mode(&s, &C25), FailureMode::Tensile);
    }

    #[test]
    fn gamma_matches_known_values() {
        assert!((gamma(1.0) - 1.0).abs() < 1e-13);
        assert!((gamma(5.0) - 24.0).abs() < 1e-11);
        assert!((gamma(0.5) - std::f64::consts::PI.sqrt()).abs() < 1e-13);
        assert!((gamma(1.2) - 0.918_168_742_399_761).abs() < 1e-13);
    }

    #[test]
    fn weibull_draws_have_the_table_mean_and_the_shape_spread() {
        let (mean, m) = (1.78e6, 5.0);
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|i| weibull(mean, m, uniform(42, i, quantity::TENSILE_STRENGTH))).collect();
        let avg = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - avg).powi(2)).sum::<f64>() / n as f64;
        // exact coefficient of variation of Weibull(m): sqrt(Γ(1+2/m)/Γ(1+1/m)² − 1) = 0.229 for m = 5
        let cv = (gamma(1.0 + 2.0 / m) / gamma(1.0 + 1.0 / m).powi(2) - 1.0).sqrt();
        // sampling error of the mean: cv/√n = 5e-4; 4 standard errors allowed
        assert!((avg / mean - 1.0).abs() < 4.0 * cv / (n as f64).sqrt(), "mean {avg}");
        assert!((var.sqrt() / avg / cv - 1.0).abs() < 0.01, "cv {}", var.sqrt() / avg);
        assert_eq!(weibull(mean, f64::INFINITY, 0.3), mean);
    }

    #[test]
    fn draws_depend_on_seed_particle_and_quantity_only() {
        assert_eq!(uniform(7, 123, 1), uniform(7, 123, 1));
        assert_ne!(uniform(7, 123, 1), uniform(8, 123, 1));
        assert_ne!(uniform(7, 123, 1), uniform(7, 124, 1));
        assert_ne!(uniform(7, 123, 1), uniform(7, 123, 2));
    }

    #[test]
    fn water_moves_one_search_radius_per_hop_and_only_along_fissures() {
        // a chain of fissures along x from the water at x = 0, and an isolated fissure at y = 5
        let dx = 0.1;
        let mut pos = vec![[0.0, 0.0]];
        let mut groups = vec![Group::Water];
        for k in 1..=5 {
            pos.push([k as f64 * dx, 0.0]);
            groups.push(Group::Fissure);
        }
        pos.push([0.3, 5.0]);
        groups.push(Group::Fissure);
        let d_t = 2.5 * dx;
        let mut hops = Vec::new();
        loop {
            let wet = wet_fissures(&pos, &groups, &[], d_t);
            if wet.is_empty() {
                break;
            }
            for &i in &wet {
                groups[i] = Group::Water;
            }
            hops.push(wet);
        }
        assert_eq!(hops, vec![vec![1, 2], vec![3, 4], vec![5]]);
        assert_eq!(groups[6], Group::Fissure, "the isolated fissure stays dry");
        // a crack segment is a water source too
        let groups = vec![Group::None, Group::Fissure, Group::Fissure];
        let pos = vec![[0.0, 0.0], [0.0, 0.2], [0.0, 1.0]];
        assert_eq!(wet_fissures(&pos, &groups, &[([-1.0, 0.0], [1.0, 0.0])], 0.25), vec![1]);
    }
}
