//! Internal force, the adjoint of the corrected strain operator (so the discrete stiffness
//! is symmetric): f_i = Σ_{j∈S_i} V_i V_j (σ_i L_i + σ_j L_j) ∇W_ij over the solid
//! neighbours S_i (paper eq. 1 in volume form with the corrected gradient).

use crate::sph::stress::Stress;

/// The pair's share V_i V_j (σ_i a + σ_j b) of the internal force on i, with
/// a = L_i ∇W_ij, b = L_j ∇W_ij and `vv` = V_i V_j.
#[inline]
pub fn pair_force(vv: f64, si: &Stress, a: [f64; 2], sj: &Stress, b: [f64; 2]) -> [f64; 2] {
    [
        vv * (si.xx * a[0] + si.xy * a[1] + sj.xx * b[0] + sj.xy * b[1]),
        vv * (si.xy * a[0] + si.yy * a[1] + sj.xy * b[0] + sj.yy * b[1]),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::forces::tests::Lattice;
    use crate::sph::tensor2::apply;

    /// Internal force on every solid of the lattice for the stress field `stress`.
    fn forces(lat: &Lattice, stress: &[Stress]) -> Vec<[f64; 2]> {
        let l = lat.corrections();
        (0..lat.len())
            .map(|i| {
                let mut f = [0.0; 2];
                for (j, g, _) in lat.pairs(i) {
                    let fi =
                        pair_force(lat.volume * lat.volume, &stress[i], apply(&l[i], g), &stress[j], apply(&l[j], g));
                    f = [f[0] + fi[0], f[1] + fi[1]];
                }
                f
            })
            .collect()
    }

    #[test]
    fn uniform_stress_is_in_equilibrium_at_interior_particles() {
        let lat = Lattice::new(14, 14, |_, _| true);
        let s = Stress::new(-2.0e6, 0.5e6, 0.8e6, -0.4e6);
        let f = forces(&lat, &vec![s; lat.len()]);
        let scale = 2.0e6 * lat.volume;
        let mut edge: f64 = 0.0;
        for (i, fi) in f.iter().enumerate() {
            if lat.interior(i, 4) {
                assert!(fi[0].hypot(fi[1]) < 1e-10 * scale, "particle {i}: {fi:?}");
            } else {
                edge = edge.max(fi[0].hypot(fi[1]));
            }
        }
        assert!(edge > 1e-3 * scale, "an unbalanced edge is expected without tractions");
    }

    #[test]
    fn stress_of_a_linear_displacement_field_is_in_equilibrium_in_the_interior() {
        // u = E x gives a uniform Hooke stress; a linear stress σ(x) (a body force) does not
        let lat = Lattice::new(14, 14, |_, _| true);
        let (lambda, g) = (4.0e9, 3.0e9);
        let (exx, eyy, exy) = (1e-4, -2e-4, 0.5e-4);
        let s = Stress::new(
            lambda * (exx + eyy) + 2.0 * g * exx,
            lambda * (exx + eyy) + 2.0 * g * eyy,
            2.0 * g * exy,
            lambda * (exx + eyy),
        );
        let f = forces(&lat, &vec![s; lat.len()]);
        for (i, fi) in f.iter().enumerate().filter(|&(i, _)| lat.interior(i, 4)) {
            assert!(fi[0].hypot(fi[1]) < 1e-10 * s.xx.abs(), "particle {i}: {fi:?}");
        }
        // a stress varying linearly in x has ∇·σ ≠ 0: the force is that body force, V_i ∂σ_xx/∂x
        let dsdx = 1.0e5;
        let varying: Vec<Stress> = lat.points.iter().map(|x| Stress::new(dsdx * x[0], 0.0, 0.0, 0.0)).collect();
        let f = forces(&lat, &varying);
        for (i, fi) in f.iter().enumerate().filter(|&(i, _)| lat.interior(i, 4)) {
            assert!((fi[0] - dsdx * lat.volume).abs() < 1e-6 * dsdx, "particle {i}: {fi:?}");
            assert!(fi[1].abs() < 1e-6 * dsdx, "particle {i}: {fi:?}");
        }
    }
}
