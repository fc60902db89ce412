//! GMRES that recycles its directions across the sequence of linear solves on one stiffness
//! (GCRO, de Sturler 1999; recycling across a sequence of systems, Parks et al. 2006).
//!
//! A fracturing run solves many systems with one K: the Newton iterations of a load case, the
//! probe ("response") at p + Δp and the event's solve all share the K of their topology, and
//! each GMRES solve of right-preconditioned GMRES(30) rebuilds the same slow directions (those
//! of the stale factor's low-rank defect and of what the compact preconditioner leaves out)
//! from scratch. The recycled space keeps pairs (u, c) with K u = c and the c orthonormal: a
//! solve first takes the least-squares solution in span(U) (x += U Cᵀ r, r −= C Cᵀ r) and then
//! runs GMRES on (I − C Cᵀ) K, outside span(C); each cycle's directions join the space
//! (K (Z − U B) = V H̄ = V Q R gives the new pairs (Z − U B) R⁻¹ and V Q), the oldest leaving
//! beyond [`RECYCLED_DIRECTIONS`]. A solve that starts with an empty space runs its first cycle
//! as plain GMRES, to the bit.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};

/// Pairs a recycled space holds at most, the directions of the last two or three solves. On
/// the base condition's Weibull run (dx 0.3 m) 20 / 40 / 80 took 753 / 703 / 700 GMRES
/// iterations (850 without recycling); each pair costs every iteration two passes over a
/// vector.
pub const RECYCLED_DIRECTIONS: usize = 40;
/// GMRES restart length.
const RESTART: usize = 30;
/// |R_kk| / max |R_jj| of a cycle's Hessenberg factor below which its directions from k on are
/// not recycled (nearly dependent ones).
const CONDITIONED_DIRECTION: f64 = 1e-8;

/// A subspace that the GMRES solves on one K share: K U = C, CᵀC = I.
#[derive(Debug, Clone)]
pub struct Recycled {
    /// U, unknowns × [`RECYCLED_DIRECTIONS`], the first `len` columns held.
    u: Mat<f64>,
    /// C = K U, orthonormal columns.
    c: Mat<f64>,
    len: usize,
}

impl Default for Recycled {
    fn default() -> Self {
        Recycled { u: Mat::new(), c: Mat::new(), len: 0 }
    }
}

/// aᵀb.
fn inner(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// y ← y + a x.
fn axpy(y: &mut [f64], a: f64, x: &[f64]) {
    y.iter_mut().zip(x).for_each(|(yi, xi)| *yi += a * xi);
}

/// R⁻¹ of the leading `n` × `n` block of the upper-triangular `r(row, col)`.
fn upper_inverse(n: usize, r: impl Fn(usize, usize) -> f64) -> Mat<f64> {
    let mut inverse = Mat::<f64>::zeros(n, n);
    for col in 0..n {
        for row in (0..=col).rev() {
            let e = if row == col { 1.0 } else { 0.0 };
            let s: f64 = (row + 1..=col).map(|k| r(row, k) * inverse[(k, col)]).sum();
            inverse[(row, col)] = (e - s) / r(row, row);
        }
    }
    inverse
}

impl Recycled {
    /// The directions held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the space is empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Removes from `v` its part in the space's image, v ← v − C Cᵀ v, and returns Cᵀ v.
    fn project_out(&self, v: &mut [f64]) -> Vec<f64> {
        if self.len == 0 {
            return Vec::new();
        }
        let n = v.len();
        let c = self.c.as_ref().subcols(0, self.len);
        let mut a = Mat::<f64>::zeros(self.len, 1);
        matmul(a.as_mut(), Accum::Replace, c.transpose(), MatRef::from_column_major_slice(v, n, 1), 1.0, Par::Seq);
        matmul(MatMut::from_column_major_slice_mut(v, n, 1), Accum::Add, c, a.as_ref(), -1.0, Par::Seq);
        (0..self.len).map(|j| a[(j, 0)]).collect()
    }

    /// x ← x + U a.
    fn add_to(&self, x: &mut [f64], a: &[f64]) {
        if self.len == 0 {
            return;
        }
        let n = x.len();
        let u = self.u.as_ref().subcols(0, self.len);
        let a = MatRef::from_column_major_slice(a, self.len, 1);
        matmul(MatMut::from_column_major_slice_mut(x, n, 1), Accum::Add, u, a, 1.0, Par::Seq);
    }

    /// Adds the directions of one GMRES cycle run outside this space: the Arnoldi vectors
    /// `basis` (V), the preconditioned directions `preconditioned` (Z), their couplings
    /// B = Cᵀ K Z to this space, and the Hessenberg matrix `reduced` to R by the Givens
    /// rotations (`cs`, `sn`), so that K (Z − U B) = V H̄ = V Q R. The new pairs are the columns
    /// of (Z − U B) R⁻¹ and V Q, as many as are well conditioned.
    fn extend(
        &mut self,
        basis: &[Vec<f64>],
        preconditioned: &[Vec<f64>],
        coupling: &[Vec<f64>],
        reduced: &[Vec<f64>],
        (cs, sn): (&[f64], &[f64]),
    ) {
        let m = reduced.len();
        let r = |row: usize, col: usize| reduced[col][row];
        let largest = (0..m).map(|k| r(k, k).abs()).fold(0.0, f64::max);
        let added =
            (0..m).take(RECYCLED_DIRECTIONS).take_while(|&k| r(k, k).abs() > CONDITIONED_DIRECTION * largest).count();
        if added == 0 {
            return;
        }
        let n = preconditioned[0].len();
        // Q = G₀ᵀ ⋯ G_{m−1}ᵀ [I; 0], (m + 1) × m, its first `added` columns
        let mut q = Mat::<f64>::zeros(m + 1, added);
        for k in 0..added {
            q[(k, k)] = 1.0;
        }
        for k in (0..m).rev() {
            for col in 0..added {
                let (a, b) = (q[(k, col)], q[(k + 1, col)]);
                q[(k, col)] = cs[k] * a - sn[k] * b;
                q[(k + 1, col)] = sn[k] * a + cs[k] * b;
            }
        }
        // (a breakdown leaves V one vector short: Q's last row is zero then)
        let v = Mat::<f64>::from_fn(n, basis.len(), |i, j| basis[j][i]);
        let mut c = Mat::<f64>::zeros(n, added);
        matmul(c.as_mut(), Accum::Replace, v.as_ref(), q.as_ref().subrows(0, basis.len()), 1.0, Par::Seq);
        let mut w = Mat::<f64>::from_fn(n, added, |i, j| preconditioned[j][i]);
        if self.len > 0 {
            let b = Mat::<f64>::from_fn(self.len, added, |i, j| coupling[j][i]);
            matmul(w.as_mut(), Accum::Add, self.u.as_ref().subcols(0, self.len), b.as_ref(), -1.0, Par::Seq);
        }
        let mut u = Mat::<f64>::zeros(n, added);
        matmul(u.as_mut(), Accum::Replace, w.as_ref(), upper_inverse(added, r).as_ref(), 1.0, Par::Seq);
        self.push(c, u);
    }

    /// Appends the pairs (columns of `u`, `c`; at most [`RECYCLED_DIRECTIONS`]), dropping the
    /// oldest ones beyond [`RECYCLED_DIRECTIONS`].
    fn push(&mut self, c: Mat<f64>, u: Mat<f64>) {
        let (n, added) = (c.nrows(), c.ncols());
        assert!(added <= RECYCLED_DIRECTIONS, "{added} directions pushed at once");
        if self.len == 0 {
            self.u = Mat::zeros(n, RECYCLED_DIRECTIONS);
            self.c = Mat::zeros(n, RECYCLED_DIRECTIONS);
        }
        let dropped = (self.len + added).saturating_sub(RECYCLED_DIRECTIONS);
        if dropped > 0 {
            for j in dropped..self.len {
                for m in [&mut self.u, &mut self.c] {
                    let (to, from) = m.as_mut().split_at_col_mut(j);
                    to.col_mut(j - dropped).copy_from(from.col(0));
                }
            }
        }
        self.len -= dropped;
        self.u.as_mut().subcols_mut(self.len, added).copy_from(u.as_ref());
        self.c.as_mut().subcols_mut(self.len, added).copy_from(c.as_ref());
        self.len += added;
    }
}

/// K x = b by GMRES(30) right-preconditioned with M⁻¹ (`precondition`; Saad & Schultz 1986),
/// outside the space `recycled` of earlier solves with the same K (`apply`), whose directions
/// it extends; to the residual `tolerance` within `max_iterations`. Returns x, the iterations
/// and whether it converged.
pub fn gmres(
    apply: impl Fn(&[f64]) -> Vec<f64>,
    precondition: impl Fn(&[f64]) -> Vec<f64>,
    recycled: &mut Recycled,
    b: &[f64],
    tolerance: f64,
    max_iterations: usize,
) -> (Vec<f64>, usize, bool) {
    let mut x = vec![0.0; b.len()];
    let mut done = 0;
    while done < max_iterations {
        // x is zero before the first cycle: r = b without a product with K
        let mut r: Vec<f64> =
            if done == 0 { b.to_vec() } else { b.iter().zip(&apply(&x)).map(|(b, k)| b - k).collect() };
        // the least-squares correction in the recycled space
        let a = recycled.project_out(&mut r);
        recycled.add_to(&mut x, &a);
        let beta = inner(&r, &r).sqrt();
        if beta <= tolerance {
            return (x, done, true);
        }
        let mut basis = vec![r.iter().map(|v| v / beta).collect::<Vec<f64>>()];
        let mut hessenberg: Vec<Vec<f64>> = Vec::new();
        // Cᵀ K z of each direction: K Z = C B + V H̄
        let mut coupling: Vec<Vec<f64>> = Vec::new();
        let (mut cs, mut sn): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        let mut g = vec![beta];
        let mut preconditioned: Vec<Vec<f64>> = Vec::new();
        for k in 0..RESTART {
            let z = precondition(&basis[k]);
            let mut w = apply(&z);
            preconditioned.push(z);
            coupling.push(recycled.project_out(&mut w));
            let mut h = vec![0.0; k + 2];
            for (j, v) in basis.iter().enumerate() {
                h[j] = inner(&w, v);
                axpy(&mut w, -h[j], v);
            }
            h[k + 1] = inner(&w, &w).sqrt();
            for j in 0..k {
                let t = cs[j] * h[j] + sn[j] * h[j + 1];
                h[j + 1] = -sn[j] * h[j] + cs[j] * h[j + 1];
                h[j] = t;
            }
            let rho = h[k].hypot(h[k + 1]);
            cs.push(h[k] / rho);
            sn.push(h[k + 1] / rho);
            let next = h[k + 1];
            h[k] = rho;
            h[k + 1] = 0.0;
            g.push(-sn[k] * g[k]);
            g[k] *= cs[k];
            hessenberg.push(h);
            done += 1;
            if next == 0.0 {
                break;
            }
            basis.push(w.iter().map(|v| v / next).collect());
            if g[k + 1].abs() <= tolerance || done >= max_iterations {
                break;
            }
        }
        // x += (Z − U B) y with the upper-triangular solve R y = g
        let m = hessenberg.len();
        let mut y = vec![0.0; m];
        for row in (0..m).rev() {
            let s: f64 = (row + 1..m).map(|c| hessenberg[c][row] * y[c]).sum();
            y[row] = (g[row] - s) / hessenberg[row][row];
        }
        for (z, yk) in preconditioned.iter().zip(&y) {
            axpy(&mut x, *yk, z);
        }
        let by: Vec<f64> =
            (0..recycled.len()).map(|j| -coupling.iter().zip(&y).map(|(b, yk)| b[j] * yk).sum::<f64>()).collect();
        recycled.add_to(&mut x, &by);
        recycled.extend(&basis, &preconditioned, &coupling, &hessenberg, (&cs, &sn));
        if g[m].abs() <= tolerance {
            return (x, done, true);
        }
    }
    (x, done, false)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 1-D operator of `n` unknowns that differs from the symmetric tridiagonal (−1, 2.05, −1)
    /// preconditioner [`tridiagonal_solve`] inverts by unsymmetric couplings in a few rows, as
    /// a kept factor differs from K after failures: M⁻¹K is the identity plus a low-rank part.
    fn operator(n: usize) -> impl Fn(&[f64]) -> Vec<f64> {
        move |x: &[f64]| {
            (0..n)
                .map(|i| {
                    let left = if i > 0 { x[i - 1] } else { 0.0 };
                    let right = if i + 1 < n { x[i + 1] } else { 0.0 };
                    let defect = if i % 37 == 5 { 0.9 * x[(i * 7 + 3) % n] - 0.4 * right } else { 0.0 };
                    2.05 * x[i] - left - right + defect
                })
                .collect()
        }
    }

    /// The solve of the symmetric tridiagonal (−1, 2.05, −1) (Thomas algorithm).
    fn tridiagonal_solve(b: &[f64]) -> Vec<f64> {
        let n = b.len();
        let (mut c, mut d) = (vec![0.0; n], vec![0.0; n]);
        for i in 0..n {
            let (lower, previous_c, previous_d) = if i > 0 { (-1.0, c[i - 1], d[i - 1]) } else { (0.0, 0.0, 0.0) };
            let pivot = 2.05 - lower * previous_c;
            c[i] = -1.0 / pivot;
            d[i] = (b[i] - lower * previous_d) / pivot;
        }
        let mut x = vec![0.0; n];
        for i in (0..n).rev() {
            x[i] = d[i] - if i + 1 < n { c[i] * x[i + 1] } else { 0.0 };
        }
        x
    }

    /// The relative residual ‖b − K x‖ / ‖b‖.
    fn residual(apply: &impl Fn(&[f64]) -> Vec<f64>, x: &[f64], b: &[f64]) -> f64 {
        let kx = apply(x);
        let r: Vec<f64> = b.iter().zip(&kx).map(|(b, k)| b - k).collect();
        inner(&r, &r).sqrt() / inner(b, b).sqrt()
    }

    /// max_j ‖K u_j − c_j‖ / ‖u_j‖ and max |CᵀC − I| of a space.
    fn defects(apply: &impl Fn(&[f64]) -> Vec<f64>, space: &Recycled) -> (f64, f64) {
        let n = space.u.nrows();
        let column = |m: &Mat<f64>, j: usize| (0..n).map(|i| m[(i, j)]).collect::<Vec<f64>>();
        let (mut image, mut orthonormal) = (0.0f64, 0.0f64);
        for j in 0..space.len() {
            let u = column(&space.u, j);
            let e: Vec<f64> = apply(&u).iter().zip(column(&space.c, j)).map(|(a, b)| a - b).collect();
            image = image.max((inner(&e, &e) / inner(&u, &u)).sqrt());
            for k in 0..space.len() {
                let e = if j == k { 1.0 } else { 0.0 };
                orthonormal = orthonormal.max((inner(&column(&space.c, j), &column(&space.c, k)) - e).abs());
            }
        }
        (image, orthonormal)
    }

    #[test]
    fn recycled_solves_reach_the_tolerance_in_fewer_iterations_and_keep_ku_equal_c() {
        let n = 400;
        let apply = operator(n);
        let precondition = tridiagonal_solve;
        let loads: Vec<Vec<f64>> = (0..4)
            .map(|s| (0..n).map(|i| ((i * (s + 3)) as f64 * 0.37).sin() + if i == n / 2 { 1.0 } else { 0.0 }).collect())
            .collect();
        let tolerance = 1e-10;
        let (mut fresh, mut kept) = (Vec::new(), Vec::new());
        let mut space = Recycled::default();
        for b in &loads {
            let b_norm = inner(b, b).sqrt();
            let (x, plain, converged) =
                gmres(&apply, precondition, &mut Recycled::default(), b, tolerance * b_norm, 2000);
            assert!(converged && residual(&apply, &x, b) <= 1.01 * tolerance);
            fresh.push(plain);
            let (x, recycled, converged) = gmres(&apply, precondition, &mut space, b, tolerance * b_norm, 2000);
            assert!(converged, "the recycled solve converges");
            let r = residual(&apply, &x, b);
            assert!(r <= 1.01 * tolerance, "its true residual {r:e} meets the tolerance");
            kept.push(recycled);
            let (image, orthonormal) = defects(&apply, &space);
            assert!(image < 1e-12 && orthonormal < 1e-12, "K U = C to {image:e}, CᵀC = I to {orthonormal:e}");
            assert!(space.len() <= RECYCLED_DIRECTIONS);
        }
        // the first solve starts from an empty space: plain GMRES
        assert_eq!(kept[0], fresh[0]);
        for s in 1..loads.len() {
            assert!(kept[s] < fresh[s], "solve {s}: {} iterations recycled, {} fresh", kept[s], fresh[s]);
        }
    }

    #[test]
    fn a_full_space_drops_its_oldest_directions() {
        let mut space = Recycled::default();
        let columns = |from: usize, count: usize| Mat::<f64>::from_fn(3, count, |i, j| (1000 * (from + j) + i) as f64);
        let batch = 3 * RECYCLED_DIRECTIONS / 4;
        space.push(columns(0, batch), columns(500, batch));
        space.push(columns(batch, batch), columns(500 + batch, batch));
        assert_eq!(space.len(), RECYCLED_DIRECTIONS);
        let dropped = 2 * batch - RECYCLED_DIRECTIONS;
        for j in 0..RECYCLED_DIRECTIONS {
            assert_eq!(space.c[(2, j)], (1000 * (dropped + j) + 2) as f64);
            assert_eq!(space.u[(1, j)], (1000 * (500 + dropped + j) + 1) as f64);
        }
    }

    #[test]
    fn a_load_solved_before_is_answered_by_the_space_alone() {
        let n = 60;
        let apply = operator(n);
        let precondition = tridiagonal_solve;
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.11).cos()).collect();
        let tolerance = 1e-8 * inner(&b, &b).sqrt();
        let mut space = Recycled::default();
        let (_, first, converged) = gmres(&apply, precondition, &mut space, &b, tolerance, 500);
        assert!(converged && first > 0 && first <= RECYCLED_DIRECTIONS, "{first} iterations");
        // every direction of that solve is kept, so its solution lies in span(U)
        let (x, again, converged) = gmres(&apply, precondition, &mut space, &b, tolerance, 500);
        assert!(converged && again == 0, "{again} iterations the second time");
        assert!(residual(&apply, &x, &b) <= 1e-8);
    }
}
