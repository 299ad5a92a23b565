//! The checker: a raw scenario validated and resolved, each error at the
//! file, line and column of the value that caused it.

use std::ops::Range;
use std::path::{Path, PathBuf};

use ballbot_core::display::Num;
use ballbot_core::models::ballbot::STATES;
use ballbot_core::sim::{ClosedLoop, PlantIntegrator, SettingsError};
use toml::Spanned;

use super::document::Spec;
use super::raw::StateRate;
use super::{ControllerSpec, Design, EstimatorSpec, ModelKind, ModelSpec, OutputSpec, Scenario};
use crate::error::{RunError, ScenarioError, Source};
use crate::plant::each_ballbot;

mod controller;
mod disturbance;
mod limits;
mod model;
mod mpc;
mod reference;
mod sensors;
mod simulation;
mod stages;

pub use limits::{traction_torque, MAX_FRICTION_COEFFICIENT};
pub use sensors::{kalman_rules, sample_steps, TIME_CONSTANT, TORQUE_NOISE};

use limits::TorqueBound;

pub(super) struct Checker<'a> {
    pub(super) src: Source<'a>,
    /// What resolving chose that the file did not say.
    pub(super) notes: std::cell::RefCell<Vec<String>>,
}

impl Checker<'_> {
    pub(super) fn error(&self, span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        ScenarioError::at(&self.src, Some(span), message)
    }

    /// A value that must be finite and satisfy `ok`, else `expected`.
    pub(super) fn number(
        &self,
        v: &Spanned<f64>,
        what: &str,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.error(v.span(), format!("{what} = {}: expected {expected}", Num(x))))
        }
    }

    /// A whole number from 0 to `max`, counting `unit`s.
    pub(super) fn count(
        &self,
        v: &Spanned<i64>,
        what: &str,
        unit: &str,
        max: usize,
    ) -> Result<usize, ScenarioError> {
        match usize::try_from(*v.get_ref()) {
            Ok(n) if n <= max => Ok(n),
            _ => Err(self.error(
                v.span(),
                format!("{what} = {}: expected a whole number of {unit} from 0 to {max}", v.get_ref()),
            )),
        }
    }

    pub(super) fn positive(&self, v: &Spanned<f64>, what: &str) -> Result<f64, ScenarioError> {
        self.number(v, what, |x| x > 0.0, "a positive number")
    }

    pub(super) fn finite_all(
        &self,
        values: &[f64],
        span: Range<usize>,
        what: &str,
    ) -> Result<(), ScenarioError> {
        match values.iter().find(|v| !v.is_finite()) {
            Some(v) => Err(self.error(span, format!("{what} contains {}: expected finite numbers", Num(*v)))),
            None => Ok(()),
        }
    }

    /// Rejects a key that the chosen kind does not use.
    pub(super) fn unused<T>(
        &self,
        field: &Option<Spanned<T>>,
        name: &str,
        kind: &str,
    ) -> Result<(), ScenarioError> {
        match field {
            Some(v) => Err(self.error(v.span(), format!("`{name}` is not used by controller kind `{kind}`"))),
            None => Ok(()),
        }
    }
}

/// The spec validated and resolved, its overrides in place. For the text of
/// a file (its `origin`), its `output.path` is checked as a run checks its
/// log path (not the scenario itself, not a folder, link, FIFO or device),
/// so that `check` refuses what `run` would.
pub(super) fn scenario(spec: &Spec) -> Result<Scenario, ScenarioError> {
    let paths = spec.override_paths();
    let raw = spec.raw(&paths)?;
    let (name, text, origin) = (spec.name.as_str(), spec.text.as_str(), spec.origin.as_deref());
    let c = Checker { src: Source { name: &spec.file, text, overrides: &paths }, notes: Default::default() };
    // A robot file is found relative to the scenario's folder.
    let base = origin.and_then(Path::parent).unwrap_or(Path::new(""));
    // The model the controller, estimator and reference are designed on,
    // and the plant simulated: the same unless `[model.actual]` says how
    // the robot differs from it.
    let (design_model, design_plant) = model::model(&c, &raw.model, base)?;
    let (model, plant, design) = match model::actual(&raw.model) {
        Some(m) => {
            let (model, plant) = model::model(&c, &m, base)?;
            (model, plant, Some((design_model, design_plant)))
        }
        None => (design_model, design_plant, None),
    };
    let (design_model, design_plant) = design.as_ref().map_or((&model, &plant), |(m, p)| (m, p));
    let x0 = model::initial_state(&c, raw.initial.as_ref(), &model)?;
    let sim = &raw.simulation;
    let duration = c.number(&sim.duration, "duration", |x| x > 0.0, "a positive time in seconds")?;
    let max_tilt_deg = match &sim.max_tilt_deg {
        Some(v) => c.number(v, "max_tilt_deg", |x| x > 0.0 && x <= 180.0, "an angle in (0, 180] degrees")?,
        None => 60.0,
    };
    let max_tilt = max_tilt_deg.to_radians();
    let raw_ctrl = raw.controller.as_ref();
    let rate = match raw_ctrl.and_then(|r| r.get_ref().rate.as_ref()) {
        Some(v) => c.positive(v, "controller rate (Hz)")?,
        None => 1000.0,
    };
    let control_period = 1.0 / rate;
    if control_period > duration {
        let span = raw_ctrl.and_then(|r| r.get_ref().rate.as_ref()).map_or(sim.duration.span(), |v| v.span());
        return Err(c.error(
            span,
            format!(
                "control period {} s is longer than the duration {} s",
                Num(control_period),
                Num(duration)
            ),
        ));
    }
    let integrator = simulation::plant_integrator(&c, &sim.integrator, rate)?;
    let torque_limit = match raw_ctrl.and_then(|r| r.get_ref().torque_limit.as_ref()) {
        Some(v) => c.positive(v, "torque_limit (N m)")?,
        // A robot's torque limit holds unless the file says otherwise.
        None => match &model {
            ModelSpec::Ballbot(robot) => robot.torque_limit,
            ModelSpec::Thesis(_) | ModelSpec::Cart(..) => f64::INFINITY,
        },
    };
    // The run's own settings, checked by the core as the run will be.
    let settings =
        ClosedLoop::<f64, 1> { control_period, integrator, input_limit: [torque_limit], max_tilt, duration };
    if let Err(e) = settings.validate() {
        let ctrl = raw_ctrl.map(|r| r.get_ref());
        let at = |v: Option<&Spanned<f64>>| v.map_or(sim.duration.span(), |v| v.span());
        let (span, message) = match e {
            SettingsError::ControlPeriod(_) => (at(ctrl.and_then(|r| r.rate.as_ref())), e.to_string()),
            SettingsError::InputLimit(_) => (at(ctrl.and_then(|r| r.torque_limit.as_ref())), e.to_string()),
            SettingsError::MaxTilt(rad) => {
                let message = format!(
                    "max_tilt_deg = {} is {} rad as the run compares it: expected a positive angle",
                    Num(max_tilt_deg),
                    Num(rad)
                );
                (at(sim.max_tilt_deg.as_ref()), message)
            }
            SettingsError::Substeps(_) | SettingsError::Dopri5Steps(_) | SettingsError::Integrator(_) => {
                (sim.integrator.span(), e.to_string())
            }
            SettingsError::Duration(_)
            | SettingsError::TooManySamples { .. }
            | SettingsError::PartialPeriod { .. } => (sim.duration.span(), e.to_string()),
        };
        return Err(c.error(span, message));
    }
    model::initial_tilt(&c, raw.initial.as_ref(), &plant, &x0, max_tilt_deg)?;
    let torques = TorqueBound { limit: torque_limit, traction: traction_torque(&model) };
    let motors = stages::actuators(&c, raw.actuators.as_ref(), &model)?;
    let seed = sensors::seed(&c, sim.seed.as_ref())?;
    let step = super::scenario::plant_step(control_period, &integrator);
    let sensors = sensors::sensors(&c, raw.sensors.as_ref(), &model, rate, step)?;
    let control_steps = match integrator {
        PlantIntegrator::Rk4 { substeps } => substeps,
        PlantIntegrator::Dopri5(_) => 1,
    };
    let estimator = sensors::estimator(&c, raw.estimator.as_ref(), &model, &sensors, control_steps)?;
    if let (EstimatorSpec::Kalman { torque_noise, steady }, Some(e), Some(imu), Some(encoders)) =
        (estimator, raw.estimator.as_ref(), &sensors.imu, &sensors.encoders)
    {
        // Designed here too, so that a filter that cannot be is an error at
        // its kind, not at the run.
        let designed = each_ballbot!(design_plant,
            m => <[f64; STATES]>::try_from(x0.as_slice()).map_err(|_| "the initial state's size".to_owned()).and_then(|x| {
                crate::model::kalman_design(m, (imu, encoders), (torque_noise, steady), step, &x).map(|_| ())
            }),
            _ => Ok(()),
        );
        designed.map_err(|why| c.error(e.get_ref().kind.span(), why))?;
    }
    if let (PlantIntegrator::Dopri5(_), Some(table)) = (integrator, raw.sensors.as_ref()) {
        return Err(c.error(
            table.span(),
            "sensors read on the fixed steps of the \"rk4\" integrator: `dopri5` has none",
        ));
    }
    let delay = stages::delay(&c, raw_ctrl.and_then(|r| r.get_ref().delay.as_ref()))?;
    let reference = reference::reference(&c, raw.reference.as_ref(), raw_ctrl, design_plant, &x0)?;
    let controller = match raw_ctrl {
        Some(rc) => {
            controller::controller(&c, rc, design_model, design_plant, control_period, duration, torques)?
        }
        None => ControllerSpec::None,
    };
    if let (ModelSpec::Cart(..) | ModelSpec::Thesis(_), Some(d)) = (&model, raw.disturbances.first()) {
        let which = if model.kind() == ModelKind::Cart {
            "the cart"
        } else {
            "the thesis model (its equations have no external force)"
        };
        return Err(c.error(
            d.span(),
            format!("disturbances act on the physical ballbot's body; {which} takes none"),
        ));
    }
    let tipping = |impulse: &[f64; 3]| each_ballbot!(&plant, m => disturbance::tips_over(m, impulse, control_period, max_tilt), _ => false);
    let disturbances = raw
        .disturbances
        .iter()
        .map(|d| disturbance::disturbance(&c, d, duration, control_period, &tipping))
        .collect::<Result<Vec<_>, _>>()?;
    let period = |v: &Option<Spanned<f64>>, what: &str, default_hz: f64| -> Result<f64, ScenarioError> {
        let hz = match v {
            Some(v) => c.positive(v, what)?,
            None => default_hz,
        };
        Ok((1.0 / hz).max(control_period))
    };
    let output = OutputSpec {
        path: match &raw.output.path {
            Some(p) => {
                if let Some(why) = crate::output::path_text_problem(p.get_ref()) {
                    return Err(c.error(p.span(), why));
                }
                let log = PathBuf::from(p.get_ref());
                if let Some(Err(RunError::Output { message, .. })) =
                    origin.map(|o| crate::output::check_output(&log, &[o]))
                {
                    return Err(c.error(p.span(), format!("output.path cannot take the log: {message}")));
                }
                Some(log)
            }
            None => None,
        },
        state_period: match &raw.output.state_rate {
            Some(v) => match *v.get_ref() {
                StateRate::Every => control_period,
                StateRate::Hz(hz) => period(&Some(Spanned::new(v.span(), hz)), "state_rate (Hz)", 100.0)?,
            },
            None => period(&None, "state_rate (Hz)", 100.0)?,
        },
        scene_period: period(&raw.output.scene_rate, "scene_rate (Hz)", 30.0)?,
    };
    Ok(Scenario {
        name: name.to_owned(),
        description: raw.description,
        text: text.to_owned(),
        overrides: spec.overrides().to_vec(),
        design: design.map(|(model, plant)| Design { model, plant }),
        model,
        plant,
        x0,
        duration,
        control_period,
        integrator,
        max_tilt,
        torque_limit,
        controller,
        reference,
        disturbances,
        motors,
        delay,
        seed,
        sensors,
        estimator,
        output,
        notes: c.notes.take(),
    })
}
