//! The model, its robot and the initial state.

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

use ballbot_core::display::Num;
use ballbot_core::models::ballbot::{q as coord, DOF};
use ballbot_core::models::cart::{self, CartState, ContactModel};
use ballbot_core::sim::BodyTilt;
use ballbot_core::BallbotParams;
use toml::Spanned;

use super::Checker;
use crate::error::ScenarioError;
use crate::plant::{each_ballbot, Plant};
use crate::spec::params::{overridden, param_error, param_span, with_overrides};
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
    Ok(robot)
}

/// `m` with its `[model.actual]` values in place of its parameters': the
/// robot as simulated; `None` without any.
pub(super) fn actual(m: &RawModel) -> Option<RawModel> {
    let table = m.actual.as_ref().filter(|t| !t.get_ref().is_empty())?;
    let mut actual = m.clone();
    actual.actual = None;
    for (key, value) in table.get_ref() {
        actual.params.insert(key.clone(), value.clone());
    }
    Some(actual)
}

/// The scenario's model: its numbers, with the file's overrides, and the
/// model built from them, once.
pub(super) fn model(c: &Checker<'_>, m: &RawModel, base: &Path) -> Result<(ModelSpec, Plant), ScenarioError> {
    let spec = model_spec(c, m, base)?;
    let plant = Plant::build(&spec).map_err(|e| match &spec {
        // At the override that caused it, else at the robot's name; in the
        // robot's words, where a value that looks like degrees gets the hint.
        ModelSpec::Ballbot(robot) => {
            let span = param_span(m, &e).or_else(|| m.robot.as_ref().map(Spanned::span));
            ScenarioError::at(&c.src, span, format!("model: {}", robot.explain(&e)))
        }
        ModelSpec::Thesis(_) | ModelSpec::Cart(..) => param_error(c, m, &e),
    })?;
    Ok((spec, plant))
}

fn model_spec(c: &Checker<'_>, m: &RawModel, base: &Path) -> Result<ModelSpec, ScenarioError> {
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
    let half = |v: Option<&Spanned<Vec<Spanned<f64>>>>, what: &str| -> Result<Vec<f64>, ScenarioError> {
        let Some(v) = v else { return Ok(vec![0.0; n]) };
        if v.get_ref().len() != n {
            return Err(c.error(
                v.span(),
                format!("{what} has {} entries: expected {n} ({})", v.get_ref().len(), coordinates(model)),
            ));
        }
        for x in v.get_ref() {
            c.finite_all(&[*x.get_ref()], x.span(), "initial state")?;
        }
        Ok(v.get_ref().iter().map(|x| *x.get_ref()).collect())
    };
    let (q, q_dot) = match init.map(|i| i.get_ref()) {
        Some(i) => (half(i.q.as_ref(), "q")?, half(i.q_dot.as_ref(), "q_dot")?),
        None => (vec![0.0; n], vec![0.0; n]),
    };
    // A body tilted a right angle or more lies on the floor, or beyond: an
    // angle written in degrees, or one turn too many (6.2 rad is -4.8 deg,
    // but the controller would see a 6.2 rad error).
    if let (ModelSpec::Ballbot(_) | ModelSpec::Thesis(_), Some(v)) =
        (model, init.and_then(|i| i.get_ref().q.as_ref()))
    {
        for (i, name) in [(coord::PSI_X, "psi_x"), (coord::PSI_Y, "psi_y")] {
            if q[i].abs() >= FRAC_PI_2 {
                return Err(c.error(
                    v.get_ref()[i].span(),
                    format!(
                        "q: the tilt {name} = {} rad ({} deg) is outside (-pi/2, pi/2): the angles of q are in \
                         radians, not degrees, and a tilt is written within a quarter turn of upright",
                        Num(q[i]),
                        Num((q[i].to_degrees() * 10.0).round() / 10.0)
                    ),
                ));
            }
        }
    }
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

/// The body's tilt (rad) in the state `x0` of `model`, as the run measures
/// it against its fall threshold; 0 for a state of another size.
fn tilt<P: BodyTilt<f64, N>, const N: usize>(model: &P, x0: &[f64]) -> f64 {
    <[f64; N]>::try_from(x0).map_or(0.0, |x| model.tilt(&x))
}

/// Refuses an initial state `x0` already beyond the fall threshold
/// `max_tilt_deg` (deg): the run would end at t = 0, most likely because an
/// angle of `q` was written in degrees.
pub(super) fn initial_tilt(
    c: &Checker<'_>,
    init: Option<&Spanned<RawInitial>>,
    plant: &Plant,
    x0: &[f64],
    max_tilt_deg: f64,
) -> Result<(), ScenarioError> {
    let tilt = each_ballbot!(plant, m => tilt(m, x0), Plant::Thesis(m) => tilt(m, x0), Plant::Cart(_) => 0.0);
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
