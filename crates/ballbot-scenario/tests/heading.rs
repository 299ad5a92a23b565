//! A heading is the same after a whole turn: a robot started at 6.2 rad
//! (a whole turn less 0.08 rad) turns the short way to its target, with
//! the LQR and with the PID, and is reported settled there.

use std::f64::consts::TAU;

use ballbot_core::models::ballbot::q;
use ballbot_scenario::{run, shipped, RunOptions, RunOutcome};

/// Runs `name` from a heading of `heading` (rad), a 0.05 rad tilt and at
/// rest; returns the final heading (rad) and the settling time (s).
fn turn(name: &str, heading: f64) -> (f64, Option<f64>) {
    let mut spec = shipped::find(name.as_ref()).unwrap().spec().unwrap();
    spec.set(&format!("initial.q[{}]", q::PSI_Z), heading).unwrap();
    spec.set(&format!("initial.q[{}]", q::PSI_X), 0.05).unwrap();
    spec.set(&format!("initial.q[{}]", q::PSI_Y), 0.0).unwrap();
    spec.set("simulation.duration", 8.0).unwrap();
    let summary = run(&spec.resolve().unwrap(), RunOptions::default()).unwrap();
    assert_eq!(summary.outcome, RunOutcome::Completed, "{name}: {}", summary.detail);
    (summary.final_state[q::PSI_Z], summary.settling_time)
}

#[test]
fn a_heading_past_half_a_turn_is_corrected_the_short_way_round() {
    for name in ["robot-kugle-lqr", "robot-rezero-pid", "pid"] {
        for start in [6.2, -6.2, 2.0 * TAU + 0.2, -TAU - 0.2] {
            let nearest = (start / TAU).round() * TAU;
            let (end, settled) = turn(name, start);
            assert!(
                (end - nearest).abs() < 1e-2,
                "{name} from {start} rad ends at {end} rad: expected the whole turn {nearest} rad"
            );
            assert!(settled.is_some(), "{name} from {start} rad is settled at {end} rad");
        }
    }
}
