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

pub mod control;
pub mod display;
pub mod generated;
pub mod integrate;
pub mod linalg;
pub mod models;
pub mod real;
pub mod sim;
pub mod system;

pub use models::ballbot::{Ballbot, BallbotParams, BallbotState};
pub use models::cart::{Cart, CartParams, CartState, ContactModel};
pub use models::thesis::{ThesisBallbot, ThesisParams};
pub use models::ParamError;
pub use real::Real;
pub use system::Dynamics;
