//! Linearisation, Riccati solvers, LQR and PID on the ballbot and on
//! textbook systems.

mod common;

use ballbot_core::control::{
    discretize_zoh, dlqr, expand_gain, linearize, lqr, select_inputs, select_states, solve_care, solve_dare,
    BallbotPid, Controller, PidGains, RiccatiError, StateFeedback, WheelMixer,
};
use ballbot_core::control::{Pid, RiccatiSolution};
use ballbot_core::linalg::Mat;
use ballbot_core::models::ballbot::{BallbotState, INPUTS, STATES};
use ballbot_core::sim::{
    simulate, BodyTilt, ClosedLoop, Divergence, Outcome, PlantIntegrator, Sample, SettingsError,
};
use ballbot_core::{Ballbot, BallbotParams};
use common::{config, rel_err};
use nalgebra::DMatrix;
use proptest::prelude::*;
use serde::Deserialize;

/// The thesis's tilt/heading states (psi, psi_dot).
const TILT_HEADING: [usize; 6] = [2, 3, 4, 7, 8, 9];

#[derive(Deserialize)]
struct Solution {
    x: Vec<Vec<f64>>,
    k: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
struct Case {
    name: String,
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    q: Vec<Vec<f64>>,
    r: Vec<Vec<f64>>,
    n: Option<Vec<Vec<f64>>>,
    dt: f64,
    ad: Vec<Vec<f64>>,
    bd: Vec<Vec<f64>>,
    care: Solution,
    dare: Solution,
}

#[derive(Deserialize)]
struct Fixture {
    cases: Vec<Case>,
}

fn fixture() -> Fixture {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/riccati_scipy.json");
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn case(name: &str) -> Case {
    fixture().cases.into_iter().find(|c| c.name == name).unwrap_or_else(|| panic!("no case {name}"))
}

fn mat<const R: usize, const C: usize>(v: &[Vec<f64>]) -> Mat<f64, R, C> {
    assert_eq!(v.len(), R);
    core::array::from_fn(|i| core::array::from_fn(|j| v[i][j]))
}

fn flat<const R: usize, const C: usize>(m: &Mat<f64, R, C>) -> Vec<f64> {
    m.iter().flatten().copied().collect()
}

fn flat_vec(v: &[Vec<f64>]) -> Vec<f64> {
    v.iter().flatten().copied().collect()
}

fn max_real_eigenvalue<const N: usize>(a: &Mat<f64, N, N>) -> f64 {
    let m = nalgebra::DMatrix::from_fn(N, N, |i, j| a[i][j]);
    m.complex_eigenvalues().iter().map(|e| e.re).fold(f64::MIN, f64::max)
}

fn spectral_radius<const N: usize>(a: &Mat<f64, N, N>) -> f64 {
    let m = nalgebra::DMatrix::from_fn(N, N, |i, j| a[i][j]);
    m.complex_eigenvalues().iter().map(|e| e.norm()).fold(0.0, f64::max)
}

fn closed_loop<const N: usize, const M: usize>(
    a: &Mat<f64, N, N>,
    b: &Mat<f64, N, M>,
    k: &Mat<f64, M, N>,
) -> Mat<f64, N, N> {
    core::array::from_fn(|i| {
        core::array::from_fn(|j| a[i][j] - (0..M).map(|l| b[i][l] * k[l][j]).sum::<f64>())
    })
}

/// Solves both Riccati equations of a fixture case and compares with scipy.
fn check_case<const N: usize, const M: usize>(name: &str) {
    let c = case(name);
    let (a, b, q, r) = (mat::<N, N>(&c.a), mat::<N, M>(&c.b), mat::<N, N>(&c.q), mat::<M, M>(&c.r));
    let n = c.n.as_ref().map(|n| mat::<N, M>(n));
    let (ad, bd) = discretize_zoh(&a, &b, c.dt);
    assert!(rel_err(&flat(&ad), &flat_vec(&c.ad), 1.0) < 1e-12, "{name}: Ad");
    assert!(rel_err(&flat(&bd), &flat_vec(&c.bd), 1e-300) < 1e-11, "{name}: Bd");
    let cont: RiccatiSolution<f64, N, M> = solve_care(&a, &b, &q, &r, n.as_ref()).unwrap();
    let disc: RiccatiSolution<f64, N, M> = solve_dare(&ad, &bd, &q, &r, n.as_ref()).unwrap();
    for (what, ours, theirs) in [
        ("CARE X", flat(&cont.x), flat_vec(&c.care.x)),
        ("CARE K", flat(&cont.k), flat_vec(&c.care.k)),
        ("DARE X", flat(&disc.x), flat_vec(&c.dare.x)),
        ("DARE K", flat(&disc.k), flat_vec(&c.dare.k)),
    ] {
        let err = rel_err(&ours, &theirs, 1e-300);
        eprintln!("{name} {what}: relative error {err:.2e}");
        assert!(err < 1e-8, "{name} {what}: {err:e}");
    }
    assert!(max_real_eigenvalue(&closed_loop(&a, &b, &cont.k)) < 0.0, "{name}: A - BK not Hurwitz");
    assert!(spectral_radius(&closed_loop(&ad, &bd, &disc.k)) < 1.0, "{name}: Ad - Bd K not Schur");
    eprintln!("{name}: {} CARE and {} DARE doublings", cont.iterations, disc.iterations);
}

#[test]
fn riccati_matches_scipy_on_the_full_ballbot() {
    check_case::<10, 4>("ballbot_full");
}

#[test]
fn riccati_matches_scipy_on_the_tilt_heading_subsystem() {
    check_case::<6, 4>("ballbot_tilt_heading");
}

#[test]
fn riccati_matches_scipy_on_a_double_integrator() {
    check_case::<2, 1>("double_integrator");
}

#[test]
fn riccati_matches_scipy_on_an_unstable_system_with_cross_weight() {
    check_case::<2, 1>("unstable_2x2_cross");
}

/// A random LQR problem of `N` states and `M` inputs.
#[derive(Debug)]
struct Problem<const N: usize, const M: usize> {
    a: Mat<f64, N, N>,
    b: Mat<f64, N, M>,
    q: Mat<f64, N, N>,
    r: Mat<f64, M, M>,
    n: Option<Mat<f64, N, M>>,
}

/// `A` with entries in [-2, 2] (often unstable), `B` in [-1, 1] (so `(A, B)`
/// is controllable with probability one), and weights `[[Q, N], [N^T, R]]
/// = L L^T + 0.1 I` from `L` with entries in [-1, 1]: jointly positive
/// definite, so `Q - N R^-1 N^T > 0` and a stabilising solution exists.
/// The cross weight `N` is used in half the cases.
fn problem<const N: usize, const M: usize>() -> impl Strategy<Value = Problem<N, M>> {
    let a = proptest::array::uniform::<_, N>(proptest::array::uniform::<_, N>(-2.0..2.0));
    let b = proptest::array::uniform::<_, N>(proptest::array::uniform::<_, M>(-1.0..1.0));
    let l = proptest::collection::vec(-1.0..1.0f64, (N + M) * (N + M));
    (a, b, l, any::<bool>()).prop_map(|(a, b, l, cross)| {
        let l = DMatrix::<f64>::from_vec(N + M, N + M, l);
        let w = &l * l.transpose() + DMatrix::identity(N + M, N + M) * 0.1;
        Problem {
            a,
            b,
            q: core::array::from_fn(|i| core::array::from_fn(|j| w[(i, j)])),
            r: core::array::from_fn(|i| core::array::from_fn(|j| w[(N + i, N + j)])),
            n: cross.then(|| core::array::from_fn(|i| core::array::from_fn(|j| w[(i, N + j)]))),
        }
    })
}

fn dmat<const R: usize, const C: usize>(m: &Mat<f64, R, C>) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| m[i][j])
}

/// `|sum of terms|_F / sum of |term|_F`: the residual of an equation
/// relative to the size of the terms that cancel in it.
fn relative_residual(terms: &[DMatrix<f64>]) -> f64 {
    let sum = terms.iter().skip(1).fold(terms[0].clone(), |acc, t| acc + t);
    sum.norm() / terms.iter().map(|t| t.norm()).sum::<f64>()
}

/// Checks the relative residual of a Riccati solution `X` against
/// `1e3 eps cond(X)`.
///
/// A backward-stable solver leaves a relative residual of order `eps`
/// times the condition number of the equation, and `cond(X)` (the ratio of
/// its extreme eigenvalues) follows that condition number here: random
/// pairs close to uncontrollable give large, ill-determined solutions
/// (`cond(X)` up to 4e7 seen). Measured over 5000 cases of each size, the
/// residual stayed below `110 eps cond(X)` (below 4e-10 in absolute
/// terms; scipy's `solve_discrete_are` leaves 1.3e-10 on a 2 x 1 case
/// where this solver leaves 1.9e-8 at `cond(X)` = 4.6e6); 1e3 leaves a
/// factor of nine, and 30000 cases of each size pass.
fn check_residual(what: &str, residual: f64, x: &DMatrix<f64>) -> Result<(), TestCaseError> {
    let e = x.clone().symmetric_eigenvalues();
    let cond = e.max() / e.min();
    // Too ill-conditioned for the bound to say anything.
    prop_assume!(cond <= 1e12, "cond(X) = {:e}", cond);
    let bound = 1e3 * f64::EPSILON * cond;
    prop_assert!(residual < bound, "{} residual {:e} above {:e}", what, residual, bound);
    Ok(())
}

/// The stabilising CARE and DARE solutions of `p` (as continuous- and as
/// discrete-time system) satisfy their equations, are symmetric positive
/// definite, and their gains stabilise the closed loop.
fn check_riccati<const N: usize, const M: usize>(p: &Problem<N, M>) -> Result<(), TestCaseError> {
    let (a, b, q, r) = (dmat(&p.a), dmat(&p.b), dmat(&p.q), dmat(&p.r));
    let n = p.n.as_ref().map_or_else(|| DMatrix::zeros(N, M), dmat);
    let r_inv = r.clone().try_inverse().unwrap();
    let spd = |x: &DMatrix<f64>| x == &x.transpose() && x.clone().symmetric_eigenvalues().min() > 0.0;

    let care = solve_care(&p.a, &p.b, &p.q, &p.r, p.n.as_ref());
    prop_assert!(care.is_ok(), "CARE: {:?}", care);
    let care = care.unwrap();
    let x = dmat(&care.x);
    let gain = &r_inv * (b.transpose() * &x + n.transpose());
    let residual = relative_residual(&[a.transpose() * &x, &x * &a, -(&x * &b + &n) * &gain, q.clone()]);
    prop_assert!(spd(&x), "CARE X not symmetric positive definite: {}", x);
    check_residual("CARE", residual, &x)?;
    prop_assert!(rel_err(&flat(&care.k), gain.transpose().as_slice(), 1e-300) < 1e-12);
    let stable = max_real_eigenvalue(&closed_loop(&p.a, &p.b, &care.k));
    prop_assert!(stable < 0.0, "A - BK not Hurwitz: {}", stable);

    let dare = solve_dare(&p.a, &p.b, &p.q, &p.r, p.n.as_ref());
    prop_assert!(dare.is_ok(), "DARE: {:?}", dare);
    let dare = dare.unwrap();
    let x = dmat(&dare.x);
    let bt_x = b.transpose() * &x;
    let lhs = &r + &bt_x * &b;
    let gain = lhs.clone().try_inverse().unwrap() * (&bt_x * &a + n.transpose());
    let residual =
        relative_residual(&[a.transpose() * &x * &a, -x.clone(), -(a.transpose() * &x * &b + &n) * &gain, q]);
    prop_assert!(spd(&x), "DARE X not symmetric positive definite: {}", x);
    prop_assert!(rel_err(&flat(&dare.k), gain.transpose().as_slice(), 1e-300) < 1e-10);
    let radius = spectral_radius(&closed_loop(&p.a, &p.b, &dare.k));
    prop_assert!(radius < 1.0, "A - BK not Schur: {}", radius);
    check_residual("DARE", residual, &x)
}

proptest! {
    #![proptest_config(config(64))]

    #[test]
    fn riccati_solutions_of_random_2x1_problems(p in problem::<2, 1>()) {
        check_riccati(&p)?;
    }

    #[test]
    fn riccati_solutions_of_random_4x2_problems(p in problem::<4, 2>()) {
        check_riccati(&p)?;
    }

    #[test]
    fn riccati_solutions_of_random_6x4_problems(p in problem::<6, 4>()) {
        check_riccati(&p)?;
    }
}

#[test]
fn double_integrator_has_its_closed_form() {
    // x'' = u, Q = I, R = 1: X = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3].
    let s = solve_care(&[[0.0, 1.0], [0.0, 0.0]], &[[0.0], [1.0]], &[[1.0, 0.0], [0.0, 1.0]], &[[1.0]], None)
        .unwrap();
    let r3 = 3f64.sqrt();
    assert!(rel_err(&flat(&s.x), &[r3, 1.0, 1.0, r3], 1.0) < 1e-14, "{:?}", s.x);
    assert!(rel_err(&flat(&s.k), &[1.0, r3], 1.0) < 1e-14, "{:?}", s.k);
}

#[test]
fn our_linearisation_matches_the_sympy_one() {
    let c = case("ballbot_full");
    let model = Ballbot::new(BallbotParams::default()).unwrap();
    let lin = linearize(&model, &[0.0; STATES], &[0.0; INPUTS]);
    assert!(rel_err(&flat(&lin.a), &flat_vec(&c.a), 1.0) < 1e-12);
    assert!(rel_err(&flat(&lin.b), &flat_vec(&c.b), 1.0) < 1e-12);
    assert!(lin.f0.iter().all(|v| *v == 0.0), "the upright at rest is an equilibrium");
}

#[test]
fn linearisation_agrees_with_finite_differences_away_from_equilibrium() {
    use ballbot_core::Dynamics;
    let model = Ballbot::new(BallbotParams::default()).unwrap();
    let x0 = [0.3, -0.1, 0.2, -0.15, 0.7, 0.5, -0.2, 0.4, 0.3, -0.6];
    let u0 = [0.3, -0.2, 0.1, 0.05];
    let lin = linearize(&model, &x0, &u0);
    let h = 1e-6;
    for j in 0..STATES + INPUTS {
        let shift = |s: f64| {
            let mut x = x0;
            let mut u = u0;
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
        assert!(rel_err(&col, &fd, 1.0) < 1e-6, "column {j}");
    }
}

#[test]
fn unstabilisable_pairs_are_reported() {
    // The mode at 2 is unstable and the input cannot reach it.
    let a = [[1.0, 0.0], [0.0, 2.0]];
    let b = [[1.0], [0.0]];
    let q = [[1.0, 0.0], [0.0, 1.0]];
    assert_eq!(solve_care(&a, &b, &q, &[[1.0]], None).unwrap_err(), RiccatiError::NoStabilizingSolution);
    let ad = [[1.1, 0.0], [0.0, 1.3]];
    assert_eq!(solve_dare(&ad, &b, &q, &[[1.0]], None).unwrap_err(), RiccatiError::NoStabilizingSolution);
}

#[test]
fn bad_weights_are_reported() {
    let a = [[0.0, 1.0], [0.0, 0.0]];
    let b = [[0.0], [1.0]];
    let q = [[1.0, 0.0], [0.0, 1.0]];
    assert_eq!(solve_care(&a, &b, &q, &[[-1.0]], None).unwrap_err(), RiccatiError::RNotPositiveDefinite);
    assert_eq!(
        solve_care(&a, &b, &[[1.0, 0.5], [0.0, 1.0]], &[[1.0]], None).unwrap_err(),
        RiccatiError::NotSymmetric("Q")
    );
    assert_eq!(
        solve_dare(&[[f64::NAN, 0.0], [0.0, 1.0]], &b, &q, &[[1.0]], None).unwrap_err(),
        RiccatiError::NonFinite("A")
    );
    assert!(RiccatiError::NoStabilizingSolution.to_string().contains("stabilisable"));
}

#[test]
fn q_that_rewards_a_state_is_refused() {
    let a = [[0.0, 1.0], [0.0, 0.0]];
    let b = [[0.0], [1.0]];
    let ad = [[1.0, 0.01], [0.0, 1.0]];
    let bd = [[0.0], [0.01]];
    let r = [[1.0]];
    // A negative weight, and positive weights with a negative direction
    // (x = (1, -1): 1 - 4 + 1 < 0), in both equations.
    for q in [[[-1.0, 0.0], [0.0, 1.0]], [[1.0, 2.0], [2.0, 1.0]]] {
        assert_eq!(solve_care(&a, &b, &q, &r, None).unwrap_err(), RiccatiError::QNotPositiveSemidefinite);
        assert_eq!(solve_dare(&ad, &bd, &q, &r, None).unwrap_err(), RiccatiError::QNotPositiveSemidefinite);
    }
    // Semidefinite is enough: a weight on the position only.
    assert!(solve_care(&a, &b, &[[1.0, 0.0], [0.0, 0.0]], &r, None).is_ok());
    // With a cross weight what counts is Q - N R^-1 N^T: here [[1, 0], [0, -3]].
    let n = [[0.0], [2.0]];
    assert_eq!(
        solve_care(&a, &b, &[[1.0, 0.0], [0.0, 1.0]], &r, Some(&n)).unwrap_err(),
        RiccatiError::QNotPositiveSemidefinite
    );
    let message = RiccatiError::QNotPositiveSemidefinite.to_string();
    assert!(message.contains("Q must be positive semidefinite"), "{message}");
}

fn model() -> Ballbot<f64> {
    Ballbot::new(BallbotParams::default()).unwrap()
}

/// The thesis's initial state pi_0 = (0, 0, 0.25, -0.25, 0.25) at rest.
fn pi_0() -> [f64; STATES] {
    let mut s = BallbotState::tilted(0.25, -0.25);
    s.q[4] = 0.25;
    s.to_array()
}

/// Wheel torque limit of the closed-loop tests (N m): what the default
/// robot's motors are assumed to deliver at the wheel.
const TORQUE_LIMIT: f64 = 20.0;

fn settings(duration: f64) -> ClosedLoop<f64, INPUTS> {
    ClosedLoop {
        control_period: 1e-3,
        integrator: PlantIntegrator::Rk4 { substeps: 2 },
        input_limit: [TORQUE_LIMIT; INPUTS],
        max_tilt: 60f64.to_radians(),
        duration,
    }
}

/// Runs the closed loop and returns the outcome, final state, the peak
/// applied torque and the last time any |psi| exceeded `bound`.
fn run<C: Controller<f64, STATES, INPUTS>>(
    ctrl: &mut C,
    x0: [f64; STATES],
    duration: f64,
    bound: f64,
) -> (Outcome<f64>, [f64; STATES], f64, f64) {
    let mut peak: f64 = 0.0;
    let mut last_out = 0.0;
    let (outcome, x) = simulate(&model(), ctrl, settings(duration), x0, |s: &Sample<f64, STATES, INPUTS>| {
        peak = s.applied.iter().fold(peak, |m, u| m.max(u.abs()));
        if s.x[2..5].iter().any(|p| p.abs() >= bound) {
            last_out = s.t;
        }
    })
    .unwrap();
    (outcome, x, peak, last_out)
}

fn tilt_heading_lqr() -> StateFeedback<f64, STATES, INPUTS> {
    let lin = linearize(&model(), &[0.0; STATES], &[0.0; INPUTS]);
    let a6 = select_states(&lin.a, &TILT_HEADING);
    let b6 = select_inputs(&lin.b, &TILT_HEADING);
    let eye6: Mat<f64, 6, 6> = ballbot_core::linalg::identity();
    let eye4: Mat<f64, 4, 4> = ballbot_core::linalg::identity();
    let k6 = lqr(&a6, &b6, &eye6, &eye4, None).unwrap().k;
    StateFeedback::new(expand_gain(&k6, &TILT_HEADING))
}

#[test]
fn tilt_heading_lqr_balances_from_the_thesis_initial_state() {
    let (outcome, x, peak, last_out) = run(&mut tilt_heading_lqr(), pi_0(), 15.0, 1e-3);
    eprintln!("LQR Q = I6, R = I4: {outcome}, |psi| < 1e-3 from t = {last_out} s, peak torque {peak:.2} N m, final {x:?}");
    assert!(outcome.is_completed(), "{outcome}");
    // Settled, and stays settled for the last third of the run.
    assert!(last_out < 10.0, "|psi| still above 1e-3 rad at t = {last_out} s");
    assert!(peak <= TORQUE_LIMIT);
}

#[test]
fn full_state_lqr_returns_the_ball_to_its_start() {
    let lin = linearize(&model(), &[0.0; STATES], &[0.0; INPUTS]);
    let eye10: Mat<f64, 10, 10> = ballbot_core::linalg::identity();
    let eye4: Mat<f64, 4, 4> = ballbot_core::linalg::identity();
    let k = lqr(&lin.a, &lin.b, &eye10, &eye4, None).unwrap().k;
    let mut ctrl = StateFeedback::new(k);
    let (outcome, x, peak, last_out) = run(&mut ctrl, pi_0(), 20.0, 1e-3);
    eprintln!(
        "full LQR: {outcome}, settled by {last_out} s, peak {peak:.2} N m, final x = {:.2e}, y = {:.2e}",
        x[0], x[1]
    );
    assert!(outcome.is_completed(), "{outcome}");
    assert!(x[0].abs() < 1e-3 && x[1].abs() < 1e-3, "ball did not return: {x:?}");
    assert!(last_out < 15.0);
}

#[test]
fn full_state_lqr_tracks_a_reference_position_and_heading() {
    let lin = linearize(&model(), &[0.0; STATES], &[0.0; INPUTS]);
    let eye10: Mat<f64, 10, 10> = ballbot_core::linalg::identity();
    let eye4: Mat<f64, 4, 4> = ballbot_core::linalg::identity();
    let k = lqr(&lin.a, &lin.b, &eye10, &eye4, None).unwrap().k;
    let mut target = [0.0; STATES];
    target[0] = 0.5;
    target[1] = -0.3;
    target[4] = 0.2;
    let mut ctrl = StateFeedback::new(k).with_reference(target);
    let (outcome, x, _, _) = run(&mut ctrl, [0.0; STATES], 25.0, f64::INFINITY);
    assert!(outcome.is_completed(), "{outcome}");
    for i in [0, 1, 4] {
        assert!((x[i] - target[i]).abs() < 1e-3, "coordinate {i}: {} vs {}", x[i], target[i]);
    }
}

/// PID tuned for the physical model by pole placement: tilt loops at a
/// triple pole of 8 rad/s (above the 6.84 rad/s unstable eigenvalue),
/// heading at 4 rad/s.
fn tuned_pid() -> BallbotPid<f64> {
    BallbotPid::pole_placement(&model(), 8.0, 4.0).unwrap()
}

#[test]
fn tuned_pid_balances_from_the_thesis_initial_state() {
    let pid = tuned_pid();
    eprintln!("tuned PID gains: tilt {:?}, heading {:?}", pid.tilt_y.gains, pid.heading.gains);
    let (outcome, x, peak, last_out) = run(&mut pid.clone(), pi_0(), 15.0, 1e-3);
    eprintln!(
        "tuned PID: {outcome}, |psi| < 1e-3 from t = {last_out} s, peak torque {peak:.2} N m, final {x:?}"
    );
    assert!(outcome.is_completed(), "{outcome}");
    assert!(last_out < 10.0, "|psi| still above 1e-3 rad at t = {last_out} s");
    assert!(peak <= TORQUE_LIMIT);
}

#[test]
fn thesis_pid_gains_on_the_physical_model() {
    // K_p = K_i = K_d = 5 on every axis with the thesis's unit wheel
    // mixing, tuned on its own model without a gravity slope.
    let g = PidGains::new(5.0, 5.0, 5.0);
    let mut pid = BallbotPid::new(g, g, WheelMixer::for_model(&model()).unwrap());
    let (outcome, _, peak, last_out) = run(&mut pid, pi_0(), 60.0, 1e-3);
    eprintln!("thesis PID gains on the physical model: {outcome}, peak torque {peak:.2} N m, settled at {last_out} s");
    // They still balance the physical robot: the tilt loop's gain, 5 N m of
    // wheel torque per radian, times the angular acceleration per unit
    // command (23 rad/s^2 per N m) exceeds the gravity term (46.8 1/s^2);
    // but slowly (the thesis reports about 30 s on its own model).
    assert!(outcome.is_completed(), "{outcome}");
    assert!(last_out > 10.0 && last_out < 30.0, "settled at {last_out} s");
}

#[test]
fn pid_with_position_loop_returns_to_the_start_and_tracks_a_target() {
    let mut pid = BallbotPid::position_hold(&model(), 8.0, 4.0, 0.7, 0.15).unwrap();
    let pos = pid.position.unwrap();
    eprintln!("gains: tilt {:?}, position x {:?}, y {:?}", pid.tilt_y.gains, pos.x.gains, pos.y.gains);
    assert!(pos.x.gains.kp > 0.0 && pos.y.gains.kp < 0.0, "psi_y leans to +x, psi_x to -y");
    let (outcome, x, peak, _) = run(&mut pid, pi_0(), 30.0, f64::INFINITY);
    eprintln!("PID + position loop from pi_0: {outcome}, peak {peak:.2} N m, final {x:?}");
    assert!(outcome.is_completed(), "{outcome}");
    assert!(x.iter().all(|v| v.abs() < 1e-3), "not back at rest at the start: {x:?}");
    let mut pid = BallbotPid::position_hold(&model(), 8.0, 4.0, 0.7, 0.15).unwrap();
    pid.position.as_mut().unwrap().target = [1.0, -0.5];
    pid.heading_target = 0.3;
    let (outcome, x, _, _) = run(&mut pid, [0.0; STATES], 30.0, f64::INFINITY);
    assert!(outcome.is_completed(), "{outcome}");
    let err = [x[0] - 1.0, x[1] + 0.5, x[4] - 0.3];
    assert!(err.iter().all(|e| e.abs() < 1e-3), "target missed by {err:?}");
}

#[test]
fn mixer_follows_the_thesis_wheel_assignment() {
    let m = WheelMixer::for_model(&model()).unwrap().matrix;
    // psi_x -> wheels 2 and 4, psi_y -> wheels 1 and 3, psi_z -> all four.
    let tiny = 1e-12;
    assert!(m[0][0].abs() < tiny && m[2][0].abs() < tiny && m[1][0].abs() > 0.01 && m[3][0].abs() > 0.01);
    assert!(m[1][1].abs() < tiny && m[3][1].abs() < tiny && m[0][1].abs() > 0.01 && m[2][1].abs() > 0.01);
    assert!((0..4).all(|w| m[w][2].abs() > 0.01));
    // Opposite wheels oppose for a tilt and agree for the heading.
    assert!(m[0][1] * m[2][1] < 0.0 && m[1][0] * m[3][0] < 0.0);
    assert!((0..4).all(|w| m[w][2] * m[0][2] > 0.0));
}

#[test]
fn pid_anti_windup_and_derivative_on_measurement() {
    let mut pid =
        Pid::new(PidGains { kp: 1.0, ki: 10.0, kd: 0.5, derivative_filter: 0.0, output_limit: 2.0 });
    // Long saturation: the integral must not keep growing.
    for _ in 0..1000 {
        assert!(pid.update(10.0, 0.0, 0.01) <= 2.0);
    }
    let [_, i, _] = pid.terms();
    assert!(i <= 2.0 + 1e-12, "integral wound up to {i}");
    // A set-point step gives no derivative kick.
    let mut pid = Pid::new(PidGains::new(0.0, 0.0, 1.0));
    pid.update(0.0, 1.0, 0.01);
    assert_eq!(pid.update(5.0, 1.0, 0.01), 0.0);
    // The low-pass filter delays the derivative response.
    let mut filtered = Pid::new(PidGains { derivative_filter: 0.1, ..PidGains::new(0.0, 0.0, 1.0) });
    filtered.update(0.0, 0.0, 0.01);
    let raw: f64 = -(1.0 - 0.0) / 0.01;
    assert!((filtered.update(0.0, 1.0, 0.01) - raw * 0.01 / 0.11).abs() < 1e-12);
}

#[test]
fn closed_loop_runs_are_bit_identical() {
    let a = run(&mut tuned_pid(), pi_0(), 2.0, 1e-3);
    let b = run(&mut tuned_pid(), pi_0(), 2.0, 1e-3);
    assert_eq!(a.1.map(f64::to_bits), b.1.map(f64::to_bits));
    let c = run(&mut tilt_heading_lqr(), pi_0(), 2.0, 1e-3);
    let d = run(&mut tilt_heading_lqr(), pi_0(), 2.0, 1e-3);
    assert_eq!(c.1.map(f64::to_bits), d.1.map(f64::to_bits));
}

#[test]
fn discrete_lqr_balances_at_its_sample_rate() {
    let lin = linearize(&model(), &[0.0; STATES], &[0.0; INPUTS]);
    let dt = 0.01;
    let (ad, bd) = discretize_zoh(&lin.a, &lin.b, dt);
    let eye10: Mat<f64, 10, 10> = ballbot_core::linalg::identity();
    let eye4: Mat<f64, 4, 4> = ballbot_core::linalg::identity();
    let k = dlqr(&ad, &bd, &eye10, &eye4, None).unwrap().k;
    let mut ctrl = StateFeedback::new(k);
    let s = ClosedLoop {
        control_period: dt,
        integrator: PlantIntegrator::Rk4 { substeps: 10 },
        ..settings(20.0)
    };
    let (outcome, x) = simulate(&model(), &mut ctrl, s, pi_0(), |_| {}).unwrap();
    assert!(outcome.is_completed(), "{outcome}");
    assert!(x.iter().all(|v| v.abs() < 1e-3), "{x:?}");
}

#[test]
fn invalid_settings_are_errors_and_divergence_an_outcome() {
    let mut ctrl = tilt_heading_lqr();
    let bad = ClosedLoop { control_period: 0.0, ..settings(1.0) };
    let err = simulate(&model(), &mut ctrl, bad, pi_0(), |_| {}).unwrap_err();
    assert_eq!(err, SettingsError::ControlPeriod(0.0), "{err}");
    // A controller that returns NaN ends the run, it does not panic.
    struct Broken;
    impl Controller<f64, STATES, INPUTS> for Broken {
        fn update(&mut self, _: f64, _: f64, _: &[f64; STATES]) -> [f64; INPUTS] {
            [f64::NAN; INPUTS]
        }
    }
    let (outcome, _) = simulate(&model(), &mut Broken, settings(1.0), pi_0(), |_| {}).unwrap();
    assert_eq!(outcome, Outcome::Diverged { t: 0.0, cause: Divergence::NonFinite });
    assert_eq!((outcome.name(), outcome.time()), ("diverged", Some(0.0)));
    // No controller: the robot falls, reported with the time.
    struct Off;
    impl Controller<f64, STATES, INPUTS> for Off {
        fn update(&mut self, _: f64, _: f64, _: &[f64; STATES]) -> [f64; INPUTS] {
            [0.0; INPUTS]
        }
    }
    let (outcome, _) = simulate(&model(), &mut Off, settings(5.0), pi_0(), |_| {}).unwrap();
    assert!(matches!(outcome, Outcome::Fell { t, .. } if t > 0.1 && t < 2.0), "{outcome}");
}

/// How a balance run from [`TENTH_RADIAN`] went: the last time the tilt
/// was above 1e-3 rad (s) and the peak applied torque (N m).
struct Balanced {
    settled: f64,
    peak: f64,
}

/// The initial tilts of the wheel-count runs: 0.1 rad from the vertical,
/// leaning on both axes.
const TENTH_RADIAN: (f64, f64) = (0.06, -0.08);

/// Runs `ctrl` on `model` for 15 s from [`TENTH_RADIAN`] at rest, wheel
/// torques clipped to `torque_limit`, and checks that it completed with
/// the tilt below 1e-3 rad for the last third of the run.
fn balance_run<const W: usize, C: Controller<f64, STATES, W>>(
    what: &str,
    model: &Ballbot<f64, W>,
    ctrl: &mut C,
    torque_limit: f64,
) -> Balanced {
    let settings = ClosedLoop {
        control_period: 1e-3,
        integrator: PlantIntegrator::Rk4 { substeps: 2 },
        input_limit: [torque_limit; W],
        max_tilt: 60f64.to_radians(),
        duration: 15.0,
    };
    let x0 = BallbotState::tilted(TENTH_RADIAN.0, TENTH_RADIAN.1).to_array();
    let (mut settled, mut peak) = (0.0, 0.0f64);
    let (outcome, x) = simulate(model, ctrl, settings, x0, |s: &Sample<f64, STATES, W>| {
        peak = s.applied.iter().fold(peak, |m, u| m.max(u.abs()));
        if model.tilt(&s.x) >= 1e-3 {
            settled = s.t;
        }
    })
    .unwrap();
    eprintln!("{what}: {outcome}, tilt < 1e-3 rad from t = {settled:.3} s, peak torque {peak:.3} N m (limit {torque_limit})");
    assert!(outcome.is_completed(), "{what}: {outcome}");
    assert!(settled < 10.0, "{what}: tilt above 1e-3 rad at t = {settled} s; final {x:?}");
    Balanced { settled, peak }
}

/// Full-state LQR (`Q = I`, `R = I`) and the pole-placement PID (tilt
/// loops at 1.25 times the unstable eigenvalue, heading at 4 rad/s)
/// balance the robot `p` from 0.1 rad within its torque limit (N m).
fn lqr_and_pid_balance<const W: usize>(name: &str, p: BallbotParams<f64, W>, torque_limit: f64) {
    let model = Ballbot::new(p).unwrap();
    assert!(model.is_balanced(), "{name}");
    let lin = linearize(&model, &[0.0; STATES], &[0.0; W]);
    let eye_x: Mat<f64, STATES, STATES> = ballbot_core::linalg::identity();
    let eye_u: Mat<f64, W, W> = ballbot_core::linalg::identity();
    let k = lqr(&lin.a, &lin.b, &eye_x, &eye_u, None).unwrap().k;
    let unstable = max_real_eigenvalue(&lin.a);
    let lqr_run =
        balance_run(&format!("{name}, {W} wheels, LQR"), &model, &mut StateFeedback::new(k), torque_limit);
    let mut pid = BallbotPid::pole_placement(&model, 1.25 * unstable, 4.0).unwrap();
    let pid_run = balance_run(&format!("{name}, {W} wheels, PID"), &model, &mut pid, torque_limit);
    eprintln!(
        "{name}: unstable eigenvalue {unstable:.4} rad/s; settled LQR {:.3} s, PID {:.3} s; peak LQR {:.3}, PID {:.3} N m",
        lqr_run.settled, pid_run.settled, lqr_run.peak, pid_run.peak
    );
}

#[test]
fn lqr_and_pid_balance_three_four_and_five_wheel_robots_from_a_tenth_of_a_radian() {
    use common::robots::{equally_spaced_deg, shipped, RobotCheck};
    /// Balances a robot within `self.0` N m per wheel.
    struct Balances(f64);
    impl RobotCheck for Balances {
        fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
            lqr_and_pid_balance(name, *p, self.0);
        }
    }
    for robot in shipped() {
        robot.visit(&robot.name, &Balances(robot.torque));
    }
    let default = BallbotParams::<f64>::default();
    lqr_and_pid_balance(
        "default",
        default.with_wheel_azimuths_deg(equally_spaced_deg::<3>(90.0)),
        TORQUE_LIMIT,
    );
    lqr_and_pid_balance(
        "default",
        default.with_wheel_azimuths_deg(equally_spaced_deg::<5>(-7.0)),
        TORQUE_LIMIT,
    );
}
