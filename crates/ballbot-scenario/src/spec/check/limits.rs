//! Torque bounds: the controller's limit and what friction passes on.

use std::ops::Range;

use ballbot_core::display::Num;
use ballbot_core::models::ballbot::INPUTS;
use ballbot_core::BallbotParams;

use super::Checker;
use crate::error::ScenarioError;
use crate::spec::ModelSpec;

/// Standard gravity (m/s^2), for the cart, whose parameters have none.
const STANDARD_GRAVITY: f64 = 9.80665;

/// Largest friction coefficient a wheel's contact is credited with: rubber
/// on dry surfaces reaches about 1, so 2 is generous.
pub const MAX_FRICTION_COEFFICIENT: f64 = 2.0;

/// The largest wheel torque (N m) the model's contacts can pass on by
/// friction: `MAX_FRICTION_COEFFICIENT * m g r_w`, the whole robot's weight
/// `m g` being the largest normal force its wheels press with and `r_w` the
/// wheel radius.
pub fn traction_torque(model: &ModelSpec) -> f64 {
    let (mass, gravity, wheel_radius) = match model {
        ModelSpec::Ballbot(robot) => {
            // The scalars only: the wheel set is the robot's.
            let p = BallbotParams::<f64>::from_array(&robot.scalars);
            (p.ball_mass + p.body_mass + robot.wheels() as f64 * p.wheel_mass, p.gravity, p.wheel_radius)
        }
        ModelSpec::Thesis(p) => {
            (p.ball_mass + p.body_mass + INPUTS as f64 * p.wheel_mass, p.gravity, p.wheel_radius)
        }
        ModelSpec::Cart(p, _) => (p.mass, STANDARD_GRAVITY, p.wheel_radius),
    };
    MAX_FRICTION_COEFFICIENT * mass * gravity * wheel_radius
}

/// The bounds on open-loop torques (N m): the scenario's torque limit (a
/// scheduled torque beyond it would be clipped) and the traction torque.
#[derive(Clone, Copy)]
pub(super) struct TorqueBound {
    pub(super) limit: f64,
    pub(super) traction: f64,
}

impl TorqueBound {
    pub(super) fn check(
        &self,
        c: &Checker<'_>,
        tau: &[f64],
        span: Range<usize>,
    ) -> Result<(), ScenarioError> {
        let Some(&bad) = tau.iter().find(|t| t.abs() > self.limit.min(self.traction)) else {
            return Ok(());
        };
        let why = if bad.abs() > self.limit {
            format!("beyond the controller's torque_limit {} N m (it would be clipped)", Num(self.limit))
        } else {
            format!(
                "beyond the {} N m a wheel can pass on by friction ({MAX_FRICTION_COEFFICIENT} x weight x wheel radius)",
                Num(self.traction)
            )
        };
        Err(c.error(span, format!("tau contains {} N m: {why}", Num(bad))))
    }
}
