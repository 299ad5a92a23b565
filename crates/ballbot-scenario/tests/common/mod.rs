//! What the stage and sensor tests share: Kugle's shipped LQR scenario with
//! overrides, and the error of one that must be refused.
#![allow(dead_code)] // each test binary uses its own subset

use ballbot_scenario::{shipped, Spec};

/// Kugle's LQR scenario (`robot-kugle-lqr`) for `seconds`, logging every
/// sample, with the overrides `set` (values as TOML text).
pub fn kugle(seconds: f64, set: &[(&str, &str)]) -> Spec {
    let mut spec = shipped::find("robot-kugle-lqr".as_ref()).unwrap().spec().unwrap();
    spec.set("simulation.duration", seconds).unwrap().set("output.state_rate", "every").unwrap();
    for (path, value) in set {
        spec.set_toml(path, value).unwrap();
    }
    spec
}

/// The error of Kugle's scenario with `set`, as text.
pub fn error(set: &[(&str, &str)]) -> String {
    kugle(1.0, set).resolve().expect_err(&format!("{set:?} must be refused")).to_string()
}
