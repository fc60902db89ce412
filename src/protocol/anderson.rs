//! Anderson acceleration of the direct solve's Newton iteration (Walker & Ni 2011, SIAM J.
//! Numer. Anal. 49, eq. (2.1), "type II" with depth m): the iteration u ← u + d(u), d = K⁻¹ f(u)
//! with K of an earlier state (a kept factor, spliced rows, kernels re-evaluated since), is a
//! fixed-point iteration that converges linearly where K differs from the real operator's
//! tangent; the accelerated step combines the last m increments,
//! s_k = d_k − (ΔU + ΔD) γ, γ = argmin ‖d_k − ΔD γ‖₂,
//! with ΔD the differences of successive increments and ΔU those of successive iterates.

use std::collections::VecDeque;

/// Increments the acceleration combines (m).
pub const DEPTH: usize = 5;
/// A difference of increments whose part orthogonal to the later ones is below this fraction
/// of its length is dropped from the least-squares problem (nearly parallel differences).
const CUTOFF: f64 = 1e-8;

/// A displacement field, two components per particle (m).
type Field = Vec<[f64; 2]>;

/// The history of one Newton iteration.
#[derive(Debug, Default)]
pub struct Anderson {
    /// The last increment proposed and the step taken from it.
    last: Option<(Field, Field)>,
    /// (ΔD, ΔU) columns, oldest first.
    history: VecDeque<(Field, Field)>,
}

/// Σ a_i · b_i over the particles, in order.
fn dot(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x[0] * y[0] + x[1] * y[1]).sum()
}

impl Anderson {
    /// The step to take from the increment `proposed` (K⁻¹ f at the current iterate): the
    /// accelerated one where `accelerate`, else `proposed` itself (recorded all the same, so
    /// that an acceleration switched on later combines the steps before it).
    pub fn step(&mut self, proposed: &[[f64; 2]], accelerate: bool) -> Field {
        if let Some((before, taken)) = self.last.take() {
            let change = proposed.iter().zip(&before).map(|(d, e)| [d[0] - e[0], d[1] - e[1]]).collect();
            self.history.push_back((change, taken));
            if self.history.len() > DEPTH {
                self.history.pop_front();
            }
        }
        let mut step = proposed.to_vec();
        let gamma = if accelerate { self.coefficients(proposed) } else { Vec::new() };
        for (g, (dd, du)) in gamma.into_iter().zip(&self.history) {
            for ((s, d), u) in step.iter_mut().zip(dd).zip(du) {
                s[0] -= g * (d[0] + u[0]);
                s[1] -= g * (d[1] + u[1]);
            }
        }
        self.last = Some((proposed.to_vec(), step.clone()));
        step
    }

    /// γ = argmin ‖d − ΔD γ‖₂ by modified Gram–Schmidt on the columns of ΔD, newest first
    /// (a column nearly in the span of the newer ones gets γ = 0).
    fn coefficients(&self, d: &[[f64; 2]]) -> Vec<f64> {
        let m = self.history.len();
        let mut basis: Vec<Field> = Vec::new();
        // r[k] = (column index, its components on the basis vectors 0..=k)
        let mut r: Vec<(usize, Vec<f64>)> = Vec::new();
        for j in (0..m).rev() {
            let mut q = self.history[j].0.clone();
            let length = dot(&q, &q).sqrt();
            let mut components = Vec::with_capacity(basis.len() + 1);
            for b in &basis {
                let c = dot(b, &q);
                q.iter_mut().zip(b).for_each(|(x, y)| *x = [x[0] - c * y[0], x[1] - c * y[1]]);
                components.push(c);
            }
            let rest = dot(&q, &q).sqrt();
            // (a zero difference, rest = length = 0, is dropped too)
            if rest <= CUTOFF * length || rest == 0.0 {
                continue;
            }
            q.iter_mut().for_each(|x| *x = [x[0] / rest, x[1] / rest]);
            components.push(rest);
            basis.push(q);
            r.push((j, components));
        }
        // R γ' = Qᵀ d, back-substitution over the kept columns
        let qd: Vec<f64> = basis.iter().map(|b| dot(b, d)).collect();
        let mut kept = vec![0.0; r.len()];
        for k in (0..r.len()).rev() {
            let tail: f64 = (k + 1..r.len()).map(|l| r[l].1[k] * kept[l]).sum();
            kept[k] = (qd[k] - tail) / r[k].1[k];
        }
        let mut gamma = vec![0.0; m];
        for (k, (j, _)) in r.iter().enumerate() {
            gamma[*j] = kept[k];
        }
        gamma
    }

    /// Forgets the history: the next step is the increment itself (after a step that raised
    /// the residual, or a change of K).
    pub fn reset(&mut self) {
        self.last = None;
        self.history.clear();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A linear fixed-point iteration u ← u + B (b − A u) with B a poor inverse of A converges
    /// at the rate of ‖I − BA‖ alone; accelerated, it reaches the solution within n + 1 steps
    /// (Anderson with full depth is GMRES on the linear problem; Walker & Ni 2011, Thm. 2.2).
    #[test]
    fn a_linear_iteration_converges_in_as_many_steps_as_unknowns() {
        // two particles (4 unknowns), A symmetric positive definite, B = I / 10
        let a = [[4.0, 1.0, 0.0, 0.5], [1.0, 3.0, 0.2, 0.0], [0.0, 0.2, 2.0, 0.3], [0.5, 0.0, 0.3, 1.0]];
        let b = [1.0, -2.0, 0.5, 3.0];
        let residual =
            |u: &[f64; 4]| -> [f64; 4] { std::array::from_fn(|i| b[i] - (0..4).map(|j| a[i][j] * u[j]).sum::<f64>()) };
        let size = |v: [f64; 4]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let relative_residual = |accelerate: bool, steps: usize| {
            let mut anderson = Anderson::default();
            let mut u = [0.0; 4];
            for _ in 0..steps {
                let r = residual(&u);
                let proposed = vec![[r[0] / 10.0, r[1] / 10.0], [r[2] / 10.0, r[3] / 10.0]];
                let s = anderson.step(&proposed, accelerate);
                u = [u[0] + s[0][0], u[1] + s[0][1], u[2] + s[1][0], u[3] + s[1][1]];
            }
            size(residual(&u)) / size(b)
        };
        let (plain, accelerated) = (relative_residual(false, 6), relative_residual(true, 6));
        assert!(accelerated < 1e-10, "accelerated residual {accelerated:e} after 6 steps");
        assert!(plain > 0.1, "the plain iteration ({plain:e}) was not slow: the test shows nothing");
    }

    /// A repeated increment difference (nearly parallel columns) is dropped, not divided by zero.
    #[test]
    fn parallel_differences_give_finite_steps() {
        let mut anderson = Anderson::default();
        for _ in 0..4 {
            let s = anderson.step(&[[1.0, 2.0], [3.0, 4.0]], true);
            assert!(s.iter().flatten().all(|x| x.is_finite()));
        }
    }
}
