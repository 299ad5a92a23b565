//! The robot models: parameters, validation and the explicit dynamics
//! around the generated equations.

pub mod ballbot;
pub mod cart;
pub mod thesis;
