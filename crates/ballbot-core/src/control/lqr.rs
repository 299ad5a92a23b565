//! Linear-quadratic regulators: sub-system selection and the state-feedback
//! controller. The gains come from [`super::lqr()`] (continuous time, the
//! CARE) and [`super::dlqr()`] (discrete time, the DARE): `u = -K x`
//! minimising `int x^T Q x + u^T R u + 2 x^T N u`.

use super::Controller;
use crate::angle::wrap;
use crate::linalg::Mat;
use crate::real::Real;

/// The sub-matrix of `a` on the states `idx` (rows and columns).
pub fn select_states<T: Real, const N: usize, const S: usize>(
    a: &Mat<T, N, N>,
    idx: &[usize; S],
) -> Mat<T, S, S> {
    core::array::from_fn(|i| core::array::from_fn(|j| a[idx[i]][idx[j]]))
}

/// The rows `idx` of an input matrix `b`.
pub fn select_inputs<T: Real, const N: usize, const M: usize, const S: usize>(
    b: &Mat<T, N, M>,
    idx: &[usize; S],
) -> Mat<T, S, M> {
    core::array::from_fn(|i| b[idx[i]])
}

/// A gain on the states `idx` as a gain on all `N` states (zero elsewhere).
pub fn expand_gain<T: Real, const M: usize, const S: usize, const N: usize>(
    k: &Mat<T, M, S>,
    idx: &[usize; S],
) -> Mat<T, M, N> {
    let mut out = [[T::zero(); N]; M];
    for (out_row, k_row) in out.iter_mut().zip(k) {
        for (&j, &v) in idx.iter().zip(k_row) {
            out_row[j] = v;
        }
    }
    out
}

/// `u = u_ref - K (x - x_ref)`: LQR (or any linear) state feedback that
/// regulates to, or tracks, a reference state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StateFeedback<T, const N: usize, const M: usize> {
    /// The gain `K`.
    pub gain: Mat<T, M, N>,
    /// The reference state `x_ref` (for the ballbot: a position and heading).
    pub x_ref: [T; N],
    /// The feed-forward input `u_ref` that holds `x_ref` (zero for the ballbot).
    pub u_ref: [T; M],
    /// The state that is an angle of a whole turn (the ballbot's heading),
    /// whose error is taken the short way round, in (-pi, pi].
    pub wrapped: Option<usize>,
}

impl<T: Real, const N: usize, const M: usize> StateFeedback<T, N, M> {
    /// Regulation to the origin with gain `gain`.
    pub fn new(gain: Mat<T, M, N>) -> Self {
        Self { gain, x_ref: [T::zero(); N], u_ref: [T::zero(); M], wrapped: None }
    }

    /// The same gain with the error in state `index` (an angle: the
    /// heading) wrapped to (-pi, pi].
    pub fn with_wrapped(mut self, index: usize) -> Self {
        self.wrapped = Some(index);
        self
    }

    /// The same gain tracking `x_ref`.
    pub fn with_reference(mut self, x_ref: [T; N]) -> Self {
        self.x_ref = x_ref;
        self
    }

    /// The error `x - x_ref` the feedback acts on, the wrapped angle's
    /// the short way round.
    #[inline]
    pub fn error(&self, x: &[T; N]) -> [T; N] {
        let mut e: [T; N] = core::array::from_fn(|j| x[j] - self.x_ref[j]);
        if let Some(e) = self.wrapped.and_then(|j| e.get_mut(j)) {
            *e = wrap(*e);
        }
        e
    }

    /// The command at state `x`.
    #[inline]
    pub fn command(&self, x: &[T; N]) -> [T; M] {
        let e = self.error(x);
        let mut u = self.u_ref;
        for (ui, k_row) in u.iter_mut().zip(&self.gain) {
            for (kij, ej) in k_row.iter().zip(&e) {
                *ui -= *kij * *ej;
            }
        }
        u
    }
}

impl<T: Real, const N: usize, const M: usize> Controller<T, N, M> for StateFeedback<T, N, M> {
    #[inline]
    fn update(&mut self, _t: T, _dt: T, x: &[T; N]) -> [T; M] {
        self.command(x)
    }
}
