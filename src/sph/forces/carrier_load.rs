//! Carrier load (paper eqs. 8–11 in the volume form of the solver): the stress carriers C_i
//! (voids, ghosts, crack-crossing pairs) fill the part of the kernel support that the solid
//! neighbours S_i miss; their kernel-weighted mean stress σ̃_i acts as
//! f_i = −σ̃_i · Σ_{j∈S_i} V_i V_j (L_i + L_j) ∇W_ij, which vanishes for a complete support
//! and balances the internal force of a uniform stress with its tractions (patch test).

use crate::sph::neighbours::NeighbourList;
use crate::sph::particles::Phase;
use crate::sph::rows;
use crate::sph::stress::Stress;

/// Running kernel-weighted sum Σ W_ij σ_j over the carriers of one particle.
#[derive(Debug, Clone, Copy, Default)]
pub struct CarrierSum {
    /// Σ W_ij σ_j.
    pub sum: Stress,
    /// Σ W_ij.
    pub weight: f64,
}

/// Mean carrier stress σ̃_i and the kernel weight Σ W_ij it came from.
#[derive(Debug, Clone, Copy)]
pub struct CarrierLoad {
    /// σ̃_i (zero without carriers).
    pub mean: Stress,
    /// Σ W_ij over the carriers (zero without carriers).
    pub weight: f64,
}

impl CarrierSum {
    /// Adds a carrier of stress `s` with kernel value `w`.
    #[inline]
    pub fn add(&mut self, s: Stress, w: f64) {
        self.sum = self.sum.add(s.scale(w));
        self.weight += w;
    }

    /// The mean σ̃ = Σ W σ / Σ W (zero without carriers).
    #[inline]
    pub fn mean(&self) -> CarrierLoad {
        let mean = if self.weight > 0.0 { self.sum.scale(1.0 / self.weight) } else { Stress::ZERO };
        CarrierLoad { mean, weight: self.weight }
    }
}

/// Directional water stress σ_p = −p_w n ⊗ n (paper eqs. 8–11), n the unit vector from the
/// water carrier at `xj` to the particle at `xi` and p_w = −σ_xx of the carrier.
#[inline]
pub fn directional_water(xi: [f64; 2], xj: [f64; 2], carrier: &Stress) -> Stress {
    let r = [xi[0] - xj[0], xi[1] - xj[1]];
    let len = r[0].hypot(r[1]);
    let (nx, ny) = (r[0] / len, r[1] / len);
    let p_w = -carrier.xx;
    Stress::new(-p_w * nx * nx, -p_w * ny * ny, -p_w * nx * ny, 0.0)
}

/// Particles without carriers of their own but with carrier-loaded neighbours (the second
/// row, where Σ (L_i + L_j) ∇W_ij ≠ 0 still) take the neighbours' kernel-weighted mean load;
/// `own` holds every particle's own carrier load, `pair_kernel` the (∇W, W) of each pair.
/// `None` for a solid with no carrier within two rows: it balances its deficiency with its
/// own stress ([`balancing_stress`]). One per particle of `rows`, in their order (of every
/// particle with None).
pub fn second_row(
    phase: &[Phase],
    neighbours: &NeighbourList,
    pair_kernel: &[([f64; 2], f64)],
    own: &[CarrierLoad],
    rows: Option<&[usize]>,
) -> Vec<Option<Stress>> {
    let n = own.len();
    rows::map(n, rows, |i| {
        let CarrierLoad { mean, weight } = own[i];
        if weight > 0.0 || phase[i] != Phase::Solid {
            return Some(mean);
        }
        let (mut sum, mut wsum) = (Stress::ZERO, 0.0);
        let start = neighbours.offsets[i];
        for (k, &j) in neighbours.of(i).iter().enumerate() {
            let j = j as usize;
            if j >= n || own[j].weight <= 0.0 || phase[j] != Phase::Solid {
                continue;
            }
            let w = pair_kernel[start + k].1;
            sum = sum.add(own[j].mean.scale(w));
            wsum += w;
        }
        (wsum > 0.0).then(|| sum.scale(1.0 / wsum))
    })
}

/// The stress that balances particle i's deficiency vector: the carrier load σ̃_i where a
/// carrier is within two rows, else the particle's own stress σ_i. Inside the solid the
/// deficiency Σ_j V_i V_j (L_i + L_j) ∇W_ij is the defect of the integration constraint of an
/// irregular particle distribution (zero on a regular lattice, by symmetry); subtracting
/// σ_i · d_i makes a uniform stress exact on any distribution (the patch test of fitted and
/// graded particles), in the spirit of variationally consistent integration (Chen, Hillman &
/// Rüter 2013) applied to the test side only.
#[inline]
pub fn balancing_stress(load: &Option<Stress>, own: &Stress) -> Stress {
    load.unwrap_or(*own)
}

/// The pair's share V_i V_j (a + b) of the deficiency vector Σ_j V_i V_j (L_i + L_j) ∇W_ij,
/// with a = L_i ∇W_ij and b = L_j ∇W_ij.
#[inline]
pub fn pair_deficiency(vv: f64, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [vv * (a[0] + b[0]), vv * (a[1] + b[1])]
}

/// σ̃_i · d, which the carrier load subtracts from the force (f_i −= σ̃_i · d) for the
/// deficiency vector d.
#[inline]
pub fn load_traction(load: &Stress, deficiency: [f64; 2]) -> [f64; 2] {
    [load.xx * deficiency[0] + load.xy * deficiency[1], load.xy * deficiency[0] + load.yy * deficiency[1]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sph::forces::internal;
    use crate::sph::forces::tests::Lattice;
    use crate::sph::tensor2::apply;

    #[test]
    fn carrier_load_balances_a_uniform_stress_at_the_edge_rows() {
        // solids in a 10×10 block inside two rows of void carriers at the same uniform stress
        let sigma = Stress::new(-3.0e6, 1.0e6, 0.7e6, 0.0);
        let lat = Lattice::new(14, 14, |ix, iy| (2..12).contains(&ix) && (2..12).contains(&iy));
        let own: Vec<CarrierLoad> = (0..lat.len())
            .map(|i| {
                let mut c = CarrierSum::default();
                for (j, _, w) in lat.pairs(i) {
                    if !lat.solid[j] {
                        c.add(sigma, w);
                    }
                }
                c.mean()
            })
            .collect();
        let phase: Vec<Phase> = lat.solid.iter().map(|&s| if s { Phase::Solid } else { Phase::Void }).collect();
        let load = second_row(&phase, &lat.neighbours, &lat.pair_kernel, &own, None);
        let l = lat.corrections();
        let mut edge_force = 0.0f64;
        for i in (0..lat.len()).filter(|&i| lat.solid[i]) {
            let (mut f, mut d) = ([0.0; 2], [0.0; 2]);
            for (j, g, _) in lat.pairs(i).filter(|&(j, _, _)| lat.solid[j]) {
                let (a, b) = (apply(&l[i], g), apply(&l[j], g));
                let vv = lat.volume * lat.volume;
                let fi = internal::pair_force(vv, &sigma, a, &sigma, b);
                let di = pair_deficiency(vv, a, b);
                for k in 0..2 {
                    f[k] += fi[k];
                    d[k] += di[k];
                }
            }
            edge_force = edge_force.max(f[0].hypot(f[1]));
            // every solid in reach of a carrier (own or second row) sees σ̃ = σ
            if d[0].hypot(d[1]) > 1e-9 {
                let l = load[i].expect("a carrier within two rows");
                assert!((l.xx - sigma.xx).abs() < 1e-6 && (l.xy - sigma.xy).abs() < 1e-6);
            }
            let t = load_traction(&balancing_stress(&load[i], &sigma), d);
            let net = [f[0] - t[0], f[1] - t[1]];
            assert!(net[0].hypot(net[1]) < 1e-9 * sigma.xx.abs(), "particle {i}: {net:?}");
        }
        assert!(edge_force > 1e-2 * sigma.xx.abs(), "the internal force alone is unbalanced at the edges");
    }
}
