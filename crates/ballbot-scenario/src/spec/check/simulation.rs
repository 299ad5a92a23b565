//! The plant integrator between control samples.

use ballbot_core::integrate::Dopri5Options;
use ballbot_core::sim::{PlantIntegrator, Rk4Step};
use toml::Spanned;

use super::Checker;
use crate::error::ScenarioError;
use crate::spec::raw::{AnyIntegrator, IntegratorKind};

pub(super) fn plant_integrator(
    c: &Checker<'_>,
    raw: &Spanned<AnyIntegrator>,
    rate: f64,
) -> Result<PlantIntegrator<f64>, ScenarioError> {
    let i = &raw.get_ref().0;
    let reject = |f: &Option<Spanned<f64>>, name: &str, kind: &str| match f {
        Some(v) => Err(c.error(v.span(), format!("`{name}` is not used by integrator `{kind}`"))),
        None => Ok(()),
    };
    match i.kind {
        IntegratorKind::Rk4 => {
            reject(&i.rtol, "rtol", "rk4")?;
            reject(&i.atol, "atol", "rk4")?;
            let dt = match &i.dt {
                Some(v) => Some(c.positive(v, "dt (s)")?),
                None => None,
            };
            let step = Rk4Step::from_rate(rate, dt)
                .map_err(|e| c.error(i.dt.as_ref().map_or(raw.span(), |v| v.span()), e.to_string()))?;
            Ok(PlantIntegrator::Rk4 { substeps: step.substeps })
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
