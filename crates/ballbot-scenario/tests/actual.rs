//! `[model.actual]`: the robot simulated differs from the one the
//! controller, estimator and reference are designed on.

use std::path::Path;

use ballbot_scenario::spec::ControllerSpec;
use ballbot_scenario::{run, RunOptions, Spec};

fn spec(name: &str) -> Spec {
    Spec::from_path(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(format!("{name}.toml")))
        .unwrap()
}

fn body_mass(spec: &Spec) -> f64 {
    let plan = spec.resolve().unwrap();
    plan.model.parameters().into_iter().find(|(n, _)| *n == "body_mass").unwrap().1
}

fn gain(c: &ControllerSpec) -> Vec<[f64; 10]> {
    match c {
        ControllerSpec::Lqr { gain, .. } => gain.clone(),
        other => panic!("not an LQR: {other:?}"),
    }
}

#[test]
fn an_actual_robot_equal_to_the_believed_one_changes_no_bit() {
    let nominal = spec("robot-kugle-lqr");
    let m = body_mass(&nominal);
    let same = nominal.clone().with_overrides([("model.actual.body_mass", m)]).unwrap();
    let (a, b) = (nominal.resolve().unwrap(), same.resolve().unwrap());
    assert!(b.design.is_some());
    let (ra, rb) = (run(&a, RunOptions::default()).unwrap(), run(&b, RunOptions::default()).unwrap());
    assert_eq!(format!("{:?}", ra.final_state), format!("{:?}", rb.final_state));
}

#[test]
fn the_controller_is_designed_on_the_believed_robot_and_the_plant_is_the_actual_one() {
    let nominal = spec("robot-kugle-lqr");
    let m = body_mass(&nominal);
    let heavier = 1.3 * m;
    let actual =
        nominal.clone().with_overrides([("model.actual.body_mass", heavier)]).unwrap().resolve().unwrap();
    let believed = nominal.resolve().unwrap();
    let known =
        nominal.clone().with_overrides([("model.params.body_mass", heavier)]).unwrap().resolve().unwrap();
    // The gain is the believed robot's, not the heavier one's.
    assert_eq!(gain(&actual.controller), gain(&believed.controller));
    assert_ne!(gain(&actual.controller), gain(&known.controller));
    // The plant is the heavier robot: the run is neither of the others.
    let end = |s| format!("{:?}", run(s, RunOptions::default()).unwrap().final_state);
    let (e_actual, e_believed, e_known) = (end(&actual), end(&believed), end(&known));
    assert_ne!(e_actual, e_believed);
    assert_ne!(e_actual, e_known);
    // The log says both.
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("actual.mcap");
    run(&actual, RunOptions { log: Some(&log), ..Default::default() }).unwrap();
    let bytes = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let metadata = mcap::read::metadata(&bytes, &summary.metadata_indexes[0]).unwrap().metadata;
    let params: serde_json::Value = serde_json::from_str(&metadata["parameters"]).unwrap();
    let design: serde_json::Value = serde_json::from_str(&metadata["design_parameters"]).unwrap();
    assert_eq!(params["body_mass"], heavier);
    assert_eq!(design["body_mass"], m);
}

#[test]
fn the_estimator_is_designed_on_the_believed_robot_too() {
    // Kugle's sim2real loop (Kalman filter on the believed model) still
    // balances a body 10 % heavier than it believes.
    let nominal = spec("sim2real-kugle");
    let m = body_mass(&nominal);
    let off = nominal.with_overrides([("model.actual.body_mass", 1.1 * m)]).unwrap().resolve().unwrap();
    let s = run(&off, RunOptions::default()).unwrap();
    assert!(s.outcome.is_completed(), "{s:?}");
}

#[test]
fn a_bad_actual_value_is_an_error_at_its_place() {
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/robot-kugle-lqr.toml"))
            .unwrap();
    for (table, says) in [
        ("[model.actual]\nbody_mas = 10.0\n", "unknown parameter `body_mas`"),
        ("[model.actual]\nbody_mass = -1.0\n", "body_mass"),
    ] {
        let text = format!("{text}\n{table}");
        let line = text.lines().count();
        let e = Spec::parse("k.toml", "k", &text).unwrap().resolve().unwrap_err().to_string();
        assert!(e.starts_with(&format!("k.toml:{line}:")) && e.contains(says), "{e}");
    }
}
