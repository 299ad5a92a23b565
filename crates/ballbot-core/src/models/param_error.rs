//! The error of a parameter set that does not describe a physical robot,
//! shared by every model.

use core::fmt;

use crate::display::Num;
use crate::real::Real;

/// A parameter that does not describe a physical robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamError {
    /// The offending field of the model's parameters (its name in the
    /// parameter struct, e.g. [`BallbotParams`](crate::BallbotParams)).
    pub field: &'static str,
    /// The wheel (numbered from 1) when the field is one wheel's entry.
    pub wheel: Option<usize>,
    /// Its value (converted to `f64`).
    pub value: f64,
    /// What it must be.
    pub reason: &'static str,
}

impl ParamError {
    pub(crate) fn new<T: Real>(field: &'static str, value: T, reason: &'static str) -> Self {
        Self { field, wheel: None, value: value.to_f64(), reason }
    }
}

impl fmt::Display for ParamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.wheel {
            Some(i) => write!(
                f,
                "invalid parameter `{}` of wheel {i} = {}: {}",
                self.field,
                Num(self.value),
                self.reason
            ),
            None => write!(f, "invalid parameter `{}` = {}: {}", self.field, Num(self.value), self.reason),
        }
    }
}

impl core::error::Error for ParamError {}
