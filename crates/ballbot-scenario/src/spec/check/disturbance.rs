//! Disturbances, refused when no robot could survive them.

use std::cmp::Ordering;

use ballbot_core::display::Num;
use ballbot_core::sim::BodyTilt;
use ballbot_core::{Ballbot, BallbotState};
use toml::Spanned;

use super::Checker;
use crate::error::ScenarioError;
use crate::spec::raw::{DisturbanceKind, RawDisturbance};
use crate::spec::Disturbance;

/// Whether an impulse (N s) at the body's centre of mass on the upright
/// robot is fast enough to pass `max_tilt` (rad) within one control
/// `period` (s): past the fall threshold before the controller can answer.
pub(super) fn tips_over<const W: usize>(
    model: &Ballbot<f64, W>,
    impulse: &[f64; 3],
    period: f64,
    max_tilt: f64,
) -> bool {
    let jump = model.velocity_jump_at_com(&BallbotState::upright().to_array(), impulse);
    // The tilt rate: the model's tilt after a small step along the jumped
    // rates (the largest moving 1e-6 rad or m), over that step.
    let largest = jump.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tilt_rate = if largest == 0.0 {
        0.0
    } else {
        let step = 1e-6 / largest;
        let q = jump.map(|v| v * step);
        model.tilt(&BallbotState { q, ..BallbotState::upright() }.to_array()) / step
    };
    // NaN (an overflowing jump) tips over too.
    !matches!((tilt_rate * period).partial_cmp(&max_tilt), Some(Ordering::Less | Ordering::Equal))
}

pub(super) fn disturbance(
    c: &Checker<'_>,
    d: &Spanned<RawDisturbance>,
    duration: f64,
    period: f64,
    tips_over: &dyn Fn(&[f64; 3]) -> bool,
) -> Result<Disturbance, ScenarioError> {
    let no_robot_survives = |what: &str, v: &[f64; 3]| {
        c.error(
            d.span(),
            format!(
                "{what} [{}, {}, {}] tips the upright robot past max_tilt_deg before the next control sample",
                Num(v[0]),
                Num(v[1]),
                Num(v[2])
            ),
        )
    };
    let r = d.get_ref();
    if !(r.t.is_finite() && (0.0..=duration).contains(&r.t)) {
        return Err(c.error(
            d.span(),
            format!("disturbance time {} s: expected a time within [0, {}] s", Num(r.t), Num(duration)),
        ));
    }
    match r.kind {
        DisturbanceKind::Impulse => {
            let (Some(impulse), None, None) = (r.impulse, r.force, r.duration) else {
                return Err(c.error(d.span(), "an impulse takes `t` and `impulse` = [x, y, z] (N s) only"));
            };
            c.finite_all(&impulse, d.span(), "impulse")?;
            if tips_over(&impulse) {
                return Err(no_robot_survives("impulse (N s)", &impulse));
            }
            Ok(Disturbance::Impulse { t: r.t, impulse })
        }
        DisturbanceKind::Push => {
            let (Some(force), Some(length), None) = (r.force, r.duration, r.impulse) else {
                return Err(
                    c.error(d.span(), "a push takes `t`, `duration` (s) and `force` = [x, y, z] (N) only")
                );
            };
            c.finite_all(&force, d.span(), "force")?;
            if !(length.is_finite() && length > 0.0) {
                return Err(
                    c.error(d.span(), format!("push duration {} s: expected a positive time", Num(length)))
                );
            }
            if tips_over(&force.map(|f| f * length.min(period))) {
                return Err(no_robot_survives(
                    "the impulse of one control period of the push force (N)",
                    &force,
                ));
            }
            Ok(Disturbance::Push { t: r.t, duration: length, force })
        }
    }
}
