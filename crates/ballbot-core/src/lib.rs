//! # ballbot-core
//!
//! Dynamics, integrators, controllers and the closed loop for a
//! ball-balancing robot driven by omniwheels (the thesis's four, or any
//! wheel set), the thesis's own model of it, and a two-wheeled cart built on
//! the same pipeline: models ([`models`]), RK4 and Dormand-Prince 5(4)
//! ([`integrate`]), linearisation, LQR, PID and the wheel mixer
//! ([`control`]) and the sampled closed loop ([`sim`]). The equations of
//! motion are derived symbolically by the `codegen/` package and emitted
//! into [`generated`]; nothing there is typed in by hand.
//!
//! The crate is `#![no_std]` and never allocates: every function works on
//! fixed-size arrays, generic over [`Real`] (`f32` for microcontrollers,
//! `f64` on the host).
//!
//! ```
//! use ballbot_core::integrate::rk4_step;
//! use ballbot_core::models::ballbot::BallbotState;
//! use ballbot_core::{Ballbot, BallbotParams};
//!
//! let model = Ballbot::new(BallbotParams::<f64>::default())?; // validated
//! let mut x = BallbotState::tilted(0.05, 0.0).to_array(); // rad
//! let tau = [0.0; 4]; // wheel torques, N m
//! for _ in 0..100 {
//!     x = rk4_step(&model, 0.0, &x, &tau, 1e-3); // 1 ms steps
//! }
//! let (kinetic, potential) = model.energy(&x); // J
//! assert!(x[2] > 0.05 && kinetic > 0.0 && potential.is_finite());
//! # Ok::<(), ballbot_core::ParamError>(())
//! ```
#![no_std]
#![forbid(unsafe_code)]

#[cfg(feature = "std")]
extern crate std;

pub mod angle;
mod array;
pub mod control;
pub mod display;
pub mod generated;
pub mod integrate;
pub mod linalg;
pub mod models;
pub mod real;
pub mod sim;
pub mod system;
pub mod trig;

pub use models::ballbot::{Ballbot, BallbotParams, BallbotState};
pub use models::cart::{Cart, CartParams, CartState, ContactModel};
pub use models::thesis::{ThesisBallbot, ThesisParams};
pub use models::ParamError;
pub use real::Real;
pub use system::Dynamics;

/// The repository's README, whose Rust example compiles and runs as this
/// doctest (its Python example runs in the Python package's tests).
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct Readme;
