//! Linear-quadratic regulators: sub-system selection and the state-feedback
//! controller. The gains come from [`super::lqr()`] (continuous time, the
//! CARE) and [`super::dlqr()`] (discrete time, the DARE): `u = -K x`
//! minimising `int x^T Q x + u^T R u + 2 x^T N u`.

use super::Controller;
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
}

impl<T: Real, const N: usize, const M: usize> StateFeedback<T, N, M> {
    /// Regulation to the origin with gain `gain`.
    pub fn new(gain: Mat<T, M, N>) -> Self {
        Self { gain, x_ref: [T::zero(); N], u_ref: [T::zero(); M] }
    }

    /// The same gain tracking `x_ref`.
    pub fn with_reference(mut self, x_ref: [T; N]) -> Self {
        self.x_ref = x_ref;
        self
    }

    /// The command at state `x`.
    #[inline]
    pub fn command(&self, x: &[T; N]) -> [T; M] {
        let mut u = self.u_ref;
        for (ui, k_row) in u.iter_mut().zip(&self.gain) {
            for ((kij, xj), rj) in k_row.iter().zip(x).zip(&self.x_ref) {
                *ui -= *kij * (*xj - *rj);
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
