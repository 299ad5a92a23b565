//! Linearisation about an operating point and its zero-order-hold
//! discretisation.

use crate::linalg::{identity, lin_comb, mat_mul, norm_inf, scale, Mat};
use crate::real::Real;
use crate::system::Dynamics;

/// A model with exact Jacobians of its state derivative.
pub trait Linearize<T: Real, const N: usize, const M: usize>: Dynamics<T, N, M> {
    /// `(df/dx, df/du)` at state `x` and input `u`.
    fn jacobians(&self, x: &[T; N], u: &[T; M]) -> (Mat<T, N, N>, Mat<T, N, M>);
}

/// `x_dot ~ f0 + A (x - x0) + B (u - u0)` about the operating point `(x0, u0)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization<T, const N: usize, const M: usize> {
    /// State of the operating point.
    pub x0: [T; N],
    /// Input of the operating point.
    pub u0: [T; M],
    /// `f(x0, u0)`; zero at an equilibrium.
    pub f0: [T; N],
    /// `df/dx` (1/s).
    pub a: Mat<T, N, N>,
    /// `df/du`.
    pub b: Mat<T, N, M>,
}

/// Linearises `model` at `(x0, u0)` from its exact Jacobians.
pub fn linearize<T, S, const N: usize, const M: usize>(
    model: &S,
    x0: &[T; N],
    u0: &[T; M],
) -> Linearization<T, N, M>
where
    T: Real,
    S: Linearize<T, N, M> + ?Sized,
{
    let (a, b) = model.jacobians(x0, u0);
    Linearization { x0: *x0, u0: *u0, f0: model.derivative(T::zero(), x0, u0), a, b }
}

/// The exact discretisation of `x_dot = A x + B u` for an input held over
/// each sample period `dt` (s): `x[k+1] = Ad x[k] + Bd u[k]` with
/// `Ad = exp(A dt)` and `Bd = int_0^dt exp(A s) ds B`.
///
/// Scaling and squaring on the pair `(exp(X), phi1(X))`, `X = A dt / 2^s`
/// with `|X| <= 1/2`, Taylor series to 16 terms (truncation below 1e-20),
/// then `exp(2X) = exp(X)^2` and `phi1(2X) = (exp(X) + I) phi1(X) / 2`.
pub fn discretize_zoh<T: Real, const N: usize, const M: usize>(
    a: &Mat<T, N, N>,
    b: &Mat<T, N, M>,
    dt: T,
) -> (Mat<T, N, N>, Mat<T, N, M>) {
    let one = T::one();
    let half = T::lit(0.5);
    let mut x = scale(dt, a);
    let mut squarings = 0;
    while norm_inf(&x) > half && squarings < 64 {
        x = scale(half, &x);
        squarings += 1;
    }
    // Horner on exp(X) = sum X^k / k! and phi1(X) = sum X^k / (k + 1)!.
    let eye: Mat<T, N, N> = identity();
    let terms = 16;
    let mut e = eye;
    let mut p = eye;
    for k in (1..=terms).rev() {
        e = lin_comb(one, &eye, one / T::lit(k as f64), &mat_mul(&x, &e));
        p = lin_comb(one, &eye, one / T::lit((k + 1) as f64), &mat_mul(&x, &p));
    }
    for _ in 0..squarings {
        p = scale(half, &mat_mul(&lin_comb(one, &e, one, &eye), &p));
        e = mat_mul(&e, &e);
    }
    (e, mat_mul(&scale(dt, &p), b))
}
