//! Running a scenario: the closed loop, its disturbances, the log and the
//! summary.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use ballbot_core::control::{Controller, StateFeedback};
use ballbot_core::display::Num;
use ballbot_core::models::ballbot::STATES;
use ballbot_core::models::cart::{self, Cart};
use ballbot_core::sim::{Outcome, Sample, Simulation};
use ballbot_core::{with_wheel_count, Ballbot, ThesisBallbot};
use serde_json::{json, Value};

use crate::error::RunError;
use crate::log::{Log, Topic};
use crate::model::LoggedModel;
use crate::scene::Scene;
use crate::spec::{ControllerSpec, Disturbance, ModelSpec, Scenario};

pub use crate::model::SETTLED;

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RunOutcome {
    /// The whole duration was simulated.
    Completed,
    /// The tilt passed the scenario's limit.
    Fell {
        /// Time (s).
        t: f64,
    },
    /// The state or the command became non-finite, or the integrator failed.
    Diverged {
        /// Time (s).
        t: f64,
    },
    /// Stopped on request (Ctrl-C) before the end.
    Interrupted {
        /// Time (s).
        t: f64,
    },
}

impl RunOutcome {
    /// A short name: `completed`, `fell`, `diverged`, `interrupted`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Completed => "completed",
            Self::Fell { .. } => "fell",
            Self::Diverged { .. } => "diverged",
            Self::Interrupted { .. } => "interrupted",
        }
    }
}

/// What a run did, in numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// How it ended.
    pub outcome: RunOutcome,
    /// A sentence on how it ended.
    pub detail: String,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Time after which the body angles stayed within [`SETTLED`] of their
    /// targets (s); `None` if the run ended outside, or for the cart.
    pub settling_time: Option<f64>,
    /// Largest tilt (deg; 0 for the cart).
    pub peak_tilt_deg: f64,
    /// Largest applied wheel torque magnitude (N m).
    pub peak_torque: f64,
    /// Final position on the floor `(x, y)` (m).
    pub final_position: [f64; 2],
    /// Final state.
    pub final_state: Vec<f64>,
    /// Control samples taken.
    pub samples: usize,
    /// The log written, and its size in bytes.
    pub log: Option<(PathBuf, u64)>,
}

/// Options of one run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Where to write the MCAP log (none: no log).
    pub log: Option<&'a Path>,
    /// Set to stop the run early; the log is still completed.
    pub cancel: Option<&'a AtomicBool>,
    /// Called now and then with the simulated time (s).
    pub progress: Option<&'a mut dyn FnMut(f64)>,
    /// Fault injection for tests: the log's writes fail as on a full disk
    /// once the file would pass this many bytes (`None` in normal use).
    pub fail_log_after: Option<u64>,
}

/// Where a disturbance is in its life.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Pending,
    Active,
    Done,
}

/// A controller of the scenario, with what it logs about itself.
trait Logged<const N: usize, const M: usize>: Controller<f64, N, M> {
    /// Controller internals for the log.
    fn terms(&self, x: &[f64; N]) -> Value;
}

/// Open-loop torques, each held from its time on (none before the first).
struct Schedule<const M: usize>(Vec<(f64, [f64; M])>);

impl<const N: usize, const M: usize> Controller<f64, N, M> for Schedule<M> {
    fn update(&mut self, t: f64, _dt: f64, _x: &[f64; N]) -> [f64; M] {
        // The last step that has started; the tolerance absorbs the
        // rounding of sample times.
        self.0.iter().rev().find(|(t0, _)| *t0 <= t + 1e-9).map_or([0.0; M], |(_, tau)| *tau)
    }
}

impl<const N: usize, const M: usize> Logged<N, M> for Schedule<M> {
    fn terms(&self, _x: &[f64; N]) -> Value {
        json!({})
    }
}

impl<const W: usize> Logged<STATES, W> for ballbot_core::control::BallbotPid<f64, W> {
    fn terms(&self, _x: &[f64; STATES]) -> Value {
        let [tx, ty, h] = self.axis_terms();
        json!({ "psi_x_pid": tx, "psi_y_pid": ty, "psi_z_pid": h })
    }
}

impl<const N: usize, const M: usize> Logged<N, M> for StateFeedback<f64, N, M> {
    fn terms(&self, x: &[f64; N]) -> Value {
        let e: Vec<f64> = x.iter().zip(&self.x_ref).map(|(a, b)| a - b).collect();
        json!({ "state_error": e })
    }
}

/// The scenario's open-loop controller for a model with `M` inputs.
fn open_loop<const N: usize, const M: usize>(
    spec: &ControllerSpec,
) -> Result<Box<dyn Logged<N, M>>, RunError> {
    let steps = match spec {
        ControllerSpec::None => vec![],
        ControllerSpec::TorqueSchedule(s) => s
            .iter()
            .map(|(t, tau)| match <[f64; M]>::try_from(tau.as_slice()) {
                Ok(tau) => Ok((*t, tau)),
                Err(_) => {
                    Err(RunError::Invalid(format!("a schedule step has {} torques: expected {M}", tau.len())))
                }
            })
            .collect::<Result<_, _>>()?,
        ControllerSpec::Pid(_) | ControllerSpec::Lqr { .. } => {
            return Err(RunError::Invalid(
                "pid and lqr balance a ballbot; the cart takes open-loop torques".into(),
            ))
        }
    };
    Ok(Box::new(Schedule(steps)))
}

fn ballbot_controller<const W: usize>(spec: &ControllerSpec) -> Result<Box<dyn Logged<STATES, W>>, RunError> {
    let rows = |n: usize| RunError::Invalid(format!("the controller drives {n} wheels: expected {W}"));
    match spec {
        ControllerSpec::Pid(p) => Ok(Box::new(p.build::<W>().ok_or_else(|| rows(p.mixer.len()))?)),
        ControllerSpec::Lqr { gain, target } => {
            let gain = <[[f64; STATES]; W]>::try_from(gain.as_slice()).map_err(|_| rows(gain.len()))?;
            Ok(Box::new(StateFeedback::new(gain).with_reference(*target)))
        }
        ControllerSpec::None | ControllerSpec::TorqueSchedule(_) => open_loop(spec),
    }
}

/// True if no number in `v` stopped being finite: serde_json writes a
/// non-finite f64 as `null`, which no schema of the log admits.
fn finite_json(v: &Value) -> bool {
    match v {
        Value::Null => false,
        Value::Array(a) => a.iter().all(finite_json),
        Value::Object(o) => o.values().all(finite_json),
        Value::Bool(_) | Value::Number(_) | Value::String(_) => true,
    }
}

/// `[x, y, z]` for an event's detail.
fn vector(v: &[f64; 3]) -> String {
    format!("[{}, {}, {}]", Num(v[0]), Num(v[1]), Num(v[2]))
}

fn event(t: f64, kind: &str, detail: String) -> Value {
    json!({ "t": t, "kind": kind, "detail": detail })
}

/// Every `period` seconds on the control grid of `dt`: the sample stride.
fn stride(period: f64, dt: f64) -> usize {
    ((period / dt).round() as usize).max(1)
}

struct Recorder<'a, const N: usize> {
    log: Option<Log>,
    scene: Box<dyn Scene<N> + 'a>,
    state_every: usize,
    scene_every: usize,
    saturated: Vec<bool>,
}

impl<const N: usize> Recorder<'_, N> {
    fn write(&mut self, topic: Topic, t: f64, msg: &Value) -> Result<(), RunError> {
        match &mut self.log {
            Some(log) => log.write(topic, t, msg),
            None => Ok(()),
        }
    }

    fn event(&mut self, t: f64, kind: &str, detail: String) -> Result<(), RunError> {
        self.write(Topic::Events, t, &event(t, kind, detail))
    }

    fn scene(&mut self, t: f64, x: &[f64; N]) -> Result<(), RunError> {
        if self.log.is_none() {
            return Ok(());
        }
        for tf in self.scene.transforms(t, x) {
            self.write(Topic::Transforms, t, &tf)?;
        }
        let update = self.scene.update(t);
        self.write(Topic::Scene, t, &update)
    }

    fn sample<const M: usize>(
        &mut self,
        k: usize,
        s: &Sample<f64, N, M>,
        state: Value,
        terms: Value,
    ) -> Result<(), RunError> {
        if k % self.state_every == 0 {
            self.write(Topic::State, s.t, &state)?;
            let control = json!({ "t": s.t, "command": &s.command[..], "applied": &s.applied[..], "saturated": &s.saturated[..], "terms": terms });
            self.write(Topic::Control, s.t, &control)?;
        }
        if k % self.scene_every == 0 {
            self.scene(s.t, &s.x)?;
        }
        for w in 0..M {
            if self.saturated[w] != s.saturated[w] {
                let kind = if s.saturated[w] { "saturation_start" } else { "saturation_end" };
                self.event(s.t, kind, format!("wheel {} torque {:.3} N m", w + 1, Num(s.command[w])))?;
            }
        }
        self.saturated = s.saturated.to_vec();
        Ok(())
    }
}

/// The metadata record of a log: the scenario text and resolved settings.
fn metadata(sc: &Scenario) -> BTreeMap<String, String> {
    let params: serde_json::Map<String, Value> =
        sc.model.parameters().into_iter().map(|(n, v)| (n.to_owned(), json!(v))).collect();
    BTreeMap::from([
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
    ])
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

/// Runs `scenario`. Errors when the log cannot be written, or when the
/// scenario was changed after reading into settings that cannot run
/// (nothing is written then); how the simulation ended is in the summary.
pub fn run(scenario: &Scenario, options: RunOptions<'_>) -> Result<RunSummary, RunError> {
    let invalid = |e: ballbot_core::ParamError| RunError::Invalid(e.to_string());
    match &scenario.model {
        ModelSpec::Ballbot(robot) => with_wheel_count!(robot.wheels(), W => {
            let params = robot.params::<W>().map_err(|e| RunError::Invalid(e.to_string()))?;
            let model = Ballbot::new(params).map_err(invalid)?;
            run_model(&model, ballbot_controller::<W>(&scenario.controller)?, scenario, options)
        }, else Err(RunError::Invalid(format!("the robot has {} wheels: expected 3 to 6", robot.wheels())))),
        ModelSpec::Thesis(p) => {
            let model = ThesisBallbot::new(*p).map_err(invalid)?;
            run_model(&model, ballbot_controller(&scenario.controller)?, scenario, options)
        }
        ModelSpec::Cart(p, contact) => {
            let model = Cart::new(*p, *contact).map_err(invalid)?;
            let ctrl = open_loop::<{ cart::STATES }, { cart::INPUTS }>(&scenario.controller)?;
            run_model(&model, ctrl, scenario, options)
        }
    }
}

fn run_model<P: LoggedModel<N, M>, const N: usize, const M: usize>(
    model: &P,
    mut ctrl: Box<dyn Logged<N, M>>,
    scenario: &Scenario,
    mut options: RunOptions<'_>,
) -> Result<RunSummary, RunError> {
    let x0 = <[f64; N]>::try_from(scenario.x0.as_slice()).map_err(|_| {
        RunError::Invalid(format!("the initial state has {} entries: expected {N}", scenario.x0.len()))
    })?;
    let mut sim =
        Simulation::new(scenario.closed_loop::<M>(), x0).map_err(|e| RunError::Invalid(e.to_string()))?;
    let log = match options.log {
        Some(path) => {
            let (topic, name, schema) = model.state_channel();
            Some(Log::create(path, (topic, name, &schema), metadata(scenario), options.fail_log_after)?)
        }
        None => None,
    };
    let dt = scenario.control_period;
    let mut rec = Recorder {
        log,
        scene: model.scene(),
        state_every: stride(scenario.output.state_period, dt),
        scene_every: stride(scenario.output.scene_period, dt),
        saturated: vec![false; M],
    };
    let heading = scenario.controller.heading_target();
    let mut phases = vec![Phase::Pending; scenario.disturbances.len()];
    let (mut peak_tilt, mut peak_torque, mut last_unsettled) = (0.0f64, 0.0f64, 0.0f64);
    rec.event(0.0, "start", format!("{}: {}", scenario.name, scenario.description))?;
    let mut k = 0usize;
    let progress_every = stride(0.05, dt);
    let cancelled = || options.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    // A sample whose messages are not all finite ends the run there, unlogged.
    let mut diverged_at = None;
    let outcome = loop {
        let t = sim.t();
        if cancelled() {
            break RunOutcome::Interrupted { t };
        }
        // A time is due at the first sample at or after it (to half a period).
        let due = |t_x: f64| t + 0.5 * dt > t_x;
        let mut force = [0.0; 3];
        for (d, phase) in scenario.disturbances.iter().zip(phases.iter_mut()) {
            match (*d, *phase) {
                (Disturbance::Impulse { t: t0, impulse }, Phase::Pending) if due(t0) => {
                    *phase = Phase::Done;
                    if model.apply_impulse(sim.state_mut(), &impulse) {
                        rec.event(
                            t,
                            "impulse",
                            format!("{} N s at the body's centre of mass", vector(&impulse)),
                        )?;
                    }
                }
                (Disturbance::Push { t: t0, duration, force: f }, Phase::Pending) if due(t0) => {
                    *phase = Phase::Active;
                    rec.event(t, "push_start", format!("{} N for {} s", vector(&f), Num(duration)))?;
                }
                (Disturbance::Push { t: t0, duration, .. }, Phase::Active) if due(t0 + duration) => {
                    *phase = Phase::Done;
                    rec.event(t, "push_end", "push over".to_owned())?;
                }
                _ => {}
            }
            if let (Disturbance::Push { force: f, .. }, Phase::Active) = (*d, *phase) {
                force = core::array::from_fn(|i| force[i] + f[i]);
            }
        }
        let mut stop = cancelled;
        let step = if force == [0.0; 3] {
            sim.step_or_stop(model, &mut *ctrl, &mut stop)
        } else {
            model.step_pushed(&mut sim, &mut *ctrl, force, &mut stop)
        };
        match step {
            Ok(Some(sample)) => {
                let state = model.state_message(sample.t, &sample.x);
                let terms = ctrl.terms(&sample.x);
                if !(finite_json(&state) && finite_json(&terms) && rec.scene.is_finite()) {
                    diverged_at = Some((sample.t, sample.x));
                    break RunOutcome::Diverged { t: sample.t };
                }
                peak_tilt = peak_tilt.max(model.tilt(&sample.x));
                peak_torque = sample.applied.iter().fold(peak_torque, |m, u| m.max(u.abs()));
                if model.settled(&sample.x, heading) == Some(false) {
                    last_unsettled = sample.t;
                }
                // The scene is at the sample's time while it is logged.
                rec.sample(k, &sample, state, terms)?;
                rec.scene.advance(&sample.x, sim.state(), dt);
                k += 1;
                if k % progress_every == 0 {
                    if let Some(p) = options.progress.as_mut() {
                        p(sim.t());
                    }
                }
            }
            Ok(None) => break RunOutcome::Interrupted { t },
            Err(Outcome::Completed) => break RunOutcome::Completed,
            Err(Outcome::Fell { t, .. }) => break RunOutcome::Fell { t },
            Err(Outcome::NonFinite { t } | Outcome::IntegrationFailed { t, .. }) => {
                break RunOutcome::Diverged { t }
            }
            // Only `simulate` reports settings (Simulation::new checked them
            // above); a step never does.
            Err(Outcome::InvalidSettings(why)) => return Err(RunError::Invalid(why.to_string())),
        }
    };
    let (t_end, x_end) = diverged_at.unwrap_or((sim.t(), *sim.state()));
    let detail = match outcome {
        RunOutcome::Completed => "completed".to_owned(),
        RunOutcome::Fell { t } => {
            format!("fell at t = {:.3} s (tilt {:.1} deg)", Num(t), Num(model.tilt(&x_end).to_degrees()))
        }
        RunOutcome::Diverged { t } => format!("the simulation diverged at t = {:.3} s", Num(t)),
        RunOutcome::Interrupted { t } => format!("interrupted at t = {:.3} s", Num(t)),
    };
    let last = model.state_message(t_end, &x_end);
    if diverged_at.is_none()
        && x_end.iter().all(|v| v.is_finite())
        && finite_json(&last)
        && rec.scene.is_finite()
    {
        rec.write(Topic::State, t_end, &last)?;
        rec.scene(t_end, &x_end)?;
    }
    let kind = if matches!(outcome, RunOutcome::Fell { .. }) { "fall" } else { "end" };
    rec.event(t_end, kind, detail.clone())?;
    let log = match rec.log.take() {
        Some(log) => Some(log.finish()?),
        None => None,
    };
    let settled = model.settled(&x_end, heading) == Some(true) && outcome == RunOutcome::Completed;
    Ok(RunSummary {
        outcome,
        detail,
        t_end,
        settling_time: settled.then_some(last_unsettled),
        peak_tilt_deg: peak_tilt.to_degrees(),
        peak_torque,
        final_position: model.position(&x_end),
        final_state: x_end.to_vec(),
        samples: k,
        log,
    })
}
