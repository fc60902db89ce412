//! The stress update of one solid particle over a time step (paper eqs. 3–7): density by
//! the continuity equation dρ/dt = −ρ ∇·v, pressure by the Mie–Grüneisen EOS (eq. 4) on top
//! of the particle's pressure offset, deviatoric stress by the Jaumann-rate hypoelastic law
//! (eqs. 5–7) in plane strain, and optionally the specific energy de/dt = σ:ε̇/ρ.

use super::material::mie_gruneisen_pressure;
use super::stress::Stress;
use super::tensor2::Mat2;
use crate::config::EosParameters;

/// Rate of the deviatoric stress by the Jaumann-rate hypoelastic law (paper eqs. 5–7)
/// in plane strain (ε̇_zz = 0, so τ_zz evolves with −2G ε̇_v/3).
/// `grad_v[a][b]` = ∂v_a/∂x_b; with `with_spin` false the rotation terms τΩᵀ + Ωτ are
/// left out (small-strain kinematics); returns dτ/dt.
pub fn deviatoric_stress_rate(tau: &Stress, grad_v: [[f64; 2]; 2], shear_modulus: f64, with_spin: bool) -> Stress {
    let exx = grad_v[0][0];
    let eyy = grad_v[1][1];
    let exy = 0.5 * (grad_v[0][1] + grad_v[1][0]);
    let spin = if with_spin { 0.5 * (grad_v[0][1] - grad_v[1][0]) } else { 0.0 };
    let ev = exx + eyy;
    let g2 = 2.0 * shear_modulus;
    Stress {
        xx: g2 * (exx - ev / 3.0) + 2.0 * spin * tau.xy,
        yy: g2 * (eyy - ev / 3.0) - 2.0 * spin * tau.xy,
        xy: g2 * exy + spin * (tau.yy - tau.xx),
        zz: g2 * (-ev / 3.0),
    }
}

/// Strain-rate power σ:ε̇ per unit volume (W/m³), for the energy equation.
pub fn stress_power(sigma: &Stress, grad_v: [[f64; 2]; 2]) -> f64 {
    sigma.xx * grad_v[0][0] + sigma.yy * grad_v[1][1] + sigma.xy * (grad_v[0][1] + grad_v[1][0])
}

/// The state of one particle that its stress update reads.
#[derive(Debug, Clone, Copy)]
pub struct StressState {
    /// Density ρ (kg/m³).
    pub density: f64,
    /// Reference density ρ_ref of the EOS (kg/m³).
    pub reference_density: f64,
    /// Pressure offset p_0 (Pa) on top of the EOS pressure (in-situ state).
    pub pressure_offset: f64,
    /// Deviatoric stress τ (Pa).
    pub deviatoric: Stress,
    /// Total stress σ (Pa), for the stress power.
    pub stress: Stress,
    /// Specific internal energy e (J/kg).
    pub energy: f64,
    /// Shear modulus G (Pa).
    pub shear_modulus: f64,
    /// Bulk modulus K (Pa).
    pub bulk_modulus: f64,
}

/// The updated (ρ, τ, e, σ) of a particle after dt with velocity gradient `grad_v`:
/// ρ ← ρ (1 − dt ∇·v), τ ← τ + dt τ̇, e ← e + dt σ:ε̇/ρ (when `energy`),
/// σ = τ − (p_0 + p_MG(η, ρ, e)) I with η = ρ/ρ_ref − 1; `spin` keeps the Jaumann rotation.
pub fn update(
    s: &StressState,
    eos: &EosParameters,
    grad_v: Mat2,
    dt: f64,
    energy: bool,
    spin: bool,
) -> (f64, Stress, f64, Stress) {
    let rho = s.density * (1.0 - dt * (grad_v[0][0] + grad_v[1][1]));
    update_to_density(s, eos, grad_v, dt, rho, energy, spin)
}

/// The update of [`update`] for a finite displacement increment with gradient `grad_u`
/// (dt = 1, v = Δu): the density by the exact integral ρ ← ρ exp(−∇·Δu) of the continuity
/// equation, so that one large increment reaches the state that many small steps do.
pub fn update_by_increment(
    s: &StressState,
    eos: &EosParameters,
    grad_u: Mat2,
    energy: bool,
) -> (f64, Stress, f64, Stress) {
    let rho = s.density * (-(grad_u[0][0] + grad_u[1][1])).exp();
    update_to_density(s, eos, grad_u, 1.0, rho, energy, false)
}

fn update_to_density(
    s: &StressState,
    eos: &EosParameters,
    grad_v: Mat2,
    dt: f64,
    rho: f64,
    energy: bool,
    spin: bool,
) -> (f64, Stress, f64, Stress) {
    let g = grad_v;
    let tau = s.deviatoric.add(deviatoric_stress_rate(&s.deviatoric, g, s.shear_modulus, spin).scale(dt));
    let mut e = s.energy;
    if energy {
        e += dt * stress_power(&s.stress, g) / s.density;
    }
    let eta = rho / s.reference_density - 1.0;
    let pressure = s.pressure_offset + mie_gruneisen_pressure(eos, s.bulk_modulus, eta, rho, e);
    (rho, tau, e, tau.add(Stress::pressure(pressure)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uniaxial_strain_rate_gives_plane_strain_hooke() {
        // constant ε̇_xx for unit time from zero stress: σ = λ ε I + 2G ε on xx, zz = λ ε
        let (e, nu) = (10e9, 0.25);
        let g = e / (2.0 * (1.0 + nu));
        let k = e / (3.0 * (1.0 - 2.0 * nu));
        let lambda = k - 2.0 / 3.0 * g;
        let eps = 1e-4;
        let tau = deviatoric_stress_rate(&Stress::ZERO, [[eps, 0.0], [0.0, 0.0]], g, true);
        let p = -k * eps;
        let sigma = tau.add(Stress::pressure(p));
        assert!((sigma.xx - (lambda + 2.0 * g) * eps).abs() < 1e-3);
        assert!((sigma.yy - lambda * eps).abs() < 1e-3);
        assert!((sigma.zz - lambda * eps).abs() < 1e-3);
    }

    #[test]
    fn rigid_rotation_rotates_the_deviator() {
        // dτ/dt under pure spin keeps the invariants: d/dt (τ:τ) = 0
        let tau = Stress::new(2.0, -1.0, 0.5, -1.0);
        let rate = deviatoric_stress_rate(&tau, [[0.0, 0.3], [-0.3, 0.0]], 1.0, true);
        let d = tau.xx * rate.xx + tau.yy * rate.yy + 2.0 * tau.xy * rate.xy + tau.zz * rate.zz;
        assert!(d.abs() < 1e-12);
    }

    #[test]
    fn uniform_compression_follows_the_bulk_modulus() {
        // ∇·v = −ε̇ for dt: ρ grows by ε̇ dt, p = K η to first order, τ stays deviatoric
        let eos = EosParameters { gruneisen: 0.0, hugoniot_slope: 1.0 };
        let (k, g, rho0) = (10e9, 6e9, 2500.0);
        let state = StressState {
            density: rho0,
            reference_density: rho0,
            pressure_offset: 1e6,
            deviatoric: Stress::ZERO,
            stress: Stress::pressure(1e6),
            energy: 0.0,
            shear_modulus: g,
            bulk_modulus: k,
        };
        let (rate, dt) = (1e-3, 1e-3);
        let (rho, tau, e, sigma) = update(&state, &eos, [[-0.5 * rate, 0.0], [0.0, -0.5 * rate]], dt, false, true);
        assert!((rho - rho0 * (1.0 + rate * dt)).abs() < 1e-9);
        assert_eq!(e, 0.0);
        assert!((tau.xx - tau.yy).abs() < 1e-9 && (tau.xx + tau.yy + tau.zz).abs() < 1e-6);
        let p = -(sigma.xx + sigma.yy + sigma.zz) / 3.0;
        assert!((p - (1e6 + k * rate * dt)).abs() < 1e-4 * k * rate * dt, "p = {p}");
        // at rest nothing changes
        let (rho, tau, _, sigma) = update(&state, &eos, [[0.0; 2]; 2], dt, true, true);
        assert_eq!((rho, tau, sigma), (rho0, Stress::ZERO, Stress::pressure(1e6)));
    }
}
