//! # ballbot-core
//!
//! Dynamics, integrators and (later) controllers for a ball-balancing robot
//! driven by four omniwheels, and for other small robots built on the same
//! pipeline. The equations of motion are derived symbolically by the
//! `codegen/` package and emitted into [`generated`]; nothing here is typed
//! in by hand.
//!
//! The crate is `#![no_std]` and never allocates: every function works on
//! fixed-size arrays, generic over [`Real`] (`f32` for microcontrollers,
//! `f64` on the host).
#![no_std]

pub mod generated;
pub mod integrate;
pub mod linalg;
pub mod models;
pub mod real;
pub mod system;

pub use models::ballbot::{Ballbot, BallbotParams, ParamError};
pub use real::Real;
pub use system::Dynamics;
