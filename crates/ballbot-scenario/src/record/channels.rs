//! The MCAP log as a recorder: each of its channels consumes the run's
//! records and writes its own messages.
//!
//! Messages go out in the order of the channels: at a sample the state,
//! the control message, the frame transforms and scene, then the events.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ballbot_core::control::reference::Reference;
use ballbot_core::display::Num;
use ballbot_core::sim::actuators::{DcMotor, DriveMode, MotorState};
use serde_json::{json, Value};

use super::{stride, Record, Recorder};
use crate::controller::Logged;
use crate::error::RunError;
use crate::log::{finite_json, Log, Topic};
use crate::model::LoggedModel;
use crate::scene::{path_entity, Scene};
use crate::spec::{EstimatorSpec, ModelSpec, Scenario};

/// The log a channel writes to: none for a run without a log, whose
/// channels still check what they would write.
pub struct Out<'a>(Option<&'a mut Log>);

impl Out<'_> {
    /// True if messages are kept.
    pub fn is_open(&self) -> bool {
        self.0.is_some()
    }

    /// Writes `message` on `topic` at time `t` (s), if there is a log.
    pub fn write(&mut self, topic: Topic, t: f64, message: &Value) -> Result<(), RunError> {
        match &mut self.0 {
            Some(log) => log.write(topic, t, message),
            None => Ok(()),
        }
    }
}

/// One channel of the log (or a few written together), for a model with
/// `N` states and `M` inputs.
pub trait Channel<const N: usize, const M: usize> {
    /// As [`Recorder::admits`]: whether what this channel writes of the
    /// state `x` at `t` (s) is finite.
    fn admits(&mut self, _t: f64, _x: &[f64; N], _controller: Option<&dyn Logged<N, M>>) -> bool {
        true
    }

    /// Writes this channel's messages for `record` to `out`.
    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError>;
}

/// The model's state (`/ballbot/state` or `/cart/state`) every `every`
/// samples, and the final state.
struct StateChannel<'a, P> {
    model: &'a P,
    every: usize,
    /// Whether a log is written: without one, admitting a state checks its
    /// message's numbers without building it.
    logging: bool,
    /// The message of the state last admitted.
    admitted: Option<Value>,
}

impl<P: LoggedModel<N, M>, const N: usize, const M: usize> Channel<N, M> for StateChannel<'_, P> {
    fn admits(&mut self, t: f64, x: &[f64; N], _controller: Option<&dyn Logged<N, M>>) -> bool {
        if !self.logging {
            return self.model.state_finite(t, x);
        }
        let message = self.model.state_message(t, x);
        let finite = finite_json(&message);
        self.admitted = Some(message);
        finite
    }

    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        let (t, x) = match record {
            // Without a log there is nothing to write.
            _ if !out.is_open() => return Ok(()),
            Record::Sample(s) if s.k % self.every == 0 => (s.sample.t, &s.sample.x),
            Record::End(e) if e.recorded => (e.t, e.x),
            _ => return Ok(()),
        };
        let message = self.admitted.take().unwrap_or_else(|| self.model.state_message(t, x));
        out.write(Topic::State, t, &message)
    }
}

/// `/ballbot/control`: command, applied torques, saturation and the
/// controller's terms, at every control sample (whatever the state rate),
/// so that a log gives back every torque the run applied.
struct ControlChannel {
    /// The controller's terms at the sample last admitted.
    terms: Option<Value>,
    /// Whether a log is written: without one, admitting a sample checks
    /// the terms' numbers without building them.
    logging: bool,
}

impl<const N: usize, const M: usize> Channel<N, M> for ControlChannel {
    fn admits(&mut self, _t: f64, x: &[f64; N], controller: Option<&dyn Logged<N, M>>) -> bool {
        if !self.logging {
            return controller.map_or(true, |c| c.terms_finite(x));
        }
        self.terms = controller.map(|c| c.terms(x));
        self.terms.as_ref().map_or(true, finite_json)
    }

    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        let Record::Sample(step) = record else { return Ok(()) };
        // Without a log there is nothing to write.
        if !out.is_open() {
            return Ok(());
        }
        let s = step.sample;
        let admitted = self.terms.take();
        // The terms of what the controller read: the estimate, if any.
        let terms = match step.estimate {
            Some(estimate) => step.controller.terms(estimate),
            None => admitted.unwrap_or_else(|| step.controller.terms(&s.x)),
        };
        let control = json!({ "t": s.t, "command": &s.command[..], "applied": &s.applied[..], "saturated": &s.saturated[..], "terms": terms });
        out.write(Topic::Control, s.t, &control)
    }
}

/// `/ballbot/motor`: the motors' voltage, current and wheel torque at every
/// control sample, in the logs of runs whose wheels have motors.
struct MotorChannel;

impl<const N: usize, const M: usize> Channel<N, M> for MotorChannel {
    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        let Record::Sample(step) = record else { return Ok(()) };
        let Some(motors) = step.motors.filter(|_| out.is_open()) else { return Ok(()) };
        let field = |f: fn(&MotorState<f64>) -> f64| motors.iter().map(f).collect::<Vec<f64>>();
        let message = json!({
            "t": step.sample.t,
            "voltage": field(|m| m.voltage),
            "current": field(|m| m.current),
            "torque": field(|m| m.torque),
        });
        out.write(Topic::Motor, step.sample.t, &message)
    }
}

/// `/ballbot/imu` and `/ballbot/encoders`: every reading delivered, at the
/// sensors' own rates, in the logs of runs with the sensors.
struct SensorChannel;

impl<const N: usize, const M: usize> Channel<N, M> for SensorChannel {
    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        let Record::Sample(step) = record else { return Ok(()) };
        if !out.is_open() {
            return Ok(());
        }
        for r in step.imu {
            out.write(Topic::Imu, r.t, &json!({ "t": r.t, "gyro": r.gyro, "accel": r.accel }))?;
        }
        for r in step.encoders {
            out.write(Topic::Encoders, r.t, &json!({ "t": r.t, "counts": &r.counts[..] }))?;
        }
        Ok(())
    }
}

/// `/ballbot/estimate`: the estimate the controller read at every control
/// sample and its error, in the logs of runs whose controller reads one.
struct EstimateChannel;

impl<const N: usize, const M: usize> Channel<N, M> for EstimateChannel {
    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        let Record::Sample(step) = record else { return Ok(()) };
        let Some(estimate) = step.estimate.filter(|_| out.is_open()) else { return Ok(()) };
        let error: Vec<f64> = estimate.iter().zip(&step.sample.x).map(|(e, x)| e - x).collect();
        let half = N / 2;
        let message =
            json!({ "t": step.sample.t, "q": &estimate[..half], "q_dot": &estimate[half..], "error": error });
        out.write(Topic::Estimate, step.sample.t, &message)
    }
}

/// `/ballbot/reference`: what the controller follows, with every logged
/// state, in the logs of runs whose controller follows a reference.
struct ReferenceChannel {
    every: usize,
}

impl<const N: usize, const M: usize> Channel<N, M> for ReferenceChannel {
    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        let Record::Sample(step) = record else { return Ok(()) };
        if !out.is_open() || step.k % self.every != 0 {
            return Ok(());
        }
        let Some(g) = step.controller.target(step.sample.t) else { return Ok(()) };
        let message = json!({ "t": step.sample.t, "position": g.position, "velocity": g.velocity, "heading": g.heading });
        out.write(Topic::Reference, step.sample.t, &message)
    }
}

/// `/tf` and `/scene`: the model's 3-D view every `every` samples and at
/// the end; the view's display-only angles advance at every sample.
struct SceneChannel<'a, const N: usize> {
    scene: Box<dyn Scene<N> + 'a>,
    every: usize,
    /// The reference's path on the floor (m), drawn with the first scene
    /// (an entity without a lifetime, which stays); empty without a
    /// reference, and once drawn.
    path: Vec<[f64; 2]>,
}

impl<const N: usize> SceneChannel<'_, N> {
    fn write(&mut self, t: f64, x: &[f64; N], out: &mut Out<'_>) -> Result<(), RunError> {
        if !out.is_open() {
            return Ok(());
        }
        for tf in self.scene.transforms(t, x) {
            out.write(Topic::Transforms, t, &tf)?;
        }
        let mut update = self.scene.update(t);
        if let (false, Some(entities)) = (self.path.is_empty(), update["entities"].as_array_mut()) {
            entities.push(path_entity(t, &std::mem::take(&mut self.path)));
        }
        out.write(Topic::Scene, t, &update)
    }
}

impl<const N: usize, const M: usize> Channel<N, M> for SceneChannel<'_, N> {
    fn admits(&mut self, _t: f64, _x: &[f64; N], _controller: Option<&dyn Logged<N, M>>) -> bool {
        self.scene.is_finite()
    }

    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        match record {
            Record::Sample(step) => {
                // The scene is at the sample's time while it is logged.
                if step.k % self.every == 0 {
                    self.write(step.sample.t, &step.sample.x, out)?;
                }
                self.scene.advance(&step.sample.x, step.next, step.dt);
                Ok(())
            }
            Record::End(e) if e.recorded => self.write(e.t, e.x, out),
            _ => Ok(()),
        }
    }
}

/// `[x, y, z]` for an event's detail.
fn vector(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", Num(v[0]), Num(v[1]), Num(v[2]))
}

/// `/ballbot/events`: the start, the disturbances, each wheel's
/// saturation starting and ending, and the end.
struct EventChannel {
    start: String,
    saturated: Vec<bool>,
}

impl<const N: usize, const M: usize> Channel<N, M> for EventChannel {
    fn record(&mut self, record: &Record<'_, N, M>, out: &mut Out<'_>) -> Result<(), RunError> {
        // Without a log there is nothing to write.
        if !out.is_open() {
            return Ok(());
        }
        let mut event = |t: f64, kind: &str, detail: String| {
            out.write(Topic::Events, t, &json!({ "t": t, "kind": kind, "detail": detail }))
        };
        match record {
            Record::Start { .. } => event(0.0, "start", self.start.clone()),
            Record::Impulse { t, impulse } => {
                event(*t, "impulse", format!("{} N s at the body's centre of mass", vector(impulse)))
            }
            Record::PushStart { t, force, duration } => {
                event(*t, "push_start", format!("{} N for {} s", vector(force), Num(*duration)))
            }
            Record::PushEnd { t } => event(*t, "push_end", "push over".to_owned()),
            Record::Sample(step) => {
                let s = step.sample;
                for (w, (was, is)) in self.saturated.iter_mut().zip(&s.saturated).enumerate() {
                    if was != is {
                        let kind = if *is { "saturation_start" } else { "saturation_end" };
                        event(s.t, kind, format!("wheel {} torque {:.3} N m", w + 1, Num(s.command[w])))?;
                        *was = *is;
                    }
                }
                Ok(())
            }
            Record::End(e) => {
                let kind = if matches!(e.outcome, super::RunOutcome::Fell { .. }) { "fall" } else { "end" };
                event(e.t, kind, e.detail.to_owned())
            }
        }
    }
}

/// The MCAP log of a run (or, without a log, the checks of what it would
/// hold): its channels, in the order their messages are written.
pub struct LogRecorder<'a, const N: usize, const M: usize> {
    log: Option<Log>,
    channels: Vec<Box<dyn Channel<N, M> + 'a>>,
}

impl<'a, const N: usize, const M: usize> LogRecorder<'a, N, M> {
    /// The log of `scenario` run on `model`, written to `path` (none: no
    /// log); `fail_after` as in [`Log::create`].
    pub fn new<P: LoggedModel<N, M>>(
        model: &'a P,
        scenario: &Scenario,
        path: Option<&Path>,
        fail_after: Option<u64>,
    ) -> Result<Self, RunError> {
        let log = match path {
            Some(path) => {
                let (topic, name, schema) = model.state_channel();
                let sensors = &scenario.sensors;
                let optional: Vec<Topic> = [
                    (Topic::Motor, scenario.motors.is_some()),
                    (Topic::Imu, sensors.imu.is_some()),
                    (Topic::Encoders, sensors.encoders.is_some()),
                    (Topic::Estimate, scenario.estimator != EstimatorSpec::True),
                    (Topic::Reference, scenario.reference.is_some()),
                ]
                .into_iter()
                .filter_map(|(topic, has)| has.then_some(topic))
                .collect();
                Some(Log::create(path, (topic, name, &schema), &optional, metadata(scenario), fail_after)?)
            }
            None => None,
        };
        let dt = scenario.control_period;
        let state_every = stride(scenario.output.state_period, dt);
        let channels: Vec<Box<dyn Channel<N, M> + 'a>> = vec![
            Box::new(StateChannel { model, every: state_every, logging: log.is_some(), admitted: None }),
            Box::new(ControlChannel { terms: None, logging: log.is_some() }),
            Box::new(MotorChannel),
            Box::new(SensorChannel),
            Box::new(EstimateChannel),
            Box::new(ReferenceChannel { every: state_every }),
            Box::new(SceneChannel {
                scene: model.scene(),
                every: stride(scenario.output.scene_period, dt),
                path: if log.is_some() { reference_path(scenario)? } else { Vec::new() },
            }),
            Box::new(EventChannel {
                start: format!("{}: {}", scenario.name, scenario.description),
                saturated: vec![false; M],
            }),
        ];
        Ok(Self { log, channels })
    }

    /// Completes the log ([`Log::finish`]): its path and size (bytes), or
    /// `None` for a run without a log.
    pub fn finish(self) -> Result<Option<(PathBuf, u64)>, RunError> {
        self.log.map(Log::finish).transpose()
    }
}

impl<const N: usize, const M: usize> Recorder<N, M> for LogRecorder<'_, N, M> {
    fn admits(&mut self, t: f64, x: &[f64; N], controller: Option<&dyn Logged<N, M>>) -> bool {
        self.channels.iter_mut().fold(true, |ok, c| c.admits(t, x, controller) & ok)
    }

    fn record(&mut self, record: &Record<'_, N, M>) -> Result<(), RunError> {
        let mut out = Out(self.log.as_mut());
        self.channels.iter_mut().try_for_each(|c| c.record(record, &mut out))
    }
}

/// The points of the scenario's reference (m, on the floor) over its
/// duration, at most [`PATH_POINTS`] of them; none without a reference.
fn reference_path(scenario: &Scenario) -> Result<Vec<[f64; 2]>, RunError> {
    let Some(spec) = &scenario.reference else { return Ok(Vec::new()) };
    let reference = spec.build().map_err(|e| RunError::Invalid(format!("reference: {e}")))?;
    let steps = PATH_POINTS - 1;
    Ok((0..=steps)
        .map(|k| {
            let g = reference.at(scenario.duration * k as f64 / steps as f64);
            [g.position[0] + spec.origin[0], g.position[1] + spec.origin[1]]
        })
        .collect())
}

/// The points of a reference's path in the scene.
const PATH_POINTS: usize = 500;

/// The version of what a log holds, in its metadata as `schema_version`:
/// 3 since a cart's control and events channels are `/cart/control` and
/// `/cart/events` (in 2 they were under `/ballbot`); 2 since the control
/// channel holds every control sample (version 1, unmarked, thinned it to
/// the state rate).
pub const SCHEMA_VERSION: u32 = 3;

/// The metadata record of a log: the scenario text, its overrides and the
/// resolved settings.
fn metadata(sc: &Scenario) -> BTreeMap<String, String> {
    let table = |m: &crate::ModelSpec| -> serde_json::Map<String, Value> {
        m.parameters().into_iter().map(|(n, v)| (n.to_owned(), json!(v))).collect()
    };
    let params = table(&sc.model);
    let mut metadata = BTreeMap::from([
        ("schema_version".to_owned(), SCHEMA_VERSION.to_string()),
        ("scenario".to_owned(), sc.text.clone()),
        ("name".to_owned(), sc.name.clone()),
        ("description".to_owned(), sc.description.clone()),
        ("model".to_owned(), format!("{:?}", sc.model.kind()).to_lowercase()),
        ("parameters".to_owned(), Value::Object(params).to_string()),
        ("robot".to_owned(), robot_name(&sc.model)),
        ("wheel_azimuths_deg".to_owned(), wheel_azimuths_deg(&sc.model).to_string()),
        ("ballbot_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned()),
        (
            "time".to_owned(),
            "log time = simulation time in nanoseconds since the start of the run".to_owned(),
        ),
    ]);
    // What was run is the text with these set on it, one `path = value` a
    // line, in order (only a run with overrides has the entry).
    // The stages between the controller and the plant, when not ideal.
    if let Some(m) = &sc.motors {
        // JSON has no infinity: a limit or bandwidth of none is "inf".
        let number = |v: f64| if v == f64::INFINITY { json!("inf") } else { json!(v) };
        let numbers: serde_json::Map<String, Value> = DcMotor::<f64>::NAMES
            .iter()
            .zip(m.motor.to_array())
            .map(|(n, v)| ((*n).to_owned(), number(v)))
            .collect();
        let drive = match m.mode {
            DriveMode::Current => "current",
            DriveMode::Voltage => "voltage",
        };
        let actuators = json!({ "kind": "dc_motor", "drive": drive, "motor": numbers });
        metadata.insert("actuators".to_owned(), actuators.to_string());
    }
    if sc.delay > 0 {
        metadata.insert("delay".to_owned(), sc.delay.to_string());
    }
    // `parameters` are the plant's; the controller's design believed these.
    if let Some(design) = &sc.design {
        metadata.insert("design_parameters".to_owned(), Value::Object(table(&design.model)).to_string());
    }
    if !sc.sensors.is_empty() {
        metadata.insert("sensors".to_owned(), sensors_json(sc).to_string());
        metadata.insert("seed".to_owned(), sc.seed.to_string());
    }
    let estimator = match sc.estimator {
        EstimatorSpec::True => None,
        EstimatorSpec::Complementary { time_constant } => {
            Some(json!({ "kind": "complementary", "time_constant": time_constant }))
        }
        EstimatorSpec::Kalman { torque_noise, steady } => Some(json!({
            "kind": "kalman",
            "torque_noise": torque_noise,
            "gain": if steady { "steady" } else { "varying" },
        })),
    };
    if let Some(estimator) = estimator {
        metadata.insert("estimator".to_owned(), estimator.to_string());
    }
    if !sc.overrides.is_empty() {
        let lines: Vec<String> = sc.overrides.iter().map(|o| format!("{} = {}", o.path, o.value)).collect();
        metadata.insert("overrides".to_owned(), lines.join("\n"));
    }
    metadata
}

/// The robot a log's metadata names: the ballbot's robot, else the model kind.
fn robot_name(model: &ModelSpec) -> String {
    match model {
        ModelSpec::Ballbot(robot) => robot.name.clone(),
        ModelSpec::Thesis(_) | ModelSpec::Cart(..) => format!("{:?}", model.kind()).to_lowercase(),
    }
}

/// The wheel azimuths (deg) of a ballbot, from +x toward +y; `[]` for the cart.
fn wheel_azimuths_deg(model: &ModelSpec) -> Value {
    match model {
        ModelSpec::Ballbot(robot) => json!(robot.azimuths_deg()),
        ModelSpec::Thesis(_) => json!(ballbot_core::models::ballbot::THESIS_AZIMUTHS_DEG),
        ModelSpec::Cart(..) => json!([]),
    }
}

/// The sensors of a scenario as the log's metadata records them (SI units;
/// rates in Hz, latencies in samples).
fn sensors_json(sc: &Scenario) -> Value {
    let h = sc.plant_step();
    let mut out = serde_json::Map::new();
    if let Some(imu) = &sc.sensors.imu {
        let s = &imu.spec;
        out.insert(
            "imu".to_owned(),
            json!({
                "rate": 1.0 / (imu.every as f64 * h),
                "position": s.position,
                "gyro_noise_density": s.gyro_noise_density,
                "accel_noise_density": s.accel_noise_density,
                "gyro_bias": s.gyro_bias,
                "gyro_bias_walk": s.gyro_bias_walk,
                "accel_bias": s.accel_bias,
                "latency": imu.latency,
            }),
        );
    }
    if let Some(e) = &sc.sensors.encoders {
        out.insert(
            "encoders".to_owned(),
            json!({ "rate": 1.0 / (e.every as f64 * h), "counts_per_rev": e.counts_per_rev, "latency": e.latency }),
        );
    }
    Value::Object(out)
}
