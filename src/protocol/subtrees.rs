//! Back-substitution with a supernodal Cholesky factor on independent subtrees at once.
//!
//! The forward solve L y = b visits the supernodes from the leaves of the elimination tree to
//! its root, each updating only the rows of its ancestors; under a nested-dissection order the
//! tree below the top separators falls into subtrees of similar size that share no rows but
//! those of the separators above them. The solve ([`SubtreeSplit::solve`]) takes the top
//! supernodes (the separators) whole and the subtrees below them in [`GROUPS`] groups of about
//! equal factor size: each group runs the forward solve of its subtrees on its own copy of the
//! right-hand side, its updates of the top rows summed into the shared vector in group order;
//! then the top supernodes forward and backward; then each group's backward solve, which reads
//! the top rows and writes only its own. The split depends on the factor's structure only and
//! the sums are in a fixed order, so the numbers are the same on any number of threads; they
//! differ from the sequential solve's only by the order of the top rows' sums.

use std::ops::Range;

use faer::linalg::matmul::matmul;
use faer::linalg::triangular_solve::{solve_lower_triangular_in_place, solve_upper_triangular_in_place};
use faer::prelude::{Reborrow, ReborrowMut};
use faer::sparse::linalg::cholesky::supernodal::{SupernodalLltRef, SymbolicSupernodalCholesky};
use faer::traits::ComplexField;
use faer::{Accum, Mat, MatMut, Par};
use rayon::prelude::*;

/// The number of groups the subtrees are split into: a fixed number, so that the arithmetic
/// does not depend on the thread count (two cores use it as well as four).
pub const GROUPS: usize = 4;

/// A subtree whose factor is larger than `IMBALANCE` times a group's share is split further.
const IMBALANCE: f64 = 1.1;

/// The split of a supernodal factor's elimination tree into top supernodes and groups of
/// subtrees (supernodes ascending in each).
#[derive(Debug, Clone)]
pub struct SubtreeSplit {
    top: Vec<usize>,
    groups: Vec<Vec<usize>>,
    /// The factor columns (rows of the solution) of each group's supernodes.
    group_rows: Vec<Vec<Range<usize>>>,
    /// The factor columns of the top supernodes.
    top_rows: Vec<Range<usize>>,
}

/// The entries of supernode s of `symbolic` (its columns times its rows): the bytes the solve
/// streams for it.
fn entries(symbolic: &SymbolicSupernodalCholesky<usize>, s: usize) -> usize {
    symbolic.col_ptr_for_val()[s + 1] - symbolic.col_ptr_for_val()[s]
}

/// The rows below the diagonal block of supernode s (ascending).
fn pattern(symbolic: &SymbolicSupernodalCholesky<usize>, s: usize) -> &[usize] {
    let start = symbolic.col_ptr_for_row_idx()[s];
    &symbolic.row_idx()[start..start + symbolic.nnz_per_super()[s]]
}

impl SubtreeSplit {
    /// The split of the elimination tree of `symbolic`: starting from its roots, the subtree
    /// with the largest factor is replaced by its children (its root joins the top) while it
    /// holds more than [`IMBALANCE`] times a group's share of the subtrees' factor; the subtrees
    /// are then dealt, largest first, to the group with the least.
    pub fn new(symbolic: &SymbolicSupernodalCholesky<usize>) -> SubtreeSplit {
        let count = symbolic.n_supernodes();
        let (begin, end) = (symbolic.supernode_begin(), symbolic.supernode_end());
        let supernode_of = |column: usize| begin.partition_point(|&b| b <= column) - 1;
        let parent: Vec<Option<usize>> =
            (0..count).map(|s| pattern(symbolic, s).first().map(|&r| supernode_of(r))).collect();
        let mut children = vec![Vec::new(); count];
        let mut subtree: Vec<usize> = (0..count).map(|s| entries(symbolic, s)).collect();
        for s in 0..count {
            if let Some(p) = parent[s] {
                children[p].push(s);
                subtree[p] += subtree[s];
            }
        }
        let mut top = Vec::new();
        let mut frontier: Vec<usize> = (0..count).filter(|&s| parent[s].is_none()).collect();
        loop {
            let share = frontier.iter().map(|&s| subtree[s]).sum::<usize>() as f64 / GROUPS as f64;
            let largest = frontier.iter().enumerate().max_by_key(|(_, s)| (subtree[**s], usize::MAX - **s));
            let Some((at, &s)) = largest else { break };
            if (subtree[s] as f64) <= IMBALANCE * share || children[s].is_empty() {
                break;
            }
            frontier.swap_remove(at);
            frontier.extend(&children[s]);
            top.push(s);
        }
        frontier.sort_by_key(|&s| (usize::MAX - subtree[s], s));
        let mut roots = vec![Vec::new(); GROUPS];
        let mut load = [0usize; GROUPS];
        for s in frontier {
            let g = (0..GROUPS).min_by_key(|&g| (load[g], g)).expect("GROUPS > 0");
            load[g] += subtree[s];
            roots[g].push(s);
        }
        let groups: Vec<Vec<usize>> = roots
            .iter()
            .map(|roots| {
                let mut members = Vec::new();
                let mut stack = roots.clone();
                while let Some(s) = stack.pop() {
                    members.push(s);
                    stack.extend(&children[s]);
                }
                members.sort_unstable();
                members
            })
            .collect();
        top.sort_unstable();
        let rows = |members: &[usize]| members.iter().map(|&s| begin[s]..end[s]).collect();
        SubtreeSplit { top_rows: rows(&top), group_rows: groups.iter().map(|g| rows(g)).collect(), top, groups }
    }

    /// The fraction of the factor's entries in the top supernodes (solved on one thread).
    pub fn top_fraction(&self, symbolic: &SymbolicSupernodalCholesky<usize>) -> f64 {
        let top: usize = self.top.iter().map(|&s| entries(symbolic, s)).sum();
        top as f64 / symbolic.len_val().max(1) as f64
    }

    /// x ← (LLᵀ)⁻¹ x, x in the factor's (permuted) numbering.
    pub fn solve<T>(&self, factor: SupernodalLltRef<'_, usize, T>, mut x: MatMut<'_, T>)
    where
        T: ComplexField + Copy + From<f32> + std::ops::AddAssign + Send + Sync,
    {
        let (n, k) = (x.nrows(), x.ncols());
        let forward: Vec<Mat<T>> = self
            .groups
            .par_iter()
            .zip(&self.group_rows)
            .map(|(members, rows)| {
                let mut own = Mat::<T>::zeros(n, k);
                copy_rows(x.rb(), own.as_mut(), rows);
                forward_solve(factor, members, own.as_mut());
                own
            })
            .collect();
        for (own, rows) in forward.iter().zip(&self.group_rows) {
            copy_rows(own.as_ref(), x.rb_mut(), rows);
            for j in 0..k {
                for i in self.top_rows.iter().cloned().flatten() {
                    x[(i, j)] += own[(i, j)];
                }
            }
        }
        forward_solve(factor, &self.top, x.rb_mut());
        backward_solve(factor, &self.top, x.rb_mut());
        let backward: Vec<Mat<T>> = self
            .groups
            .par_iter()
            .map(|members| {
                let mut own = x.rb().to_owned();
                backward_solve(factor, members, own.as_mut());
                own
            })
            .collect();
        for (own, rows) in backward.iter().zip(&self.group_rows) {
            copy_rows(own.as_ref(), x.rb_mut(), rows);
        }
    }
}

fn copy_rows<T: Copy>(from: faer::MatRef<'_, T>, mut to: MatMut<'_, T>, rows: &[Range<usize>]) {
    for j in 0..from.ncols() {
        for i in rows.iter().cloned().flatten() {
            to[(i, j)] = from[(i, j)];
        }
    }
}

/// The forward solve L y = x over the supernodes `members` (ascending), in place: each solves
/// its diagonal block and subtracts its update from the rows of its pattern.
fn forward_solve<T>(factor: SupernodalLltRef<'_, usize, T>, members: &[usize], mut x: MatMut<'_, T>)
where
    T: ComplexField + Copy + From<f32> + std::ops::AddAssign,
{
    let k = x.ncols();
    let longest = members.iter().map(|&s| factor.supernode(s).pattern().len()).max().unwrap_or(0);
    let mut scratch = Mat::<T>::zeros(longest, k);
    for &s in members {
        let node = factor.supernode(s);
        let (top, below) = node.val().split_at_row(node.val().ncols());
        let mut x_top = x.rb_mut().subrows_mut(node.start(), top.ncols());
        solve_lower_triangular_in_place(top, x_top.rb_mut(), Par::Seq);
        let mut update = scratch.as_mut().subrows_mut(0, below.nrows());
        matmul(update.rb_mut(), Accum::Replace, below, x_top.rb(), T::from(-1.0), Par::Seq);
        for j in 0..k {
            for (idx, &i) in node.pattern().iter().enumerate() {
                x[(i, j)] += update[(idx, j)];
            }
        }
    }
}

/// The backward solve Lᵀ x = y over the supernodes `members` (visited descending), in place.
fn backward_solve<T>(factor: SupernodalLltRef<'_, usize, T>, members: &[usize], mut x: MatMut<'_, T>)
where
    T: ComplexField + Copy + From<f32>,
{
    let k = x.ncols();
    let longest = members.iter().map(|&s| factor.supernode(s).pattern().len()).max().unwrap_or(0);
    let mut scratch = Mat::<T>::zeros(longest, k);
    for &s in members.iter().rev() {
        let node = factor.supernode(s);
        let (top, below) = node.val().split_at_row(node.val().ncols());
        let mut gathered = scratch.as_mut().subrows_mut(0, below.nrows());
        for j in 0..k {
            for (idx, &i) in node.pattern().iter().enumerate() {
                gathered[(idx, j)] = x[(i, j)];
            }
        }
        let mut x_top = x.rb_mut().subrows_mut(node.start(), top.ncols());
        matmul(x_top.rb_mut(), Accum::Add, below.transpose(), gathered.rb(), T::from(-1.0), Par::Seq);
        solve_upper_triangular_in_place(top.transpose(), x_top.rb_mut(), Par::Seq);
    }
}

#[cfg(test)]
mod tests {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::perm::PermRef;
    use faer::sparse::linalg::SupernodalThreshold;
    use faer::sparse::linalg::cholesky::{
        CholeskySymbolicParams, LltRef, SymbolicCholeskyRaw, SymmetricOrdering, factorize_symbolic_cholesky,
    };
    use faer::sparse::{SparseColMat, SymbolicSparseColMat};
    use faer::{Conj, Side};

    use super::super::direct::numeric_llt;
    use super::super::ordering::{nested_dissection, tests::grid};
    use super::*;

    /// The supernodal LLᵀ of the shifted 5-point Laplacian (4.1 on the diagonal, −1 beside it)
    /// on an n × n grid in nested-dissection order: (symbolic, values).
    fn factor(n: usize) -> (faer::sparse::linalg::cholesky::SymbolicCholesky<usize>, Vec<f64>) {
        let (col_ptr, row_idx, point) = grid(n);
        let order = nested_dissection(&col_ptr, &row_idx, &point);
        let mut inverse = vec![0; order.len()];
        order.iter().enumerate().for_each(|(k, &i)| inverse[i] = k);
        let values = (0..row_idx.len()).map(|e| if col_ptr.contains(&e) { 4.1 } else { -1.0 }).collect::<Vec<f64>>();
        let pattern = SymbolicSparseColMat::new_checked(n * n, n * n, col_ptr, None, row_idx);
        let lower = SparseColMat::new(pattern, values);
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
            ..Default::default()
        };
        let ordering = SymmetricOrdering::Custom(PermRef::new_checked(&order, &inverse, n * n));
        let symbolic = factorize_symbolic_cholesky(lower.symbolic(), Side::Lower, ordering, params).unwrap();
        let l = numeric_llt(&symbolic, lower.as_ref(), 0.0).unwrap();
        (symbolic, l)
    }

    fn supernodal(
        symbolic: &faer::sparse::linalg::cholesky::SymbolicCholesky<usize>,
    ) -> &SymbolicSupernodalCholesky<usize> {
        match symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => s,
            SymbolicCholeskyRaw::Simplicial(_) => panic!("forced supernodal"),
        }
    }

    #[test]
    fn the_split_covers_every_supernode_once_and_balances_the_groups() {
        let (symbolic, _) = factor(60);
        let s = supernodal(&symbolic);
        let split = SubtreeSplit::new(s);
        let mut seen: Vec<usize> = split.top.iter().chain(split.groups.iter().flatten()).copied().collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..s.n_supernodes()).collect::<Vec<_>>());
        // a group's supernodes update only their own rows and the top's
        for (members, rows) in split.groups.iter().zip(&split.group_rows) {
            let owned = |r: usize| rows.iter().chain(&split.top_rows).any(|range| range.contains(&r));
            assert!(members.iter().all(|&m| pattern(s, m).iter().all(|&r| owned(r))));
        }
        // the top of a grid's nested dissection is its first separators, a small part of the
        // factor (measured 7.7 % on this 60 × 60 grid; bound twice that), and the four groups'
        // factors differ by 10 % (bound 25 %)
        let top = split.top_fraction(s);
        assert!(top < 0.15, "top fraction {top}");
        let load: Vec<usize> = split.groups.iter().map(|g| g.iter().map(|&m| entries(s, m)).sum()).collect();
        let (least, most) = (*load.iter().min().unwrap(), *load.iter().max().unwrap());
        assert!(most as f64 <= 1.25 * least as f64, "group loads {load:?}");
    }

    #[test]
    fn the_split_solve_is_the_sequential_one_on_any_number_of_threads() {
        let (symbolic, l) = factor(60);
        let split = SubtreeSplit::new(supernodal(&symbolic));
        let n = symbolic.nrows();
        let rhs = Mat::<f64>::from_fn(n, 2, |i, j| ((i * 7 + j * 13) % 11) as f64 - 5.0);
        let mut sequential = rhs.clone();
        let mut memory = MemBuffer::new(symbolic.solve_in_place_scratch::<f64>(2, Par::Seq));
        LltRef::new(&symbolic, &l).solve_in_place_with_conj(
            Conj::No,
            sequential.as_mut(),
            Par::Seq,
            MemStack::new(&mut memory),
        );
        let solve_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (forward, inverse) = symbolic.perm().unwrap().arrays();
            let mut x = Mat::<f64>::from_fn(n, 2, |i, j| rhs[(forward[i], j)]);
            pool.install(|| split.solve(SupernodalLltRef::new(supernodal(&symbolic), &l), x.as_mut()));
            Mat::<f64>::from_fn(n, 2, |i, j| x[(inverse[i], j)])
        };
        let (one, two) = (solve_on(1), solve_on(2));
        assert_eq!(one, two, "thread-count independent to the bit");
        let difference = (&one - &sequential).norm_l2() / sequential.norm_l2();
        assert!(difference < 1e-14, "relative difference from the sequential solve {difference:e}");
    }
}
