//! The one place where a control rate and a requested RK4 step become a
//! control period and the whole number of RK4 steps within it; the
//! scenario files, the Python package and the command line all ask here.

use core::fmt;

use super::MAX_SUBSTEPS;
use crate::display::Num;

/// A control period and the RK4 steps that integrate the plant across it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rk4Step {
    /// The control period (s): one over the control rate.
    pub period: f64,
    /// RK4 steps per period, 1 to [`MAX_SUBSTEPS`].
    pub substeps: usize,
}

/// Why a control rate and an RK4 step make no period of whole steps; the
/// numbers are the request's (Hz, s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepError {
    /// The control rate is not positive and finite.
    Rate(f64),
    /// The RK4 step is not positive and finite.
    Dt(f64),
    /// The step makes more than [`MAX_SUBSTEPS`] steps per period.
    TooManySteps {
        /// The step (s).
        dt: f64,
        /// The control period (s).
        period: f64,
    },
    /// The step does not divide the period into whole steps.
    NotWhole {
        /// The step (s).
        dt: f64,
        /// The control period (s).
        period: f64,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Rate(r) => write!(f, "control rate {} Hz: expected a positive, finite rate", Num(r)),
            Self::Dt(dt) => write!(f, "dt = {} s: expected a positive, finite time", Num(dt)),
            Self::TooManySteps { dt, period } => write!(
                f,
                "dt = {} s makes {} RK4 steps per control period of {} s: at most {MAX_SUBSTEPS}",
                Num(dt),
                Num(libm::round(period / dt)),
                Num(period)
            ),
            Self::NotWhole { dt, period } => write!(
                f,
                "dt = {} s must divide the control period {} s into whole steps",
                Num(dt),
                Num(period)
            ),
        }
    }
}

impl Rk4Step {
    /// The period of `rate` (Hz) and the steps of `dt` (s) in it; one step
    /// per period without a `dt`. A `dt` within a billionth of the period
    /// of dividing it counts as dividing it (the rounding of `1 / rate`).
    pub fn from_rate(rate: f64, dt: Option<f64>) -> Result<Self, StepError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(StepError::Rate(rate));
        }
        let period = 1.0 / rate;
        let Some(dt) = dt else { return Ok(Self { period, substeps: 1 }) };
        if !(dt.is_finite() && dt > 0.0) {
            return Err(StepError::Dt(dt));
        }
        let steps = libm::round(period / dt);
        if steps > MAX_SUBSTEPS as f64 {
            return Err(StepError::TooManySteps { dt, period });
        }
        if steps < 1.0 || (steps * dt - period).abs() > 1e-9 * period {
            return Err(StepError::NotWhole { dt, period });
        }
        Ok(Self { period, substeps: steps as usize })
    }

    /// The RK4 step `period / substeps` (s).
    pub fn h(&self) -> f64 {
        self.period / self.substeps as f64
    }
}
