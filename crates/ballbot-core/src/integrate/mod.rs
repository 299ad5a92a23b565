//! Time integration of [`Dynamics`] with the input held
//! constant over each step (zero-order hold).
//!
//! * [`Rk4`] / [`rk4_step`]: classic fixed-step fourth-order Runge–Kutta, for
//!   real-time loops with a fixed control period.
//! * [`Dopri5`]: adaptive Dormand–Prince 5(4) with the same coefficients,
//!   error norm and step-size controller as Hairer's DOPRI5 and scipy's
//!   `RK45`, plus fourth-order dense output.
//!
//! Times and step sizes are in seconds. Nothing here allocates; failures are
//! reported as [`IntegrationError`]s, never as panics or endless loops.

mod dopri5;
mod rk4;

pub use dopri5::{Dopri5, Dopri5Options, Stats, StepInfo};
pub use rk4::{rk4_step, Rk4};

use crate::{Dynamics, Real};
use core::fmt;

/// Why an integration stopped before reaching its end time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IntegrationError {
    /// The state or its derivative stopped being finite at time `t` (s).
    NonFinite {
        /// Time of the last finite state (s).
        t: f64,
    },
    /// The step budget was used up at time `t` (s).
    MaxSteps {
        /// Time reached (s).
        t: f64,
        /// Steps attempted (accepted and rejected).
        steps: usize,
    },
    /// The adaptive step size `h` (s) fell below `10 * epsilon * |t|`.
    StepTooSmall {
        /// Time reached (s).
        t: f64,
        /// The rejected step size (s).
        h: f64,
    },
    /// An option or argument is out of range; the message names it.
    InvalidOptions(&'static str),
}

impl fmt::Display for IntegrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NonFinite { t } => {
                write!(f, "state or derivative became non-finite at t = {t} s")
            }
            Self::MaxSteps { t, steps } => {
                write!(f, "step limit reached at t = {t} s after {steps} steps")
            }
            Self::StepTooSmall { t, h } => write!(
                f,
                "step size {h:e} s became too small at t = {t} s (singular or very stiff system?)"
            ),
            Self::InvalidOptions(what) => write!(f, "invalid integrator option: {what}"),
        }
    }
}

impl core::error::Error for IntegrationError {}

/// True if every component is finite.
#[inline(always)]
fn all_finite<T: Real, const N: usize>(x: &[T; N]) -> bool {
    x.iter().fold(true, |ok, v| ok & v.is_finite())
}

/// `x + h * sum_j c[j] * k[j]`, skipping zero coefficients.
#[inline(always)]
fn lincomb<T: Real, const N: usize>(x: &[T; N], h: T, k: &[[T; N]], c: &[T]) -> [T; N] {
    let mut dy = [T::zero(); N];
    for (kj, &cj) in k.iter().zip(c) {
        if cj != T::zero() {
            for (d, &v) in dy.iter_mut().zip(kj) {
                *d += cj * v;
            }
        }
    }
    core::array::from_fn(|i| x[i] + h * dy[i])
}

/// The explicit part of a Butcher tableau with `S` stages.
struct Tableau<const S: usize> {
    /// Stage coefficients, strictly lower triangular.
    a: [[f64; S]; S],
    /// Stage times as fractions of the step.
    c: [f64; S],
}

impl<const S: usize> Tableau<S> {
    /// Fills `k[1..S]` given `k[0] = f(t, x, u)`:
    /// `k[s] = f(t + c[s] h, x + h sum_j a[s][j] k[j])`.
    #[inline(always)]
    fn stages<T, D, const N: usize, const M: usize>(
        &self,
        sys: &D,
        t: T,
        x: &[T; N],
        u: &[T; M],
        h: T,
        k: &mut [[T; N]],
    ) where
        T: Real,
        D: Dynamics<T, N, M> + ?Sized,
    {
        for s in 1..S {
            let xs = lincomb(x, h, &k[..s], &self.a[s].map(T::lit)[..s]);
            k[s] = sys.derivative(t + T::lit(self.c[s]) * h, &xs, u);
        }
    }
}
