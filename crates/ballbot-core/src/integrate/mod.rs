//! Time integration of [`Dynamics`](crate::Dynamics) with the input held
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

use crate::array::from_fn;
use crate::display::Num;
use crate::Real;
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
                write!(f, "state or derivative became non-finite at t = {} s", Num(t))
            }
            Self::MaxSteps { t, steps } => {
                write!(f, "step limit reached at t = {} s after {steps} steps", Num(t))
            }
            Self::StepTooSmall { t, h } => {
                write!(
                    f,
                    "step size {h:e} s became too small at t = {} s (singular or very stiff system?)",
                    Num(t)
                )
            }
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

/// `x + h * k`.
#[inline(always)]
fn axpy<T: Real, const N: usize>(x: &[T; N], h: T, k: &[T; N]) -> [T; N] {
    from_fn(|i| x[i] + h * k[i])
}

/// `x + h * sum_j c(j) * k[j]`.
#[inline(always)]
fn lincomb<T: Real, const N: usize, const S: usize>(
    x: &[T; N],
    h: T,
    k: [&[T; N]; S],
    c: impl Fn(usize) -> T,
) -> [T; N] {
    from_fn(|i| {
        let dy = (1..S).fold(c(0) * k[0][i], |dy, j| dy + c(j) * k[j][i]);
        x[i] + h * dy
    })
}
