//! 2×2 matrix helpers (row-major `m[a][b]`) shared by the gradient and force terms.

/// A 2×2 matrix, `m[a][b]` row a, column b.
pub type Mat2 = [[f64; 2]; 2];

/// The 2×2 identity.
pub const IDENTITY: Mat2 = [[1.0, 0.0], [0.0, 1.0]];

/// The 2×2 zero matrix.
pub const ZERO: Mat2 = [[0.0; 2]; 2];

/// M a for a 2×2 matrix and a vector.
#[inline]
pub fn apply(m: &Mat2, a: [f64; 2]) -> [f64; 2] {
    [m[0][0] * a[0] + m[0][1] * a[1], m[1][0] * a[0] + m[1][1] * a[1]]
}

/// A Bᵀ for 2×2 matrices.
#[inline]
pub fn times_transpose(a: Mat2, b: Mat2) -> Mat2 {
    let mut c = ZERO;
    for (r, row) in c.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = a[r][0] * b[k][0] + a[r][1] * b[k][1];
        }
    }
    c
}

/// Largest singular value of a 2×2 matrix.
pub fn spectral_norm(m: Mat2) -> f64 {
    let frob2 = m[0][0].powi(2) + m[0][1].powi(2) + m[1][0].powi(2) + m[1][1].powi(2);
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    (0.5 * (frob2 + (frob2 * frob2 - 4.0 * det * det).max(0.0).sqrt())).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_and_norm_of_small_matrices() {
        let a = [[1.0, 2.0], [3.0, 4.0]];
        assert_eq!(apply(&a, [1.0, -1.0]), [-1.0, -1.0]);
        assert_eq!(times_transpose(a, IDENTITY), a);
        assert_eq!(times_transpose(IDENTITY, a), [[1.0, 3.0], [2.0, 4.0]]);
        assert!((spectral_norm([[3.0, 0.0], [0.0, -2.0]]) - 3.0).abs() < 1e-12);
    }
}
