//! Every shipped robot (`robots/*.toml`, iterated, never named here): the
//! unstable eigenvalue the loader reports (the core's tests check the
//! linearisation itself against an independent planar model for every
//! robot file), its wheel set's symmetry, and balancing from a 0.1 rad tilt
//! under both controllers; and a robot file the project does not ship, run
//! with no code change.

use ballbot_core::control::Linearize;
use ballbot_core::models::ballbot::{q, rate, DEFAULT_WHEELS, STATES};
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams};
use ballbot_robot::{self as robot, Robot};
use ballbot_scenario::log::Messages;
use ballbot_scenario::stability::unstable_eigenvalue;
use ballbot_scenario::{run, RunOptions, RunOutcome, Scenario};
use serde_json::Value;

/// The eigenvalues of the robot's linearisation at the upright, with its
/// wheel set turned by `turn` (rad), sorted by real then imaginary part.
fn eigenvalues(robot: &Robot, turn: f64) -> Vec<(f64, f64)> {
    with_wheel_count!(robot.wheels(), W => {
        let p = robot.params::<W>().unwrap();
        let turned = p.with_wheel_azimuths(p.wheel_azimuths.map(|b| b + turn));
        let model = Ballbot::new(turned).unwrap();
        let (a, _) = model.jacobians(&[0.0; STATES], &[0.0; W]);
        let m = nalgebra::SMatrix::<f64, STATES, STATES>::from_fn(|i, j| a[i][j]);
        let mut e: Vec<(f64, f64)> = m.complex_eigenvalues().iter().map(|e| (e.re, e.im)).collect();
        e.sort_by(|x, y| x.partial_cmp(y).unwrap());
        e
    }, else unreachable!("a shipped robot has 3 to 6 wheels"))
}

#[test]
fn turning_the_wheel_set_leaves_the_eigenvalues_unchanged() {
    for robot in robot::shipped().unwrap() {
        let upright = eigenvalues(&robot, 0.0);
        let scale = upright.iter().fold(1.0f64, |m, (re, im)| m.max(re.abs()).max(im.abs()));
        for turn in [0.3, 1.234_567, -2.0] {
            let turned = eigenvalues(&robot, turn);
            for (a, b) in upright.iter().zip(&turned) {
                let gap = (a.0 - b.0).abs().max((a.1 - b.1).abs());
                assert!(gap < 1e-9 * scale, "{} turned by {turn} rad: {a:?} vs {b:?}", robot.name);
            }
        }
        // The largest is the unstable tilt pole, the one the loader reports.
        let largest = upright.last().unwrap().0;
        assert!((largest - unstable_eigenvalue(&robot)).abs() < 1e-12 * largest, "{}", robot.name);
    }
}

/// A scenario on `robot` (a name or path) from a 0.1 rad tilt about x and a
/// little about y, with `controller` lines; the robot's own torque limit.
fn from_tilt(robot: &str, controller: &str) -> String {
    format!(
        r#"description = "{robot} from a 0.1 rad tilt"
[model]
kind = "ballbot"
robot = "{robot}"
[initial]
q = [0.0, 0.0, 0.1, -0.02, 0.0]
[simulation]
duration = 10.0
integrator = {{ kind = "rk4", dt = 0.0005 }}
[controller]
rate = 1000.0
{controller}
"#
    )
}

/// Full-state LQR with unit weights on `wheels` wheels.
fn lqr(wheels: usize) -> String {
    let ones = |n: usize| vec!["1.0"; n].join(", ");
    format!("kind = \"lqr\"\nstates = \"full\"\nq = [{}]\nr = [{}]", ones(STATES), ones(wheels))
}

/// Pole-placement PID at 1.5 times the unstable eigenvalue.
fn pid(robot: &Robot) -> String {
    let bandwidth = 1.5 * unstable_eigenvalue(robot);
    format!("kind = \"pid\"\ntuning = {{ tilt_bandwidth = {bandwidth}, heading_bandwidth = 4.0 }}")
}

/// Runs `scenario` and checks that the robot is upright (tilt below 1e-3
/// rad) at the end, settled, with no torque beyond its limit.
fn balances(scenario: &Scenario, what: &str) {
    let ballbot_scenario::ModelSpec::Ballbot(robot) = &scenario.model else { panic!("{what}: a ballbot") };
    assert_eq!(scenario.torque_limit, robot.torque_limit, "{what}: the robot's torque limit applies");
    let s = run(scenario, RunOptions::default()).unwrap();
    assert_eq!(s.outcome, RunOutcome::Completed, "{what}: {}", s.detail);
    let x: [f64; STATES] = s.final_state.as_slice().try_into().unwrap();
    let tilt = (x[q::PSI_X].cos() * x[q::PSI_Y].cos()).acos();
    assert!(tilt < 1e-3 && x[rate(q::PSI_X)].abs() < 1e-2, "{what}: final state {x:?}");
    assert!(s.settling_time.is_some(), "{what}: not settled");
    assert!(s.peak_torque <= robot.torque_limit, "{what}: peak torque {} N m", s.peak_torque);
    eprintln!(
        "{what}: settled after {:.3} s, peak torque {:.3} N m",
        s.settling_time.unwrap(),
        s.peak_torque
    );
}

#[test]
fn every_robot_balances_from_a_tenth_of_a_radian_under_lqr_and_pid() {
    for robot in robot::shipped().unwrap() {
        for (kind, controller) in [("lqr", lqr(robot.wheels())), ("pid", pid(&robot))] {
            let text = from_tilt(&robot.name, &controller);
            let scenario = Scenario::parse("robot.toml", "robot", &text).unwrap();
            balances(&scenario, &format!("{} {kind}", robot.name));
        }
    }
}

/// A five-wheel robot the project does not ship: the thesis robot's numbers
/// on five equally spaced wheels at 40 degrees.
fn five_wheels() -> String {
    robot::shipped_text("thesis")
        .unwrap()
        .replace("name = \"thesis\"", "name = \"pentagon\"")
        .replace("[90.0, 0.0, 270.0, 180.0]", "[10.0, 82.0, 154.0, 226.0, 298.0]")
        .replace("zenith_deg = 38.8721", "zenith_deg = 40.0")
        .replace("torque = 10.0", "torque = 6.0")
}

#[test]
fn a_robot_file_given_by_path_runs_with_no_code_change() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("robots")).unwrap();
    std::fs::write(dir.path().join("robots/pentagon.toml"), five_wheels()).unwrap();
    let file = dir.path().join("pentagon-lqr.toml");
    // The path is relative to the scenario's folder, wherever the run starts.
    std::fs::write(&file, from_tilt("robots/pentagon.toml", &lqr(5))).unwrap();
    let scenario = Scenario::from_path(&file).unwrap();
    let ballbot_scenario::ModelSpec::Ballbot(robot) = &scenario.model else { panic!("a ballbot") };
    assert_eq!((robot.name.as_str(), robot.wheels(), robot.torque_limit), ("pentagon", 5, 6.0));
    assert_eq!(robot.azimuths_deg(), [10.0, 82.0, 154.0, 226.0, 298.0]);
    balances(&scenario, "pentagon lqr");
    let pid_file = dir.path().join("pentagon-pid.toml");
    std::fs::write(&pid_file, from_tilt("robots/pentagon.toml", &pid(robot))).unwrap();
    balances(&Scenario::from_path(&pid_file).unwrap(), "pentagon pid");

    // Its log: five wheel speeds, five torques, five wheels in the scene,
    // the robot and its azimuths in the metadata.
    let log = dir.path().join("pentagon.mcap");
    run(&scenario, RunOptions { log: Some(&log), ..Default::default() }).unwrap();
    let bytes = std::fs::read(&log).unwrap();
    let (mut states, mut controls, mut wheel_frames) = (0, 0, std::collections::BTreeSet::new());
    for m in Messages::new(&bytes) {
        let m = m.unwrap();
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        match m.channel.topic.as_str() {
            "/ballbot/state" => {
                states += 1;
                assert_eq!(v["wheel_speeds"].as_array().unwrap().len(), 5);
                let schema: Value = serde_json::from_slice(&m.channel.schema.as_ref().unwrap().data).unwrap();
                assert_eq!(schema["properties"]["wheel_speeds"]["maxItems"], 5);
            }
            "/ballbot/control" => {
                controls += 1;
                assert_eq!(v["applied"].as_array().unwrap().len(), 5);
            }
            "/tf" => {
                if let Some(frame) = v["child_frame_id"].as_str().filter(|f| f.starts_with("wheel_")) {
                    wheel_frames.insert(frame.to_owned());
                }
            }
            _ => {}
        }
    }
    assert!(states > 0 && controls > 0);
    assert_eq!(
        wheel_frames.into_iter().collect::<Vec<_>>(),
        ["wheel_1", "wheel_2", "wheel_3", "wheel_4", "wheel_5"]
    );
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let index = &summary.metadata_indexes[0];
    let metadata = mcap::read::metadata(&bytes, index).unwrap();
    assert_eq!(metadata.metadata["robot"], "pentagon");
    let azimuths: Vec<f64> = serde_json::from_str(&metadata.metadata["wheel_azimuths_deg"]).unwrap();
    assert_eq!(azimuths, [10.0, 82.0, 154.0, 226.0, 298.0]);
}

#[test]
fn scenario_robot_errors_name_the_scenario_key_and_the_robot_file() {
    let dir = tempfile::tempdir().unwrap();
    let broken = five_wheels().replace("wheel_mass = 0.06", "wheel_mass = -0.06");
    std::fs::write(dir.path().join("bad.toml"), broken).unwrap();
    let file = dir.path().join("s.toml");
    std::fs::write(&file, from_tilt("bad.toml", &lqr(5))).unwrap();
    let e = Scenario::from_path(&file).unwrap_err().to_string();
    assert!(
        e.contains("s.toml:4:9: robot: ")
            && e.contains("bad.toml:")
            && e.contains("params.wheel_mass = -0.06: must be positive"),
        "{e}"
    );
    let e = Scenario::parse("s.toml", "s", &from_tilt("nosuch", &lqr(3))).unwrap_err().to_string();
    assert!(e.contains("no robot `nosuch`: expected a shipped robot"), "{e}");
    // Overrides apply on top of the robot and are checked with it.
    let text =
        from_tilt("kugle", &lqr(3)).replace("[initial]", "[model.params]\nwheel_mass = -1.0\n[initial]");
    let e = Scenario::parse("s.toml", "s", &text).unwrap_err().to_string();
    assert!(e.contains("s.toml:6:14: model: invalid parameter `wheel_mass`"), "{e}");
    let text =
        from_tilt("kugle", &lqr(3)).replace("[initial]", "[model.params]\nbody_mass = 20.0\n[initial]");
    let s = Scenario::parse("s.toml", "s", &text).unwrap();
    assert!(s.model.parameters().contains(&("body_mass", 20.0)));
    // A schedule, an explicit gain and r follow the robot's wheel count.
    let e = Scenario::parse("s.toml", "s", &from_tilt("kugle", &lqr(4))).unwrap_err().to_string();
    assert!(e.contains("r has the wrong size: expected 3"), "{e}");
    let schedule = "kind = \"torque_schedule\"\nschedule = [{ t = 0.0, tau = [0.1, 0.0, 0.0, 0.0] }]";
    let e = Scenario::parse("s.toml", "s", &from_tilt("rezero", schedule)).unwrap_err().to_string();
    assert!(e.contains("tau has 4 entries: expected 3 wheel torques"), "{e}");
    let gain = format!(
        "kind = \"lqr\"\ngain = [{}]",
        vec![format!("[{}]", ["0.0"; STATES].join(", ")); 4].join(", ")
    );
    let e = Scenario::parse("s.toml", "s", &from_tilt("kugle", &gain)).unwrap_err().to_string();
    assert!(e.contains("expected 3 rows (one per wheel) of 10"), "{e}");
    // `robot` belongs to the ballbot only.
    let text = from_tilt("kugle", &lqr(4)).replace("kind = \"ballbot\"", "kind = \"thesis\"");
    let e = Scenario::parse("s.toml", "s", &text).unwrap_err().to_string();
    assert!(e.contains("`robot` chooses the robot of kind `ballbot`"), "{e}");
    // Without `robot`: the thesis robot, today's default parameters.
    let text = from_tilt("x", &lqr(DEFAULT_WHEELS)).replace("robot = \"x\"\n", "");
    let s = Scenario::parse("s.toml", "s", &text).unwrap();
    let ballbot_scenario::ModelSpec::Ballbot(r) = &s.model else { panic!() };
    assert_eq!(r.name, robot::DEFAULT);
    assert_eq!(r.params::<DEFAULT_WHEELS>().unwrap(), BallbotParams::<f64>::default());
    assert_eq!(s.torque_limit, r.torque_limit);
}

#[test]
fn an_lqr_on_an_irregular_wheel_set_is_designed_at_its_trim_and_holds_it() {
    // Three wheels bunched on one side: their weight tilts the upright body,
    // which at zero torque is no equilibrium to design a regulator about;
    // the rest state that is one is the trim, tilted.
    let dir = tempfile::tempdir().unwrap();
    let irregular = five_wheels()
        .replace("name = \"pentagon\"", "name = \"lopsided\"")
        .replace("[10.0, 82.0, 154.0, 226.0, 298.0]", "[80.0, 200.0, 325.0]");
    std::fs::write(dir.path().join("lopsided.toml"), irregular).unwrap();
    let file = dir.path().join("s.toml");
    let text = from_tilt("lopsided.toml", &lqr(3));
    std::fs::write(&file, &text).unwrap();
    // By default: at the trim, saying so.
    let s = Scenario::from_path(&file).unwrap();
    assert_eq!(s.notes.len(), 1, "{:?}", s.notes);
    assert!(
        s.notes[0].contains("no upright equilibrium") && s.notes[0].contains("at = \"trim\""),
        "{:?}",
        s.notes
    );
    let trim = s.plant.rest(0.0).expect("an irregular wheel set has a tilted rest");
    let ballbot_scenario::spec::ControllerSpec::Lqr { target, .. } = &s.controller else { panic!("an lqr") };
    assert!(trim[q::PSI_X].abs().max(trim[q::PSI_Y].abs()) > 5e-5, "the trim is tilted: {trim:?}");
    assert_eq!([target[q::PSI_X], target[q::PSI_Y]], [trim[q::PSI_X], trim[q::PSI_Y]]);
    // It holds the trim: settled there, at rest, within its torque limit.
    let summary = run(&s, RunOptions::default()).unwrap();
    assert_eq!(summary.outcome, RunOutcome::Completed, "{}", summary.detail);
    assert!(summary.settling_time.is_some(), "settled at the trim");
    let x = &summary.final_state;
    for i in [q::PSI_X, q::PSI_Y] {
        // Nearer the trim than a tenth of its tilt.
        assert!((x[i] - trim[i]).abs() < 1e-5 && x[rate(i)].abs() < 1e-4, "{i}: {x:?} vs trim {trim:?}");
    }
    assert!(summary.peak_torque <= s.torque_limit);
    // Said in the file: the same plan, with nothing to note.
    let said_file = dir.path().join("said.toml");
    std::fs::write(&said_file, text.replace("rate = 1000.0", "rate = 1000.0\nat = \"trim\"")).unwrap();
    let said = Scenario::from_path(&said_file).unwrap();
    assert!(said.notes.is_empty());
    assert_eq!(said.controller, s.controller);
    // At the upright: refused, the moving state named, the way out given.
    let upright = text.replace("rate = 1000.0", "rate = 1000.0\nat = \"upright\"");
    std::fs::write(&file, upright).unwrap();
    let e = Scenario::from_path(&file).unwrap_err().to_string();
    assert!(e.contains("not an equilibrium: psi_") && e.contains("at = \"trim\""), "{e}");
    assert!(!e.contains("component"), "states are named, not numbered: {e}");
    // `at` is the lqr's; a balanced robot's trim is its upright.
    let e = Scenario::parse(
        "s.toml",
        "s",
        &from_tilt("kugle", &pid(&robot::load("kugle", std::path::Path::new("")).unwrap()))
            .replace("heading_bandwidth = 4.0 }", "heading_bandwidth = 4.0 }\nat = \"trim\""),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("`at`"), "{e}");
    let plain = Scenario::parse("s.toml", "s", &from_tilt("kugle", &lqr(3))).unwrap();
    let trimmed =
        Scenario::parse("s.toml", "s", &from_tilt("kugle", &format!("{}\nat = \"trim\"", lqr(3)))).unwrap();
    assert_eq!(plain.controller, trimmed.controller);
    assert!(plain.notes.is_empty() && trimmed.notes.is_empty());
}
