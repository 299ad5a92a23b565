//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test binary uses its own subset

pub mod dual;

use ballbot_core::BallbotParams;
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
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/fixtures/ballbot_dynamics.json");
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        serde_json::from_str(&text).expect("fixture parses")
    }

    /// The parameters of set `i`, in the generated code's order.
    pub fn params(&self, i: usize) -> BallbotParams<f64> {
        let set = &self.parameter_sets[i];
        let mut a = [0.0; 14];
        assert_eq!(self.parameter_order.len(), a.len());
        for (slot, name) in a.iter_mut().zip(&self.parameter_order) {
            *slot = set.params[name];
        }
        BallbotParams::from_array(&a)
    }
}

/// A small deterministic generator (xorshift64*) for random test states.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
    /// A moving state: tilts within +-0.5 rad, any heading, speeds of a few units.
    pub fn state(&mut self) -> [f64; 10] {
        let mut x = [0.0; 10];
        for (i, v) in x.iter_mut().enumerate() {
            *v = match i {
                0 | 1 => self.uniform(-1.0, 1.0),
                2 | 3 => self.uniform(-0.5, 0.5),
                4 => self.uniform(-3.0, 3.0),
                _ => self.uniform(-2.0, 2.0),
            };
        }
        x
    }
    pub fn torques(&mut self) -> [f64; 4] {
        core::array::from_fn(|_| self.uniform(-1.0, 1.0))
    }
}

/// `|a - b|_inf / max(|b|_inf, floor)`.
pub fn rel_err(a: &[f64], b: &[f64], floor: f64) -> f64 {
    let diff = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    let scale = b.iter().map(|y| y.abs()).fold(floor, f64::max);
    diff / scale
}
