//! The integration methods `step` and `simulate` take, and the adaptive
//! method's tolerances checked under their Python names.

use ballbot_core::display::Num;
use ballbot_core::integrate::Dopri5Options;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::positive;

/// An integration method of `step` and `simulate`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Method {
    /// Classic fixed-step fourth-order Runge-Kutta.
    Rk4,
    /// Adaptive Dormand-Prince 5(4), scipy's `RK45`.
    Rk45,
}

impl Method {
    /// Parses `"rk4"` or `"rk45"`.
    pub fn parse(name: &str) -> PyResult<Self> {
        match name {
            "rk4" => Ok(Self::Rk4),
            "rk45" => Ok(Self::Rk45),
            other => Err(PyValueError::new_err(format!("method must be 'rk4' or 'rk45', got {other:?}"))),
        }
    }
}

/// Smallest relative tolerance: 100 machine epsilons, as scipy's `RK45`
/// uses; below it the error estimate is rounding noise that no step meets.
pub const MIN_RTOL: f64 = 100.0 * f64::EPSILON;

/// Smallest absolute tolerance. Any smaller one means nothing for SI
/// quantities (it is below the Planck length in metres), and the adaptive
/// step control squares `error / atol`, which overflows from about 1e-150
/// for the ballbot's derivatives.
pub const MIN_ATOL: f64 = 1e-30;

/// Tolerances of the adaptive method, checked under their Python names.
pub fn dopri5_options(rtol: f64, atol: f64) -> PyResult<Dopri5Options<f64>> {
    let rtol = positive("rtol", rtol)?;
    let atol = positive("atol", atol)?;
    if rtol < MIN_RTOL {
        return Err(PyValueError::new_err(format!(
            "rtol = {} is below what float64 can meet: at least 100 machine epsilons ({:.2e})",
            Num(rtol),
            MIN_RTOL
        )));
    }
    if atol < MIN_ATOL {
        return Err(PyValueError::new_err(format!(
            "atol = {} is below {:e}, the smallest absolute tolerance the step control can work with",
            Num(atol),
            MIN_ATOL
        )));
    }
    Ok(Dopri5Options { rtol, atol, ..Dopri5Options::default() })
}
