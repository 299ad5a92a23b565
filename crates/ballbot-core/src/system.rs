//! The one trait every integrable model implements.

use crate::real::Real;

/// A continuous-time system `x_dot = f(t, x, u)` with `N` states and `M`
/// inputs, held constant over an integration step (zero-order hold).
///
/// Implementations allocate nothing. A model whose equations break down at
/// some state (for example a mass matrix that is no longer positive
/// definite) returns non-finite components rather than panicking; the
/// integrators turn those into [`crate::integrate::IntegrationError`]s.
pub trait Dynamics<T: Real, const N: usize, const M: usize> {
    /// The state derivative at time `t` (s), state `x` and input `u`.
    fn derivative(&self, t: T, x: &[T; N], u: &[T; M]) -> [T; N];
}

impl<T: Real, const N: usize, const M: usize, S: Dynamics<T, N, M> + ?Sized> Dynamics<T, N, M> for &S {
    #[inline(always)]
    fn derivative(&self, t: T, x: &[T; N], u: &[T; M]) -> [T; N] {
        (**self).derivative(t, x, u)
    }
}
