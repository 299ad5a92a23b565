//! The scenario file format (TOML) and its validation.
//!
//! A file is parsed into raw serde types that keep the byte span of every
//! value (module `raw`), then checked and resolved (`check`) into a
//! [`Scenario`] (`scenario`): unknown keys, wrong types and impossible
//! values are reported with the file, line and column and what was
//! expected. See `scenarios/README.md` for the format.

mod check;
mod document;
mod lqr;
mod params;
mod raw;
mod reference;
mod scenario;

pub use check::{
    kalman_rules, sample_steps, traction_torque, MAX_FRICTION_COEFFICIENT, TIME_CONSTANT, TORQUE_NOISE,
};
pub use document::{Override, Spec};
pub use lqr::{design_lqr, DesignError, LqrStates, OperatingPoint, Weights, TILT_HEADING};
pub use reference::{DynReference, ReferenceShape, ReferenceSpec, MAX_POINTS};
pub use scenario::{
    ControllerKind, ControllerSpec, Design, Disturbance, EncoderSetup, EstimatorSpec, ImuSetup, ModelKind,
    ModelSpec, MpcSpec, OutputSpec, PidSpec, Scenario, SensorSpec,
};
