//! What the stage and sensor tests share: Kugle's shipped LQR scenario with
//! overrides, the error of one that must be refused, the check that a
//! batch gives each plan the summary it has alone, whether plans balance,
//! and logged rows as model arrays.
#![allow(dead_code)] // each test binary uses its own subset

use ballbot_batch::{Isa, Never};
use ballbot_scenario::{run, run_batch, shipped, RunOptions, Scenario, Spec};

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

/// That the closed-loop batch of `plans`, in every instruction set of this
/// CPU, gives each the summary of running it alone, to the bit (every
/// number in its exact `Debug` form).
pub fn batch_equals_alone(plans: &[&Scenario]) {
    for isa in Isa::detected() {
        for (plan, result) in plans.iter().zip(run_batch(plans, isa, &mut Never).unwrap()) {
            let alone = run(plan, RunOptions::default()).unwrap();
            assert_eq!(format!("{:?}", result.unwrap()), format!("{alone:?}"), "{isa:?}");
        }
    }
}

/// Whether each plan runs its whole duration without falling, run as one
/// closed-loop batch.
pub fn balances(plans: &[Scenario]) -> Vec<bool> {
    let refs: Vec<&Scenario> = plans.iter().collect();
    run_batch(&refs, Isa::widest(), &mut Never)
        .unwrap()
        .into_iter()
        .map(|r| r.unwrap().outcome.is_completed())
        .collect()
}

/// A logged row as the array a model takes (its length from the use).
pub fn row<const K: usize>(v: &[f64]) -> [f64; K] {
    v.try_into().unwrap_or_else(|_| panic!("a row of {} numbers, expected {K}", v.len()))
}
