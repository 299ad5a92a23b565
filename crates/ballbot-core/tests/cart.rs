//! The two-wheeled cart against the SymPy fixture, closed forms of simple
//! motions, and the invariants its physics must obey.

mod common;

use ballbot_core::control::{linearize, Controller, Linearize};
use ballbot_core::integrate::{Dopri5, Dopri5Options};
use ballbot_core::models::cart::{INPUTS, STATES};
use ballbot_core::sim::{simulate, ClosedLoop, PlantIntegrator};
use ballbot_core::{Cart, CartParams, CartState, ContactModel, Dynamics};
use common::dual::Dual;
use common::{config, rel_err};
use proptest::prelude::*;
use serde::Deserialize;

const MODELS: [ContactModel; 2] = [ContactModel::Free, ContactModel::NoSlip];

#[derive(Deserialize)]
struct ParamSet {
    name: String,
    params: std::collections::BTreeMap<String, f64>,
}

#[derive(Deserialize)]
struct Case {
    set: usize,
    model: String,
    q: [f64; 3],
    q_dot: [f64; 3],
    tau: [f64; 2],
    q_ddot: [f64; 3],
    #[serde(default)]
    lateral_force: Option<f64>,
}

/// `tests/fixtures/cart_dynamics.json`, written by `codegen/`.
#[derive(Deserialize)]
struct Fixture {
    parameter_order: Vec<String>,
    parameter_sets: Vec<ParamSet>,
    cases: Vec<Case>,
}

impl Fixture {
    fn load() -> Self {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/cart_dynamics.json");
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path}: {e}"));
        serde_json::from_str(&text).expect("fixture parses")
    }

    fn params(&self, i: usize) -> CartParams<f64> {
        let set = &self.parameter_sets[i];
        let mut a = [0.0; 8];
        assert_eq!(self.parameter_order.len(), a.len(), "parameter set {}", set.name);
        for (slot, name) in a.iter_mut().zip(&self.parameter_order) {
            *slot = set.params[name];
        }
        CartParams::from_array(&a)
    }
}

impl Case {
    fn contact(&self) -> ContactModel {
        match self.model.as_str() {
            "free" => ContactModel::Free,
            "no_slip" => ContactModel::NoSlip,
            other => panic!("unknown contact model {other}"),
        }
    }
    fn state(&self) -> [f64; STATES] {
        CartState { q: self.q, q_dot: self.q_dot }.to_array()
    }
}

/// A cart with both centre-of-mass offsets and friction, to exercise every term.
fn offset_params() -> CartParams<f64> {
    CartParams {
        mass: 3.4,
        inertia: 0.051,
        com_x: -0.045,
        com_y: 0.021,
        half_track: 0.16,
        wheel_radius: 0.05,
        wheel_friction: 0.012,
        yaw_friction: 0.03,
    }
}

fn frictionless(p: CartParams<f64>) -> CartParams<f64> {
    CartParams { wheel_friction: 0.0, yaw_friction: 0.0, ..p }
}

fn centred(p: CartParams<f64>) -> CartParams<f64> {
    CartParams { com_x: 0.0, com_y: 0.0, ..p }
}

/// A moving cart: heading within +-3.2 rad, position within +-2 m, yaw rate
/// within +-4 rad/s, velocity within +-1.5 m/s on each axis.
fn state() -> impl Strategy<Value = [f64; STATES]> {
    let q = (-3.2..3.2, -2.0..2.0, -2.0..2.0);
    let q_dot = (-4.0..4.0, -1.5..1.5, -1.5..1.5);
    (q, q_dot).prop_map(|((a, x, y), (a_dot, x_dot, y_dot))| {
        CartState { q: [a, x, y], q_dot: [a_dot, x_dot, y_dot] }.to_array()
    })
}

/// A moving cart without lateral slip: forward speed within +-1.5 m/s.
fn rolling_state() -> impl Strategy<Value = [f64; STATES]> {
    (state(), -1.5..1.5).prop_map(|(x, v)| {
        let s = CartState::from_array(&x);
        CartState::rolling(s.q[0], s.q[1], s.q[2], v, s.q_dot[0]).to_array()
    })
}

/// Wheel torques within +-0.5 N m.
fn torques() -> impl Strategy<Value = [f64; INPUTS]> {
    proptest::array::uniform(-0.5..0.5)
}

/// A random cart: 0.2 to 20 kg, 1e-3 to 1 kg m^2, centre of mass within
/// 0.3 m ahead or behind and anywhere between the wheels (|c_y| < 0.99 l),
/// half track 0.05 to 0.4 m, wheels of 1 to 20 cm, frictions 1e-3 to 0.05
/// N m s/rad. The defaults and `offset_params` lie inside these ranges.
fn params() -> impl Strategy<Value = CartParams<f64>> {
    let body = (0.2..20.0, 1e-3..1.0, -0.3..0.3, -0.99..0.99);
    let wheels = (0.05..0.4, 0.01..0.2, 1e-3..0.05, 1e-3..0.05);
    (body, wheels).prop_map(|((mass, inertia, com_x, side), (l, r, b_w, b_a))| CartParams {
        mass,
        inertia,
        com_x,
        com_y: side * l,
        half_track: l,
        wheel_radius: r,
        wheel_friction: b_w,
        yaw_friction: b_a,
    })
}

/// Either contact model.
fn contact() -> impl Strategy<Value = ContactModel> {
    proptest::sample::select(MODELS.to_vec())
}

/// A state the contact model admits: the no-slip constraint force does no
/// work only on states that do not slide.
fn consistent_state(contact: ContactModel) -> BoxedStrategy<[f64; STATES]> {
    match contact {
        ContactModel::Free => state().boxed(),
        ContactModel::NoSlip => rolling_state().boxed(),
    }
}

fn tight() -> Dopri5Options<f64> {
    Dopri5Options { rtol: 1e-10, atol: 1e-12, ..Dopri5Options::default() }
}

/// The state at each of `times` (s) under constant `tau`, Dopri5 at rtol 1e-10.
fn trajectory(model: &Cart<f64>, x0: [f64; STATES], tau: [f64; 2], times: &[f64]) -> Vec<[f64; STATES]> {
    let mut out = Vec::with_capacity(times.len());
    let mut stepper = Dopri5::new(tight(), 0.0, &x0).unwrap();
    stepper.advance(model, &tau, times, |_, x| out.push(*x)).unwrap();
    out
}

fn times(duration: f64, n: usize) -> Vec<f64> {
    (1..=n).map(|i| duration * i as f64 / n as f64).collect()
}

#[test]
fn accelerations_match_sympy_fixture_in_f64() {
    let fx = Fixture::load();
    assert!(fx.cases.len() >= 40 && fx.parameter_sets.len() >= 2);
    let mut worst: f64 = 0.0;
    for case in &fx.cases {
        let model = Cart::new(fx.params(case.set), case.contact()).unwrap();
        let qdd = model.accelerations(&case.q, &case.q_dot, &case.tau);
        let err = rel_err(&qdd, &case.q_ddot, 1e-300);
        assert!(
            err < 1e-10,
            "{} set {} q {:?}: {qdd:?} vs {:?} ({err:e})",
            case.model,
            case.set,
            case.q,
            case.q_ddot
        );
        worst = worst.max(err);
        let lambda = model.lateral_force(&case.state(), &case.tau);
        match case.lateral_force {
            Some(want) => {
                let err = (lambda - want).abs() / want.abs().max(1e-300);
                assert!(err < 1e-10, "lateral force {lambda} vs {want}");
                worst = worst.max(err);
            }
            None => assert_eq!(lambda, 0.0, "the free model has no constraint force"),
        }
    }
    assert!(fx.cases.iter().any(|c| c.lateral_force.is_some()));
    eprintln!("worst f64 relative error against SymPy: {worst:e}");
}

#[test]
fn accelerations_match_sympy_fixture_in_f32() {
    let fx = Fixture::load();
    let mut worst: f64 = 0.0;
    for case in &fx.cases {
        let p = CartParams::from_array(&fx.params(case.set).to_array().map(|v| v as f32));
        let model = Cart::new(p, case.contact()).unwrap();
        let qdd = model.accelerations(
            &case.q.map(|v| v as f32),
            &case.q_dot.map(|v| v as f32),
            &case.tau.map(|v| v as f32),
        );
        worst = worst.max(rel_err(&qdd.map(f64::from), &case.q_ddot, 1e-300));
    }
    eprintln!("worst f32 relative error against SymPy: {worst:e}");
    // f32 carries 6e-8 relative; the solves and the cancelling velocity
    // terms lose a little more.
    assert!(worst < 1e-4, "{worst:e}");
}

/// The closed form of `docs/cart-model.md` ("Lagrange's equations"), typed in.
fn spec_mass_matrix(p: &CartParams<f64>, alpha: f64) -> [[f64; 3]; 3] {
    let (s, c) = alpha.sin_cos();
    let (m, cx, cy) = (p.mass, p.com_x, p.com_y);
    let m01 = -m * (cx * s + cy * c);
    let m02 = m * (cx * c - cy * s);
    [[p.inertia + m * (cx * cx + cy * cy), m01, m02], [m01, m, 0.0], [m02, 0.0, m]]
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn mass_matrix_is_the_spec_closed_form_and_positive_definite(
        p in params(),
        q in (-7.0..7.0, -5.0..5.0, -5.0..5.0),
    ) {
        let model = Cart::new(p, ContactModel::Free).unwrap();
        let q = [q.0, q.1, q.2];
        let m = model.mass_matrix(&q);
        let want = spec_mass_matrix(&p, q[0]);
        for i in 0..3 {
            prop_assert!(rel_err(&m[i], &want[i], 1e-300) < 1e-14, "row {}: {:?} vs {:?}", i, m[i], want[i]);
        }
        let mat = nalgebra::SMatrix::<f64, 3, 3>::from_fn(|i, j| m[i][j]);
        prop_assert_eq!(mat, mat.transpose(), "M not symmetric at {:?}", q);
        let min = mat.symmetric_eigenvalues().min();
        prop_assert!(min > 0.0, "M not positive definite: {} for {:?}", min, p);
        // det M = m^2 I, the reason the affine form is a trig polynomial.
        let det = mat.determinant();
        prop_assert!((det - p.mass * p.mass * p.inertia).abs() < 1e-12 * det, "{}", det);
    }
}

proptest! {
    #![proptest_config(config(200))]

    /// The generated `L D L^T` solve of both contact models against the
    /// dense Cholesky and LU solves: all three are backward stable, so they
    /// differ by about `cond(M)` units of rounding; over these carts
    /// `cond(M)` reaches about 2e4 (20 kg on 1e-3 kg m^2), whence 1e-11
    /// (the largest difference seen is 1.8e-14).
    #[test]
    fn generated_solve_agrees_with_cholesky_and_lu(p in params(), x in state(), tau in torques()) {
        use ballbot_core::linalg::{cholesky_solve, lu_solve};
        for contact in MODELS {
            let model = Cart::new(p, contact).unwrap();
            let s = CartState::from_array(&x);
            let m = model.mass_matrix(&s.q);
            let f = model.forcing(&s.q, &s.q_dot, &tau);
            let mut rhs = vec![f];
            if contact == ContactModel::NoSlip {
                rhs.push(ballbot_core::generated::cart::no_slip_constraint(&s.q, &s.q_dot).0);
            }
            let factor = ballbot_core::generated::cart::ldl(&m);
            for b in rhs {
                let x = ballbot_core::generated::cart::ldl_solve(&factor, &b);
                let lu = lu_solve(&m, &b.map(|v| [v])).unwrap().map(|row| row[0]);
                for (name, reference) in [("Cholesky", cholesky_solve(&m, &b)), ("LU", lu)] {
                    prop_assert!(rel_err(&x, &reference, 1e-300) < 1e-11, "{}: {:?} vs {:?}", name, x, reference);
                }
            }
        }
    }
}

#[test]
fn a_cart_mass_matrix_that_is_not_positive_definite_gives_no_finite_entry() {
    use ballbot_core::generated::cart::{ldl, ldl_solve};
    let m = Cart::new(CartParams::default(), ContactModel::Free).unwrap().mass_matrix(&[0.3, 0.0, 0.0]);
    let b: [f64; 3] = [1.0, -0.5, 0.25];
    assert!(ldl_solve(&ldl(&m), &b).iter().all(|v| v.is_finite()));
    for j in 0..3 {
        for diag in [-1.0, 0.0, f64::NAN] {
            let mut bad = m;
            bad[j][j] = diag;
            let x = ldl_solve(&ldl(&bad), &b);
            assert!(x.iter().all(|v| !v.is_finite()), "M[{j}][{j}] = {diag}: {x:?}");
        }
    }
}

proptest! {
    #![proptest_config(config(100))]

    #[test]
    fn velocity_terms_and_input_matrix_are_the_spec_closed_forms(p in params(), x in state()) {
        let model = Cart::new(p, ContactModel::Free).unwrap();
        let s = CartState::from_array(&x);
        let (sa, ca) = s.q[0].sin_cos();
        let (m, cx, cy, ad) = (p.mass, p.com_x, p.com_y, s.q_dot[0]);
        let want = [0.0, -m * ad * ad * (cx * ca - cy * sa), -m * ad * ad * (cx * sa + cy * ca)];
        let got = model.velocity_terms(&s.q, &s.q_dot);
        prop_assert!(rel_err(&got, &want, 1e-300) < 1e-14, "{:?} vs {:?}", got, want);
        let (l, r) = (p.half_track, p.wheel_radius);
        let e = model.input_matrix(&s.q);
        let want_e = [[l / r, -l / r], [ca / r, ca / r], [sa / r, sa / r]];
        for i in 0..3 {
            prop_assert!(rel_err(&e[i], &want_e[i], 1e-300) < 1e-14, "E row {}", i);
        }
    }
}

proptest! {
    // Two contact models and two parameter sets of 200 states each before.
    #![proptest_config(config(800))]

    #[test]
    fn affine_form_equals_the_derivative(
        contact in contact(),
        p in params(),
        x in state(),
        tau in torques(),
    ) {
        let model = Cart::new(p, contact).unwrap();
        let f = model.drift(&x);
        let g = model.input_gain(&x);
        let affine: [f64; STATES] = core::array::from_fn(|i| f[i] + g[i][0] * tau[0] + g[i][1] * tau[1]);
        let dx = model.derivative(0.0, &x, &tau);
        let err = rel_err(&affine, &dx, 1.0);
        prop_assert!(err < 1e-12, "{:?} at {:?}: {:?} vs {:?} ({:e})", contact, x, affine, dx, err);
        prop_assert_eq!(&f[..3], &x[3..], "f(X) starts with q_dot");
        prop_assert!(g[..3].iter().all(|row| row == &[0.0; 2]));
    }
}

fn energy_drift(model: &Cart<f64>, x0: [f64; STATES]) -> f64 {
    let t0 = model.kinetic_energy(&x0);
    let path = trajectory(model, x0, [0.0; 2], &times(5.0, 500));
    path.iter().map(|x| (model.kinetic_energy(x) - t0).abs() / t0).fold(0.0, f64::max)
}

#[test]
fn kinetic_energy_is_conserved_without_torque() {
    let p = frictionless(offset_params());
    // Free: spinning at 3 rad/s while sliding sideways and forward.
    let free = Cart::new(p, ContactModel::Free).unwrap();
    let mut x_free = CartState::<f64>::at_rest(0.4, 0.2, -0.1);
    x_free.q_dot = [3.0, 0.3, 0.5];
    let x_free = x_free.to_array();
    assert!(CartState::from_array(&x_free).lateral_speed().abs() > 0.3);
    // No-slip: rolling at 0.8 m/s while turning at 2.5 rad/s.
    let no_slip = Cart::new(p, ContactModel::NoSlip).unwrap();
    let x_rolling = CartState::rolling(0.4, 0.2, -0.1, 0.8, 2.5).to_array();
    for (model, x0) in [(&free, x_free), (&no_slip, x_rolling)] {
        let drift = energy_drift(model, x0);
        eprintln!("{:?}: relative energy drift over 5 s: {drift:e}", model.contact());
        assert!(drift < 1e-8, "{:?}: {drift:e}", model.contact());
        // The motion is not trivial: the heading turns and the speeds change.
        let end = trajectory(model, x0, [0.0; 2], &[5.0])[0];
        assert!((end[0] - x0[0]).abs() > 1.0 && rel_err(&end[3..], &x0[3..], 1.0) > 1e-3);
    }
}

proptest! {
    // Each case integrates 5 s at rtol 1e-10.
    #![proptest_config(config(16))]

    /// The same from random frictionless carts and consistent states.
    #[test]
    fn kinetic_energy_is_conserved_from_random_states(
        (contact, x0) in contact().prop_flat_map(|c| (Just(c), consistent_state(c))),
        p in params(),
    ) {
        let model = Cart::new(frictionless(p), contact).unwrap();
        let drift = energy_drift(&model, x0);
        prop_assert!(drift < 1e-8, "{:?}: {:e}", contact, drift);
    }
}

#[test]
fn no_slip_axle_never_slides_sideways() {
    let model = Cart::new(offset_params(), ContactModel::NoSlip).unwrap();
    // A torque profile: accelerate, turn one way, brake while turning the other.
    let profile = [([0.3, 0.3], 1.0), ([0.4, -0.2], 1.5), ([-0.3, 0.1], 1.5), ([0.05, 0.25], 1.0)];
    let mut stepper =
        Dopri5::new(tight(), 0.0, &CartState::rolling(0.3, 0.0, 0.0, 0.2, 0.5).to_array()).unwrap();
    let (mut worst, mut fastest, mut t_end) = (0.0f64, 0.0f64, 0.0);
    for (tau, dt) in profile {
        t_end += dt;
        let ts: Vec<f64> = (1..=200).map(|i| t_end - dt + dt * i as f64 / 200.0).collect();
        stepper
            .advance(&model, &tau, &ts, |_, x| {
                let s = CartState::from_array(x);
                worst = worst.max(s.lateral_speed().abs());
                fastest = fastest.max(s.forward_speed().abs());
            })
            .unwrap();
    }
    eprintln!("largest lateral speed {worst:e} m/s (forward speeds up to {fastest:.2} m/s)");
    assert!(fastest > 0.5, "the cart barely moved: {fastest}");
    assert!(worst < 1e-9, "{worst:e}");
    // The free model under the same torques does slide (the constraint matters).
    let free = Cart::new(offset_params(), ContactModel::Free).unwrap();
    let end =
        trajectory(&free, CartState::rolling(0.3, 0.0, 0.0, 0.2, 0.5).to_array(), [0.4, -0.2], &[1.5])[0];
    assert!(CartState::from_array(&end).lateral_speed().abs() > 1e-3);
}

#[test]
fn no_slip_keeps_the_lateral_speed_of_an_inconsistent_start() {
    // Documented behaviour: the constraint acts on the accelerations.
    let model = Cart::new(offset_params(), ContactModel::NoSlip).unwrap();
    let mut s = CartState::<f64>::rolling(0.3, 0.0, 0.0, 0.5, 1.0);
    s.q_dot[1] -= 0.1 * s.q[0].sin();
    s.q_dot[2] += 0.1 * s.q[0].cos();
    assert!((s.lateral_speed() - 0.1).abs() < 1e-15);
    let end = trajectory(&model, s.to_array(), [0.2, -0.1], &[2.0])[0];
    assert!((CartState::from_array(&end).lateral_speed() - 0.1).abs() < 1e-9);
}

#[test]
fn equal_torques_drive_straight_along_the_heading() {
    let p = frictionless(CartParams { com_x: 0.04, com_y: 0.0, ..offset_params() });
    let (alpha0, tau, t) = (0.7, 0.15, 2.0);
    for contact in MODELS {
        let model = Cart::new(p, contact).unwrap();
        let x = trajectory(&model, CartState::at_rest(alpha0, 0.5, -0.3).to_array(), [tau; 2], &[t])[0];
        // x_ddot along the heading = (tau_1 + tau_2) / (r m), no yaw.
        let dist = 2.0 * tau / (p.wheel_radius * p.mass) * t * t / 2.0;
        let (dx, dy) = (x[1] - 0.5, x[2] + 0.3);
        assert!((x[0] - alpha0).abs() < 1e-12 && x[3].abs() < 1e-12, "{contact:?} yawed: {x:?}");
        assert!(
            (dx - dist * alpha0.cos()).abs() < 1e-9 * dist,
            "{contact:?}: {dx} vs {}",
            dist * alpha0.cos()
        );
        assert!(
            (dy - dist * alpha0.sin()).abs() < 1e-9 * dist,
            "{contact:?}: {dy} vs {}",
            dist * alpha0.sin()
        );
        // With the centre of mass off the centre line the same push yaws the cart.
        let lopsided = Cart::new(CartParams { com_y: 0.03, ..p }, contact).unwrap();
        let y = trajectory(&lopsided, CartState::at_rest(alpha0, 0.5, -0.3).to_array(), [tau; 2], &[t])[0];
        assert!((y[0] - alpha0).abs() > 1e-2, "{contact:?}: no yaw with c_y != 0");
    }
}

#[test]
fn opposite_torques_turn_in_place_about_the_axle_centre() {
    let p = frictionless(centred(offset_params()));
    let (tau, t) = (0.05, 1.5);
    for contact in MODELS {
        let model = Cart::new(p, contact).unwrap();
        let path =
            trajectory(&model, CartState::at_rest(-0.4, 1.0, 2.0).to_array(), [tau, -tau], &times(t, 30));
        for x in &path {
            assert!(
                (x[1] - 1.0).abs() < 1e-12 && (x[2] - 2.0).abs() < 1e-12,
                "{contact:?} centre moved: {x:?}"
            );
        }
        // alpha_ddot = 2 l tau / (r I).
        let want = -0.4 + p.half_track * 2.0 * tau / (p.wheel_radius * p.inertia) * t * t / 2.0;
        let end = path.last().unwrap();
        assert!((end[0] - want).abs() < 1e-9 * want.abs(), "{contact:?}: {} vs {want}", end[0]);
    }
}

proptest! {
    #![proptest_config(config(200))]

    #[test]
    fn centred_free_cart_is_a_rigid_body(p in params(), x in state(), tau in torques()) {
        let p = frictionless(centred(p));
        let model = Cart::new(p, ContactModel::Free).unwrap();
        let (m, i, l, r) = (p.mass, p.inertia, p.half_track, p.wheel_radius);
        let dx = model.derivative(0.0, &x, &tau);
        let push = (tau[0] + tau[1]) / r;
        let torque = l * (tau[0] - tau[1]) / r;
        let want = [torque / i, push * x[0].cos() / m, push * x[0].sin() / m];
        prop_assert!(rel_err(&dx[3..], &want, 1e-300) < 1e-13, "{:?} vs {:?} at {:?}", &dx[3..], want, x);
    }
}

/// dT/dt along the motion, exactly: the energy on dual numbers moving along X_dot.
fn energy_rate(p: &CartParams<f64>, contact: ContactModel, x: &[f64; STATES], x_dot: &[f64; STATES]) -> f64 {
    let model = Cart::new(CartParams::from_array(&p.to_array().map(|v| Dual::new(v, 0.0))), contact).unwrap();
    let xd: [Dual; STATES] = core::array::from_fn(|i| Dual::new(x[i], x_dot[i]));
    model.kinetic_energy(&xd).d
}

proptest! {
    // Two contact models of 200 states each before.
    #![proptest_config(config(400))]

    #[test]
    fn power_balance_with_friction(
        (contact, x) in contact().prop_flat_map(|c| (Just(c), consistent_state(c))),
        p in params(),
        tau in torques(),
    ) {
        let model = Cart::new(p, contact).unwrap();
        let w = model.wheel_speeds(&x);
        let wheel_power = tau[0] * w[0] + tau[1] * w[1];
        let losses = p.wheel_friction * (w[0] * w[0] + w[1] * w[1]) + p.yaw_friction * x[3] * x[3];
        prop_assert!(losses > 0.0);
        let rate = energy_rate(&p, contact, &x, &model.derivative(0.0, &x, &tau));
        let scale = wheel_power.abs().max(losses).max(1e-3);
        let err = (rate - (wheel_power - losses)).abs() / scale;
        prop_assert!(err < 1e-12, "{:?}: dT/dt {} vs {} - {} at {:?}", contact, rate, wheel_power, losses, x);
    }
}

#[test]
fn friction_dissipates_energy() {
    let p = offset_params();
    for contact in MODELS {
        let model = Cart::new(p, contact).unwrap();
        let path = trajectory(
            &model,
            CartState::rolling(0.0, 0.0, 0.0, 1.0, 3.0).to_array(),
            [0.0; 2],
            &times(5.0, 100),
        );
        let energies: Vec<f64> = path.iter().map(|x| model.kinetic_energy(x)).collect();
        assert!(energies.windows(2).all(|w| w[1] < w[0]), "{contact:?}: energy rose");
        let start = model.kinetic_energy(&CartState::rolling(0.0, 0.0, 0.0, 1.0, 3.0).to_array());
        assert!(energies.last().unwrap() < &(0.9 * start), "{contact:?}: {energies:?}");
    }
}

proptest! {
    #![proptest_config(config(100))]

    #[test]
    fn lateral_force_is_mass_times_the_lateral_acceleration_of_the_centre_of_mass(
        p in params(),
        x in rolling_state(),
        tau in torques(),
    ) {
        // Newton along the axle: only the constraint force acts there, and the
        // centre of mass accelerates sideways by c_x w_dot + w v - c_y w^2.
        let model = Cart::new(p, ContactModel::NoSlip).unwrap();
        let (w, v) = (x[3], CartState::from_array(&x).forward_speed());
        let w_dot = model.derivative(0.0, &x, &tau)[3];
        let want = p.mass * (p.com_x * w_dot + w * v - p.com_y * w * w);
        let got = model.lateral_force(&x, &tau);
        prop_assert!((got - want).abs() < 1e-12 * want.abs().max(1.0), "{} vs {} at {:?}", got, want, x);
    }
}

#[test]
fn wheel_speeds_of_a_rolling_cart() {
    let p = offset_params();
    let model = Cart::new(p, ContactModel::NoSlip).unwrap();
    let (v, w) = (0.7, -1.3);
    let x = CartState::rolling(2.1, 0.3, 0.4, v, w).to_array();
    let speeds = model.wheel_speeds(&x);
    // Right wheel at -l: v + l w; left wheel at +l: v - l w.
    let want = [(v + p.half_track * w) / p.wheel_radius, (v - p.half_track * w) / p.wheel_radius];
    assert!(rel_err(&speeds, &want, 1e-300) < 1e-14, "{speeds:?} vs {want:?}");
}

#[test]
fn rolling_states_do_not_slide() {
    let s = CartState::<f64>::rolling(1.2, 0.0, 0.0, 0.6, 2.0);
    assert!(s.lateral_speed().abs() < 1e-16);
    assert!((s.forward_speed() - 0.6).abs() < 1e-15);
    assert_eq!(CartState::from_array(&s.to_array()), s);
}

proptest! {
    // Two contact models of 50 states each before.
    #![proptest_config(config(100))]

    #[test]
    fn jacobians_are_exact(contact in contact(), p in params(), x in state(), tau in torques()) {
        let model = Cart::new(p, contact).unwrap();
        let dual =
            Cart::new(CartParams::from_array(&p.to_array().map(|v| Dual::new(v, 0.0))), contact).unwrap();
        let (a, b) = model.jacobians(&x, &tau);
        for j in 0..STATES + INPUTS {
            let xd: [Dual; STATES] = core::array::from_fn(|i| Dual::new(x[i], f64::from(i == j)));
            let td: [Dual; INPUTS] = core::array::from_fn(|i| Dual::new(tau[i], f64::from(STATES + i == j)));
            let col: Vec<f64> = dual.derivative(Dual::new(0.0, 0.0), &xd, &td).iter().map(|v| v.d).collect();
            let got: Vec<f64> =
                (0..STATES).map(|i| if j < STATES { a[i][j] } else { b[i][j - STATES] }).collect();
            let err = rel_err(&got, &col, 1.0);
            prop_assert!(err < 1e-11, "{:?} column {}: {:?} vs {:?}", contact, j, got, col);
        }
    }
}

#[test]
fn frictionless_straight_line_is_steady() {
    for contact in MODELS {
        let steady = Cart::new(frictionless(offset_params()), contact).unwrap();
        let lin = linearize(&steady, &CartState::rolling(0.5, 0.0, 0.0, 0.4, 0.0).to_array(), &[0.0; 2]);
        assert_eq!(lin.f0[3..], [0.0; 3][..], "{contact:?}: frictionless straight line is not steady");
    }
}

struct ConstantTorque([f64; 2]);

impl Controller<f64, STATES, INPUTS> for ConstantTorque {
    fn update(&mut self, _t: f64, _dt: f64, _x: &[f64; STATES]) -> [f64; INPUTS] {
        self.0
    }
}

#[test]
fn runs_in_the_closed_loop_simulator() {
    let model = Cart::new(offset_params(), ContactModel::NoSlip).unwrap();
    let x0 = CartState::rolling(0.2, 0.0, 0.0, 0.3, 0.0).to_array();
    let tau = [0.2, 0.1];
    let settings = ClosedLoop { integrator: PlantIntegrator::Rk4 { substeps: 2 }, ..ClosedLoop::new(2.0) };
    let mut samples = 0;
    let (outcome, x) = simulate(&model, &mut ConstantTorque(tau), settings, x0, |_| samples += 1).unwrap();
    assert!(outcome.is_completed(), "{outcome}");
    assert_eq!(samples, 2000);
    let want = trajectory(&model, x0, tau, &[2.0])[0];
    assert!(rel_err(&x, &want, 1.0) < 1e-9, "{x:?} vs {want:?}");
}

#[test]
fn bad_parameters_are_rejected_naming_the_field() {
    let good = CartParams::<f64>::default();
    assert!(Cart::new(good, ContactModel::Free).is_ok());
    let set = |i: usize, v: f64| {
        let mut a = good.to_array();
        a[i] = v;
        CartParams::from_array(&a)
    };
    for (i, name) in CartParams::<f64>::NAMES.iter().enumerate() {
        for bad in [f64::NAN, f64::INFINITY] {
            let err = Cart::new(set(i, bad), ContactModel::NoSlip).unwrap_err();
            assert_eq!(err.field, *name);
            assert!(err.to_string().contains(name), "{err}");
        }
    }
    let cases: [(usize, f64, &str); 10] = [
        (0, 0.0, "mass"),
        (0, -1.0, "mass"),
        (1, 0.0, "inertia"),
        (4, 0.0, "half_track"),
        (5, -0.03, "wheel_radius"),
        (6, -1e-3, "wheel_friction"),
        (7, -1e-3, "yaw_friction"),
        (3, 0.1, "com_y"),
        (3, -0.15, "com_y"),
        (5, 0.0, "wheel_radius"),
    ];
    for (i, v, name) in cases {
        let err = Cart::new(set(i, v), ContactModel::Free).unwrap_err();
        assert_eq!(err.field, name, "{err}");
    }
    // Centre of mass anywhere ahead or behind is fine; friction zero is fine.
    assert!(Cart::new(set(2, -0.5), ContactModel::Free).is_ok());
    assert!(Cart::new(set(3, 0.099), ContactModel::Free).is_ok());
}
