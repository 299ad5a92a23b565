//! Physical laws of the ballbot, checked at one state of any robot: shared
//! by the tests of the thesis's wheel set (`ballbot_dynamics.rs`) and of
//! every wheel set (`wheel_set_physics.rs`).

use ballbot_core::integrate::{Dopri5, Dopri5Options};
use ballbot_core::models::ballbot::{split_state, DOF, STATES};
use ballbot_core::Ballbot;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

/// `M` symmetric positive definite and `T = 1/2 q_dot^T M q_dot` (to
/// 1e-12 relative) at `x`.
pub fn mass_matrix_law<const W: usize>(
    model: &Ballbot<f64, W>,
    x: &[f64; STATES],
) -> Result<(), TestCaseError> {
    let (q, q_dot) = split_state(x);
    let (m, _) = model.mass_matrix_and_forcing(q, q_dot, &[0.0; W]);
    let mat = nalgebra::SMatrix::<f64, DOF, DOF>::from_fn(|i, j| m[i][j]);
    prop_assert_eq!(mat, mat.transpose(), "M not symmetric at {:?}", q);
    let min = mat.symmetric_eigenvalues().min();
    prop_assert!(min > 0.0, "M not positive definite at {:?}: {}", q, min);
    let (t, _) = model.energy(x);
    let form =
        (0..DOF).map(|i| (0..DOF).map(|j| q_dot[i] * m[i][j] * q_dot[j]).sum::<f64>()).sum::<f64>() / 2.0;
    prop_assert!((t - form).abs() <= 1e-12 * t, "T {} vs 1/2 q_dot^T M q_dot {}", t, form);
    Ok(())
}

/// The largest relative drift of `T + V` over 2 s without torque from `x0`
/// (Dopri5 at rtol 1e-10, sampled every 50 ms), the initial energy (J) and
/// the final state.
pub fn energy_drift<const W: usize>(
    model: &Ballbot<f64, W>,
    x0: &[f64; STATES],
) -> (f64, f64, [f64; STATES]) {
    let energy = |x: &[f64; STATES]| {
        let (t, v) = model.energy(x);
        t + v
    };
    let e0 = energy(x0);
    let opts = Dopri5Options { rtol: 1e-10, atol: 1e-12, ..Dopri5Options::default() };
    let mut stepper = Dopri5::new(opts, 0.0, x0).unwrap();
    let times: Vec<f64> = (1..=40).map(|i| f64::from(i) * 0.05).collect();
    let mut worst: f64 = 0.0;
    stepper
        .advance(model, &[0.0; W], &times, |_, x| worst = worst.max((energy(x) - e0).abs() / e0.abs()))
        .unwrap();
    (worst, e0, *stepper.x())
}
