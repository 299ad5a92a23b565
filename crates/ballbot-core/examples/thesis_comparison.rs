//! The thesis model next to the physical model: the numbers and time series
//! of `docs/thesis-comparison.md`, as JSON on stdout.
//!
//! `cargo run --release -p ballbot-core --example thesis_comparison > out.json`
//!
//! `scripts/thesis-report` runs this and writes the page and its plots.
//! Everything is deterministic: the same build prints the same bytes.
//!
//! What is computed, for the thesis model (`ThesisBallbot`, section 1.4's
//! parameters) and the physical model (`Ballbot`, the defaults of `docs/model.md`):
//! - the open-loop eigenvalues at the upright, at rest;
//! - the LQR gains on the 6 tilt/heading states for the thesis's weights
//!   (Q = I6, R = I4, and its faster Q = 10 I6 and gentler R = 5 I4), and the
//!   closed-loop eigenvalues of every gain on both models' linearisations;
//! - the three open-loop torque tests of section 2.2 from rest;
//! - closed-loop runs from the thesis's pi_0 = (0, 0, 0.25, -0.25, 0.25): the
//!   thesis's PID (K_p = K_i = K_d = 5 through the physical model's wheel
//!   mixer) and each LQR gain, on both models: how each run ends, when the
//!   angles settle within 1e-3 rad, the peak wheel torque.

use ballbot_core::control::{
    expand_gain, linearize, lqr, select_inputs, select_states, BallbotPid, Controller, Linearize, PidGains,
    StateFeedback, WheelMixer,
};
use ballbot_core::integrate::rk4_step;
use ballbot_core::linalg::{identity, scale, Mat};
use ballbot_core::models::ballbot::{BallbotState, INPUTS, STATES};
use ballbot_core::sim::{simulate, BodyTilt, ClosedLoop, Divergence, Outcome, PlantIntegrator, Sample};
use ballbot_core::{Ballbot, BallbotParams, Dynamics, ThesisBallbot, ThesisParams};
use serde_json::{json, Value};

/// The thesis's tilt/heading states (psi, psi_dot).
const TILT_HEADING: [usize; 6] = [2, 3, 4, 7, 8, 9];
/// Simulated time of the closed-loop runs (s).
const CLOSED_LOOP_DURATION: f64 = 60.0;
/// Duration of the open-loop torque tests (s).
const TORQUE_TEST_DURATION: f64 = 1.5;
/// Sample spacing of the recorded time series (s).
const RECORD_EVERY: f64 = 0.02;
/// Control and integration step (s).
const DT: f64 = 1e-3;
/// A run ends when the body tilts past this (deg).
const MAX_TILT_DEG: f64 = 60.0;
/// The angles count as settled once every |psi| stays below this (rad).
const SETTLED: f64 = 1e-3;

/// The models under comparison, by name.
struct Models {
    thesis: ThesisBallbot<f64>,
    physical: Ballbot<f64>,
}

/// Eigenvalues `[re, im]` (1/s) of a square matrix, largest real part first.
fn eigenvalues<const N: usize>(a: &Mat<f64, N, N>) -> Vec<[f64; 2]> {
    let m = nalgebra::DMatrix::<f64>::from_fn(N, N, |i, j| a[i][j]);
    let mut eig: Vec<[f64; 2]> = m.complex_eigenvalues().iter().map(|l| [l.re, l.im]).collect();
    eig.sort_by(|a, b| b[0].total_cmp(&a[0]).then(b[1].total_cmp(&a[1])));
    eig
}

/// The 6-state tilt/heading LQR gain of `model` for `Q = q I6`, `R = r I4`,
/// as a 4 x 10 gain.
fn tilt_heading_lqr<M: Linearize<f64, STATES, INPUTS>>(
    model: &M,
    q: f64,
    r: f64,
) -> Mat<f64, INPUTS, STATES> {
    let lin = linearize(model, &[0.0; STATES], &[0.0; INPUTS]);
    let a6 = select_states(&lin.a, &TILT_HEADING);
    let b6 = select_inputs(&lin.b, &TILT_HEADING);
    let k6 = lqr(&a6, &b6, &scale(q, &identity()), &scale(r, &identity()), None).expect("stabilisable").k;
    expand_gain(&k6, &TILT_HEADING)
}

/// Eigenvalues of the tilt/heading closed loop `A6 - B6 K` of `model` at the
/// upright (the ball position feeds back into the angles of neither model,
/// so the full closed loop only adds four zero eigenvalues).
fn closed_loop_eigenvalues<M: Linearize<f64, STATES, INPUTS>>(
    model: &M,
    k: &Mat<f64, INPUTS, STATES>,
) -> Vec<[f64; 2]> {
    let lin = linearize(model, &[0.0; STATES], &[0.0; INPUTS]);
    let a6 = select_states(&lin.a, &TILT_HEADING);
    let b6 = select_inputs(&lin.b, &TILT_HEADING);
    let acl: Mat<f64, 6, 6> = core::array::from_fn(|i| {
        core::array::from_fn(|j| {
            a6[i][j] - (0..INPUTS).map(|m| b6[i][m] * k[m][TILT_HEADING[j]]).sum::<f64>()
        })
    });
    eigenvalues(&acl)
}

fn gain_rows(k: &Mat<f64, INPUTS, STATES>) -> Value {
    json!(k.iter().map(|row| TILT_HEADING.map(|j| row[j])).collect::<Vec<_>>())
}

/// The section 2.2 torque test `tau` from rest at the upright: (t, q)
/// samples until the body has tilted past 60 degrees (then `fell_at`).
fn torque_test<M: Dynamics<f64, STATES, INPUTS> + BodyTilt<f64, STATES>>(model: &M, tau: [f64; 4]) -> Value {
    let every = (RECORD_EVERY / DT).round() as usize;
    let steps = (TORQUE_TEST_DURATION / DT).round() as usize;
    let mut x = [0.0; STATES];
    let (mut t, mut q, mut fell_at) = (vec![0.0], vec![x[..5].to_vec()], None);
    for k in 0..steps {
        x = rk4_step(model, k as f64 * DT, &x, &tau, DT);
        let fell = model.tilt(&x) > MAX_TILT_DEG.to_radians();
        if (k + 1) % every == 0 || fell {
            t.push((k + 1) as f64 * DT);
            q.push(x[..5].to_vec());
        }
        if fell {
            fell_at = Some((k + 1) as f64 * DT);
            break;
        }
    }
    json!({"t": t, "q": q, "fell_at": fell_at})
}

/// The thesis's initial state pi_0 at rest.
fn pi_0() -> [f64; STATES] {
    let mut s = BallbotState::tilted(0.25, -0.25);
    s.q[4] = 0.25;
    s.to_array()
}

/// One closed-loop run from pi_0: outcome, settling, peak torque and the
/// recorded (t, q, tau) series.
fn closed_loop<P, C>(plant: &P, controller: &mut C) -> Value
where
    P: Dynamics<f64, STATES, INPUTS> + BodyTilt<f64, STATES>,
    C: Controller<f64, STATES, INPUTS>,
{
    let settings = ClosedLoop {
        control_period: DT,
        integrator: PlantIntegrator::Rk4 { substeps: 2 },
        max_tilt: MAX_TILT_DEG.to_radians(),
        ..ClosedLoop::new(CLOSED_LOOP_DURATION)
    };
    let every = (RECORD_EVERY / DT).round() as usize;
    let (mut t, mut q, mut tau) = (vec![], vec![], vec![]);
    let (mut peak, mut last_out, mut n) = (0.0f64, 0.0, 0usize);
    let (outcome, x_end) =
        simulate(plant, controller, settings, pi_0(), |s: &Sample<f64, STATES, INPUTS>| {
            peak = s.applied.iter().fold(peak, |m, u| m.max(u.abs()));
            if s.x[2..5].iter().any(|p| p.abs() >= SETTLED) {
                last_out = s.t;
            }
            if n % every == 0 {
                t.push(s.t);
                q.push(s.x[..5].to_vec());
                tau.push(s.applied.to_vec());
            }
            n += 1;
        })
        .expect("the comparison's settings are valid");
    let (status, fell_at) = match outcome {
        Outcome::Completed => ("completed", None),
        Outcome::Fell { t, .. } => ("fell", Some(t)),
        Outcome::Diverged { t, cause: Divergence::NonFinite } => ("non-finite", Some(t)),
        _ => ("failed", None),
    };
    let settled = outcome.is_completed() && last_out < CLOSED_LOOP_DURATION - 1.0;
    json!({
        "outcome": status,
        "outcome_text": outcome.to_string(),
        "fell_at": fell_at,
        "settled_at": if settled { Some(last_out + DT) } else { None },
        "peak_torque": peak,
        "final_position": [x_end[0], x_end[1]],
        "t": t, "q": q, "tau": tau,
    })
}

/// The same controller (built fresh for each run) on both models.
fn on_both<C: Controller<f64, STATES, INPUTS>>(models: &Models, make: impl Fn() -> C) -> Value {
    json!({
        "thesis": closed_loop(&models.thesis, &mut make()),
        "physical": closed_loop(&models.physical, &mut make()),
    })
}

fn main() {
    let models = Models {
        thesis: ThesisBallbot::new(ThesisParams::default()).expect("the thesis's parameters are valid"),
        physical: Ballbot::new(BallbotParams::default()).expect("the default parameters are valid"),
    };
    let open_loop = json!({
        "thesis": eigenvalues(&linearize(&models.thesis, &[0.0; STATES], &[0.0; INPUTS]).a),
        "physical": eigenvalues(&linearize(&models.physical, &[0.0; STATES], &[0.0; INPUTS]).a),
    });

    let weights =
        [("Q = I6, R = I4", 1.0, 1.0), ("Q = 10 I6, R = I4", 10.0, 1.0), ("Q = I6, R = 5 I4", 1.0, 5.0)];
    let mut lqr_designs = vec![];
    let mut lqr_runs = vec![];
    for (name, q, r) in weights {
        let k_thesis = tilt_heading_lqr(&models.thesis, q, r);
        let k_physical = tilt_heading_lqr(&models.physical, q, r);
        lqr_designs.push(json!({
            "weights": name,
            "gain": {"thesis": gain_rows(&k_thesis), "physical": gain_rows(&k_physical)},
            "closed_loop_eigenvalues": {
                "thesis_gain_on_thesis": closed_loop_eigenvalues(&models.thesis, &k_thesis),
                "thesis_gain_on_physical": closed_loop_eigenvalues(&models.physical, &k_thesis),
                "physical_gain_on_physical": closed_loop_eigenvalues(&models.physical, &k_physical),
                "physical_gain_on_thesis": closed_loop_eigenvalues(&models.thesis, &k_physical),
            },
        }));
        lqr_runs.push(json!({
            "weights": name,
            "thesis_gain": on_both(&models, || StateFeedback::new(k_thesis)),
            "physical_gain": on_both(&models, || StateFeedback::new(k_physical)),
        }));
    }

    let mixer = WheelMixer::for_model(&models.physical).expect("the physical wheels act on every angle");
    let gains = PidGains::new(5.0, 5.0, 5.0);
    let pid = on_both(&models, || BallbotPid::new(gains, gains, mixer));
    // The physical psi_y loop through the mixer: psi_y_ddot = a psi_y + b u at
    // the upright; a proportional gain above a / b holds the tilt up.
    let lin_p = linearize(&models.physical, &[0.0; STATES], &[0.0; INPUTS]);
    let (a_tilt, b_tilt) =
        (lin_p.a[8][3], (0..INPUTS).map(|w| lin_p.b[8][w] * mixer.matrix[w][1]).sum::<f64>());

    let tests = [[0.1, 0.0, -0.1, 0.0], [0.1, 0.0, 0.1, 0.0], [0.1, 0.1, 0.0, 0.0]];
    let torque_tests: Vec<Value> = tests
        .iter()
        .map(|&tau| {
            json!({"tau": tau, "thesis": torque_test(&models.thesis, tau), "physical": torque_test(&models.physical, tau)})
        })
        .collect();

    let q1 = models.thesis.input_matrix();
    let (a_thesis, _) = models.thesis.implicit_equations(&[0.0; 5], &[0.0; 5], &[0.0; 4]);
    let (m_physical, _) = models.physical.mass_matrix_and_forcing(&[0.0; 5], &[0.0; 5], &[0.0; 4]);
    // At rest M q_ddot = F(q) to first order, so dF/dq = M (d q_ddot / d q):
    // the gravity torque per radian of tilt (N m/rad) on each model's psi_x.
    let stiffness = |inertia: &Mat<f64, 5, 5>, a: &Mat<f64, STATES, STATES>| {
        (0..5).map(|k| inertia[2][k] * a[5 + k][2]).sum::<f64>()
    };
    let gravity_stiffness = [
        stiffness(&a_thesis, &linearize(&models.thesis, &[0.0; STATES], &[0.0; INPUTS]).a),
        stiffness(&m_physical, &linearize(&models.physical, &[0.0; STATES], &[0.0; INPUTS]).a),
    ];
    let doc = json!({
        "settings": {
            "dt": DT, "record_every": RECORD_EVERY, "closed_loop_duration": CLOSED_LOOP_DURATION,
            "torque_test_duration": TORQUE_TEST_DURATION, "settled_below": SETTLED,
            "max_tilt_deg": MAX_TILT_DEG, "torque_limit": "none",
        },
        "mixer": mixer.matrix,
        "physical_tilt_loop": {"a": a_tilt, "b": b_tilt, "kp_min": a_tilt / b_tilt},
        "thesis_q1_levers": {"tilt": q1[3][0], "heading": -q1[4][0]},
        "upright": {
            "thesis": {"inertia": a_thesis, "input": q1, "gravity_stiffness": gravity_stiffness[0]},
            "physical": {
                "inertia": m_physical,
                "input": models.physical.input_matrix(&[0.0; 5]),
                "gravity_stiffness": gravity_stiffness[1],
            },
        },
        "open_loop_eigenvalues": open_loop,
        "lqr": lqr_designs,
        "lqr_runs": lqr_runs,
        "pid": pid,
        "torque_tests": torque_tests,
    });
    println!("{}", serde_json::to_string(&doc).expect("serialisable"));
}
