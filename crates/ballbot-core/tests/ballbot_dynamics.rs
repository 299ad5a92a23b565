//! The physical ballbot against the SymPy fixture and the physics it must obey.

mod common;

use ballbot_core::control::Linearize;
use ballbot_core::generated::ballbot as gen;
use ballbot_core::integrate::Dopri5Options;
use ballbot_core::models::ballbot::{split_state, STATES};
use ballbot_core::{Ballbot, BallbotParams, Dynamics};
use common::dual::Dual;
use common::laws::{energy_drift, mass_matrix_law};
use common::{ballbot_params, ballbot_state, ballbot_torques, config, rel_err, Fixture};
use proptest::prelude::*;

fn default_model() -> Ballbot<f64> {
    Ballbot::new(BallbotParams::default()).unwrap()
}

fn dual_model(p: &BallbotParams<f64>) -> Ballbot<Dual> {
    Ballbot::new(BallbotParams::from_array(&p.to_array().map(|v| Dual::new(v, 0.0)))).unwrap()
}

#[test]
fn accelerations_match_sympy_fixture_in_f64() {
    let fx = Fixture::load();
    assert!(fx.cases.len() >= 20 && fx.parameter_sets.len() >= 2);
    let mut worst: f64 = 0.0;
    for case in &fx.cases {
        let model = Ballbot::new(fx.params(case.set)).unwrap();
        let qdd = model.accelerations(&case.q, &case.q_dot, &case.tau);
        let err = rel_err(&qdd, &case.q_ddot, 1e-300);
        assert!(err < 1e-10, "set {} q {:?}: {qdd:?} vs {:?} ({err:e})", case.set, case.q, case.q_ddot);
        worst = worst.max(err);
    }
    eprintln!("worst f64 relative error against SymPy: {worst:e}");
}

#[test]
fn accelerations_match_sympy_fixture_in_f32() {
    let fx = Fixture::load();
    let mut worst: f64 = 0.0;
    for case in &fx.cases {
        let p = BallbotParams::from_array(&fx.params(case.set).to_array().map(|v| v as f32));
        let model = Ballbot::new(p).unwrap();
        let qdd = model.accelerations(
            &case.q.map(|v| v as f32),
            &case.q_dot.map(|v| v as f32),
            &case.tau.map(|v| v as f32),
        );
        let err = rel_err(&qdd.map(f64::from), &case.q_ddot, 1e-300);
        worst = worst.max(err);
    }
    eprintln!("worst f32 relative error against SymPy: {worst:e}");
    // f32 carries 6e-8 relative; the solve and cancellations in F lose about
    // three more digits at strongly tilted, fast states.
    assert!(worst < 1e-4, "{worst:e}");
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy(
        p in ballbot_params(),
        x in ballbot_state(),
    ) {
        mass_matrix_law(&Ballbot::new(p).unwrap(), &x)?;
    }
}

/// d(T+V)/dt along the motion, exactly: energy evaluated on dual numbers
/// moving along (q_dot, q_ddot).
fn energy_rate(p: &BallbotParams<f64>, x: &[f64; 10], x_dot: &[f64; 10]) -> f64 {
    let xd: [Dual; 10] = core::array::from_fn(|i| Dual::new(x[i], x_dot[i]));
    let (t, v) = dual_model(p).energy(&xd);
    (t + v).d
}

/// The fixture's parameter sets in half the cases, else [`ballbot_params`].
fn fixture_or_random_params() -> impl Strategy<Value = BallbotParams<f64>> {
    let fx = Fixture::load();
    let sets =
        proptest::sample::select((0..fx.parameter_sets.len()).map(|i| fx.params(i)).collect::<Vec<_>>());
    prop_oneof![sets, ballbot_params()]
}

proptest! {
    // 200 states on each of the two fixture sets before: as many on them
    // now (in expectation), and as many again on random robots.
    #![proptest_config(config(800))]

    #[test]
    fn power_balance_holds_at_random_states(
        p in fixture_or_random_params(),
        x in ballbot_state(),
        tau in ballbot_torques(),
    ) {
        let model = Ballbot::new(p).unwrap();
        let x_dot = model.derivative(0.0, &x, &tau);
        let power: f64 = model.wheel_speeds(&x).iter().zip(&tau).map(|(w, t)| w * t).sum();
        let rate = energy_rate(&p, &x, &x_dot);
        // Relative to the size of the terms that cancel.
        let xd_free = model.derivative(0.0, &x, &[0.0; 4]);
        let scale = energy_rate(&p, &x, &{
            let mut v = xd_free;
            v[5..].fill(0.0);
            v
        })
        .abs()
        .max(power.abs())
        .max(1.0);
        prop_assert!((rate - power).abs() < 1e-9 * scale, "dE/dt {} vs power {} at {:?}", rate, power, x);
    }
}

proptest! {
    #![proptest_config(config(12))]

    /// `T + V` conserved over 2 s from random robots and states (falling
    /// or not); `wheel_set_physics.rs` checks named robots.
    #[test]
    fn energy_is_conserved_without_torque_from_random_states(p in ballbot_params(), x0 in ballbot_state()) {
        let (worst, e0, _) = energy_drift(&Ballbot::new(p).unwrap(), &x0);
        prop_assert!(worst < 1e-8, "drift {:e} of E0 = {} J", worst, e0);
    }
}

/// Exact directional derivative of the state derivative along (dx, du).
fn derivative_jvp(
    p: &BallbotParams<f64>,
    x: &[f64; 10],
    u: &[f64; 4],
    dx: &[f64; 10],
    du: &[f64; 4],
) -> [f64; 10] {
    let xd: [Dual; 10] = core::array::from_fn(|i| Dual::new(x[i], dx[i]));
    let ud: [Dual; 4] = core::array::from_fn(|i| Dual::new(u[i], du[i]));
    dual_model(p).derivative(Dual::lit(0.0), &xd, &ud).map(|v| v.d)
}

use ballbot_core::Real;

proptest! {
    #![proptest_config(config(20))]

    #[test]
    fn jacobians_match_automatic_and_finite_differences(
        p in ballbot_params(),
        x in ballbot_state(),
        u in ballbot_torques(),
    ) {
        let model = Ballbot::new(p).unwrap();
        let (a, b) = model.jacobians(&x, &u);
        for j in 0..14 {
            let mut dx = [0.0; 10];
            let mut du = [0.0; 4];
            if j < 10 {
                dx[j] = 1.0;
            } else {
                du[j - 10] = 1.0;
            }
            let exact = derivative_jvp(&p, &x, &u, &dx, &du);
            let col: Vec<f64> = (0..10).map(|i| if j < 10 { a[i][j] } else { b[i][j - 10] }).collect();
            prop_assert!(rel_err(&col, &exact, 1.0) < 1e-10, "column {}: {:?} vs {:?}", j, col, exact);
            // Central finite differences, step 1e-6: truncation error ~1e-12.
            let h = 1e-6;
            let shift = |s: f64| {
                let xs: [f64; 10] = core::array::from_fn(|i| x[i] + s * dx[i]);
                let us: [f64; 4] = core::array::from_fn(|i| u[i] + s * du[i]);
                model.derivative(0.0, &xs, &us)
            };
            let (fp, fm) = (shift(h), shift(-h));
            let fd: Vec<f64> = (0..10).map(|i| (fp[i] - fm[i]) / (2.0 * h)).collect();
            prop_assert!(rel_err(&col, &fd, 1.0) < 1e-6, "column {}: {:?} vs fd {:?}", j, col, fd);
        }
    }
}

/// Integrates 0.2 s from rest at the upright with constant torques.
fn response(tau: [f64; 4]) -> [f64; 10] {
    let model = default_model();
    let opts = Dopri5Options { rtol: 1e-10, atol: 1e-13, ..Dopri5Options::default() };
    opts.integrate(&model, 0.0, &[0.0; 10], &tau, 0.2).unwrap().0
}

fn moved(x: &[f64; 10]) -> [bool; 5] {
    core::array::from_fn(|i| x[i].abs() > 1e-9)
}

#[test]
fn opposite_torques_on_wheels_1_and_3_move_only_x_and_psi_y() {
    let x = response([0.1, 0.0, -0.1, 0.0]);
    assert_eq!(moved(&x), [true, false, false, true, false], "{x:?}");
}

#[test]
fn equal_torques_on_wheels_1_and_3_move_only_the_heading() {
    let x = response([0.1, 0.0, 0.1, 0.0]);
    assert_eq!(moved(&x), [false, false, false, false, true], "{x:?}");
}

#[test]
fn torques_on_wheels_1_and_2_give_the_thesis_initial_signs() {
    let model = default_model();
    let qdd = model.accelerations(&[0.0; 5], &[0.0; 5], &[0.1, 0.1, 0.0, 0.0]);
    // x decreases, y increases, psi_x increases, psi_y increases, psi_z decreases.
    let signs = qdd.map(f64::signum);
    assert_eq!(signs, [-1.0, 1.0, 1.0, 1.0, -1.0], "{qdd:?}");
    let x = response([0.1, 0.1, 0.0, 0.0]);
    assert_eq!(x[..5].iter().map(|v| v.signum()).collect::<Vec<_>>(), signs.to_vec());
}

/// The sagittal plane (x, psi_y) written from scratch for `n` equally
/// spaced wheels: ball, body, the wheel masses and transverse inertias, and
/// the wheels' spin as one virtual wheel of spin inertia
/// `(n/2) cos^2(theta_c) J_ws`. Over the set, `sum cos^2 beta_i = sum sin^2
/// beta_i = n/2` whatever its heading. Returns the unstable eigenvalue of its
/// linearisation at the upright (1/s).
fn planar_unstable_eigenvalue<const W: usize>(p: &BallbotParams<f64, W>) -> f64 {
    let n = W as f64;
    let (r, rw, l) = (p.ball_radius, p.wheel_radius, p.body_com_height);
    let (s, c) = (p.contact_zenith.sin(), p.contact_zenith.cos());
    let d = r + rw; // ball centre to wheel centre
    let (mw, jws, jwt) = (p.wheel_mass, p.wheel_spin_inertia, p.wheel_transverse_inertia);
    let j_virtual = n / 2.0 * c * c * jws;
    // Kinetic energy 1/2 [m_xx x_dot^2 + 2 m_xp x_dot phi_dot + m_pp phi_dot^2] at phi = 0.
    let ball = p.ball_mass + p.ball_inertia_factor * p.ball_mass;
    let m_xx = ball + p.body_mass + n * mw + j_virtual / (rw * rw);
    let m_xp = p.body_mass * l + n * mw * d * c - j_virtual * d / (rw * rw);
    let wheel_arms = n / 2.0 * (d * s).powi(2) + n * (d * c).powi(2); // sum of X^2 + Z^2
    let m_pp = p.body_mass * l * l
        + p.body_inertia_y
        + mw * wheel_arms
        // the part of the tilt rate off each wheel's axle: sum (1 - (a_i . e_y)^2)
        + jwt * (n - n / 2.0 * c * c)
        + j_virtual * d * d / (rw * rw);
    // V = g (m_r l + n m_w d cos(theta_c)) cos(phi): negative stiffness on phi.
    let gravity = p.gravity * (p.body_mass * l + n * mw * d * c);
    let det = m_xx * m_pp - m_xp * m_xp;
    (gravity * m_xx / det).sqrt()
}

fn unstable_eigenvalue_3d<const W: usize>(model: &Ballbot<f64, W>) -> f64 {
    let (a, _) = model.jacobians(&[0.0; STATES], &[0.0; W]);
    let m = nalgebra::SMatrix::<f64, STATES, STATES>::from_fn(|i, j| a[i][j]);
    m.complex_eigenvalues().iter().map(|e| e.re).fold(f64::MIN, f64::max)
}

fn check_planar<const W: usize>(name: &str, p: BallbotParams<f64, W>) -> f64 {
    let planar = planar_unstable_eigenvalue(&p);
    let full = unstable_eigenvalue_3d(&Ballbot::new(p).unwrap());
    eprintln!("{name}, {W} wheels: planar {planar}, 3-D {full}");
    assert!((planar - full).abs() < 1e-9 * planar, "{name}, {W} wheels: planar {planar} vs 3-D {full}");
    full
}

#[test]
fn sagittal_plane_model_gives_the_same_unstable_eigenvalue() {
    let fx = Fixture::load();
    for set in 0..fx.parameter_sets.len() {
        let p = fx.params(set);
        let name = &fx.parameter_sets[set].name;
        check_planar(name, p);
        // Equally spaced sets of three and five wheels, at any heading.
        check_planar(name, p.with_wheel_azimuths_deg([90.0, 210.0, 330.0]));
        check_planar(name, p.with_wheel_azimuths_deg([90.0, 210.0, 330.0].map(|d| d + 23.9)));
        check_planar(name, p.with_wheel_azimuths_deg([0.0, 72.0, 144.0, 216.0, 288.0].map(|d| d - 7.0)));
    }
    let four = check_planar("default", BallbotParams::default());
    assert!((four - 6.8375).abs() < 5e-5, "spec: +-6.8375 rad/s, got {four}");
    let three =
        check_planar("default", BallbotParams::default().with_wheel_azimuths_deg([90.0, 210.0, 330.0]));
    assert!((three - 6.9368).abs() < 5e-5, "spec: +-6.9368 rad/s, got {three}");
    // Every shipped robot (their tilt planes may differ slightly, I_x != I_y:
    // the check takes the larger eigenvalue).
    struct Planar;
    impl common::robots::RobotCheck for Planar {
        fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
            check_planar(name, *p);
        }
    }
    for robot in common::robots::shipped() {
        robot.visit(&robot.name, &Planar);
    }
}

#[test]
fn ball_angular_velocity_is_rolling_without_spin() {
    let model = default_model();
    let x = [0.0, 0.0, 0.1, 0.2, 0.3, 0.5, -0.25, 1.0, 2.0, 3.0];
    let w = model.ball_angular_velocity(&x);
    let r = BallbotParams::<f64>::default().ball_radius;
    assert_eq!(w, [0.25 / r, 0.5 / r, 0.0]);
}

#[test]
fn parameter_cache_matches_the_generated_order() {
    let p = BallbotParams::<f64>::default();
    assert_eq!(BallbotParams::from_array(&p.to_array()), p);
    assert_eq!(BallbotParams::<f64>::NAMES.len(), gen::PARAM_LEN);
}

#[test]
fn invalid_parameters_are_rejected_with_the_field_named() {
    let ok = BallbotParams::<f64>::default();
    assert!(ok.validate().is_ok());
    type Spoil = fn(&mut BallbotParams<f64>);
    let cases: [(Spoil, &str); 11] = [
        (|p| p.ball_mass = -1.0, "ball_mass"),
        (|p| p.ball_radius = 0.0, "ball_radius"),
        (|p| p.wheel_spin_inertia = 0.0, "wheel_spin_inertia"),
        (|p| p.body_inertia_z = -0.1, "body_inertia_z"),
        (|p| p.body_com_height = f64::NAN, "body_com_height"),
        (|p| p.gravity = f64::INFINITY, "gravity"),
        (|p| p.gravity = -9.81, "gravity"),
        (|p| p.contact_zenith = 0.0, "contact_zenith"),
        (|p| p.contact_zenith = core::f64::consts::FRAC_PI_2, "contact_zenith"),
        (|p| p.ball_inertia_factor = 0.9, "ball_inertia_factor"),
        (|p| p.body_inertia_z = 1.0, "body_inertia_z"),
    ];
    for (spoil, field) in cases {
        let mut p = ok;
        spoil(&mut p);
        let err = Ballbot::new(p).unwrap_err();
        assert_eq!(err.field, field, "{err}");
        assert!(err.to_string().contains(field), "{err}");
    }
}

#[test]
fn a_diverging_integration_returns_an_error() {
    use ballbot_core::integrate::{IntegrationError, Rk4};
    let model = default_model();
    let mut x0 = [0.0; 10];
    x0[3] = 0.3;
    // 0.5 s steps are far beyond RK4's stability limit for 6.8 rad/s: the state explodes.
    let err = Rk4 { dt: 0.5 }.integrate(&model, 0.0, &x0, &[0.0; 4], 1000.0).unwrap_err();
    assert!(matches!(err, IntegrationError::NonFinite { .. }), "{err}");
    // Dopri5 with a small step budget stops with an error instead of running on.
    let opts = Dopri5Options { max_steps: 50, ..Dopri5Options::default() };
    let err = opts.integrate(&model, 0.0, &x0, &[50.0; 4], 1000.0).unwrap_err();
    assert!(matches!(err, IntegrationError::MaxSteps { .. } | IntegrationError::NonFinite { .. }), "{err}");
}

/// A push on the body within +-20 N on each axis.
fn push_force() -> impl Strategy<Value = [f64; 3]> {
    proptest::array::uniform(-20.0..20.0)
}

proptest! {
    #![proptest_config(config(50))]

    #[test]
    fn a_push_does_work_at_the_body_centre_of_mass(
        x in ballbot_state(),
        tau in ballbot_torques(),
        force in push_force(),
    ) {
        use ballbot_core::models::ballbot::Pushed;
        let p = BallbotParams::default();
        let model = Ballbot::new(p).unwrap();
        let pushed = Pushed { model: &model, force };
        let x_dot = pushed.derivative(0.0, &x, &tau);
        // Velocity of the centre of mass, exactly, from the kinetic energy's
        // own kinematics: v = J q_dot, cross-checked by the push power below.
        let (q, q_dot) = split_state(&x);
        let q_f = model.generalised_force_at_com(q, &force);
        let push_power: f64 = q_f.iter().zip(q_dot).map(|(a, b)| a * b).sum();
        let motor_power: f64 = model.wheel_speeds(&x).iter().zip(&tau).map(|(w, t)| w * t).sum();
        let rate = energy_rate(&p, &x, &x_dot);
        prop_assert!((rate - motor_power - push_power).abs() < 1e-9 * (1.0 + push_power.abs() + rate.abs()));
        // A vertical push does the work of lifting: f_z times the CoM's vertical speed,
        // which is the rate of change of the body's potential energy divided by m g.
        let up = Pushed { model: &model, force: [0.0, 0.0, 1.0] };
        let lift: f64 =
            model.generalised_force_at_com(q, &up.force).iter().zip(q_dot).map(|(a, b)| a * b).sum();
        let xd: [Dual; 10] = core::array::from_fn(|i| Dual::new(x[i], if i < 5 { q_dot[i] } else { 0.0 }));
        let body_only = BallbotParams { wheel_mass: 1e-300, ..p };
        let (_, v) = dual_model(&body_only).energy(&xd);
        prop_assert!(
            (lift - v.d / (p.gravity * p.body_mass)).abs() < 1e-9,
            "{} vs {}",
            lift,
            v.d / (p.gravity * p.body_mass)
        );
    }
}

#[test]
fn an_impulse_is_the_limit_of_a_short_push() {
    use ballbot_core::integrate::rk4_step;
    use ballbot_core::models::ballbot::Pushed;
    let model = default_model();
    let x = [0.0, 0.0, 0.1, -0.05, 0.2, 0.1, 0.0, 0.3, -0.2, 0.1];
    let impulse = [3.0, -2.0, 0.5];
    let jump = model.velocity_jump_at_com(&x, &impulse);
    let dt = 1e-7;
    let push = Pushed { model: &model, force: impulse.map(|p| p / dt) };
    let after = rk4_step(&push, 0.0, &x, &[0.0; 4], dt);
    let jump_fd: Vec<f64> = (0..5).map(|i| after[5 + i] - x[5 + i]).collect();
    // The short push also feels the ordinary dynamics for 1e-7 s: O(1e-7) error.
    assert!(rel_err(&jump, &jump_fd, 1.0) < 1e-5, "{jump:?} vs {jump_fd:?}");
}

/// Without the `irregular-wheels` feature only balanced sets build a model;
/// the others are refused with the feature named.
#[cfg(not(feature = "irregular-wheels"))]
#[test]
fn a_build_without_irregular_wheels_refuses_an_irregular_set() {
    let p = BallbotParams::<f64>::default();
    assert!(Ballbot::new(p.with_wheel_azimuths_deg([90.0, 210.0, 330.0])).is_ok());
    let err = Ballbot::new(p.with_wheel_azimuths_deg([80.0, 200.0, 325.0])).unwrap_err();
    assert_eq!(err.field, "wheel_azimuths");
    assert!(err.to_string().contains("irregular-wheels"), "{err}");
}
