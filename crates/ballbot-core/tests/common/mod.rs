//! Helpers shared by the integration tests: the ballbot's SymPy fixture,
//! the configuration of the property tests and the strategies they draw
//! ballbot states, torques and parameter sets from, the laws checked at
//! one state, and the explicit robots of the wheel-set tests.
#![allow(dead_code)] // each test binary uses its own subset

pub mod dual;
pub mod laws;
pub mod robots;

pub use ballbot_testkit::config;

use ballbot_core::generated::ballbot as gen;
use ballbot_core::models::ballbot::{DOF, INPUTS, STATES};
use ballbot_core::{BallbotParams, BallbotState};
use proptest::array::uniform;
use proptest::prelude::*;
use serde::Deserialize;

/// One parameter set of a fixture.
#[derive(Deserialize)]
pub struct ParamSet {
    pub name: String,
    pub params: std::collections::BTreeMap<String, f64>,
}

/// One evaluated state of `tests/fixtures/ballbot_dynamics.json`.
#[derive(Deserialize)]
pub struct Case {
    pub set: usize,
    pub q: [f64; 5],
    pub q_dot: [f64; 5],
    pub tau: [f64; 4],
    pub q_ddot: [f64; 5],
}

/// The SymPy fixture written by `codegen/`.
#[derive(Deserialize)]
pub struct Fixture {
    pub parameter_order: Vec<String>,
    pub parameter_sets: Vec<ParamSet>,
    pub cases: Vec<Case>,
}

impl Fixture {
    pub fn load() -> Self {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/ballbot_dynamics.json");
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        serde_json::from_str(&text).expect("fixture parses")
    }

    /// The parameters of set `i`, in the generated code's order.
    pub fn params(&self, i: usize) -> BallbotParams<f64> {
        BallbotParams::from_array(&scalar_params(&self.parameter_order, &self.parameter_sets[i]))
    }
}

/// The scalar parameters of `set`, named in `order`, in the generated code's order.
pub fn scalar_params(order: &[String], set: &ParamSet) -> [f64; gen::PARAM_LEN] {
    let mut a = [0.0; gen::PARAM_LEN];
    assert_eq!(order.len(), a.len());
    for (slot, name) in a.iter_mut().zip(order) {
        *slot = set.params[name];
    }
    a
}

/// One wheel set of `tests/fixtures/ballbot_wheels_dynamics.json`.
#[derive(Deserialize)]
pub struct WheelSet {
    pub name: String,
    /// Azimuths (rad), the exact values the fixture was evaluated at.
    pub azimuths: Vec<f64>,
}

/// One evaluated state of the wheel-set fixture: `tau` has one torque per wheel.
#[derive(Deserialize)]
pub struct WheelsCase {
    pub set: usize,
    pub wheels: usize,
    pub q: [f64; DOF],
    pub q_dot: [f64; DOF],
    pub tau: Vec<f64>,
    pub q_ddot: [f64; DOF],
}

/// The SymPy fixture of other wheel sets written by `codegen/`.
#[derive(Deserialize)]
pub struct WheelsFixture {
    pub parameter_order: Vec<String>,
    pub parameter_sets: Vec<ParamSet>,
    pub wheel_sets: Vec<WheelSet>,
    pub cases: Vec<WheelsCase>,
}

impl WheelsFixture {
    pub fn load() -> Self {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/ballbot_wheels_dynamics.json");
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        serde_json::from_str(&text).expect("fixture parses")
    }

    /// The parameters of a case, with its wheel set of `W` wheels.
    pub fn params<const W: usize>(&self, case: &WheelsCase) -> BallbotParams<f64, W> {
        let scalars = scalar_params(&self.parameter_order, &self.parameter_sets[case.set]);
        let azimuths = &self.wheel_sets[case.wheels].azimuths;
        BallbotParams::from_parts(&scalars, core::array::from_fn(|i| azimuths[i]))
    }
}

/// A moving ballbot state (also the thesis model's layout): ball position
/// within +-1 m, tilts within +-0.5 rad, heading within +-3 rad, every rate
/// within +-2 (m/s, rad/s).
pub fn ballbot_state() -> impl Strategy<Value = [f64; STATES]> {
    let q = (-1.0..1.0, -1.0..1.0, -0.5..0.5, -0.5..0.5, -3.0..3.0);
    (q, uniform(-2.0..2.0)).prop_map(|((x, y, psi_x, psi_y, psi_z), q_dot)| {
        BallbotState { q: [x, y, psi_x, psi_y, psi_z], q_dot }.to_array()
    })
}

/// Wheel torques within +-1 N m.
pub fn ballbot_torques() -> impl Strategy<Value = [f64; INPUTS]> {
    uniform(-1.0..1.0)
}

/// A physical ballbot around the default one: every mass and length the
/// default's times a factor in [0.1, 10] (log-uniform), `k_b` in [0.3, 2/3],
/// the contact zenith in [0.3, 1.3] rad, `g` in [0, 20] m/s^2, and body
/// inertias `(b + c, a + c, a + b)` from second moments `a, b, c` (kg m^2)
/// each the default's times such a factor, so that they always satisfy the
/// triangle inequality of a rigid body.
pub fn ballbot_params() -> impl Strategy<Value = BallbotParams<f64>> {
    let default = BallbotParams::<f64>::default();
    let factor = || (-1.0..1.0).prop_map(|e: f64| 10f64.powf(e));
    let scaled = uniform::<_, { gen::PARAM_LEN }>(factor());
    let moments = uniform::<_, 3>(factor());
    (scaled, moments, 0.3..2.0 / 3.0, 0.3..1.3, 0.0..20.0).prop_map(move |(f, m, k_b, zenith, g)| {
        let d = default.to_array();
        let p = BallbotParams::from_array(&core::array::from_fn(|i| d[i] * f[i]));
        // The default body's second moments: I_x = b + c, I_y = a + c, I_z = a + b.
        let (ix, iy, iz) = (default.body_inertia_x, default.body_inertia_y, default.body_inertia_z);
        let half = |s: f64| s / 2.0;
        let [a, b, c] = [half(iy + iz - ix) * m[0], half(ix + iz - iy) * m[1], half(ix + iy - iz) * m[2]];
        BallbotParams {
            ball_inertia_factor: k_b,
            body_inertia_x: b + c,
            body_inertia_y: a + c,
            body_inertia_z: a + b,
            contact_zenith: zenith,
            gravity: g,
            ..p
        }
    })
}

/// `|a - b|_inf / max(|b|_inf, floor)`.
pub fn rel_err(a: &[f64], b: &[f64], floor: f64) -> f64 {
    let diff = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = b.iter().map(|y| y.abs()).fold(floor, f64::max);
    diff / scale
}
