//! The generated `L D L^T` solves of the ballbot's mass matrix: the fused
//! `accelerations` (M, F and the solve in one body) and the `ldl` /
//! `ldl_solve` pair agree with the generic dense solves on random states of
//! every robot, and give non-finite results when the matrix is not positive
//! definite.

mod common;

use ballbot_core::generated::ballbot as gen;
use ballbot_core::linalg::{cholesky_solve, lu_solve, mat_vec, norm_inf};
use ballbot_core::models::ballbot::{BallbotState, DOF, MAX_WHEELS, STATES};
use ballbot_core::{Ballbot, BallbotParams};
use common::robots::{each_robot, RobotCheck};
use common::{ballbot_state, rel_err};
use proptest::array::uniform;
use proptest::test_runner::TestRunner;

/// Random states, torques and an extra generalised force per robot.
const CASES: u32 = 48;

/// Largest backward error `|M x - b| / (|M| |x| + |b|)` (infinity norms)
/// accepted: 8 units of rounding (the robots here reach 0.67).
const BACKWARD: f64 = 8.0 * f64::EPSILON;

/// Largest relative difference from the dense Cholesky and LU solutions:
/// each solve is backward stable, so they differ by up to about `cond(M)`
/// times a few units of rounding; the mass matrices drawn here have
/// condition numbers (infinity norm) up to about 200, so 1e-12 leaves a
/// margin of ten over 200 x 2 eps (the largest difference seen is 1.7e-15).
const FORWARD: f64 = 1e-12;

fn backward_error(m: &[[f64; DOF]; DOF], x: &[f64; DOF], b: &[f64; DOF]) -> f64 {
    let r = mat_vec(m, x);
    let res = r.iter().zip(b).map(|(ri, bi)| (ri - bi).abs()).fold(0.0, f64::max);
    let xn = x.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let bn = b.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    res / (norm_inf(m) * xn + bn)
}

fn check_solution(name: &str, what: &str, m: &[[f64; DOF]; DOF], x: &[f64; DOF], b: &[f64; DOF]) {
    let back = backward_error(m, x, b);
    assert!(back <= BACKWARD, "{name}: {what}: backward error {back:e} at M = {m:?}, b = {b:?}");
    let chol = cholesky_solve(m, b);
    let lu = lu_solve(m, &b.map(|v| [v])).expect("M is regular").map(|row| row[0]);
    for (other, reference) in [("Cholesky", chol), ("LU", lu)] {
        let err = rel_err(x, &reference, 1e-300);
        assert!(err <= FORWARD, "{name}: {what}: {err:e} from {other} ({x:?} vs {reference:?})");
    }
}

struct AgreesWithDenseSolves;

impl RobotCheck for AgreesWithDenseSolves {
    fn check<const W: usize>(&self, name: &str, p: &BallbotParams<f64, W>) {
        let model = Ballbot::new(*p).unwrap();
        let mut runner = TestRunner::new(common::config(CASES));
        let inputs = (ballbot_state(), uniform::<_, MAX_WHEELS>(-1.0..1.0), uniform::<_, DOF>(-5.0..5.0));
        runner
            .run(&inputs, |(x, tau_all, q_ext)| {
                let BallbotState { q, q_dot } = BallbotState::from_array(&x);
                let tau: [f64; W] = core::array::from_fn(|i| tau_all[i]);
                let (m, f) = model.mass_matrix_and_forcing(&q, &q_dot, &tau);
                check_solution(name, "accelerations", &m, &model.accelerations(&q, &q_dot, &tau), &f);
                let pushed = model.accelerations_with_force(&q, &q_dot, &tau, &q_ext);
                let f_ext: [f64; DOF] = core::array::from_fn(|i| f[i] + q_ext[i]);
                check_solution(name, "accelerations_with_force", &m, &pushed, &f_ext);
                Ok(())
            })
            .unwrap();
    }
}

#[test]
fn generated_solves_agree_with_cholesky_and_lu_on_every_robot() {
    each_robot(&AgreesWithDenseSolves);
}

/// The factor and solve of one layout, on a matrix of its zero pattern.
type FactorSolve = fn(&[[f64; DOF]; DOF], &[f64; DOF]) -> [f64; DOF];

fn layouts() -> [(&'static str, FactorSolve); 2] {
    [
        ("balanced", |m, b| gen::ldl_solve_balanced(&gen::ldl_balanced(m), b)),
        ("general", |m, b| gen::ldl_solve(&gen::ldl(m), b)),
    ]
}

/// A symmetric matrix that is positive definite but for pivot `j`: the
/// identity plus a coupling of every pair allowed by the balanced layout's
/// zero pattern (`M[3][4] = 0`), with `M[j][j]` set to `diag`.
fn crafted(j: usize, diag: f64) -> [[f64; DOF]; DOF] {
    let mut m = [[0.0; DOF]; DOF];
    for (i, row) in m.iter_mut().enumerate() {
        for (k, v) in row.iter_mut().enumerate() {
            *v = if i == k {
                4.0
            } else if (i, k) == (3, 4) || (i, k) == (4, 3) {
                0.0
            } else {
                0.25
            };
        }
    }
    m[j][j] = diag;
    m
}

#[test]
fn a_matrix_that_is_not_positive_definite_gives_no_finite_entry() {
    let b = [1.0, -2.0, 0.5, 3.0, -1.0];
    for (layout, solve) in layouts() {
        // The crafted matrices themselves are fine at diagonal 4.
        for j in 0..DOF {
            let x = solve(&crafted(j, 4.0), &b);
            assert!(x.iter().all(|v| v.is_finite()), "{layout}: {x:?}");
        }
        // One negative or zero pivot, wherever it falls in the elimination
        // order, and NaN or infinity in the matrix: every entry non-finite.
        for j in 0..DOF {
            for diag in [-1.0, -1e-300, 0.0, f64::NAN, f64::NEG_INFINITY] {
                let x = solve(&crafted(j, diag), &b);
                assert!(x.iter().all(|v| !v.is_finite()), "{layout}: M[{j}][{j}] = {diag}: {x:?}");
            }
        }
        // Indefinite with every diagonal entry positive: a 2 x 2 block of
        // [[1, 2], [2, 1]] in rows 0 and 1.
        let mut m = crafted(0, 1.0);
        m[1][1] = 1.0;
        m[0][1] = 2.0;
        m[1][0] = 2.0;
        let x = solve(&m, &b);
        assert!(x.iter().all(|v| !v.is_finite()), "{layout}: indefinite block: {x:?}");
    }
}

#[test]
fn the_fused_path_of_a_robot_with_negative_inertia_is_not_finite() {
    // `Ballbot::new` refuses such a robot; the generated code is called with
    // its cache directly.
    let mut p = BallbotParams::<f64>::default().to_array();
    let at = |name: &str| BallbotParams::<f64>::NAMES.iter().position(|n| *n == name).unwrap();
    p[at("body_inertia_x")] = -10.0;
    p[at("body_inertia_y")] = -10.0;
    // Four equally spaced wheels: (n, sum cos, sum sin, sum cos^2, sum sin cos).
    let moments = [4.0, 0.0, 0.0, 2.0, 0.0];
    let k = gen::cache(&p, &moments);
    let x: [f64; STATES] = [0.1, -0.2, 0.05, -0.08, 0.3, 0.2, -0.1, 0.4, -0.3, 0.6];
    let BallbotState { q, q_dot } = BallbotState::from_array(&x);
    let w = [0.1, -0.05, 0.02];
    let (m, f) = gen::mass_matrix_and_forcing_balanced(&k, &q, &q_dot, &w);
    assert!(cholesky_solve(&m, &f).iter().any(|v| !v.is_finite()), "M is positive definite: {m:?}");
    let fused = gen::accelerations_balanced(&k, &q, &q_dot, &w);
    assert!(fused.iter().all(|v| !v.is_finite()), "{fused:?}");
    let general = gen::accelerations(&k, &q, &q_dot, &w);
    assert!(general.iter().all(|v| !v.is_finite()), "{general:?}");
}
