//! The thesis model against the SymPy fixture, the identities it must obey,
//! the thesis's own qualitative results, and the model interface it shares
//! with the physical model.

mod common;

use ballbot_core::control::{
    expand_gain, linearize, lqr, select_inputs, select_states, BallbotPid, Linearize, PidGains,
    StateFeedback, WheelMixer,
};
use ballbot_core::integrate::{rk4_step, Dopri5, Dopri5Options};
use ballbot_core::linalg::{identity, Mat};
use ballbot_core::models::ballbot::{split_state, BallbotState, INPUTS, STATES};
use ballbot_core::sim::{simulate, BodyTilt, ClosedLoop, Divergence, Outcome, PlantIntegrator};
use ballbot_core::{Ballbot, BallbotParams, Dynamics, ThesisBallbot, ThesisParams};
use common::dual::Dual;
use common::{ballbot_state, ballbot_torques, config, rel_err, ParamSet};
use proptest::prelude::*;
use serde::Deserialize;

/// One evaluated state of `tests/fixtures/thesis_dynamics.json`.
#[derive(Deserialize)]
struct Case {
    set: usize,
    q: [f64; 5],
    pi_dot: [f64; 5],
    tau: [f64; 4],
    pi_ddot: [f64; 5],
    energy: [f64; 2],
}

#[derive(Deserialize)]
struct Fixture {
    parameter_order: Vec<String>,
    parameter_sets: Vec<ParamSet>,
    cases: Vec<Case>,
}

/// The thesis's parameter symbols, in `ThesisParams::to_array` order.
const THESIS_SYMBOLS: [&str; 16] = [
    "r_ball",
    "d_torobot",
    "d_toengine",
    "alpha",
    "d_engine",
    "r_wheel",
    "m_ball",
    "m_robot",
    "l_robot",
    "r_robot",
    "d_cm",
    "m_wheel",
    "l_wheel",
    "gear",
    "I_rot",
    "g",
];

impl Fixture {
    fn load() -> Self {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/thesis_dynamics.json");
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        serde_json::from_str(&text).expect("fixture parses")
    }

    fn params(&self, i: usize) -> ThesisParams<f64> {
        assert_eq!(self.parameter_order, THESIS_SYMBOLS);
        let set = &self.parameter_sets[i];
        ThesisParams::from_array(&core::array::from_fn(|k| set.params[&self.parameter_order[k]]))
    }
}

fn thesis() -> ThesisBallbot<f64> {
    ThesisBallbot::new(ThesisParams::default()).unwrap()
}

fn physical() -> Ballbot<f64> {
    Ballbot::new(BallbotParams::default()).unwrap()
}

#[test]
fn accelerations_and_energy_match_the_sympy_fixture_in_f64() {
    let fx = Fixture::load();
    assert!(fx.cases.len() >= 20 && fx.parameter_sets.len() >= 2);
    let mut worst: f64 = 0.0;
    for case in &fx.cases {
        let model = ThesisBallbot::new(fx.params(case.set)).unwrap();
        let pdd = model.accelerations(&case.q, &case.pi_dot, &case.tau);
        let err = rel_err(&pdd, &case.pi_ddot, 1e-300);
        assert!(err < 1e-10, "set {} q {:?}: {pdd:?} vs {:?} ({err:e})", case.set, case.q, case.pi_ddot);
        let x = BallbotState { q: case.q, q_dot: case.pi_dot }.to_array();
        let (t, v) = model.energy(&x);
        assert!(rel_err(&[t, v], &case.energy, 1e-300) < 1e-12, "energy {t}, {v} vs {:?}", case.energy);
        worst = worst.max(err);
    }
    eprintln!("worst f64 relative error against SymPy: {worst:e}");
}

#[test]
fn accelerations_match_the_sympy_fixture_in_f32() {
    let fx = Fixture::load();
    let mut worst: f64 = 0.0;
    for case in &fx.cases {
        let model =
            ThesisBallbot::new(ThesisParams::from_array(&fx.params(case.set).to_array().map(|v| v as f32)))
                .unwrap();
        let pdd = model.accelerations(
            &case.q.map(|v| v as f32),
            &case.pi_dot.map(|v| v as f32),
            &case.tau.map(|v| v as f32),
        );
        worst = worst.max(rel_err(&pdd.map(f64::from), &case.pi_ddot, 1e-300));
    }
    eprintln!("worst f32 relative error against SymPy: {worst:e}");
    // f32 carries 6e-8 relative; the cancellations in b and the solve lose
    // more than a digit (1.0e-6 measured).
    assert!(worst < 1e-5, "{worst:e}");
}

proptest! {
    #![proptest_config(config(100))]

    #[test]
    fn implicit_matrix_is_symmetric_and_dominated_by_the_rotor_inertia(x in ballbot_state()) {
        let model = thesis();
        let (q, pi_dot) = split_state(&x);
        let (a, _) = model.implicit_equations(q, pi_dot, &[0.0; 4]);
        let mat = nalgebra::SMatrix::<f64, 5, 5>::from_fn(|i, j| a[i][j]);
        prop_assert_eq!(mat, mat.transpose(), "A not symmetric at {:?}", q);
        // With I_rot = 2.38 kg m^2 as printed, the thesis's A stays positive
        // definite; its tilt and heading diagonal is about 43 kg m^2.
        prop_assert!(mat.symmetric_eigenvalues().min() > 0.0, "A not positive definite at {:?}", q);
        prop_assert!(a[2][2] > 42.0 && a[4][4] > 42.0, "{:?}", a);
    }
}

#[test]
fn the_thesis_printed_equations_at_the_upright() {
    // Section 1.4 at q = 0: 13.74 x_ddot + 7.572 psi_y_ddot = 0,
    // (42.6163 + 6.1608 + 0.0012) psi_x_ddot - 7.572 y_ddot = 8.5656 (m_2 - m_4), ...
    let (a, b) = thesis().implicit_equations(&[0.0; 5], &[0.0; 5], &[1.0, 0.0, 0.0, 0.0]);
    let close = |v: f64, printed: f64, digits: i32| (v - printed).abs() <= 0.5 * 10f64.powi(-digits);
    assert!(close(a[0][0], 13.74, 2) && close(a[0][3], 7.572, 3));
    assert!(close(a[2][2], 42.6163 + 6.1608 + 0.0012, 4) && close(a[2][1], -7.572, 3));
    assert!(close(a[3][3], 48.7771 + 0.0012, 4) && close(a[4][4], 42.6177, 4));
    assert!(close(b[3], 8.5656, 4) && close(b[4], -11.7796, 4) && b[0] == 0.0 && b[1] == 0.0);
}

#[test]
fn linearisation_at_rest_has_no_gravity_term() {
    let lin = linearize(&thesis(), &[0.0; STATES], &[0.0; INPUTS]);
    // x_dot = [[0, I], [0, 0]] x + B u, exactly: (1 - cos psi) has no slope.
    for i in 0..STATES {
        for j in 0..STATES {
            let want = if i < 5 && j == i + 5 { 1.0 } else { 0.0 };
            assert_eq!(lin.a[i][j], want, "A[{i}][{j}]");
        }
    }
    let a = nalgebra::SMatrix::<f64, 10, 10>::from_fn(|i, j| lin.a[i][j]);
    let eig = a.complex_eigenvalues();
    assert!(eig.iter().all(|l| l.norm() == 0.0), "{eig:?}");
    // The physical model's tilts are unstable at +-6.84 rad/s.
    let lin_p = linearize(&physical(), &[0.0; STATES], &[0.0; INPUTS]);
    let max = nalgebra::SMatrix::<f64, 10, 10>::from_fn(|i, j| lin_p.a[i][j])
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::MIN, f64::max);
    assert!((max - 6.84).abs() < 0.01, "{max}");
}

#[test]
fn linearisation_agrees_with_finite_differences_away_from_equilibrium() {
    for params in [ThesisParams::default(), Fixture::load().params(1)] {
        let model = ThesisBallbot::new(params).unwrap();
        let x0 = [0.3, -0.1, 0.2, -0.15, 0.7, 0.5, -0.2, 0.4, 0.3, -0.6];
        let u0 = [0.3, -0.2, 0.1, 0.05];
        let lin = linearize(&model, &x0, &u0);
        let h = 1e-6;
        for j in 0..STATES + INPUTS {
            let shift = |s: f64| {
                let (mut x, mut u) = (x0, u0);
                if j < STATES {
                    x[j] += s;
                } else {
                    u[j - STATES] += s;
                }
                model.derivative(0.0, &x, &u)
            };
            let (p, m) = (shift(h), shift(-h));
            let fd: Vec<f64> = (0..STATES).map(|i| (p[i] - m[i]) / (2.0 * h)).collect();
            let col: Vec<f64> =
                (0..STATES).map(|i| if j < STATES { lin.a[i][j] } else { lin.b[i][j - STATES] }).collect();
            assert!(rel_err(&col, &fd, 1.0) < 1e-7, "column {j}: {col:?} vs {fd:?}");
        }
    }
}

/// d(T+V)/dt along the motion, exactly, on dual numbers.
fn energy_rate(p: &ThesisParams<f64>, x: &[f64; STATES], x_dot: &[f64; STATES]) -> f64 {
    let model =
        ThesisBallbot::new(ThesisParams::from_array(&p.to_array().map(|v| Dual::new(v, 0.0)))).unwrap();
    let (t, v) = model.energy(&core::array::from_fn(|i| Dual::new(x[i], x_dot[i])));
    (t + v).d
}

/// A thesis robot around the printed one: every length, mass, the gear
/// ratio and the rotor inertia the printed value times a factor in
/// [0.1, 10] (log-uniform), the motor tilt in [1.6, 2.8] rad, `g` in
/// [0, 20] m/s^2; or, in half the cases, one of the fixture's sets.
fn thesis_params() -> impl Strategy<Value = ThesisParams<f64>> {
    let printed = ThesisParams::<f64>::default().to_array();
    let factors = proptest::array::uniform::<_, 16>((-1.0..1.0).prop_map(|e: f64| 10f64.powf(e)));
    let random = (factors, 1.6..2.8, 0.0..20.0).prop_map(move |(f, motor_tilt, gravity)| ThesisParams {
        motor_tilt,
        gravity,
        ..ThesisParams::from_array(&core::array::from_fn(|i| printed[i] * f[i]))
    });
    let fx = Fixture::load();
    let sets =
        proptest::sample::select((0..fx.parameter_sets.len()).map(|i| fx.params(i)).collect::<Vec<_>>());
    prop_oneof![sets, random]
}

proptest! {
    // 200 states on each of the two fixture sets before: as many on them
    // now (in expectation), and as many again on random robots.
    #![proptest_config(config(800))]

    #[test]
    fn power_balance_with_the_thesis_generalised_forces(
        p in thesis_params(),
        x in ballbot_state(),
        tau in ballbot_torques(),
    ) {
        // Appell's equations conserve T + V (V the potential of Q2) up to the
        // power of Q1: d(T+V)/dt = pi_dot . B tau.
        let model = ThesisBallbot::new(p).unwrap();
        let b = model.input_matrix();
        let x_dot = model.derivative(0.0, &x, &tau);
        let power: f64 = (0..5).map(|i| x[5 + i] * (0..4).map(|j| b[i][j] * tau[j]).sum::<f64>()).sum();
        let rate = energy_rate(&p, &x, &x_dot);
        // |T|: the thesis's A(q), so its T, is indefinite for some robots
        // (a tall body over a small ball).
        let (t, _) = model.energy(&x);
        prop_assert!(
            (rate - power).abs() < 1e-10 * (t.abs() + power.abs() + 1.0),
            "dE/dt {} vs {} at {:?}",
            rate,
            power,
            x
        );
    }
}

#[test]
fn energy_is_conserved_without_torques() {
    let model = thesis();
    let x0 = [0.0, 0.0, 0.2, -0.1, 0.3, 0.3, -0.2, 0.5, -0.4, 0.8];
    let opts = Dopri5Options { rtol: 1e-11, atol: 1e-12, ..Dopri5Options::default() };
    let mut stepper = Dopri5::new(opts, 0.0, &x0).unwrap();
    let e0 = {
        let (t, v) = model.energy(&x0);
        t + v
    };
    let mut worst: f64 = 0.0;
    stepper
        .advance(&model, &[0.0; 4], &[1.0, 2.0, 3.0, 4.0, 5.0], |_, x| {
            let (t, v) = model.energy(x);
            worst = worst.max((t + v - e0).abs());
        })
        .unwrap();
    assert!(worst < 1e-8 * e0.abs().max(1.0), "energy drift {worst:e} of {e0}");
}

/// From rest at the upright under constant torques for `t` seconds.
fn response(model: &ThesisBallbot<f64>, tau: [f64; 4], t: f64) -> [f64; STATES] {
    let dt = 1e-3;
    let mut x = [0.0; STATES];
    for k in 0..(t / dt).round() as usize {
        x = rk4_step(model, k as f64 * dt, &x, &tau, dt);
    }
    x
}

/// A coordinate that "does not change" (section 2.2): rounding only.
const STILL: f64 = 1e-14;

#[test]
fn section_2_2_opposite_wheels_1_and_3_move_only_x_and_psi_y() {
    let x = response(&thesis(), [0.1, 0.0, -0.1, 0.0], 2.0);
    eprintln!("(0.1, 0, -0.1, 0) after 2 s: {x:?}");
    for i in [1, 2, 4, 6, 7, 9] {
        assert!(x[i].abs() < STILL, "coordinate {i} moved: {x:?}");
    }
    assert!(x[0] < -1e-3 && x[3] > 1e-3, "x and psi_y: {x:?}");
}

#[test]
fn section_2_2_wheels_1_and_3_together_move_only_psi_z() {
    let x = response(&thesis(), [0.1, 0.0, 0.1, 0.0], 2.0);
    eprintln!("(0.1, 0, 0.1, 0) after 2 s: {x:?}");
    for i in [0, 1, 2, 3, 5, 6, 7, 8] {
        assert!(x[i].abs() < STILL, "coordinate {i} moved: {x:?}");
    }
    assert!(x[4] < -1e-3, "psi_z: {x:?}");
}

#[test]
fn section_2_2_wheels_1_and_2_move_every_coordinate_the_printed_way() {
    // x decreases, y increases, psi_x increases, psi_y increases, psi_z decreases.
    let x = response(&thesis(), [0.1, 0.1, 0.0, 0.0], 0.5);
    eprintln!("(0.1, 0.1, 0, 0) after 0.5 s: {x:?}");
    assert!(x[0] < 0.0 && x[1] > 0.0 && x[2] > 0.0 && x[3] > 0.0 && x[4] < 0.0, "{x:?}");
}

#[test]
fn section_2_3_each_wheel_turns_the_body_as_the_pid_design_assumes() {
    // Wheel 1: psi_y up, psi_z down; 2: psi_x up, psi_z down; 3: psi_y down,
    // psi_z down; 4: psi_x down, psi_z down. The other tilt moves too, through
    // the 0.0006 couplings of the heading, but a thousand times less.
    let signs = [(0.0, 1.0), (1.0, 0.0), (0.0, -1.0), (-1.0, 0.0)];
    for (wheel, (sx, sy)) in signs.into_iter().enumerate() {
        let mut tau = [0.0; 4];
        tau[wheel] = 0.1;
        let x = response(&thesis(), tau, 0.2);
        let scale = x[2..5].iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        let sign = |v: f64| if v.abs() < 1e-3 * scale { 0.0 } else { v.signum() };
        assert_eq!((sign(x[2]), sign(x[3]), sign(x[4])), (sx, sy, -1.0), "wheel {}: {x:?}", wheel + 1);
    }
}

/// The thesis's initial state pi_0 = (0, 0, 0.25, -0.25, 0.25) at rest.
fn pi_0() -> [f64; STATES] {
    let mut s = BallbotState::tilted(0.25, -0.25);
    s.q[4] = 0.25;
    s.to_array()
}

const TILT_HEADING: [usize; 6] = [2, 3, 4, 7, 8, 9];

/// What `exercise` measured on a model.
#[derive(Debug)]
struct Exercised {
    /// Largest real part of the open-loop eigenvalues (1/s).
    open_loop_max_re: f64,
    /// Largest real part with the tilt/heading LQR (Q = I6, R = I4) (1/s).
    closed_loop_max_re: f64,
    /// Largest |psi| after 20 s under that LQR from pi_0 (rad).
    lqr_final_angle: f64,
    /// How the thesis's PID (K = 5) run from pi_0 ended.
    pid_outcome: Outcome<f64>,
}

/// Every generic part of the core on one model: integrators, linearisation,
/// LQR design, the closed-loop simulator with two controllers.
fn exercise<M>(model: &M) -> Exercised
where
    M: Dynamics<f64, STATES, INPUTS> + Linearize<f64, STATES, INPUTS> + BodyTilt<f64, STATES>,
{
    let x0 = pi_0();
    let rk4 = rk4_step(model, 0.0, &x0, &[0.0; 4], 1e-3);
    let mut dopri = Dopri5::new(Dopri5Options::default(), 0.0, &x0).unwrap();
    dopri.advance(model, &[0.0; 4], &[1e-3], |_, _| {}).unwrap();
    assert!(rel_err(&rk4, dopri.x(), 1e-3) < 1e-8, "integrators disagree");
    assert!((model.tilt(&x0) - (0.25f64.cos() * 0.25f64.cos()).acos()).abs() < 1e-15);

    let lin = linearize(model, &[0.0; STATES], &[0.0; INPUTS]);
    let max_re = |a: &Mat<f64, 6, 6>| {
        nalgebra::SMatrix::<f64, 6, 6>::from_fn(|i, j| a[i][j])
            .complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(f64::MIN, f64::max)
    };
    let a6 = select_states(&lin.a, &TILT_HEADING);
    let b6 = select_inputs(&lin.b, &TILT_HEADING);
    let eye6: Mat<f64, 6, 6> = identity();
    let eye4: Mat<f64, 4, 4> = identity();
    let k6 = lqr(&a6, &b6, &eye6, &eye4, None).unwrap().k;
    let closed: Mat<f64, 6, 6> = core::array::from_fn(|i| {
        core::array::from_fn(|j| a6[i][j] - (0..4).map(|k| b6[i][k] * k6[k][j]).sum::<f64>())
    });

    let settings = ClosedLoop { integrator: PlantIntegrator::Rk4 { substeps: 2 }, ..ClosedLoop::new(20.0) };
    let mut lqr_ctrl = StateFeedback::new(expand_gain(&k6, &TILT_HEADING));
    let (outcome, x) = simulate(model, &mut lqr_ctrl, settings, x0, |_| {}).unwrap();
    assert!(outcome.is_completed(), "{outcome}");

    let gains = PidGains::new(5.0, 5.0, 5.0);
    let mut pid = BallbotPid::new(gains, gains, WheelMixer::for_model(&physical()).unwrap());
    let (pid_outcome, _) =
        simulate(model, &mut pid, ClosedLoop { duration: 5.0, ..settings }, x0, |_| {}).unwrap();
    Exercised {
        open_loop_max_re: max_re(&a6),
        closed_loop_max_re: max_re(&closed),
        lqr_final_angle: x[2..5].iter().fold(0.0, |m, v| m.max(v.abs())),
        pid_outcome,
    }
}

#[test]
fn both_models_work_with_every_integrator_controller_and_the_simulator() {
    let t = exercise(&thesis());
    let p = exercise(&physical());
    eprintln!("thesis model: {t:?}\nphysical model: {p:?}");
    assert_eq!(t.open_loop_max_re, 0.0, "the thesis model is a chain of integrators at rest");
    assert!((p.open_loop_max_re - 6.84).abs() < 0.01);
    for e in [&t, &p] {
        assert!(e.closed_loop_max_re < -0.1 && e.lqr_final_angle < 1e-3, "{e:?}");
    }
    // The thesis's PID (K = 5 through the physical model's mixer) runs on both.
    assert!(t.pid_outcome.is_completed() && p.pid_outcome.is_completed(), "{t:?} {p:?}");
}

#[test]
fn invalid_parameters_are_named() {
    let check = |edit: fn(&mut ThesisParams<f64>), field: &str| {
        let mut p = ThesisParams::default();
        edit(&mut p);
        let err = ThesisBallbot::new(p).unwrap_err();
        assert_eq!(err.field, field, "{err}");
        assert!(err.to_string().contains(field));
    };
    check(|p| p.wheel_radius = -0.01, "wheel_radius");
    check(|p| p.body_mass = 0.0, "body_mass");
    check(|p| p.body_offset = f64::NAN, "body_offset");
    check(|p| p.rotor_inertia = -1.0, "rotor_inertia");
    check(|p| p.gravity = f64::INFINITY, "gravity");
    check(|p| p.motor_tilt = 3.2, "motor_tilt");
    check(|p| p.motor_tilt = 0.0, "motor_tilt");
    // Zero rotor inertia and no gravity are allowed.
    let p = ThesisParams { rotor_inertia: 0.0, gravity: 0.0, ..ThesisParams::default() };
    assert!(ThesisBallbot::new(p).is_ok());
}

#[test]
fn a_non_finite_state_is_reported_not_a_panic() {
    let model = thesis();
    let mut x = pi_0();
    x[3] = f64::NAN;
    assert!(model.derivative(0.0, &x, &[0.0; 4])[5..].iter().all(|v| v.is_nan()));
    let (a, b) = model.jacobians(&x, &[0.0; 4]);
    assert!(a[5..].iter().flatten().chain(b[5..].iter().flatten()).all(|v| v.is_nan()));
    // A state that leaves the finite range mid-run ends the run as an outcome.
    let settings = ClosedLoop::new(1.0);
    let mut blow_up = StateFeedback::new([[1e200; STATES]; INPUTS]);
    let (outcome, _) = simulate(&model, &mut blow_up, settings, pi_0(), |_| {}).unwrap();
    assert!(matches!(outcome, Outcome::Diverged { cause: Divergence::NonFinite, .. }), "{outcome}");
}
