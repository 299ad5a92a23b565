//! How fast a robot falls: the unstable eigenvalue of its linearised rest
//! state, which `ballbot robots` and `ballbot.robots()` report.

use ballbot_core::control::Linearize;
use ballbot_core::models::ballbot::STATES;
use ballbot_core::Ballbot;
use ballbot_robot::Robot;

use crate::plant::{each_ballbot, Plant};
use crate::spec::ModelSpec;

/// Most QR sweeps of the eigenvalue computation: a 10 x 10 matrix
/// converges in a few dozen.
const SCHUR_ITERATIONS: usize = 10_000;

/// The largest real part of the eigenvalues of `robot`'s 3-D model
/// linearised at its rest state ([`Ballbot::trim`]: the upright for an
/// equally spaced wheel set), rad/s: the rate at which the upright robot
/// falls. NaN if the robot's numbers build no model (possible only after
/// its fields were changed by hand: loading validates them) or the
/// eigenvalue iteration does not converge.
pub fn unstable_eigenvalue(robot: &Robot) -> f64 {
    match Plant::build(&ModelSpec::Ballbot(robot.clone())) {
        Ok(plant) => each_ballbot!(&plant, m => largest_real_part(m), _ => f64::NAN),
        Err(_) => f64::NAN,
    }
}

/// The largest real part of the eigenvalues of `model` at its rest state.
fn largest_real_part<const W: usize>(model: &Ballbot<f64, W>) -> f64 {
    let (a, _) = model.jacobians(&model.trim(0.0).to_array(), &[0.0; W]);
    let m = nalgebra::SMatrix::<f64, STATES, STATES>::from_fn(|i, j| a[i][j]);
    // A bounded number of QR sweeps: a matrix that does not converge
    // (hostile numbers) gives NaN, never a hang.
    nalgebra::linalg::Schur::try_new(m, f64::EPSILON, SCHUR_ITERATIONS).map_or(f64::NAN, |schur| {
        schur.complex_eigenvalues().iter().map(|e| e.re).fold(f64::NEG_INFINITY, f64::max)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_robot_falls_from_its_upright() {
        for robot in ballbot_robot::shipped().unwrap() {
            assert!(unstable_eigenvalue(&robot) > 0.0, "{}: the upright is unstable", robot.name);
        }
        let mut broken = ballbot_robot::load("kugle", "".as_ref()).unwrap();
        broken.scalars[0] = -1.0;
        assert!(unstable_eigenvalue(&broken).is_nan());
    }
}
