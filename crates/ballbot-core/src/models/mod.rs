//! The robot models: parameters, validation and the explicit dynamics
//! around the generated equations.

pub mod ballbot;
pub mod cart;
mod param_error;
pub mod thesis;

pub use param_error::ParamError;

use crate::real::Real;
use crate::system::Dynamics;

/// `model` if its derivative at rest (zero state, zero input) is finite.
///
/// Range checks cannot see every set that breaks the arithmetic: values
/// that each pass, but so large or so small (1e-220 m wheels, a 1e280 kg
/// ball) that the model's terms overflow or underflow. Such a set is
/// rejected naming the parameter of the most extreme magnitude (the most
/// decades away from 1), the likeliest cause.
fn finite_at_rest<T, S, const N: usize, const M: usize, const P: usize>(
    model: S,
    names: &[&'static str; P],
    values: &[T; P],
) -> Result<S, ParamError>
where
    T: Real,
    S: Dynamics<T, N, M>,
{
    let x_dot = model.derivative(T::zero(), &[T::zero(); N], &[T::zero(); M]);
    if x_dot.iter().all(|v| v.is_finite()) {
        return Ok(model);
    }
    Err(extreme_parameter(
        names,
        values,
        "must not be so large or so small that the model's terms overflow or underflow \
         (its derivative at rest is not finite)",
    ))
}

/// The error for a set whose arithmetic breaks: it names the parameter of
/// the most extreme magnitude (the most decades away from 1), the likeliest
/// cause.
fn extreme_parameter<T: Real, const P: usize>(
    names: &[&'static str; P],
    values: &[T; P],
    reason: &'static str,
) -> ParamError {
    let decades = |v: &T| {
        let v = libm::fabs(v.to_f64());
        if v == 0.0 {
            0.0
        } else {
            libm::fabs(libm::log10(v))
        }
    };
    let mut worst = 0;
    for (i, v) in values.iter().enumerate() {
        if decades(v) > decades(&values[worst]) {
            worst = i;
        }
    }
    ParamError { field: names[worst], wheel: None, value: values[worst].to_f64(), reason }
}
