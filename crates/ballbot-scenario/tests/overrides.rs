//! Overrides by path: every public path of a scenario can be set, the plan
//! resolved from a spec with an override equals the one resolved from the
//! TOML edited by hand, and a bad value or an unknown path is an error that
//! names the path and the rule.

use ballbot_core::BallbotParams;
use ballbot_scenario::{shipped, Scenario, Spec};

fn spec(name: &str) -> Spec {
    shipped::find(name.as_ref()).unwrap().spec().unwrap()
}

fn text(name: &str) -> String {
    shipped::text(name).unwrap().to_owned()
}

/// `name`'s text with `from` replaced by `to` (which must occur), resolved.
fn edited(name: &str, from: &str, to: &str) -> Scenario {
    let t = text(name);
    assert!(t.contains(from), "{name} has no {from:?}");
    Scenario::parse(&format!("scenarios/{name}.toml"), name, &t.replacen(from, to, 1)).unwrap()
}

/// `plan` as resolved from the edited text: the same but for the text and
/// the overrides it records.
fn same_plan(mut overridden: Scenario, by_hand: &Scenario) {
    assert!(!overridden.overrides.is_empty());
    overridden.text.clone_from(&by_hand.text);
    overridden.overrides.clone_from(&by_hand.overrides);
    assert_eq!(&overridden, by_hand);
}

#[test]
fn an_override_resolves_to_the_plan_of_the_edited_file() {
    let cases: [(&str, &str, toml::Value, &str, &str); 12] = [
        (
            "lqr",
            "initial.q[2]",
            0.1.into(),
            "q = [0.0, 0.0, 0.25, -0.25, 0.25]",
            "q = [0.0, 0.0, 0.1, -0.25, 0.25]",
        ),
        (
            "lqr-tilt-heading",
            "controller.q[3]",
            10.into(),
            "q = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
            "q = [1.0, 1.0, 1.0, 10, 1.0, 1.0]",
        ),
        ("lqr", "simulation.duration", 2.0.into(), "duration = 10.0", "duration = 2.0"),
        ("lqr", "controller.rate", 500.0.into(), "rate = 1000.0", "rate = 500.0"),
        ("lqr", "controller.torque_limit", 4.5.into(), "torque_limit = 10.0", "torque_limit = 4.5"),
        (
            "lqr-tilt-heading",
            "controller.discrete",
            true.into(),
            "states = \"tilt_heading\"",
            "states = \"tilt_heading\"\ndiscrete = true",
        ),
        (
            "push-recovery",
            "disturbance[1].impulse[1]",
            (-2.0).into(),
            "impulse = [0.0, -3.0, 0.0]",
            "impulse = [0.0, -2.0, 0.0]",
        ),
        ("push-recovery", "disturbance[0].t", 3.0.into(), "t = 2.0", "t = 3.0"),
        (
            "pid",
            "controller.tuning.tilt_bandwidth",
            9.0.into(),
            "tilt_bandwidth = 8.0",
            "tilt_bandwidth = 9.0",
        ),
        ("robot-kugle-lqr", "model.robot", "rezero".into(), "robot = \"kugle\"", "robot = \"rezero\""),
        ("lqr", "simulation.integrator.dt", 0.001.into(), "dt = 0.0005", "dt = 0.001"),
        (
            "lqr",
            "description",
            "another".into(),
            "description = \"Full-state LQR on the thesis robot, Q = I10, R = I4, from the thesis's pi_0: balances and holds its spot\"",
            "description = \"another\"",
        ),
    ];
    for (name, path, value, from, to) in cases {
        let mut s = spec(name);
        // The second override of a path wins.
        s.set(path, value.clone()).unwrap().set(path, value).unwrap();
        let overridden = s.resolve().unwrap_or_else(|e| panic!("{name} {path}: {e}"));
        same_plan(overridden, &edited(name, from, to));
    }
    // Keys the file does not have are added, with their tables.
    let mut s = spec("lqr");
    s.set("model.params.body_mass", 12.0).unwrap().set("output.state_rate", 50.0).unwrap();
    // (lqr.toml has an [output] table: the override replaces its value.)
    let by_hand = text("lqr")
        .replacen("kind = \"ballbot\"", "kind = \"ballbot\"\nparams = { body_mass = 12.0 }", 1)
        .replacen("state_rate = 100.0", "state_rate = 50.0", 1);
    same_plan(s.resolve().unwrap(), &Scenario::parse("scenarios/lqr.toml", "lqr", &by_hand).unwrap());
}

#[test]
fn every_parameter_of_every_model_can_be_set() {
    for (name, names) in [
        ("lqr", BallbotParams::<f64>::NAMES.to_vec()),
        ("thesis-lqr", ballbot_core::ThesisParams::<f64>::NAMES.to_vec()),
        ("cart-arc", ballbot_core::models::cart::CartParams::<f64>::NAMES.to_vec()),
    ] {
        let base = spec(name).resolve().unwrap();
        for (i, param) in names.iter().enumerate() {
            let value = base.model.parameters()[i].1 * 0.99;
            let mut s = spec(name);
            s.set(&format!("model.params.{param}"), value).unwrap();
            let plan = s.resolve().unwrap_or_else(|e| panic!("{name}: {param} x 0.99: {e}"));
            assert_eq!(plan.model.parameters()[i], (*param, value), "{name}");
        }
    }
}

#[test]
fn a_bad_value_or_path_is_an_error_naming_the_path_and_the_rule() {
    let cases: [(&str, toml::Value, &str); 8] = [
        (
            "model.params.body_mass",
            (-1.0).into(),
            "model.params.body_mass: model: invalid parameter `body_mass` = -1: must be positive",
        ),
        ("model.params.bodymass", 4.0.into(), "model.params.bodymass: unknown parameter `bodymass`"),
        ("nope.x", 1.into(), "nope.x: unknown field `nope`"),
        (
            "simulation.duration",
            "long".into(),
            "simulation.duration: invalid type: string \"long\", expected f64",
        ),
        (
            "simulation.duration",
            0.0.into(),
            "simulation.duration: duration = 0: expected a positive time in seconds",
        ),
        (
            "controller.rate",
            (-5.0).into(),
            "controller.rate: controller rate (Hz) = -5: expected a positive number",
        ),
        (
            "initial.q[2]",
            6.2.into(),
            "initial.q[2]: q: the tilt psi_x = 6.2 rad (355.2 deg) is outside (-pi/2, pi/2)",
        ),
        ("model.params.contact_zenith", 40.0.into(), "40 looks like degrees"),
    ];
    for (path, value, expected) in cases {
        let mut s = spec("lqr");
        let e = s.set(path, value).and_then(|s| s.resolve()).map(|_| ()).unwrap_err();
        assert!(e.to_string().contains(expected), "{path}: {e}");
        assert!(e.location.is_none(), "an override has no place in the file: {e}");
    }
    // Path errors at once, when set.
    for (path, expected) in [
        ("initial.q[9]", "index 9 is out of range: `q` has 5 entries"),
        ("initial.q[0].x", "`q` is float with no key `x`"),
        ("a..b", "is no scenario path"),
        ("description[0]", "not an array to index with [0]"),
    ] {
        let e = spec("lqr").set(path, 1.0).map(|_| ()).unwrap_err();
        assert!(e.to_string().contains(expected), "{path}: {e}");
    }
    // An entry of an array the file does not have cannot be set alone.
    let e = spec("push-recovery").set("initial.q[2]", 0.1).map(|_| ()).unwrap_err();
    assert!(e.to_string().contains("has no `q` to set an entry of: set the whole `q`"), "{e}");
    // The file's own errors keep their place.
    let e = Spec::parse("x.toml", "x", "description = 1\n").unwrap().resolve().unwrap_err();
    assert_eq!(e.location.map(|l| l.line), Some(1), "{e}");
}

#[test]
fn text_values_take_toml_and_bare_words() {
    let mut s = spec("robot-kugle-lqr");
    s.set_toml("model.robot", "rezero").unwrap().set_toml("initial.q", "[0, 0, 0.05, 0, 0]").unwrap();
    let plan = s.resolve().unwrap();
    assert_eq!(plan.x0[2], 0.05);
    let ballbot_scenario::ModelSpec::Ballbot(robot) = &plan.model else { panic!("a ballbot") };
    assert_eq!(robot.name, "rezero");
    assert_eq!(s.overrides()[0].value, "\"rezero\"");
}

#[test]
fn weights_that_reward_a_state_are_refused_in_the_design() {
    for (path, expected) in [
        ("controller.q[0]", "Q must be positive semidefinite"),
        ("controller.r[1]", "R must be positive definite"),
    ] {
        let mut s = spec("lqr");
        let e = s.set(path, -1.0).and_then(|s| s.resolve()).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(expected), "{path}: {e}");
        assert!(e.contains(path.split('[').next().unwrap()), "{path}: the message names the weights: {e}");
    }
}
