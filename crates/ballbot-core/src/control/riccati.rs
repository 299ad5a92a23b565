//! Algebraic Riccati equations by the structure-preserving doubling
//! algorithm (SDA).
//!
//! Both the continuous equation (CARE)
//! `A^T X + X A - (X B + N) R^-1 (B^T X + N^T) + Q = 0` and the discrete one
//! (DARE) `X = A^T X A - (A^T X B + N)(R + B^T X B)^-1 (B^T X A + N^T) + Q`
//! are solved for their stabilising solution. SDA iterates on `n x n`
//! matrices only and converges quadratically; it makes no assumption on the
//! stability of `A` (unlike integrating the Riccati ODE), so it handles the
//! open-loop unstable ballbot. The CARE is first mapped to a DARE by the
//! Cayley transform `(H - g I)^-1 (H + g I)` of its Hamiltonian `H`.
//!
//! Reference: Chu, Fan, Lin, "A structure-preserving doubling algorithm for
//! continuous-time algebraic Riccati equations", Linear Algebra Appl. 396
//! (2005); Huang, Li, Lin, "Structure-Preserving Doubling Algorithms for
//! Nonlinear Matrix Equations", SIAM (2018).

use core::fmt;

use crate::linalg::{
    cholesky_solve, identity, inverse, is_positive_semidefinite, lin_comb, lu_solve, mat_mul, max_abs,
    norm_inf, scale, symmetrize, transpose, Mat,
};
use crate::real::Real;

/// Iteration cap: SDA converges quadratically, so 64 doublings cover a
/// closed-loop contraction as weak as `1 - 1e-18` per step.
const MAX_ITERATIONS: usize = 64;

/// Why a Riccati equation could not be solved.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RiccatiError {
    /// An input matrix has a NaN or infinite entry.
    NonFinite(&'static str),
    /// `Q` or `R` is not symmetric.
    NotSymmetric(&'static str),
    /// `R` is not positive definite.
    RNotPositiveDefinite,
    /// `Q` (less `N R^-1 N^T` with a cross weight) is not positive
    /// semidefinite.
    QNotPositiveSemidefinite,
    /// No stabilising solution exists: the pair `(A, B)` is not stabilisable
    /// or `(Q, A)` has unobservable modes on the stability boundary (the
    /// iteration broke down or its closed loop does not contract).
    NoStabilizingSolution,
    /// The doubling iteration did not converge within its iteration cap.
    NotConverged {
        /// Doublings performed.
        iterations: usize,
    },
}

impl fmt::Display for RiccatiError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NonFinite(what) => write!(f, "Riccati equation: {what} has a non-finite entry"),
            Self::NotSymmetric(what) => write!(f, "Riccati equation: {what} must be symmetric"),
            Self::RNotPositiveDefinite => write!(
                f,
                "R must be positive definite (u^T R u > 0 for every torque u other than 0): \
                 every weight on the diagonal positive, and the off-diagonal ones smaller"
            ),
            Self::QNotPositiveSemidefinite => write!(
                f,
                "Q must be positive semidefinite (x^T Q x >= 0 for every state x, less N R^-1 N^T with a \
                 cross weight N): no negative weight on the diagonal, and the off-diagonal ones smaller"
            ),
            Self::NoStabilizingSolution => write!(
                f,
                "Riccati equation has no stabilising solution: (A, B) is not stabilisable \
                 or (Q, A) has an unobservable mode on the stability boundary"
            ),
            Self::NotConverged { iterations } => {
                write!(f, "Riccati iteration did not converge after {iterations} doublings")
            }
        }
    }
}

impl core::error::Error for RiccatiError {}

/// A stabilising Riccati solution and the optimal gain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RiccatiSolution<T, const N: usize, const M: usize> {
    /// The symmetric solution `X`.
    pub x: Mat<T, N, N>,
    /// The gain `K` of the optimal feedback `u = -K x`.
    pub k: Mat<T, M, N>,
    /// Doubling iterations used.
    pub iterations: usize,
}

/// The problem after removing the cross weight: `A - B R^-1 N^T`,
/// `G = B R^-1 B^T`, `Q - N R^-1 N^T`; and `R^-1 B^T`, `R^-1 N^T` for the gain.
struct Reduced<T, const N: usize, const M: usize> {
    a: Mat<T, N, N>,
    g: Mat<T, N, N>,
    q: Mat<T, N, N>,
    r_inv_bt: Mat<T, M, N>,
    r_inv_nt: Mat<T, M, N>,
}

fn check_finite<T: Real, const R: usize, const C: usize>(
    m: &Mat<T, R, C>,
    what: &'static str,
) -> Result<(), RiccatiError> {
    if m.iter().flatten().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(RiccatiError::NonFinite(what))
    }
}

fn check_symmetric<T: Real, const N: usize>(
    m: &Mat<T, N, N>,
    what: &'static str,
) -> Result<(), RiccatiError> {
    let tol = T::lit(100.0) * T::epsilon() * max_abs(m);
    let asymmetric = m
        .iter()
        .enumerate()
        .any(|(i, row)| row[..i].iter().zip(m).any(|(v, other)| (*v - other[i]).abs() > tol));
    if asymmetric {
        Err(RiccatiError::NotSymmetric(what))
    } else {
        Ok(())
    }
}

/// Validates the inputs and removes the cross weight.
fn reduce<T: Real, const N: usize, const M: usize>(
    a: &Mat<T, N, N>,
    b: &Mat<T, N, M>,
    q: &Mat<T, N, N>,
    r: &Mat<T, M, M>,
    n: Option<&Mat<T, N, M>>,
) -> Result<Reduced<T, N, M>, RiccatiError> {
    check_finite(a, "A")?;
    check_finite(b, "B")?;
    check_finite(q, "Q")?;
    check_finite(r, "R")?;
    check_symmetric(q, "Q")?;
    check_symmetric(r, "R")?;
    // Positive definite iff the Cholesky factorisation succeeds.
    if !cholesky_solve(r, &[T::one(); M]).iter().all(|v| v.is_finite()) {
        return Err(RiccatiError::RNotPositiveDefinite);
    }
    let zero_n = [[T::zero(); M]; N];
    let n = n.unwrap_or(&zero_n);
    check_finite(n, "N")?;
    let r_inv_bt = lu_solve(r, &transpose(b)).ok_or(RiccatiError::RNotPositiveDefinite)?;
    let r_inv_nt = lu_solve(r, &transpose(n)).ok_or(RiccatiError::RNotPositiveDefinite)?;
    let one = T::one();
    let q = symmetrize(&lin_comb(one, q, -one, &mat_mul(n, &r_inv_nt)));
    // A negative direction of Q is rewarded, not penalised: the "optimal"
    // gain would drive that state away (and SDA may still converge on it).
    if !is_positive_semidefinite(&q, T::lit(100.0) * T::lit(N as f64) * T::epsilon() * max_abs(&q)) {
        return Err(RiccatiError::QNotPositiveSemidefinite);
    }
    Ok(Reduced {
        a: lin_comb(one, a, -one, &mat_mul(b, &r_inv_nt)),
        g: symmetrize(&mat_mul(b, &r_inv_bt)),
        q,
        r_inv_bt,
        r_inv_nt,
    })
}

/// SDA on the DARE `X = H + A^T X (I + G X)^-1 A`; returns `X` and the
/// number of doublings.
fn doubling<T: Real, const N: usize>(
    mut a: Mat<T, N, N>,
    mut g: Mat<T, N, N>,
    mut h: Mat<T, N, N>,
) -> Result<(Mat<T, N, N>, usize), RiccatiError> {
    let eye: Mat<T, N, N> = identity();
    let one = T::one();
    let eps = T::epsilon();
    for k in 1..=MAX_ITERATIONS {
        let w = lin_comb(one, &eye, one, &mat_mul(&g, &h));
        let w_inv_a = lu_solve(&w, &a).ok_or(RiccatiError::NoStabilizingSolution)?;
        let w_inv_g = lu_solve(&w, &g).ok_or(RiccatiError::NoStabilizingSolution)?;
        let a_t = transpose(&a);
        let h_next = symmetrize(&lin_comb(one, &h, one, &mat_mul(&mat_mul(&a_t, &h), &w_inv_a)));
        g = symmetrize(&lin_comb(one, &g, one, &mat_mul(&mat_mul(&a, &w_inv_g), &a_t)));
        a = mat_mul(&a, &w_inv_a);
        let change = max_abs(&lin_comb(one, &h_next, -one, &h));
        h = h_next;
        let size = max_abs(&h);
        if !size.is_finite() {
            return Err(RiccatiError::NoStabilizingSolution);
        }
        // A_k = (I + G_k X) S^(2^k) vanishes iff the closed loop S contracts,
        // i.e. iff X is the stabilising solution. Done once it has reached
        // rounding, or once X stopped changing with A_k small.
        let contraction = norm_inf(&a);
        if contraction <= eps || (change <= eps * size && contraction <= eps.sqrt()) {
            return Ok((h, k));
        }
    }
    if norm_inf(&a) > eps.sqrt() {
        return Err(RiccatiError::NoStabilizingSolution);
    }
    Err(RiccatiError::NotConverged { iterations: MAX_ITERATIONS })
}

/// Solves the continuous-time algebraic Riccati equation (see the module
/// docs) for `N` states and `M` inputs, with optional cross weight `N`.
pub fn solve_care<T: Real, const N: usize, const M: usize>(
    a: &Mat<T, N, N>,
    b: &Mat<T, N, M>,
    q: &Mat<T, N, N>,
    r: &Mat<T, M, M>,
    n: Option<&Mat<T, N, M>>,
) -> Result<RiccatiSolution<T, N, M>, RiccatiError> {
    let p = reduce(a, b, q, r, n)?;
    let one = T::one();
    // g exceeds the spectral radius of the Hamiltonian [[A, -G], [-Q, -A^T]],
    // so H - g I (and with it A - g I) is invertible.
    let bound = (norm_inf(&p.a) + norm_inf(&p.g)).max(norm_inf(&p.q) + norm_inf(&transpose(&p.a)));
    let gamma = (T::lit(1.01) * bound).max(T::lit(1e-6));
    let two_g = gamma + gamma;
    let eye: Mat<T, N, N> = identity();
    let a_minus = lin_comb(one, &p.a, -gamma, &eye);
    let a_minus_inv = inverse(&a_minus).ok_or(RiccatiError::NoStabilizingSolution)?;
    // V = A_g + G A_g^-T Q; E0 = I + 2g V^-1, G0 = 2g V^-1 G A_g^-T, H0 = 2g V^-T Q A_g^-1.
    let v = lin_comb(one, &a_minus, one, &mat_mul(&mat_mul(&p.g, &transpose(&a_minus_inv)), &p.q));
    let v_inv = inverse(&v).ok_or(RiccatiError::NoStabilizingSolution)?;
    let e0 = lin_comb(one, &eye, two_g, &v_inv);
    let g0 = symmetrize(&scale(two_g, &mat_mul(&mat_mul(&v_inv, &p.g), &transpose(&a_minus_inv))));
    let h0 = symmetrize(&scale(two_g, &mat_mul(&mat_mul(&transpose(&v_inv), &p.q), &a_minus_inv)));
    let (x, iterations) = doubling(e0, g0, h0)?;
    // K = R^-1 (B^T X + N^T)
    let k = lin_comb(one, &mat_mul(&p.r_inv_bt, &x), one, &p.r_inv_nt);
    Ok(RiccatiSolution { x, k, iterations })
}

/// Solves the discrete-time algebraic Riccati equation (see the module
/// docs) for `N` states and `M` inputs, with optional cross weight `N`.
pub fn solve_dare<T: Real, const N: usize, const M: usize>(
    a: &Mat<T, N, N>,
    b: &Mat<T, N, M>,
    q: &Mat<T, N, N>,
    r: &Mat<T, M, M>,
    n: Option<&Mat<T, N, M>>,
) -> Result<RiccatiSolution<T, N, M>, RiccatiError> {
    let p = reduce(a, b, q, r, n)?;
    let (x, iterations) = doubling(p.a, p.g, p.q)?;
    // K = (R + B^T X B)^-1 (B^T X A + N^T)
    let one = T::one();
    let bt_x = mat_mul(&transpose(b), &x);
    let lhs = symmetrize(&lin_comb(one, r, one, &mat_mul(&bt_x, b)));
    let zero_n = [[T::zero(); M]; N];
    let rhs = lin_comb(one, &mat_mul(&bt_x, a), one, &transpose(n.unwrap_or(&zero_n)));
    let k = lu_solve(&lhs, &rhs).ok_or(RiccatiError::NoStabilizingSolution)?;
    Ok(RiccatiSolution { x, k, iterations })
}
