//! The run summary: what it reports for each model, and its serialised form
//! (the CLI's `--json` and Python's dict).

use std::path::Path;

use ballbot_core::models::ballbot::q;
use ballbot_scenario::log::Messages;
use ballbot_scenario::{run, RunOptions, RunOutcome, RunSummary, Scenario, Spec};

fn scenario(name: &str) -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name);
    Scenario::from_path(&file).unwrap()
}

fn unlogged(s: &Scenario) -> RunSummary {
    run(s, RunOptions::default()).unwrap()
}

#[test]
fn peak_tilt_includes_the_initial_state() {
    // Beyond the fall limit from the start (a scenario changed after it was
    // read): the run falls before its first sample. Its peak tilt used to
    // say 0 deg.
    let mut s = scenario("lqr.toml");
    s.x0 = vec![0.0; s.x0.len()];
    s.x0[q::PSI_X] = 1.2;
    let summary = unlogged(&s);
    assert!(
        matches!(summary.outcome, RunOutcome::Fell { t: 0.0, tilt } if tilt == 1.2),
        "{:?}",
        summary.outcome
    );
    assert_eq!(summary.samples, 0);
    let peak = summary.peak_tilt_deg.expect("a ballbot has a tilt");
    assert!((peak - 1.2f64.to_degrees()).abs() < 1e-9, "{peak}");
    assert!(summary.detail.contains(&format!("tilt {peak:.1} deg")), "{}", summary.detail);
}

/// The largest `tilt_deg` of a log's state messages.
fn logged_peak_tilt(log: &Path) -> f64 {
    let bytes = std::fs::read(log).unwrap();
    Messages::new(&bytes)
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/ballbot/state")
        .map(|m| serde_json::from_slice::<serde_json::Value>(&m.data).unwrap()["tilt_deg"].as_f64().unwrap())
        .fold(0.0, f64::max)
}

#[test]
fn peak_tilt_is_the_largest_tilt_of_every_state_logged() {
    // Open-loop torques tilt the robot further until the end: the final
    // state, logged at the end time, is the most tilted (it used to be left
    // out of the peak).
    let dir = tempfile::tempdir().unwrap();
    for name in ["torque-wheels-1-2.toml", "thesis-torque-wheels-1-3-opposite.toml", "push-recovery.toml"] {
        let mut s = scenario(name);
        s.output.state_period = s.control_period;
        let log = dir.path().join("log.mcap");
        let summary = run(&s, RunOptions { log: Some(&log), ..Default::default() }).unwrap();
        assert_eq!(summary.peak_tilt_deg, Some(logged_peak_tilt(&log)), "{name}");
    }
}

#[test]
fn a_model_without_body_angles_has_no_tilt_or_settling() {
    for name in ["cart-arc.toml", "cart-straight.toml", "cart-turn-in-place.toml", "cart-torque-profile.toml"]
    {
        let summary = unlogged(&scenario(name));
        assert_eq!(summary.outcome, RunOutcome::Completed, "{name}");
        assert!(!summary.has_body_angles() && summary.settling_time.is_none(), "{name}: {summary:?}");
    }
    let summary = unlogged(&scenario("lqr.toml"));
    assert!(summary.has_body_angles() && summary.settling_time.is_some(), "{summary:?}");
}

#[test]
fn the_final_position_error_is_the_distance_from_the_held_target_or_the_reference() {
    // The LQR holds its target: the error is the final position's distance
    // from it.
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/lqr.toml");
    let spec = Spec::from_path(&file).unwrap();
    let moved = spec.with_overrides([("controller.target.x", 0.3)]).unwrap().resolve().unwrap();
    let s = unlogged(&moved);
    let want = (s.final_position[0] - 0.3).hypot(s.final_position[1]);
    assert_eq!(s.final_position_error, Some(want));
    assert!(want < 0.05, "{s:?}");
    // Following a reference: the distance from it at the last sample.
    let s = unlogged(&scenario("track-figure8-lqr-kugle.toml"));
    let error = s.final_position_error.unwrap();
    assert!(error > 0.0 && error <= s.tracking_error_peak.unwrap(), "{s:?}");
    // Open-loop torques hold no position.
    assert_eq!(unlogged(&scenario("torque-wheels-1-2.toml")).final_position_error, None);
}

#[test]
fn the_summary_serialises_to_the_documented_keys() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("cart.mcap");
    let summary =
        run(&scenario("cart-arc.toml"), RunOptions { log: Some(&log), ..Default::default() }).unwrap();
    let json = serde_json::to_value(&summary).unwrap();
    let mut keys: Vec<&str> = json.as_object().unwrap().keys().map(String::as_str).collect();
    keys.sort_unstable();
    let documented = [
        "detail",
        "final_position",
        "final_position_error",
        "final_state",
        "log",
        "log_bytes",
        "outcome",
        "peak_tilt_deg",
        "peak_torque",
        "samples",
        "scenario",
        "settling_time",
        "t_end",
        "tracking_error_peak",
        "tracking_error_rms",
    ];
    assert_eq!(keys, documented);
    assert_eq!(json["scenario"], "cart-arc");
    assert_eq!(json["outcome"], "completed");
    assert_eq!(json["log"], log.display().to_string());
    assert_eq!(json["log_bytes"], std::fs::metadata(&log).unwrap().len());
    assert!(json["peak_tilt_deg"].is_null() && json["settling_time"].is_null());
    assert!(json["tracking_error_rms"].is_null() && json["tracking_error_peak"].is_null());
    assert_eq!(json["final_state"].as_array().unwrap().len(), summary.final_state.len());
    let unlogged = serde_json::to_value(unlogged(&scenario("lqr.toml"))).unwrap();
    assert!(unlogged["log"].is_null() && unlogged["log_bytes"].is_null(), "{unlogged}");
    assert!(unlogged["peak_tilt_deg"].as_f64().unwrap() > 5.0, "{unlogged}");
}

#[cfg(unix)]
#[test]
fn a_log_path_that_is_not_utf8_serialises() {
    use std::os::unix::ffi::OsStrExt;
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join(std::ffi::OsStr::from_bytes(b"log-\xff.mcap"));
    let summary =
        run(&scenario("cart-arc.toml"), RunOptions { log: Some(&log), ..Default::default() }).unwrap();
    let json = serde_json::to_value(&summary).unwrap();
    assert!(json["log"].as_str().unwrap().ends_with("log-\u{fffd}.mcap"), "{json}");
}

#[test]
fn an_interrupted_run_reports_the_settling_it_saw() {
    // The lqr scenario settles near 5.5 s of its 10; stopped at 8 s it has
    // been settled for 2.5 s, and says so, as a completed run does.
    let s = scenario("lqr.toml");
    let full = unlogged(&s);
    let settled = full.settling_time.expect("lqr settles");
    assert!(settled < 8.0, "{settled}");
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let mut stop_at_8 = |t: f64| {
        if t >= 8.0 {
            cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let options = RunOptions { cancel: Some(&cancel), progress: Some(&mut stop_at_8), ..Default::default() };
    let stopped = run(&s, options).unwrap();
    assert!(
        matches!(stopped.outcome, RunOutcome::Interrupted { t } if (8.0..9.0).contains(&t)),
        "{:?}",
        stopped.outcome
    );
    assert_eq!(stopped.settling_time, Some(settled));
    // Stopped before it settled: not settled.
    let cancel = std::sync::atomic::AtomicBool::new(false);
    let mut stop_at_2 = |t: f64| {
        if t >= 2.0 {
            cancel.store(true, std::sync::atomic::Ordering::Relaxed);
        }
    };
    let early =
        run(&s, RunOptions { cancel: Some(&cancel), progress: Some(&mut stop_at_2), ..Default::default() })
            .unwrap();
    assert_eq!(early.settling_time, None);
}
