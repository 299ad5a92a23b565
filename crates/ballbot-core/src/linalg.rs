//! Small dense linear algebra on fixed-size arrays, without allocation.

use crate::real::Real;

/// Solves `A x = b` for a symmetric positive definite `A` by an in-place
/// Cholesky factorisation `A = L L^T`, reading only the lower triangle.
///
/// Branch-free: a matrix that is not positive definite (or contains NaN)
/// yields a non-finite `x` instead of an error, so callers on the hot path
/// check the result once.
// Index loops mirror the textbook recurrences; iterator forms obscure them.
#[allow(clippy::needless_range_loop)]
#[inline]
pub fn cholesky_solve<T: Real, const N: usize>(a: &[[T; N]; N], b: &[T; N]) -> [T; N] {
    let mut l = *a;
    for j in 0..N {
        let mut d = l[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        let d = d.sqrt();
        l[j][j] = d;
        let inv = T::one() / d;
        for i in (j + 1)..N {
            let mut s = l[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s * inv;
        }
    }
    let mut x = *b;
    for i in 0..N {
        let mut s = x[i];
        for k in 0..i {
            s -= l[i][k] * x[k];
        }
        x[i] = s / l[i][i];
    }
    for i in (0..N).rev() {
        let mut s = x[i];
        for k in (i + 1)..N {
            s -= l[k][i] * x[k];
        }
        x[i] = s / l[i][i];
    }
    x
}

/// `A x` for an `R x C` matrix stored row by row.
#[inline]
pub fn mat_vec<T: Real, const R: usize, const C: usize>(a: &[[T; C]; R], x: &[T; C]) -> [T; R] {
    let mut y = [T::zero(); R];
    for (yi, row) in y.iter_mut().zip(a) {
        let mut s = T::zero();
        for (aij, xj) in row.iter().zip(x) {
            s += *aij * *xj;
        }
        *yi = s;
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_spd_system() {
        let a = [[4.0, 2.0, 0.4], [2.0, 5.0, 1.0], [0.4, 1.0, 3.0]];
        let x_true = [1.0, -2.0, 0.5];
        let b = mat_vec(&a, &x_true);
        let x = cholesky_solve(&a, &b);
        for (xi, ti) in x.iter().zip(&x_true) {
            assert!((xi - ti).abs() < 1e-14, "{x:?}");
        }
    }

    #[test]
    fn cholesky_of_indefinite_matrix_is_not_finite() {
        let a = [[1.0, 2.0], [2.0, 1.0]];
        let x = cholesky_solve(&a, &[1.0, 1.0]);
        assert!(x.iter().any(|v: &f64| !v.is_finite()));
    }
}
