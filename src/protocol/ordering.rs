//! Fill-reducing elimination order for the sparse Cholesky factor of the stiffness: geometric
//! nested dissection (George 1973; Lipton, Rose & Tarjan 1979). The unknowns are split at the
//! median coordinate across the longer side of their bounding box; the unknowns of one half
//! coupled to the other (the thinner of the two boundary layers) are a vertex separator,
//! eliminated last; each remaining half is ordered the same way down to small leaves. On a
//! two-dimensional body the factor then holds O(n log n) entries, where a minimum-degree
//! order of the SPH stiffness — whose stencil reaches several particle spacings — fills far
//! more (measured in `docs/method.md`).

/// Unknowns below which a part is not dissected further (eliminated in its given order).
const LEAF: usize = 64;

/// The elimination order (the k-th unknown eliminated is `order[k]`) of the symmetric matrix
/// whose lower triangle has the column pointers `col_ptr` and row indices `row_idx`, each
/// unknown at the point `point[k]`.
pub fn nested_dissection(col_ptr: &[usize], row_idx: &[usize], point: &[[f64; 2]]) -> Vec<usize> {
    let n = point.len();
    let adjacency = Adjacency::symmetric(n, col_ptr, row_idx);
    let mut part = vec![0u32; n];
    let mut order = Vec::with_capacity(n);
    let mut next_part = 1;
    dissect((0..n).collect(), &adjacency, point, &mut part, &mut next_part, &mut order);
    order
}

/// Both triangles' off-diagonal pattern, row by row.
struct Adjacency {
    start: Vec<usize>,
    neighbour: Vec<u32>,
}

impl Adjacency {
    fn symmetric(n: usize, col_ptr: &[usize], row_idx: &[usize]) -> Adjacency {
        let mut degree = vec![0usize; n + 1];
        let edges = || (0..n).flat_map(|j| row_idx[col_ptr[j]..col_ptr[j + 1]].iter().map(move |&i| (i, j)));
        for (i, j) in edges().filter(|(i, j)| i != j) {
            degree[i + 1] += 1;
            degree[j + 1] += 1;
        }
        for k in 0..n {
            degree[k + 1] += degree[k];
        }
        let start = degree.clone();
        let mut fill = degree;
        let mut neighbour = vec![0u32; start[n]];
        for (i, j) in edges().filter(|(i, j)| i != j) {
            neighbour[fill[i]] = j as u32;
            fill[i] += 1;
            neighbour[fill[j]] = i as u32;
            fill[j] += 1;
        }
        Adjacency { start, neighbour }
    }

    fn of(&self, k: usize) -> impl Iterator<Item = usize> + '_ {
        self.neighbour[self.start[k]..self.start[k + 1]].iter().map(|&m| m as usize)
    }
}

/// Appends the order of the unknowns `set` to `order`: its two halves', then their separator.
/// `part[k]` labels the part an unknown was last put in (a fresh label from `next_part`).
fn dissect(
    mut set: Vec<usize>,
    adjacency: &Adjacency,
    point: &[[f64; 2]],
    part: &mut [u32],
    next_part: &mut u32,
    order: &mut Vec<usize>,
) {
    if set.len() <= LEAF {
        order.extend(set);
        return;
    }
    let (lo, hi) = set.iter().fold(([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]), |(lo, hi), &k| {
        ([lo[0].min(point[k][0]), lo[1].min(point[k][1])], [hi[0].max(point[k][0]), hi[1].max(point[k][1])])
    });
    let axis = if hi[0] - lo[0] >= hi[1] - lo[1] { 0 } else { 1 };
    let middle = set.len() / 2;
    set.select_nth_unstable_by(middle, |&a, &b| point[a][axis].total_cmp(&point[b][axis]).then(a.cmp(&b)));
    let second = set.split_off(middle);
    let mut label = |members: &[usize], part: &mut [u32]| {
        let id = *next_part;
        *next_part += 1;
        members.iter().for_each(|&k| part[k] = id);
        id
    };
    let first_id = label(&set, part);
    let second_id = label(&second, part);
    let coupled_to =
        |members: &[usize], other: u32| members.iter().map(|&k| adjacency.of(k).any(|m| part[m] == other)).collect();
    let first_boundary: Vec<bool> = coupled_to(&set, second_id);
    let second_boundary: Vec<bool> = coupled_to(&second, first_id);
    let split = |members: Vec<usize>, boundary: Vec<bool>| -> (Vec<usize>, Vec<usize>) {
        let (inner, separator): (Vec<_>, Vec<_>) = members.into_iter().zip(boundary).partition(|(_, b)| !b);
        (inner.into_iter().map(|(k, _)| k).collect(), separator.into_iter().map(|(k, _)| k).collect())
    };
    let (first, second, separator) =
        if first_boundary.iter().filter(|&&b| b).count() <= second_boundary.iter().filter(|&&b| b).count() {
            let (inner, separator) = split(set, first_boundary);
            (inner, second, separator)
        } else {
            let (inner, separator) = split(second, second_boundary);
            (set, inner, separator)
        };
    if first.is_empty() || second.is_empty() {
        // no split that separates (a dense part): eliminate it as it is
        order.extend(first.into_iter().chain(second).chain(separator));
        return;
    }
    dissect(first, adjacency, point, part, next_part, order);
    dissect(second, adjacency, point, part, next_part, order);
    order.extend(separator);
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;

    /// The lower pattern of the 5-point Laplacian on an n × n grid, with the grid's points.
    pub(in crate::protocol) fn grid(n: usize) -> (Vec<usize>, Vec<usize>, Vec<[f64; 2]>) {
        let (mut col_ptr, mut row_idx) = (vec![0], Vec::new());
        for j in 0..n * n {
            row_idx.push(j);
            if j % n + 1 < n {
                row_idx.push(j + 1);
            }
            if j + n < n * n {
                row_idx.push(j + n);
            }
            col_ptr.push(row_idx.len());
        }
        let point = (0..n * n).map(|k| [(k % n) as f64, (k / n) as f64]).collect();
        (col_ptr, row_idx, point)
    }

    #[test]
    fn the_order_is_a_permutation_with_the_top_separator_last() {
        let n = 40;
        let (col_ptr, row_idx, point) = grid(n);
        let order = nested_dissection(&col_ptr, &row_idx, &point);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..n * n).collect::<Vec<_>>());
        // the first cut is across x at the median (a square: x first): one grid line of n
        // points, all at x = 19 or x = 20, eliminated last
        let last = &order[n * n - n..];
        let x = point[last[0]][0];
        assert!(x == 19.0 || x == 20.0, "top separator at x = {x}");
        assert!(last.iter().all(|&k| point[k][0] == x));
    }
}
