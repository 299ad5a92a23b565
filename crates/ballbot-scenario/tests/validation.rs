//! Hostile scenario values: what `check` accepts, `run` runs without a
//! panic, a hang or a log that breaks its schemas; transforms logged with
//! the state they come from.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use ballbot_core::models::ballbot::{INPUTS, STATES};
use ballbot_core::{Ballbot, BallbotParams, BallbotState};
use ballbot_scenario::scene::{turn, Quat};
use ballbot_scenario::spec::TILT_HEADING;
use ballbot_scenario::{run, Divergence, RunOptions, RunOutcome, Scenario, ScenarioError};
use serde_json::Value;

fn shipped(name: &str) -> String {
    ballbot_scenario::shipped::text(name.trim_end_matches(".toml")).unwrap().to_owned()
}

/// The shipped scenario `name` with `from` replaced by `to` (which must occur).
fn edited(name: &str, from: &str, to: &str) -> String {
    let text = shipped(name);
    assert!(text.contains(from), "{name} has no {from:?}");
    text.replacen(from, to, 1)
}

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse("edited.toml", "edited", text)
}

/// `edited.toml:LINE:`, the place of the first line of `text` holding `needle`.
fn at_line_of(text: &str, needle: &str) -> String {
    let line = text.lines().position(|l| l.contains(needle)).unwrap_or_else(|| panic!("no {needle:?}"));
    format!("edited.toml:{}:", line + 1)
}

/// The error of a scenario that must be rejected, as `file:line:column: message`.
fn rejected(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => {
            assert!(e.location.is_some(), "no location: {e}");
            e.to_string()
        }
    }
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ballbot-validation-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Every message of a log: topic, log time (ns), JSON.
fn read_log(path: &Path) -> Vec<(String, u64, Value)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), m.log_time, serde_json::from_slice(&m.data).unwrap())
        })
        .collect()
}

/// No schema of the log admits `null`: serde_json writes a non-finite f64 so.
fn has_null(v: &Value) -> bool {
    match v {
        Value::Null => true,
        Value::Array(a) => a.iter().any(has_null),
        Value::Object(o) => o.values().any(has_null),
        _ => false,
    }
}

#[test]
fn a_fall_threshold_that_is_zero_in_radians_is_rejected() {
    for tiny in ["5e-324", "1e-322"] {
        let text = edited("pid-thesis-gains.toml", "max_tilt_deg = 60.0", &format!("max_tilt_deg = {tiny}"));
        let e = rejected(&text);
        assert!(e.contains(&at_line_of(&text, "max_tilt_deg")) && e.contains("max_tilt_deg"), "{e}");
    }
}

#[test]
fn an_initial_tilt_beyond_the_fall_threshold_is_rejected_naming_radians_and_degrees() {
    let pi_0 = "q = [0.0, 0.0, 0.25, -0.25, 0.25]";
    // 1.2 rad (69 deg) is past 60 degrees on both ballbot models; the
    // threshold lowered below the thesis's pi_0 (a tilt of 0.352 rad, 20.2 deg).
    let cases = [
        ("lqr-tilt-heading.toml", pi_0, "q = [0.0, 0.0, 1.2, 0.0, 0.0]"),
        ("thesis-lqr.toml", pi_0, "q = [0.0, 0.0, 0.0, 1.2, 0.0]"),
        ("pid-thesis-gains.toml", "max_tilt_deg = 60.0", "max_tilt_deg = 20.0"),
    ];
    for (name, from, to) in cases {
        let text = edited(name, from, to);
        let e = rejected(&text);
        let line = text.lines().position(|l| l.starts_with("q = ")).unwrap() + 1;
        assert!(e.starts_with(&format!("edited.toml:{line}:")), "{name}: {e}");
        assert!(e.contains("initial tilt") && e.contains("max_tilt_deg"), "{name}: {e}");
        assert!(e.contains(" rad") && e.contains(" deg") && e.contains("radians"), "{name}: {e}");
    }
    // Tilts of a quarter turn or more: degrees, or a turn too many (6.2 rad
    // is -4.8 deg, but a controller would see a 6.2 rad error).
    for (name, at) in [("lqr-tilt-heading.toml", 2), ("thesis-lqr.toml", 3)] {
        for tilt in [5.0, 5.7, 6.0, 6.2, 12.0, -1.6, std::f64::consts::FRAC_PI_2] {
            let mut q = [0.0; 5];
            q[at] = tilt;
            let text = edited(name, pi_0, &format!("q = {q:?}"));
            let e = rejected(&text);
            assert!(
                e.contains("is outside (-pi/2, pi/2)") && e.contains("in radians, not degrees"),
                "{tilt}: {e}"
            );
            let line = text.lines().position(|l| l.starts_with("q = ")).unwrap() + 1;
            assert!(e.starts_with(&format!("edited.toml:{line}:")), "{name}: {e}");
        }
    }
    // Just inside the threshold: accepted, and it runs.
    let text = edited("pid-thesis-gains.toml", "max_tilt_deg = 60.0", "max_tilt_deg = 20.4");
    assert!(parse(&text).is_ok());
}

#[test]
fn a_scenario_file_too_large_or_not_text_is_refused_before_it_is_parsed() {
    let limit = ballbot_robot::MAX_FILE_BYTES as usize;
    let valid = shipped("lqr-tilt-heading.toml");
    let big = tmp("big.toml");
    // Valid TOML all the same: a comment pads it past the limit.
    std::fs::write(&big, format!("{valid}#{}\n", "x".repeat(limit))).unwrap();
    let refused = |path: &Path| match Scenario::from_path(path) {
        Ok(_) => panic!("{} accepted", path.display()),
        Err(e) => e.to_string(),
    };
    let e = refused(&big);
    assert!(e.contains("big.toml") && e.contains(&format!("larger than {limit} bytes")), "{e}");
    let binary = tmp("binary.toml");
    std::fs::write(&binary, [valid.as_bytes(), &[0xff, 0xfe]].concat()).unwrap();
    let e = refused(&binary);
    assert!(e.contains("binary.toml") && e.contains("not UTF-8 text"), "{e}");
    // At the limit it is read.
    std::fs::write(&big, format!("{valid}#{}\n", "x".repeat(limit - valid.len() - 2))).unwrap();
    assert!(Scenario::from_path(&big).is_ok());
}

#[test]
fn a_scenario_changed_after_its_check_is_an_error_of_the_run_not_a_panic() {
    let mut scenario = parse(&shipped("lqr-tilt-heading.toml")).unwrap();
    scenario.max_tilt = 0.0;
    let log = tmp("changed.mcap");
    let e = run(&scenario, RunOptions { log: Some(&log), ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("max tilt"), "{e}");
    assert!(!log.exists() && !log.with_extension("mcap.partial").exists());
}

#[test]
fn huge_durations_and_tiny_steps_are_rejected_with_short_numbers() {
    for (from, to, what) in [
        ("duration = 10.0", "duration = 1.8e308", "overflow"),
        ("duration = 10.0", "duration = 1.7e308", "samples"),
        ("duration = 10.0", "duration = 1e6", "samples"),
        ("dt = 0.0005", "dt = 1e-300", "dt"),
        ("dt = 0.0005", "dt = 1e-10", "dt"),
    ] {
        let e = rejected(&edited("lqr-tilt-heading.toml", from, to));
        assert!(e.contains(what), "{to}: {e}");
        assert!(!e.contains("0000000000"), "{to}: a number printed in full: {e}");
    }
}

#[test]
fn tolerances_the_precision_cannot_meet_are_rejected() {
    let dopri = |tol: &str| {
        edited(
            "lqr-tilt-heading.toml",
            "{ kind = \"rk4\", dt = 0.0005 }",
            &format!("{{ kind = \"dopri5\", {tol} }}"),
        )
    };
    let text = dopri("rtol = 1e-300, atol = 1e-300");
    let e = rejected(&text);
    assert!(e.contains(&at_line_of(&text, "dopri5")) && e.contains("rtol") && e.contains("epsilon"), "{e}");
    assert!(parse(&dopri("rtol = 1e-10, atol = 1e-12")).is_ok());
}

#[test]
fn a_duration_must_be_a_whole_number_of_control_periods() {
    let text = edited("lqr-tilt-heading.toml", "duration = 10.0", "duration = 1.5")
        .replace("rate = 1000.0", "rate = 1.0");
    let e = rejected(&text);
    assert!(e.contains(&at_line_of(&text, "duration = 1.5")) && e.contains("1 s or 2 s"), "{e}");
    // Shipped durations at their rates are fine, also with periods that are
    // not binary fractions.
    let text = edited("lqr-tilt-heading.toml", "rate = 1000.0", "rate = 3.0").replace(", dt = 0.0005", "");
    assert!(parse(&text.replace("duration = 10.0", "duration = 12.0")).is_ok());
    assert!(parse(&text.replace("duration = 10.0", "duration = 0.9")).is_err());
}

#[test]
fn torques_and_impulses_no_robot_can_take_are_rejected() {
    let e =
        rejected(&edited("push-recovery.toml", "impulse = [0.0, -3.0, 0.0]", "impulse = [0.0, -1e300, 0.0]"));
    assert!(e.contains("impulse") && e.contains("-1e300"), "{e}");
    let e = rejected(&edited(
        "torque-wheels-1-2.toml",
        "tau = [0.1, 0.1, 0.0, 0.0]",
        "tau = [0.1, 0.1, 1e308, 0.0]",
    ));
    assert!(e.contains("tau") && e.contains("1e308"), "{e}");
    // A schedule beyond the scenario's own torque limit would be clipped.
    let limited = edited("torque-wheels-1-2.toml", "rate = 1000.0", "rate = 1000.0\ntorque_limit = 0.05");
    let e = rejected(&limited);
    assert!(e.contains("torque_limit") && e.contains("0.1"), "{e}");
    // The shipped disturbances and torques stay well inside.
    for name in ["push-recovery.toml", "torque-wheels-1-2.toml", "cart-torque-profile.toml"] {
        parse(&shipped(name)).unwrap();
    }
}

/// Runs `text` with a log of every sample; the outcome and the messages.
fn run_logged(text: &str, name: &str) -> (RunOutcome, Vec<(String, u64, Value)>) {
    let text = text
        .replace("state_rate = 100.0", "state_rate = 1000.0")
        .replace("scene_rate = 30.0", "scene_rate = 1000.0");
    let log = tmp(name);
    let summary = run(&parse(&text).unwrap(), RunOptions { log: Some(&log), ..Default::default() }).unwrap();
    (summary.outcome, read_log(&log))
}

#[test]
fn a_run_whose_numbers_overflow_stops_as_diverged_and_logs_only_finite_samples() {
    // A heading rate of 1e155 rad/s: a finite state whose kinetic energy
    // overflows. It used to be logged as `"kinetic": null` at t = 0.
    let spinning = edited(
        "lqr-tilt-heading.toml",
        "q_dot = [0.0, 0.0, 0.0, 0.0, 0.0]",
        "q_dot = [0.0, 0.0, 0.0, 0.0, 1e155]",
    );
    // An explicit gain of 1e150 with a torque limit far above it (a file
    // without one gets the robot's): a finite command that makes the state
    // non-finite within one period (its /tf used to be logged with that
    // state, as nulls, at t = 0).
    let row = format!("[{}]", ["1e150"; TILT_HEADING.len()].join(", "));
    let gain = format!("gain = [{}]", vec![row; INPUTS].join(", "));
    let strong = edited(
        "lqr-tilt-heading.toml",
        "q = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]\nr = [1.0, 1.0, 1.0, 1.0]",
        &gain,
    )
    .replace("torque_limit = 10.0\n", "torque_limit = 1e300\n");
    for (text, name, diverged_at) in [(spinning, "spinning.mcap", 0.0), (strong, "strong.mcap", 1e-3)] {
        let (outcome, msgs) = run_logged(&text, name);
        assert_eq!(outcome, RunOutcome::Diverged { t: diverged_at, cause: Divergence::NonFinite }, "{name}");
        // Without a log the run checks the same numbers, and ends the same.
        let unlogged = run(&parse(&text).unwrap(), RunOptions::default()).unwrap();
        assert_eq!(unlogged.outcome, outcome, "{name} without a log");
        let kinds: Vec<&Value> =
            msgs.iter().filter(|(t, _, _)| t == "/ballbot/events").map(|(_, _, v)| &v["kind"]).collect();
        assert_eq!(kinds, ["start", "end"], "{name}");
        for (topic, ns, v) in &msgs {
            assert!(!has_null(v), "{name}: {topic} at {ns} ns: {v}");
            assert!(
                *ns as f64 <= diverged_at * 1e9 + 0.5,
                "{name}: {topic} at {ns} ns, after the divergence"
            );
        }
    }
}

/// The ball's orientation from the logged states alone: rotations by the
/// mean of consecutive angular velocities over each period.
fn ball_orientations(model: &Ballbot<f64>, states: &[[f64; STATES]], dt: f64) -> Vec<Quat> {
    let mut q = Quat::identity();
    let mut out = vec![q];
    for w in states.windows(2) {
        let (a, b) = (model.ball_angular_velocity(&w[0]), model.ball_angular_velocity(&w[1]));
        let mean: [f64; 3] = core::array::from_fn(|i| 0.5 * (a[i] + b[i]));
        q = turn(mean, dt) * q;
        out.push(q);
    }
    out
}

/// The ballbot's coordinates as its state message names them.
const COORDINATES: [&str; STATES / 2] = ["x", "y", "psi_x", "psi_y", "psi_z"];

/// The logged states `(ns, x)`, each time once, and the ball's logged
/// orientations `(ns, [x, y, z, w])` of a run's messages.
type StatesAndBalls = (Vec<(u64, [f64; STATES])>, Vec<(u64, [f64; 4])>);

fn states_and_balls(msgs: &[(String, u64, Value)]) -> StatesAndBalls {
    let number = |v: &Value| v.as_f64().unwrap();
    let mut states: Vec<(u64, [f64; STATES])> = msgs
        .iter()
        .filter(|(topic, _, _)| topic == "/ballbot/state")
        .map(|(_, ns, v)| {
            let coordinates = |key: &str| COORDINATES.map(|k| number(&v[key][k]));
            (*ns, BallbotState { q: coordinates("q"), q_dot: coordinates("q_dot") }.to_array())
        })
        .collect();
    // The final state is logged once more at the end time.
    states.dedup_by_key(|(ns, _)| *ns);
    let balls = msgs
        .iter()
        .filter(|(topic, _, v)| topic == "/tf" && v["child_frame_id"] == "ball")
        .map(|(_, ns, v)| (*ns, ["x", "y", "z", "w"].map(|k| number(&v["rotation"][k]))))
        .collect();
    (states, balls)
}

/// `1 - |q . r|`: zero when the unit quaternions are the same rotation.
fn apart(q: &[f64; 4], r: &Quat) -> f64 {
    1.0 - q.iter().zip(r.coords.iter()).map(|(a, b)| a * b).sum::<f64>().abs()
}

/// An impulse changes the state between two periods: over the period that
/// starts at it, the scene turns the ball by the rates after the impulse,
/// not by those the last period ended with.
#[test]
fn the_ball_turns_by_the_rates_after_an_impulse() {
    let text = shipped("push-recovery.toml")
        .replace("duration = 12.0", "duration = 0.5")
        .replace("t = 2.0", "t = 0.1")
        .replace("t = 6.0", "t = 0.25")
        .replace("impulse = [0.0, -3.0, 0.0]", "impulse = [2.0, -3.0, 0.0]")
        + "\n[output]\nstate_rate = 1000.0\nscene_rate = 1000.0\n";
    let (outcome, msgs) = run_logged(&text, "tf-kick.mcap");
    assert_eq!(outcome, RunOutcome::Completed);
    let dt = parse(&text).unwrap().control_period;
    let kick = msgs.iter().find(|(topic, _, v)| topic == "/ballbot/events" && v["kind"] == "impulse");
    let kick = kick.expect("the impulse is logged").1;
    let (states, balls) = states_and_balls(&msgs);
    let model = Ballbot::new(BallbotParams::default()).unwrap();
    let mut compared = 0;
    for (s, b) in states.windows(2).zip(balls.windows(2)).filter(|(s, _)| s[0].0 >= kick) {
        assert_eq!((s[0].0, s[1].0), (b[0].0, b[1].0), "a state and a transform apart");
        let (w0, w1) = (model.ball_angular_velocity(&s[0].1), model.ball_angular_velocity(&s[1].1));
        let mean: [f64; 3] = core::array::from_fn(|i| 0.5 * (w0[i] + w1[i]));
        let [x, y, z, w] = b[0].1;
        let start = Quat::new_unchecked(nalgebra::Quaternion::new(w, x, y, z));
        let expected = turn(mean, dt) * start;
        assert!(apart(&b[1].1, &expected) < 1e-12, "t = {} ns: {:?} vs {:?}", b[1].0, b[1].1, expected);
        compared += 1;
    }
    assert!(compared > 200, "{compared}");
}

#[test]
fn transforms_are_logged_at_the_time_of_their_state() {
    let text = shipped("lqr-tilt-heading.toml").replace("duration = 10.0", "duration = 0.5");
    let (outcome, msgs) = run_logged(&text, "tf.mcap");
    assert_eq!(outcome, RunOutcome::Completed);
    let dt = parse(&text).unwrap().control_period;
    let (states, balls) = states_and_balls(&msgs);
    let model = Ballbot::new(BallbotParams::default()).unwrap();
    let x: Vec<[f64; STATES]> = states.iter().map(|(_, x)| *x).collect();
    let expected = ball_orientations(&model, &x, dt);
    assert_eq!(balls.first().map(|b| b.1), Some([0.0, 0.0, 0.0, 1.0]), "the ball turned before t = 0");
    let mut compared = 0;
    for (ns, q) in &balls {
        let k = states.iter().position(|(t, _)| t == ns).expect("a transform without a state");
        assert!(
            apart(q, &expected[k]) < 1e-12,
            "t = {ns} ns: logged {q:?}, from the states {:?}",
            expected[k]
        );
        compared += 1;
    }
    assert!(compared > 400, "{compared}");
}

#[test]
fn a_stop_request_is_seen_inside_a_long_control_period() {
    // One control period of a second in a million RK4 steps: minutes in a
    // debug build. The request must stop the run inside the first period.
    let text =
        edited("lqr-tilt-heading.toml", "rate = 1000.0", "rate = 1.0").replace("dt = 0.0005", "dt = 1e-6");
    let scenario = parse(&text).unwrap();
    let cancel = AtomicBool::new(false);
    let summary = std::thread::scope(|s| {
        s.spawn(|| {
            std::thread::sleep(Duration::from_millis(200));
            cancel.store(true, Ordering::Relaxed);
        });
        run(&scenario, RunOptions { cancel: Some(&cancel), ..Default::default() }).unwrap()
    });
    assert_eq!(summary.outcome, RunOutcome::Interrupted { t: 0.0 });
    assert_eq!(summary.samples, 0);
}

#[test]
fn a_wrongly_typed_huge_number_is_named_in_exponent_form() {
    // Found by the fuzzer: serde spelled f64::MAX out in 309 digits.
    let text = edited("lqr-tilt-heading.toml", "[output]\n", "[output]\npath = 1.7976931348623157e308\n");
    let message = rejected(&text);
    assert!(message.contains("1.7976931348623157e308"), "{message}");
    assert!(!message.contains("179769313486231570000"), "{message}");
}

#[test]
fn the_tilt_heading_states_have_the_command_lines_spelling_too() {
    let snake = parse(&shipped("thesis-lqr.toml")).unwrap();
    let kebab = parse(&edited("thesis-lqr.toml", "\"tilt_heading\"", "\"tilt-heading\"")).unwrap();
    let (
        ballbot_scenario::spec::ControllerSpec::Lqr { gain: a, .. },
        ballbot_scenario::spec::ControllerSpec::Lqr { gain: b, .. },
    ) = (&snake.controller, &kebab.controller)
    else {
        panic!("both are LQR")
    };
    assert_eq!(a, b);
}

#[test]
fn messages_say_what_to_write() {
    // The integrator's kind alone is its short form.
    let short = parse(&edited(
        "lqr-tilt-heading.toml",
        "integrator = { kind = \"rk4\", dt = 0.0005 }",
        "integrator = \"rk4\"",
    ))
    .unwrap();
    let table = parse(&edited(
        "lqr-tilt-heading.toml",
        "integrator = { kind = \"rk4\", dt = 0.0005 }",
        "integrator = { kind = \"rk4\" }",
    ))
    .unwrap();
    assert_eq!(short.integrator, table.integrator);
    for bad in ["integrator = 3", "integrator = [\"rk4\"]"] {
        let e =
            rejected(&edited("lqr-tilt-heading.toml", "integrator = { kind = \"rk4\", dt = 0.0005 }", bad));
        assert!(e.contains("expected an integrator: \"rk4\", \"dopri5\" or a table"), "{bad}: {e}");
        assert!(!e.contains("Raw"), "no internal names: {e}");
    }
    let e = rejected(&edited(
        "lqr-tilt-heading.toml",
        "integrator = { kind = \"rk4\", dt = 0.0005 }",
        "integrator = \"euler\"",
    ));
    assert!(e.contains("unknown variant `euler`, expected `rk4` or `dopri5`"), "{e}");
    // A table written twice names itself.
    let e = rejected(&format!("{}\n[simulation]\nduration = 1.0\n", shipped("lqr-tilt-heading.toml")));
    assert!(e.contains("duplicate key `simulation`"), "{e}");
    // A pid without its gains, with both kinds, with half of them.
    let tuning = "tuning = { tilt_bandwidth = 8.0, heading_bandwidth = 4.0 }";
    let e = rejected(&edited("pid.toml", tuning, ""));
    assert!(e.contains("pid needs its gains: `tuning`"), "{e}");
    let gains = "tilt = { kp = 1.0 }\nheading = { kp = 1.0 }";
    let e = rejected(&edited("pid.toml", tuning, &format!("{tuning}\n{gains}")));
    assert!(e.contains("not both"), "{e}");
    let e = rejected(&edited("pid.toml", tuning, "tilt = { kp = 1.0 }"));
    assert!(e.contains("needs both `tilt` and `heading`"), "{e}");
}
