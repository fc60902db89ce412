//! The particles a pass computes: every particle, or a list of them (the neighbourhood of a
//! change near a failure, [`crate::sph::Simulation::change_topology_near`]), so that a few
//! rows of a large model cost a few rows.

use rayon::prelude::*;

/// The particles with their flag set, ascending.
pub fn listed(flags: &[bool]) -> Vec<usize> {
    (0..flags.len()).filter(|&i| flags[i]).collect()
}

/// The particles of `rows` in their order, or 0..n where it is None.
pub fn particles(n: usize, rows: Option<&[usize]>) -> Box<dyn Iterator<Item = usize> + '_> {
    match rows {
        Some(rows) => Box::new(rows.iter().copied()),
        None => Box::new(0..n),
    }
}

/// f(i) for each particle i of `rows` in their order (of 0..n where it is None), in parallel.
pub fn map<T: Send>(n: usize, rows: Option<&[usize]>, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
    match rows {
        Some(rows) => rows.par_iter().map(|&i| f(i)).collect(),
        None => (0..n).into_par_iter().map(f).collect(),
    }
}

/// [`map`] with a scratch state per worker, made by `init`.
pub fn map_init<S, T: Send>(
    n: usize,
    rows: Option<&[usize]>,
    init: impl Fn() -> S + Sync + Send,
    f: impl Fn(&mut S, usize) -> T + Sync + Send,
) -> Vec<T> {
    match rows {
        Some(rows) => rows.par_iter().map_init(init, |s, &i| f(s, i)).collect(),
        None => (0..n).into_par_iter().map_init(init, f).collect(),
    }
}

/// One value per particle: `values` (one per particle of `rows`, as [`map`] gives them) where
/// computed, `other` elsewhere.
pub fn spread<T: Clone>(n: usize, rows: Option<&[usize]>, values: Vec<T>, other: T) -> Vec<T> {
    let Some(rows) = rows else { return values };
    let mut all = vec![other; n];
    for (&i, v) in rows.iter().zip(values) {
        all[i] = v;
    }
    all
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pass_over_listed_rows_is_the_whole_pass_there() {
        let flags: Vec<bool> = (0..10).map(|i| i % 3 == 1).collect();
        let rows = listed(&flags);
        assert_eq!(rows, vec![1, 4, 7]);
        let square = |i: usize| i * i;
        let whole = map(10, None, square);
        let few = map(10, Some(&rows), square);
        assert_eq!(map_init(10, Some(&rows), || 1, |one, i| square(i) * *one), few);
        assert_eq!(few, vec![1, 16, 49]);
        assert_eq!(particles(10, Some(&rows)).collect::<Vec<_>>(), rows);
        assert_eq!(particles(3, None).collect::<Vec<_>>(), vec![0, 1, 2]);
        let spread_few = spread(10, Some(&rows), few, 0);
        assert_eq!(spread_few, (0..10).map(|i| if flags[i] { whole[i] } else { 0 }).collect::<Vec<_>>());
        assert_eq!(spread(10, None, whole.clone(), 0), whole);
    }
}
