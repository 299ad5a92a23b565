//! The physics every wheel set must obey, each law one check generic over
//! the wheel count `W`, run on every robot of [`each_robot`]: Kugle and
//! Rezero (three wheels), a turned three-wheel set, the thesis robot with
//! three, four and five equally spaced wheels, and irregular sets of three
//! and five wheels.
//!
//! The laws: `M` symmetric positive definite with `T = 1/2 q_dot^T M
//! q_dot`; the power balance `d(T + V)/dt = sum_i tau_i theta_i_dot`;
//! energy conserved without torque; the direction each wheel's torque
//! drives the body and the ball, predicted from its axle; turning the
//! wheel set is turning the heading; f32 agrees with f64.

mod common;

use ballbot_core::models::ballbot::{q, BallbotState, DOF, STATES};
use ballbot_core::{Ballbot, BallbotParams, Dynamics};
#[cfg(feature = "irregular-wheels")]
use common::ballbot_params;
use common::dual::Dual;
use common::laws::{energy_drift, mass_matrix_law};
use common::robots::{each_robot, RobotCheck};
use common::{ballbot_state, config, rel_err};
use proptest::array::uniform;
use proptest::prelude::*;
use proptest::test_runner::{TestCaseError, TestRunner};

/// Runs `test` on `cases` values of `strategy` (the fixed seed of
/// [`config`]), panicking with `name` and the shrunk counterexample.
fn for_cases<S: Strategy>(
    name: &str,
    cases: u32,
    strategy: S,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) {
    let mut runner = TestRunner::new(config(cases));
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{name}: {e}");
    }
}

/// Wheel torques within +-1 N m.
fn torques<const W: usize>() -> impl Strategy<Value = [f64; W]> {
    uniform(-1.0..1.0)
}

fn model<const W: usize>(name: &str, p: &BallbotParams<f64, W>) -> Ballbot<f64, W> {
    Ballbot::new(*p).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `d(T + V)/dt = sum_i tau_i theta_i_dot` at `x`, `d/dt` exactly on dual
/// numbers moving along `x_dot`, to 1e-10 of the largest of the terms
/// that cancel.
fn power_law<const W: usize>(
    p: &BallbotParams<f64, W>,
    x: &[f64; STATES],
    tau: &[f64; W],
) -> Result<(), TestCaseError> {
    let model = Ballbot::new(*p).unwrap();
    let dual = Ballbot::new(p.map(|v| Dual::new(v, 0.0))).unwrap();
    let x_dot = model.derivative(0.0, x, tau);
    let power: f64 = model.wheel_speeds(x).iter().zip(tau).map(|(w, t)| w * t).sum();
    let xd: [Dual; STATES] = core::array::from_fn(|i| Dual::new(x[i], x_dot[i]));
    let (t, v) = dual.energy(&xd);
    let scale = t.d.abs().max(v.d.abs()).max(power.abs());
    let rate = t.d + v.d;
    prop_assert!(
        (rate - power).abs() <= 1e-10 * scale,
        "dE/dt {} vs power {} (scale {})",
        rate,
        power,
        scale
    );
    Ok(())
}

struct MassMatrix;

impl RobotCheck for MassMatrix {
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let model = model(name, p);
        for_cases(name, 100, ballbot_state(), |x| mass_matrix_law(&model, &x));
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy() {
    each_robot(&MassMatrix);
}

struct PowerBalance;

impl RobotCheck for PowerBalance {
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        model(name, p);
        for_cases(name, 100, (ballbot_state(), torques::<W>()), |(x, tau)| power_law(p, &x, &tau));
    }
}

#[test]
fn power_balance_holds_at_random_states() {
    each_robot(&PowerBalance);
}

/// Random robots ([`ballbot_params`]) with `W` wheels at random azimuths
/// that span the plane (almost all irregular).
#[cfg(feature = "irregular-wheels")]
fn random_wheel_set<const W: usize>() -> impl Strategy<Value = BallbotParams<f64, W>> {
    (ballbot_params(), uniform::<_, W>(0.0..std::f64::consts::TAU))
        .prop_map(|(p, b)| p.with_wheel_azimuths(b))
        .prop_filter("wheels that span the plane", |p| p.validate().is_ok())
}

/// The mass matrix and power laws on random robots with random sets of `W`
/// wheels, `cases` of each.
#[cfg(feature = "irregular-wheels")]
fn random_robots_obey_the_laws<const W: usize>(cases: u32) {
    let name = format!("random robots with {W} wheels");
    let robot_state = (random_wheel_set::<W>(), ballbot_state(), torques::<W>());
    for_cases(&name, cases, robot_state, |(p, x, tau)| {
        mass_matrix_law(&Ballbot::new(p).unwrap(), &x)?;
        power_law(&p, &x, &tau)
    });
}

#[cfg(feature = "irregular-wheels")]
#[test]
fn random_wheel_sets_of_three_four_and_five_wheels_obey_the_laws() {
    random_robots_obey_the_laws::<3>(200);
    random_robots_obey_the_laws::<4>(100);
    random_robots_obey_the_laws::<5>(100);
}

struct EnergyConservation;

impl RobotCheck for EnergyConservation {
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let model = model(name, p);
        let x0 = [0.1, -0.2, 0.15, -0.1, 0.3, 0.4, -0.3, 0.8, -0.5, 1.2];
        let (worst, _, x) = energy_drift(&model, &x0);
        eprintln!("{name}: energy drift over 2 s {worst:e} relative");
        assert!(worst < 1e-8, "{name}: drift {worst:e}");
        // The motion is not trivial: the robot fell noticeably.
        assert!((x[q::PSI_X] - x0[q::PSI_X]).abs() > 0.1, "{name}: {x:?}");
        for_cases(name, 3, ballbot_state(), |x0| {
            let (worst, _, _) = energy_drift(&model, &x0);
            prop_assert!(worst < 1e-8, "drift {:e}", worst);
            Ok(())
        });
    }
}

#[test]
fn energy_is_conserved_without_torque() {
    each_robot(&EnergyConservation);
}

/// The response `M^-1 B e_i` of the accelerations to a unit torque on each
/// wheel, at rest upright at `heading` (rad): `q_ddot(e_i) - q_ddot(0)` (at
/// rest `q_ddot` is affine in the torques).
fn unit_torque_responses<const W: usize>(model: &Ballbot<f64, W>, heading: f64) -> [[f64; DOF]; W] {
    let mut rest = BallbotState::upright();
    rest.q[q::PSI_Z] = heading;
    let free = model.accelerations(&rest.q, &rest.q_dot, &[0.0; W]);
    core::array::from_fn(|i| {
        let tau: [f64; W] = core::array::from_fn(|j| if j == i { 1.0 } else { 0.0 });
        let qdd = model.accelerations(&rest.q, &rest.q_dot, &tau);
        core::array::from_fn(|k| qdd[k] - free[k])
    })
}

/// Wheel `i`'s axle `a_i = cos(theta_c) e_r(beta_i) - sin(theta_c) e_z`
/// in the world, for the upright body at `heading` (rad).
fn world_axle<const W: usize>(p: &BallbotParams<f64, W>, i: usize, heading: f64) -> [f64; 3] {
    let (c, s) = (p.contact_zenith.cos(), p.contact_zenith.sin());
    let b = p.wheel_azimuths[i] + heading;
    [c * b.cos(), c * b.sin(), -s]
}

const HEADINGS: [f64; 3] = [0.0, 0.9, -2.3];

struct TorqueSigns;

impl RobotCheck for TorqueSigns {
    /// A positive torque `tau_i` drives wheel `i` about `+a_i` against the
    /// body. The ball then feels the rim's force `(tau_i / r_w) e_t(beta_i)`
    /// at the contact `r_b n_i` (`e_t = -a_i x n_i`, horizontal), and its
    /// reaction gives body and wheels the moment `r_b n_i x (-(tau_i / r_w)
    /// e_t) = (r_b / r_w) tau_i a_i` about the ball centre. So the body
    /// turns about `+a_i`: its heading decreases (`a_z = -sin(theta_c)`), it
    /// tilts about the horizontal part `(a_x, a_y)`, and the ball starts
    /// along `e_t = (-a_y, a_x) / cos(theta_c)`, opposite to the lean.
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let model = model(name, p);
        for heading in HEADINGS {
            for (i, d) in unit_torque_responses(&model, heading).iter().enumerate() {
                let a = world_axle(p, i, heading);
                let wheel = format!("{name}, heading {heading}, wheel {}: response {d:?}, axle {a:?}", i + 1);
                assert!(d[q::PSI_Z] < 0.0, "{wheel}");
                let along_tilt = d[q::PSI_X] * a[0] + d[q::PSI_Y] * a[1];
                assert!(along_tilt > 0.0, "{wheel}");
                let along_push = -d[q::X] * a[1] + d[q::Y] * a[0];
                assert!(along_push > 0.0, "{wheel}");
            }
        }
    }
}

#[test]
fn each_wheel_drives_body_and_ball_the_way_its_axle_says() {
    each_robot(&TorqueSigns);
}

struct AxisymmetricResponse;

impl RobotCheck for AxisymmetricResponse {
    /// With a balanced set and an axisymmetric body the upright robot is
    /// isotropic: the responses of [`TorqueSigns`] are exactly along the
    /// axle, `(psi_x, psi_y)_ddot = alpha (a_x, a_y)` and `(x, y)_ddot =
    /// beta (-a_y, a_x)`, with the same `alpha, beta > 0` and heading
    /// response for every wheel and every heading.
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let p = BallbotParams { body_inertia_y: p.body_inertia_x, ..*p };
        let model = model(name, &p);
        if !model.is_balanced() {
            return;
        }
        // alpha, beta and the heading response from wheel 1 at heading 0.
        let (d, a) = (unit_torque_responses(&model, 0.0)[0], world_axle(&p, 0, 0.0));
        let horizontal = a[0] * a[0] + a[1] * a[1];
        let expected = [
            (d[q::PSI_X] * a[0] + d[q::PSI_Y] * a[1]) / horizontal,
            (-d[q::X] * a[1] + d[q::Y] * a[0]) / horizontal,
            d[q::PSI_Z],
        ];
        assert!(expected.iter().all(|v| v.abs() > 1e-3), "{name}: {d:?}");
        for heading in HEADINGS {
            for (i, d) in unit_torque_responses(&model, heading).iter().enumerate() {
                let a = world_axle(&p, i, heading);
                let wheel = format!("{name}, heading {heading}, wheel {}: response {d:?}, axle {a:?}", i + 1);
                let [alpha, beta, spin] = expected;
                let predicted = [-beta * a[1], beta * a[0], alpha * a[0], alpha * a[1], spin];
                assert!(rel_err(d, &predicted, 1e-300) < 1e-12, "{wheel}, predicted {predicted:?}");
            }
        }
        assert!(expected[0] > 0.0 && expected[1] > 0.0, "{name}: {expected:?}");
    }
}

#[test]
fn an_isotropic_robot_responds_exactly_along_each_axle() {
    each_robot(&AxisymmetricResponse);
}

struct TurnedWheelSet;

impl RobotCheck for TurnedWheelSet {
    /// The body frame is `Rx(psi_x) Ry(psi_y) Rz(psi_z)`, the heading
    /// innermost: the robot with its wheel set turned by `delta` at heading
    /// `psi_z` is, wheel by wheel, the robot at heading `psi_z + delta`,
    /// when the body's inertia is axisymmetric (`I_y` set to `I_x`). The
    /// whole derivative agrees at moving states.
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let p = BallbotParams { body_inertia_y: p.body_inertia_x, ..*p };
        let delta = 0.731;
        let original = model(name, &p);
        let turned = model(name, &p.with_wheel_azimuths(p.wheel_azimuths.map(|b| b + delta)));
        assert_eq!(turned.is_balanced(), original.is_balanced(), "{name}");
        for_cases(name, 50, (ballbot_state(), torques::<W>()), |(x, tau)| {
            let mut x_ahead = x;
            x_ahead[q::PSI_Z] += delta;
            let a = turned.derivative(0.0, &x, &tau);
            let b = original.derivative(0.0, &x_ahead, &tau);
            prop_assert!(rel_err(&a, &b, 1.0) < 1e-12, "turned {:?} vs ahead {:?}", a, b);
            Ok(())
        });
    }
}

#[test]
fn turning_the_wheel_set_is_turning_the_heading() {
    each_robot(&TurnedWheelSet);
}

struct SinglePrecision;

impl RobotCheck for SinglePrecision {
    /// As on the four-wheel fixture: f32 keeps the accelerations to 1e-4
    /// relative (it carries 6e-8, and the solve and the cancellations in
    /// `F` lose about three digits at strongly tilted, fast states).
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let model = model(name, p);
        let single = Ballbot::new(p.map(|v| v as f32)).unwrap_or_else(|e| panic!("{name} in f32: {e}"));
        assert_eq!(single.is_balanced(), model.is_balanced(), "{name}");
        for_cases(name, 100, (ballbot_state(), torques::<W>()), |(x, tau)| {
            let wide = model.derivative(0.0, &x, &tau);
            let narrow = single.derivative(0.0, &x.map(|v| v as f32), &tau.map(|v| v as f32));
            let err = rel_err(&narrow.map(f64::from)[DOF..], &wide[DOF..], 1e-300);
            prop_assert!(err < 1e-4, "f32 {:?} vs f64 {:?}: {:e}", narrow, wide, err);
            Ok(())
        });
        // At rest upright the balanced model is exactly at rest in f32 too.
        if model.is_balanced() {
            let rest = single.derivative(0.0, &[0.0; STATES], &[0.0; W]);
            assert!(rest.iter().all(|v| *v == 0.0), "{name}: {rest:?}");
        }
    }
}

#[test]
fn single_precision_agrees_with_double() {
    each_robot(&SinglePrecision);
}
