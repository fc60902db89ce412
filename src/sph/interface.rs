//! The own-side strain of a particle at a bonded material interface.
//!
//! At a particle i with solid neighbours of another material, the corrected gradient G_i
//! fits one linear field across both materials. The displacement of a bonded bimaterial is
//! continuous with a gradient that jumps by a ⊗ n across the interface (Hadamard), so on
//! the exact piecewise-linear field the corrected gradient returns G_i = G_own + a ⊗ m_i,
//! m_i = Σ_j V_j χ_j ψ_j L_i ∇W_ij over the other material's neighbours j, with ψ_j the
//! distance of j beyond the interface. Traction continuity, (C_own : G_own) n =
//! (C_other : (G_own + a ⊗ n)) n, fixes a from G_i: a linear 2×2 solve. The particle's stress
//! then follows from G_own = G_i − a ⊗ m_i, a linear map P_i of G_i, instead of from the
//! blend of both materials' strains. The displacement coupling of the two materials (the
//! force pair terms, the hourglass control) is the plain corrected gradient's. Where the
//! interface forms with a traction out of balance across it (a material born stress-free
//! beside a stressed one), the particles beside it get that imbalance's kink once, as a
//! stress ([`InterfaceStrain::formation_stress`]).

use super::boundary::Ghost;
use super::model::Model;
use super::particles::Phase;
use super::rows;
use super::stress::Stress;
use super::tensor2::{Mat2, apply};

/// The map P_i: G ↦ G − a(G) ⊗ m_i of one interface particle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InterfaceStrain {
    /// Unit normal of the interface, toward the other material.
    pub normal: [f64; 2],
    /// m_i: what the kink of unit amplitude adds to the corrected gradient.
    pub kink_moment: [f64; 2],
    /// Inverse of the 2×2 traction-continuity matrix that gives a.
    pub inverse: Mat2,
    /// λ_own − λ_other (Pa).
    pub lambda_jump: f64,
    /// μ_own − μ_other (Pa).
    pub shear_jump: f64,
    /// λ and μ of the particle's own material (Pa).
    pub own_moduli: (f64, f64),
    /// The other material's particle nearest to this one (the source of a ghost).
    pub nearest_other: usize,
}

impl InterfaceStrain {
    /// The own side's gradient G − a ⊗ m of a corrected gradient G.
    #[inline]
    pub fn own_gradient(&self, g: Mat2) -> Mat2 {
        let n = self.normal;
        let trace = g[0][0] + g[1][1];
        let sym = [[g[0][0], 0.5 * (g[0][1] + g[1][0])], [0.5 * (g[0][1] + g[1][0]), g[1][1]]];
        let sn = apply(&sym, n);
        let rhs = [0, 1].map(|r| self.lambda_jump * trace * n[r] + 2.0 * self.shear_jump * sn[r]);
        let a = apply(&self.inverse, rhs);
        let m = self.kink_moment;
        [[g[0][0] - a[0] * m[0], g[0][1] - a[0] * m[1]], [g[1][0] - a[1] * m[0], g[1][1] - a[1] * m[1]]]
    }

    /// The stress the stage adds to the particle where its interface forms with the traction
    /// (σ_own − σ_other) n out of balance across it (a material born stress-free beside a
    /// stressed one): the increment's kink then carries a0 = M⁻¹ (σ_own − σ_other) n more than
    /// the gradient map gives, and the own side's stress −C_own : sym(a0 ⊗ m).
    pub fn formation_stress(&self, own: &Stress, other: &Stress) -> Stress {
        let (to, tx) = (own.traction(self.normal), other.traction(self.normal));
        let a0 = apply(&self.inverse, [to[0] - tx[0], to[1] - tx[1]]);
        let m = self.kink_moment;
        let (exx, eyy, exy) = (-a0[0] * m[0], -a0[1] * m[1], -0.5 * (a0[0] * m[1] + a0[1] * m[0]));
        let (lambda, mu) = self.own_moduli;
        let trace = exx + eyy;
        Stress::new(lambda * trace + 2.0 * mu * exx, lambda * trace + 2.0 * mu * eyy, 2.0 * mu * exy, lambda * trace)
    }
}

/// What the interface maps read of the model.
pub struct InterfaceInput<'a> {
    /// The model: particles (material, moduli, spacing) and ghosts (points n.. of the
    /// neighbour lists).
    pub model: &'a Model,
    /// Neighbour lists over particles then ghosts.
    pub neighbours: &'a super::neighbours::NeighbourList,
    /// ∇_i W_ij and W_ij of every pair.
    pub pair_kernel: &'a [([f64; 2], f64)],
    /// Crack index + 1 crossed by every pair, 0 for none.
    pub pair_crack: &'a [u32],
    /// Kernel-configuration positions of particles then ghosts.
    pub kernel_points: &'a [[f64; 2]],
    /// Whether each point (particles then ghosts) is a deforming solid, and its volume.
    pub point_states: &'a [super::particles::PointState],
    /// The correction matrix L_i of each particle.
    pub correction: &'a [Mat2],
    /// The particles to compute, ascending (`None`: all).
    pub rows: Option<&'a [usize]>,
}

/// The particle (itself, or a ghost's source) that point j stands for.
fn source(ghosts: &[Ghost], n: usize, j: usize) -> Option<usize> {
    if j < n { Some(j) } else { ghosts[j - n].source }
}

/// The map of each particle of `rows` (of every particle with None), in their order: for a
/// solid with solid neighbours of another material (None elsewhere and where the moduli of
/// both sides are equal).
pub fn strain_maps(input: &InterfaceInput) -> Vec<Option<InterfaceStrain>> {
    let (p, ghosts) = (&input.model.particles, &input.model.ghosts);
    let n = p.len();
    let lame = |k: usize| (p.bulk_modulus[k] - 2.0 / 3.0 * p.shear_modulus[k], p.shear_modulus[k]);
    rows::map(n, input.rows, |i| {
        if p.phase[i] != Phase::Solid {
            return None;
        }
        let start = input.neighbours.offsets[i];
        // the other material's neighbours: (pair, point, source)
        let other: Vec<(usize, usize, usize)> = input
            .neighbours
            .of(i)
            .iter()
            .enumerate()
            .filter_map(|(k, &j)| {
                let (pair, j) = (start + k, j as usize);
                let usable =
                    input.pair_kernel[pair].1 != 0.0 && input.pair_crack[pair] == 0 && input.point_states[j].solid;
                let s = source(ghosts, n, j)?;
                (usable && p.material[s] != p.material[i]).then_some((pair, j, s))
            })
            .collect();
        let &(_, _, nearest) =
            other.iter().max_by(|a, b| input.pair_kernel[a.0].1.total_cmp(&input.pair_kernel[b.0].1))?;
        let ((lambda_own, mu_own), (lambda_other, mu_other)) = (lame(i), lame(nearest));
        if lambda_own == lambda_other && mu_own == mu_other {
            return None;
        }
        let mut sum = [0.0; 2];
        for &(pair, j, _) in &other {
            let (g, v) = (input.pair_kernel[pair].0, input.point_states[j].volume);
            sum = [sum[0] + v * g[0], sum[1] + v * g[1]];
        }
        let len = sum[0].hypot(sum[1]);
        if len == 0.0 {
            return None;
        }
        let normal = [sum[0] / len, sum[1] / len];
        let xi = input.kernel_points[i];
        let beyond = |j: usize| {
            let xj = input.kernel_points[j];
            (xj[0] - xi[0]) * normal[0] + (xj[1] - xi[1]) * normal[1]
        };
        // the interface lies half a spacing short of the nearest row of the other material
        let interface =
            other.iter().map(|&(_, j, _)| beyond(j)).fold(f64::INFINITY, f64::min) - 0.5 * input.model.spacing(i);
        let mut moment = [0.0; 2];
        for &(pair, j, _) in &other {
            let lg = apply(&input.correction[i], input.pair_kernel[pair].0);
            let weight = input.point_states[j].volume * (beyond(j) - interface);
            moment = [moment[0] + weight * lg[0], moment[1] + weight * lg[1]];
        }
        // (T_other(·, n) + T_own(·, m) − T_other(·, m)) a = ((C_own − C_other) : G) n, with
        // T(a, v) = λ (a·v) n + μ (a (v·n) + v (a·n))
        let traction = |lambda: f64, mu: f64, v: [f64; 2]| -> Mat2 {
            let vn = v[0] * normal[0] + v[1] * normal[1];
            [0, 1].map(|r| {
                [0, 1].map(|c| lambda * normal[r] * v[c] + mu * (if r == c { vn } else { 0.0 } + v[r] * normal[c]))
            })
        };
        let (t_n, t_own, t_other) = (
            traction(lambda_other, mu_other, normal),
            traction(lambda_own, mu_own, moment),
            traction(lambda_other, mu_other, moment),
        );
        let m: Mat2 = [0, 1].map(|r| [0, 1].map(|c| t_n[r][c] + t_own[r][c] - t_other[r][c]));
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        if det.abs() <= 1e-12 * (m[0][0].abs() + m[1][1].abs()).powi(2) || !det.is_finite() {
            return None;
        }
        Some(InterfaceStrain {
            normal,
            kink_moment: moment,
            inverse: [[m[1][1] / det, -m[0][1] / det], [-m[1][0] / det, m[0][0] / det]],
            lambda_jump: lambda_own - lambda_other,
            shear_jump: mu_own - mu_other,
            own_moduli: (lambda_own, mu_own),
            nearest_other: nearest,
        })
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The map of the unit test below: own λ 2, μ 1; other λ 6, μ 4; n = y, m = (0.1, 0.3).
    fn sample_map() -> InterfaceStrain {
        let normal = [0.0, 1.0];
        let (lo, mo, lx, mx) = (2.0, 1.0, 6.0, 4.0);
        let moment = [0.1, 0.3];
        let t = |l: f64, mu: f64, v: [f64; 2], a: [f64; 2]| {
            let (av, vn, an) = (a[0] * v[0] + a[1] * v[1], v[1], a[1]);
            [0, 1].map(|r| l * av * normal[r] + mu * (a[r] * vn + v[r] * an))
        };
        let col = |a: [f64; 2]| {
            let (x, y, z) = (t(lx, mx, normal, a), t(lo, mo, moment, a), t(lx, mx, moment, a));
            [x[0] + y[0] - z[0], x[1] + y[1] - z[1]]
        };
        let (c0, c1) = (col([1.0, 0.0]), col([0.0, 1.0]));
        let det = c0[0] * c1[1] - c1[0] * c0[1];
        InterfaceStrain {
            normal,
            kink_moment: moment,
            inverse: [[c1[1] / det, -c1[0] / det], [-c0[1] / det, c0[0] / det]],
            lambda_jump: lo - lx,
            shear_jump: mo - mx,
            own_moduli: (lo, mo),
            nearest_other: 0,
        }
    }

    /// Plane-strain stress (xx, yy, xy) of gradient `e` with Lamé constants λ, μ.
    fn hooke(l: f64, mu: f64, e: Mat2) -> Stress {
        let tr = e[0][0] + e[1][1];
        Stress::new(l * tr + 2.0 * mu * e[0][0], l * tr + 2.0 * mu * e[1][1], mu * (e[0][1] + e[1][0]), l * tr)
    }

    #[test]
    fn the_formation_stress_balances_the_traction_jump_across_the_new_interface() {
        // a lining born stress-free (own) beside stressed rock (other): after the formation
        // stress and the other side's share of the kink a0 (own gradient −a0 ⊗ m, other
        // −a0 ⊗ m + a0 ⊗ n), the total tractions agree
        let map = sample_map();
        let (own0, other0) = (Stress::ZERO, Stress::new(-3.0, -1.5, 0.4, -1.2));
        let added = map.formation_stress(&own0, &other0);
        let a0 = apply(&map.inverse, {
            let (to, tx) = (own0.traction(map.normal), other0.traction(map.normal));
            [to[0] - tx[0], to[1] - tx[1]]
        });
        let (m, n) = (map.kink_moment, map.normal);
        let own_gradient = [[-a0[0] * m[0], -a0[0] * m[1]], [-a0[1] * m[0], -a0[1] * m[1]]];
        let other_gradient = [0, 1].map(|r| [0, 1].map(|c| own_gradient[r][c] + a0[r] * n[c]));
        let expected = hooke(2.0, 1.0, own_gradient);
        for (a, b) in
            [(added.xx, expected.xx), (added.yy, expected.yy), (added.xy, expected.xy), (added.zz, expected.zz)]
        {
            assert!((a - b).abs() < 1e-12, "{added:?} {expected:?}");
        }
        let own = own0.add(added).traction(n);
        let other = other0.add(hooke(6.0, 4.0, other_gradient)).traction(n);
        for r in 0..2 {
            assert!((own[r] - other[r]).abs() < 1e-12, "{own:?} {other:?}");
        }
    }

    #[test]
    fn the_own_gradient_of_a_bonded_bimaterial_field_has_continuous_traction() {
        let map = sample_map();
        let (normal, moment) = (map.normal, map.kink_moment);
        let g = [[0.3, -0.2], [0.1, 0.5]];
        let own = map.own_gradient(g);
        // the kink a = (G − G_own) rows over m; the other side's gradient G_own + a ⊗ n
        let a = [(g[0][0] - own[0][0]) / moment[0], (g[1][0] - own[1][0]) / moment[0]];
        let other = [[own[0][0], own[0][1] + a[0]], [own[1][0], own[1][1] + a[1]]];
        let (to, tx) = (hooke(2.0, 1.0, own).traction(normal), hooke(6.0, 4.0, other).traction(normal));
        for r in 0..2 {
            assert!((to[r] - tx[r]).abs() < 1e-12, "{to:?} {tx:?}");
        }
        // and the own gradient plus the kink's share gives back the corrected gradient
        for r in 0..2 {
            for c in 0..2 {
                assert!((own[r][c] + a[r] * moment[c] - g[r][c]).abs() < 1e-12);
            }
        }
    }
}
