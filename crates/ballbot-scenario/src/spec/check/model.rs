//! The model, its robot and the initial state.

use std::path::Path;

use ballbot_core::display::Num;
use ballbot_core::models::ballbot::{DOF, STATES};
use ballbot_core::models::cart::{self, CartState, ContactModel};
use ballbot_core::sim::BodyTilt;
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams, ThesisBallbot};
use toml::Spanned;

use super::Checker;
use crate::error::{Location, ScenarioError};
use crate::spec::params::{overridden, param_error, with_overrides};
use crate::spec::raw::{RawContact, RawInitial, RawModel};
use crate::spec::{ModelKind, ModelSpec};
use ballbot_robot::{self as robot, Robot};

/// The scenario's robot (a shipped name or a path relative to `base`),
/// with the file's overrides.
pub(super) fn robot_spec(c: &Checker<'_>, m: &RawModel, base: &Path) -> Result<Robot, ScenarioError> {
    let mut robot = match &m.robot {
        Some(name) => {
            robot::load(name.get_ref(), base).map_err(|e| c.error(name.span(), format!("robot: {e}")))?
        }
        None => {
            robot::load(robot::DEFAULT, base).map_err(|e| c.error(m.kind.span(), format!("robot: {e}")))?
        }
    };
    let values = with_overrides(c, m, &BallbotParams::<f64>::NAMES, robot.scalars.to_vec())?;
    robot.scalars.copy_from_slice(&values);
    robot.check().map_err(|e| {
        let mut error = param_error(c, m, &e);
        // The robot's words: a value that looks like degrees gets the hint.
        error.message = format!("model: {}", robot.explain(&e));
        if error.location.is_none() {
            error.location = m.robot.as_ref().map(|r| Location::of(c.src.text, r.span().start));
        }
        error
    })?;
    Ok(robot)
}

pub(super) fn model_spec(c: &Checker<'_>, m: &RawModel, base: &Path) -> Result<ModelSpec, ScenarioError> {
    if let (ModelKind::Thesis | ModelKind::Cart, Some(r)) = (m.kind.get_ref(), &m.robot) {
        return Err(c.error(
            r.span(),
            "`robot` chooses the robot of kind `ballbot`; the thesis model and the cart have their own parameters",
        ));
    }
    match (*m.kind.get_ref(), &m.contact) {
        (ModelKind::Ballbot, None) => Ok(ModelSpec::Ballbot(robot_spec(c, m, base)?)),
        (ModelKind::Thesis, None) => Ok(ModelSpec::Thesis(overridden(c, m)?)),
        (ModelKind::Ballbot | ModelKind::Thesis, Some(contact)) => {
            Err(c.error(contact.span(), "`contact` is a cart setting; the ballbot's contacts are fixed"))
        }
        (ModelKind::Cart, contact) => {
            let contact = match contact.as_ref().map(|k| *k.get_ref()) {
                Some(RawContact::Free) => ContactModel::Free,
                Some(RawContact::NoSlip) | None => ContactModel::NoSlip,
            };
            Ok(ModelSpec::Cart(overridden(c, m)?, contact))
        }
    }
}

/// Coordinate names of each model, for messages.
pub(super) fn coordinates(model: &ModelSpec) -> &'static str {
    match model {
        ModelSpec::Ballbot(_) | ModelSpec::Thesis(_) => "x, y, psi_x, psi_y, psi_z",
        ModelSpec::Cart(..) => "alpha, x, y",
    }
}

pub(super) fn initial_state(
    c: &Checker<'_>,
    init: Option<&Spanned<RawInitial>>,
    model: &ModelSpec,
) -> Result<Vec<f64>, ScenarioError> {
    let n = match model {
        ModelSpec::Ballbot(_) | ModelSpec::Thesis(_) => DOF,
        ModelSpec::Cart(..) => cart::STATES / 2,
    };
    let half = |v: Option<&Spanned<Vec<f64>>>, what: &str| -> Result<Vec<f64>, ScenarioError> {
        let Some(v) = v else { return Ok(vec![0.0; n]) };
        if v.get_ref().len() != n {
            return Err(c.error(
                v.span(),
                format!("{what} has {} entries: expected {n} ({})", v.get_ref().len(), coordinates(model)),
            ));
        }
        c.finite_all(v.get_ref(), v.span(), "initial state")?;
        Ok(v.get_ref().clone())
    };
    let (q, q_dot) = match init.map(|i| i.get_ref()) {
        Some(i) => (half(i.q.as_ref(), "q")?, half(i.q_dot.as_ref(), "q_dot")?),
        None => (vec![0.0; n], vec![0.0; n]),
    };
    if let (ModelSpec::Cart(_, ContactModel::NoSlip), Some(init)) = (model, init) {
        let s = CartState { q: [q[0], q[1], q[2]], q_dot: [q_dot[0], q_dot[1], q_dot[2]] };
        if s.lateral_speed().abs() > 1e-12 {
            return Err(c.error(
                init.span(),
                format!(
                    "a no-slip cart cannot start sliding sideways (lateral speed {} m/s): q_dot must be \
                     (turn rate, v cos alpha, v sin alpha)",
                    s.lateral_speed()
                ),
            ));
        }
    }
    Ok(q.into_iter().chain(q_dot).collect())
}

/// The body's tilt (rad) in the state `x0`, as the run measures it against
/// its fall threshold; 0 for the cart, which has no body to tilt.
fn tilt(model: &ModelSpec, x0: &[f64]) -> f64 {
    let Ok(x) = <[f64; STATES]>::try_from(x0) else { return 0.0 };
    match model {
        // Validation has built the model before: it builds.
        ModelSpec::Ballbot(robot) => with_wheel_count!(robot.wheels(), W => robot
            .params::<W>()
            .ok()
            .and_then(|p| Ballbot::new(p).ok())
            .map_or(0.0, |m| m.tilt(&x)), else 0.0),
        ModelSpec::Thesis(p) => ThesisBallbot::new(*p).map_or(0.0, |m| m.tilt(&x)),
        ModelSpec::Cart(..) => 0.0,
    }
}

/// Refuses an initial state `x0` already beyond the fall threshold
/// `max_tilt_deg` (deg): the run would end at t = 0, most likely because an
/// angle of `q` was written in degrees.
pub(super) fn initial_tilt(
    c: &Checker<'_>,
    init: Option<&Spanned<RawInitial>>,
    model: &ModelSpec,
    x0: &[f64],
    max_tilt_deg: f64,
) -> Result<(), ScenarioError> {
    let tilt = tilt(model, x0);
    if tilt <= max_tilt_deg.to_radians() {
        return Ok(());
    }
    let span = init.map_or(0..0, |i| i.get_ref().q.as_ref().map_or(i.span(), |q| q.span()));
    Err(c.error(
        span,
        format!(
            "the initial tilt is {tilt:.4} rad ({:.1} deg), beyond max_tilt_deg = {}: the robot would fall \
             at t = 0 (the angles of q are in radians, not degrees)",
            tilt.to_degrees(),
            Num(max_tilt_deg),
        ),
    ))
}
