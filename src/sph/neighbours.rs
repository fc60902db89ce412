//! Fixed-radius neighbour search: cell-linked lists, a brute-force reference,
//! a probe grid for off-particle queries, and a Verlet-skin rebuild policy.
//!
//! Two points are neighbours when `dx² + dy² < radius²`, evaluated in `f64`
//! with `dx = x_i − x_j`; every search here uses that same test, so their
//! results agree bit for bit, also for points at exactly `radius`. Points with
//! a non-finite coordinate are never anyone's neighbour and have none.

use rayon::prelude::*;

/// Neighbour lists in CSR form: for each query particle i < n_query, every point j != i (of all points) with |x_i - x_j| < radius, sorted ascending by j.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct NeighbourList {
    /// `offsets[i]..offsets[i + 1]` is the range of `indices` holding the neighbours of i; length n_query + 1.
    pub offsets: Vec<usize>,
    /// Neighbour indices of all queries, concatenated in query order.
    pub indices: Vec<u32>,
}

impl NeighbourList {
    /// Neighbours of query particle `i`, ascending. Panics if `i >= self.len()`.
    pub fn of(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Number of query particles (n_query).
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// True when there are no query particles.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Total number of stored (i, j) entries; each pair among queries counts twice.
    pub fn pair_count(&self) -> usize {
        self.indices.len()
    }

    /// The lists turned round: for each of `n` particles s, the queries i whose list holds a
    /// point j with `particle(j) = Some(s)` (a point standing for a particle, such as a
    /// ghost for its source), ascending, once per such point.
    pub fn seen_by(&self, n: usize, particle: impl Fn(usize) -> Option<usize>) -> NeighbourList {
        let mut offsets = vec![0usize; n + 1];
        let owner = |j: &u32| particle(*j as usize).filter(|&s| s < n);
        for s in self.indices.iter().filter_map(owner) {
            offsets[s + 1] += 1;
        }
        for s in 0..n {
            offsets[s + 1] += offsets[s];
        }
        let mut next = offsets.clone();
        let mut indices = vec![0u32; offsets[n]];
        for i in 0..self.len() {
            for s in self.of(i).iter().filter_map(owner) {
                indices[next[s]] = i as u32;
                next[s] += 1;
            }
        }
        NeighbourList { offsets, indices }
    }
}

/// The neighbour test shared by every search in this module.
#[inline(always)]
fn within(a: [f64; 2], b: [f64; 2], radius_sq: f64) -> bool {
    let dx = a[0] - b[0];
    let dy = a[1] - b[1];
    dx * dx + dy * dy < radius_sq
}

/// Checks the common preconditions; panics with a clear message on misuse.
fn check_inputs(points: &[[f64; 2]], n_query: usize) {
    assert!(n_query <= points.len(), "n_query ({n_query}) exceeds the number of points ({})", points.len());
    assert!(u32::try_from(points.len()).is_ok(), "more than u32::MAX points ({})", points.len());
}

/// Queries handled by one rayon task.
const QUERIES_PER_TASK: usize = 512;

/// Uniform grid of square cells (side ≥ radius) holding the finite points, sorted by cell (row-major) then index.
#[derive(Debug, Clone)]
struct CellGrid {
    origin: [f64; 2],
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// Points of cell c are `sorted[cell_start[c]..cell_start[c + 1]]`.
    cell_start: Vec<usize>,
    sorted_index: Vec<u32>,
    sorted_point: Vec<[f64; 2]>,
    radius_sq: f64,
}

impl CellGrid {
    /// Builds the grid; `radius` must be finite and > 0.
    ///
    /// The cell side starts at `radius · (1 + 1e-9)` (the margin absorbs rounding in
    /// the cell index) and grows when the bounding box would need more than
    /// max(2n, 64) cells, so memory stays O(n) for widely spread points.
    fn new(points: &[[f64; 2]], radius: f64) -> Self {
        let finite = |p: &[f64; 2]| p[0].is_finite() && p[1].is_finite();
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in points.iter().filter(|p| finite(p)) {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
        if lo[0] > hi[0] {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let extent = [hi[0] - lo[0], hi[1] - lo[1]];
        let max_cells = (2 * points.len()).max(64) as f64;
        let cells_for = |cell: f64| {
            let nx = (extent[0] / cell).floor() + 1.0;
            let ny = (extent[1] / cell).floor() + 1.0;
            (nx, ny)
        };
        let mut cell = radius * (1.0 + 1e-9);
        let (mut nx, mut ny) = cells_for(cell);
        while nx * ny > max_cells && cell.is_finite() {
            cell *= ((nx * ny) / max_cells).sqrt().max(1.01);
            (nx, ny) = cells_for(cell);
        }
        // A bounding box too large for f64 (extent = inf) collapses to one cell.
        let (nx, ny, inv_cell) =
            if nx * ny <= max_cells { (nx as usize, ny as usize, 1.0 / cell) } else { (1, 1, 0.0) };
        let mut grid = CellGrid {
            origin: lo,
            inv_cell,
            nx,
            ny,
            cell_start: vec![0; nx * ny + 1],
            sorted_index: Vec::new(),
            sorted_point: Vec::new(),
            radius_sq: radius * radius,
        };
        let cell_of: Vec<usize> =
            points.iter().map(|p| if finite(p) { grid.cell_index(*p) } else { usize::MAX }).collect();
        for &c in cell_of.iter().filter(|&&c| c != usize::MAX) {
            grid.cell_start[c + 1] += 1;
        }
        for c in 0..nx * ny {
            grid.cell_start[c + 1] += grid.cell_start[c];
        }
        let n_finite = grid.cell_start[nx * ny];
        let mut fill = grid.cell_start.clone();
        grid.sorted_index = vec![0; n_finite];
        grid.sorted_point = vec![[0.0; 2]; n_finite];
        for (j, &c) in cell_of.iter().enumerate() {
            if c != usize::MAX {
                grid.sorted_index[fill[c]] = j as u32;
                grid.sorted_point[fill[c]] = points[j];
                fill[c] += 1;
            }
        }
        grid
    }

    /// Cell coordinate along one axis, clamped into the grid (valid for any finite or infinite input).
    #[inline(always)]
    fn axis_cell(&self, x: f64, axis: usize, n: usize) -> usize {
        let t = ((x - self.origin[axis]) * self.inv_cell).floor();
        if t <= 0.0 { 0 } else { (t as usize).min(n - 1) }
    }

    #[inline(always)]
    fn cell_index(&self, p: [f64; 2]) -> usize {
        self.axis_cell(p[1], 1, self.ny) * self.nx + self.axis_cell(p[0], 0, self.nx)
    }

    /// Calls `visit(j)` for every finite grid point j with `within(p, x_j)`, in cell order.
    #[inline]
    fn for_each_near(&self, p: [f64; 2], mut visit: impl FnMut(u32)) {
        if !(p[0].is_finite() && p[1].is_finite()) {
            return;
        }
        let cx = self.axis_cell(p[0], 0, self.nx);
        let cy = self.axis_cell(p[1], 1, self.ny);
        let x0 = cx.saturating_sub(1);
        let x1 = (cx + 1).min(self.nx - 1);
        for row in cy.saturating_sub(1)..=(cy + 1).min(self.ny - 1) {
            let first = self.cell_start[row * self.nx + x0];
            let last = self.cell_start[row * self.nx + x1 + 1];
            for k in first..last {
                if within(p, self.sorted_point[k], self.radius_sq) {
                    visit(self.sorted_index[k]);
                }
            }
        }
    }
}

/// True when `radius` admits any neighbour and a grid can be built for it.
fn grid_radius(radius: f64) -> bool {
    radius > 0.0 && radius.is_finite()
}

/// Cell-linked-list search (cells of size >= radius), parallel over queries with rayon, deterministic output.
///
/// Result is identical to [`brute_force`] and independent of the thread count.
/// `radius <= 0` or NaN gives empty lists; `radius = +inf` falls back to [`brute_force`].
///
/// # Panics
/// If `n_query > points.len()` or there are more than `u32::MAX` points.
pub fn cell_list(points: &[[f64; 2]], n_query: usize, radius: f64) -> NeighbourList {
    check_inputs(points, n_query);
    if radius == f64::INFINITY {
        return brute_force(points, n_query, radius);
    }
    if !grid_radius(radius) {
        return NeighbourList { offsets: vec![0; n_query + 1], indices: Vec::new() };
    }
    let grid = CellGrid::new(points, radius);
    let n_tasks = n_query.div_ceil(QUERIES_PER_TASK);
    let chunks: Vec<(Vec<usize>, Vec<u32>)> = (0..n_tasks)
        .into_par_iter()
        .map(|task| {
            let start = task * QUERIES_PER_TASK;
            let end = (start + QUERIES_PER_TASK).min(n_query);
            let mut counts = Vec::with_capacity(end - start);
            let mut indices = Vec::new();
            for (i, &p) in points.iter().enumerate().take(end).skip(start) {
                let begin = indices.len();
                grid.for_each_near(p, |j| {
                    if j as usize != i {
                        indices.push(j);
                    }
                });
                indices[begin..].sort_unstable();
                counts.push(indices.len() - begin);
            }
            (counts, indices)
        })
        .collect();
    let total: usize = chunks.iter().map(|(_, idx)| idx.len()).sum();
    let mut offsets = Vec::with_capacity(n_query + 1);
    let mut indices = Vec::with_capacity(total);
    offsets.push(0);
    for (counts, chunk_indices) in chunks {
        for c in counts {
            offsets.push(offsets[offsets.len() - 1] + c);
        }
        indices.extend_from_slice(&chunk_indices);
    }
    NeighbourList { offsets, indices }
}

/// O(N²) reference search, for tests.
///
/// # Panics
/// If `n_query > points.len()` or there are more than `u32::MAX` points.
pub fn brute_force(points: &[[f64; 2]], n_query: usize, radius: f64) -> NeighbourList {
    check_inputs(points, n_query);
    let radius_sq = radius * radius;
    let mut offsets = Vec::with_capacity(n_query + 1);
    let mut indices = Vec::new();
    offsets.push(0);
    if radius > 0.0 {
        for (i, &p) in points.iter().enumerate().take(n_query) {
            for (j, &q) in points.iter().enumerate() {
                if j != i && within(p, q, radius_sq) {
                    indices.push(j as u32);
                }
            }
            offsets.push(indices.len());
        }
    } else {
        offsets.resize(n_query + 1, 0);
    }
    NeighbourList { offsets, indices }
}

/// Cell grid over a fixed point set for off-particle queries (probes, interpolation stencils).
#[derive(Debug, Clone)]
pub struct ProbeGrid {
    grid: Option<CellGrid>,
}

impl ProbeGrid {
    /// Builds the grid for queries of radius `radius` (finite, > 0; otherwise every query is empty).
    ///
    /// # Panics
    /// If there are more than `u32::MAX` points.
    pub fn new(points: &[[f64; 2]], radius: f64) -> Self {
        check_inputs(points, 0);
        let grid = grid_radius(radius).then(|| CellGrid::new(points, radius));
        ProbeGrid { grid }
    }

    /// Indices of all points with |x_j − probe| < radius, ascending.
    pub fn near(&self, probe: [f64; 2]) -> Vec<u32> {
        let mut found = Vec::new();
        if let Some(grid) = &self.grid {
            grid.for_each_near(probe, |j| found.push(j));
            found.sort_unstable();
        }
        found
    }
}

/// Indices of all points with |x_j − probe| < radius, ascending; O(N), for one-off queries.
pub fn points_within(points: &[[f64; 2]], probe: [f64; 2], radius: f64) -> Vec<u32> {
    if radius.is_nan() || radius <= 0.0 {
        return Vec::new();
    }
    let radius_sq = radius * radius;
    (0..points.len()).filter(|&j| within(probe, points[j], radius_sq)).map(|j| j as u32).collect()
}

/// Verlet-skin bookkeeping: tracks displacement since the last build and says when a rebuild is needed (max displacement > skin/2).
///
/// Build the lists with radius `support · h + skin`; while no particle has moved
/// more than `skin / 2` since, no pair can have come closer than the kernel
/// support without being listed. Callers must still reject pairs with r ≥ support·h
/// (the kernels return zero there).
#[derive(Debug, Clone)]
pub struct RebuildPolicy {
    skin: f64,
    reference: Option<Vec<[f64; 2]>>,
}

impl RebuildPolicy {
    /// A policy with the given skin width (m); nothing is built yet, so the first check asks for a build.
    ///
    /// # Panics
    /// If `skin` is negative or not finite.
    pub fn new(skin: f64) -> Self {
        assert!(skin >= 0.0 && skin.is_finite(), "skin must be finite and >= 0, got {skin}");
        RebuildPolicy { skin, reference: None }
    }

    /// The skin width (m).
    pub fn skin(&self) -> f64 {
        self.skin
    }

    /// True when never built, the point count changed, or some point moved more than skin/2 (or became non-finite) since [`Self::mark_built`].
    pub fn needs_rebuild(&self, points: &[[f64; 2]]) -> bool {
        let Some(reference) = &self.reference else {
            return true;
        };
        if reference.len() != points.len() {
            return true;
        }
        let limit_sq = 0.25 * self.skin * self.skin;
        points.par_iter().zip(reference.par_iter()).any(|(p, q)| {
            let dx = p[0] - q[0];
            let dy = p[1] - q[1];
            let moved_sq = dx * dx + dy * dy;
            moved_sq.is_nan() || moved_sq > limit_sq
        })
    }

    /// Largest displacement since the last build, or `None` if never built or the point count changed.
    pub fn max_displacement(&self, points: &[[f64; 2]]) -> Option<f64> {
        let reference = self.reference.as_ref().filter(|r| r.len() == points.len())?;
        let max_sq = points
            .par_iter()
            .zip(reference.par_iter())
            .map(|(p, q)| {
                let dx = p[0] - q[0];
                let dy = p[1] - q[1];
                dx * dx + dy * dy
            })
            .reduce(|| 0.0, f64::max);
        Some(max_sq.sqrt())
    }

    /// Records `points` as the positions at which the lists were just built.
    pub fn mark_built(&mut self, points: &[[f64; 2]]) {
        match &mut self.reference {
            Some(reference) => {
                reference.clear();
                reference.extend_from_slice(points);
            }
            None => self.reference = Some(points.to_vec()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::test_support::Rng as SplitMix64;

    fn uniform_points(rng: &mut SplitMix64, n: usize, lo: f64, hi: f64) -> Vec<[f64; 2]> {
        (0..n).map(|_| [lo + (hi - lo) * rng.uniform(), lo + (hi - lo) * rng.uniform()]).collect()
    }

    fn assert_same(points: &[[f64; 2]], n_query: usize, radius: f64) -> NeighbourList {
        let fast = cell_list(points, n_query, radius);
        let slow = brute_force(points, n_query, radius);
        assert_eq!(fast, slow, "cell_list != brute_force (n={}, n_query={n_query}, r={radius})", points.len());
        assert_eq!(fast.len(), n_query);
        assert_eq!(fast.offsets.len(), n_query + 1);
        fast
    }

    #[test]
    fn seen_by_is_the_transpose_through_the_points_particles() {
        // 300 particles and 100 further points, each standing for particle 3k or for none
        let mut rng = SplitMix64(7);
        let points = uniform_points(&mut rng, 400, 0.0, 1.0);
        let n = 300;
        let list = cell_list(&points, n, 0.12);
        let particle = |j: usize| if j < n { Some(j) } else { j.is_multiple_of(2).then_some(3 * (j - n)) };
        let seen_by = list.seen_by(n, particle);
        for s in 0..n {
            let expected: Vec<u32> = (0..n)
                .flat_map(|i| list.of(i).iter().filter(|&&j| particle(j as usize) == Some(s)).map(move |_| i as u32))
                .collect();
            assert_eq!(seen_by.of(s), expected.as_slice(), "particle {s}");
        }
    }

    #[test]
    fn matches_brute_force_on_uniform_random_points() {
        let mut rng = SplitMix64(1);
        for (n, radius) in [(2000, 0.03), (2000, 0.1), (500, 0.5), (300, 2.0), (1000, 1e-3)] {
            let points = uniform_points(&mut rng, n, -1.0, 1.0);
            let list = assert_same(&points, n, radius);
            if radius == 0.1 {
                // ≈ π r² n / area neighbours per point, a sanity check on the density.
                let mean = list.pair_count() as f64 / n as f64;
                assert!((mean - 15.7).abs() < 3.0, "mean neighbour count {mean}");
            }
        }
    }

    #[test]
    fn matches_brute_force_on_clustered_points() {
        let mut rng = SplitMix64(2);
        let mut points = Vec::new();
        for (centre, sigma, count) in [([0.0, 0.0], 0.002, 800), ([0.3, -0.2], 0.05, 600), ([-0.5, 0.4], 1e-6, 300)] {
            for _ in 0..count {
                points.push([centre[0] + sigma * rng.normal(), centre[1] + sigma * rng.normal()]);
            }
        }
        points.extend(uniform_points(&mut rng, 300, -1.0, 1.0));
        for radius in [0.01, 0.05, 0.3] {
            assert_same(&points, points.len(), radius);
            assert_same(&points, 1234, radius);
        }
    }

    #[test]
    fn lattice_at_exactly_the_radius_is_excluded() {
        // Spacing 0.25 is exact in binary, so lattice neighbours sit at distance exactly `radius`.
        let spacing = 0.25;
        let points: Vec<[f64; 2]> = (0..400).map(|k| [(k % 20) as f64 * spacing, (k / 20) as f64 * spacing]).collect();
        let at_radius = assert_same(&points, points.len(), spacing);
        assert_eq!(at_radius.pair_count(), 0);
        let just_above = assert_same(&points, points.len(), spacing * (1.0 + 1e-12));
        assert_eq!(just_above.of(21), &[1, 20, 22, 41]);
        // Diagonal neighbours at √2·spacing, a distance that rounds either way.
        assert_same(&points, points.len(), spacing * std::f64::consts::SQRT_2);
        // Spacing 0.1 is inexact: distances land just below or above; both searches must agree.
        let inexact: Vec<[f64; 2]> =
            (0..400).map(|k| [(k % 20) as f64 * 0.1 + 3.7, (k / 20) as f64 * 0.1 - 1.3]).collect();
        for radius in [0.1, 0.2, 0.1 * std::f64::consts::SQRT_2, 0.3] {
            assert_same(&inexact, inexact.len(), radius);
        }
    }

    #[test]
    fn degenerate_inputs() {
        assert_same(&[], 0, 1.0);
        let one = assert_same(&[[0.5, 0.5]], 1, 1.0);
        assert_eq!(one.of(0), &[] as &[u32]);
        let same = vec![[1.0, -2.0]; 50];
        let all = assert_same(&same, 50, 0.1);
        assert_eq!(all.pair_count(), 50 * 49);
        assert_eq!(all.of(7).len(), 49);
        assert!(!all.of(7).contains(&7));
        // n_query < n: ghosts are found but do not query.
        let mut rng = SplitMix64(3);
        let points = uniform_points(&mut rng, 400, 0.0, 1.0);
        let list = assert_same(&points, 100, 0.1);
        assert!(list.indices.iter().any(|&j| j >= 100));
        assert_same(&points, 0, 0.1);
        // No radius, NaN radius, infinite radius.
        assert_eq!(assert_same(&points, 400, 0.0).pair_count(), 0);
        assert_eq!(assert_same(&points, 400, -1.0).pair_count(), 0);
        assert_eq!(cell_list(&points, 400, f64::NAN).pair_count(), 0);
        assert_eq!(assert_same(&points, 400, f64::INFINITY).pair_count(), 400 * 399);
        // A non-finite point neither has nor is a neighbour.
        let mut with_nan = points.clone();
        with_nan[5] = [f64::NAN, 0.5];
        with_nan[6] = [f64::INFINITY, 0.5];
        let list = assert_same(&with_nan, 400, 0.2);
        assert!(list.of(5).is_empty() && list.of(6).is_empty());
        assert!(!list.indices.iter().any(|&j| j == 5 || j == 6));
    }

    #[test]
    fn widely_spread_points_and_large_offsets() {
        let mut rng = SplitMix64(4);
        // Two clusters 1e9 apart with a tiny radius: the grid must coarsen, not allocate 1e22 cells.
        let mut points = uniform_points(&mut rng, 300, 0.0, 1.0);
        points.extend(uniform_points(&mut rng, 300, 1e9, 1e9 + 1.0));
        assert_same(&points, points.len(), 0.05);
        // A bounding box whose extent overflows f64.
        let extreme = vec![[-1.5e308, 0.0], [1.5e308, 0.0], [1.5e308, 1e-3], [0.0, 0.0]];
        assert_eq!(assert_same(&extreme, 4, 0.01).pair_count(), 2);
        // Coordinates far from the origin.
        let offset: Vec<[f64; 2]> =
            uniform_points(&mut rng, 1000, 0.0, 1.0).iter().map(|p| [p[0] + 1e6, p[1] - 3e7]).collect();
        assert_same(&offset, offset.len(), 0.05);
    }

    #[test]
    fn identical_with_one_and_two_threads() {
        let mut rng = SplitMix64(5);
        let points = uniform_points(&mut rng, 5000, 0.0, 1.0);
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
            pool.install(|| cell_list(&points, 4000, 0.03))
        };
        let single = run(1);
        let double = run(2);
        assert_eq!(single, double);
        assert_eq!(single, brute_force(&points, 4000, 0.03));
    }

    #[test]
    fn probe_grid_matches_linear_scan() {
        let mut rng = SplitMix64(6);
        let points = uniform_points(&mut rng, 2000, 0.0, 1.0);
        let radius = 0.04;
        let grid = ProbeGrid::new(&points, radius);
        for _ in 0..500 {
            // Probes also outside the point cloud's bounding box.
            let probe = [rng.uniform() * 1.4 - 0.2, rng.uniform() * 1.4 - 0.2];
            assert_eq!(grid.near(probe), points_within(&points, probe, radius));
        }
        assert!(grid.near([50.0, -50.0]).is_empty());
        assert!(grid.near([f64::NAN, 0.5]).is_empty());
        assert!(ProbeGrid::new(&points, 0.0).near([0.5, 0.5]).is_empty());
        assert!(ProbeGrid::new(&[], 0.1).near([0.5, 0.5]).is_empty());
    }

    #[test]
    fn rebuild_policy_tracks_displacement() {
        let mut points = vec![[0.0, 0.0], [1.0, 1.0], [2.0, 0.5]];
        let mut policy = RebuildPolicy::new(0.1);
        assert!(policy.needs_rebuild(&points));
        assert_eq!(policy.max_displacement(&points), None);
        policy.mark_built(&points);
        assert!(!policy.needs_rebuild(&points));
        points[1] = [1.0294, 1.0392]; // moved 0.049 < skin/2: not yet
        assert!(!policy.needs_rebuild(&points));
        let moved = policy.max_displacement(&points).expect("built");
        assert!((moved - 0.049).abs() < 1e-12);
        points[2][0] += 0.0501;
        assert!(policy.needs_rebuild(&points));
        policy.mark_built(&points);
        assert!(!policy.needs_rebuild(&points));
        points[0] = [f64::NAN, 0.0];
        assert!(policy.needs_rebuild(&points));
        points.push([3.0, 3.0]);
        assert!(policy.needs_rebuild(&points));
        assert_eq!(policy.max_displacement(&points), None);
    }

    #[test]
    fn skin_lists_cover_the_support_until_rebuild() {
        let mut rng = SplitMix64(7);
        let mut points = uniform_points(&mut rng, 1500, 0.0, 1.0);
        let (support, skin) = (0.05, 0.01);
        let mut policy = RebuildPolicy::new(skin);
        let mut list = cell_list(&points, points.len(), support + skin);
        policy.mark_built(&points);
        let mut rebuilds = 0;
        for _ in 0..40 {
            for p in points.iter_mut() {
                p[0] += 0.001 * rng.normal();
                p[1] += 0.001 * rng.normal();
            }
            if policy.needs_rebuild(&points) {
                list = cell_list(&points, points.len(), support + skin);
                policy.mark_built(&points);
                rebuilds += 1;
            }
            let exact = brute_force(&points, points.len(), support);
            for i in 0..points.len() {
                for j in exact.of(i) {
                    assert!(list.of(i).binary_search(j).is_ok(), "pair ({i},{j}) missing from skin list");
                }
            }
        }
        assert!(rebuilds > 0 && rebuilds < 40, "rebuilds: {rebuilds}");
    }
}
