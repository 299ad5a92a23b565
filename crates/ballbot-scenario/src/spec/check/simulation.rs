//! The plant integrator between control samples.

use ballbot_core::display::Num;
use ballbot_core::integrate::Dopri5Options;
use ballbot_core::sim::{PlantIntegrator, MAX_SUBSTEPS};
use toml::Spanned;

use super::Checker;
use crate::error::ScenarioError;
use crate::spec::raw::{IntegratorKind, RawIntegrator};

pub(super) fn plant_integrator(
    c: &Checker<'_>,
    raw: &Spanned<RawIntegrator>,
    control_period: f64,
) -> Result<PlantIntegrator<f64>, ScenarioError> {
    let i = raw.get_ref();
    let reject = |f: &Option<Spanned<f64>>, name: &str, kind: &str| match f {
        Some(v) => Err(c.error(v.span(), format!("`{name}` is not used by integrator `{kind}`"))),
        None => Ok(()),
    };
    match i.kind {
        IntegratorKind::Rk4 => {
            reject(&i.rtol, "rtol", "rk4")?;
            reject(&i.atol, "atol", "rk4")?;
            let dt = match &i.dt {
                Some(v) => c.positive(v, "dt (s)")?,
                None => control_period,
            };
            let substeps = (control_period / dt).round();
            if substeps > MAX_SUBSTEPS as f64 {
                let span = i.dt.as_ref().map_or(raw.span(), |v| v.span());
                return Err(c.error(
                    span,
                    format!(
                        "dt = {} s makes {} RK4 steps per control period of {} s: at most {MAX_SUBSTEPS}",
                        Num(dt),
                        Num(substeps),
                        Num(control_period)
                    ),
                ));
            }
            if substeps < 1.0 || (substeps * dt - control_period).abs() > 1e-9 * control_period {
                let span = i.dt.as_ref().map_or(raw.span(), |v| v.span());
                return Err(c.error(
                    span,
                    format!(
                        "dt = {} s must divide the control period {} s into whole steps",
                        Num(dt),
                        Num(control_period)
                    ),
                ));
            }
            Ok(PlantIntegrator::Rk4 { substeps: substeps as usize })
        }
        IntegratorKind::Dopri5 => {
            reject(&i.dt, "dt", "dopri5")?;
            let tol = |v: &Option<Spanned<f64>>, name: &str, default: f64| match v {
                Some(v) => c.positive(v, name),
                None => Ok(default),
            };
            Ok(PlantIntegrator::Dopri5(Dopri5Options {
                rtol: tol(&i.rtol, "rtol", 1e-8)?,
                atol: tol(&i.atol, "atol", 1e-10)?,
                ..Dopri5Options::default()
            }))
        }
    }
}
