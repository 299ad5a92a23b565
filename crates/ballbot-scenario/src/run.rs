//! Running a scenario: the closed loop, its disturbances, the log and the
//! summary.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use ballbot_core::control::{BallbotPid, Controller, StateFeedback};
use ballbot_core::models::ballbot::{Pushed, INPUTS, STATES};
use ballbot_core::sim::{BodyTilt, ClosedLoop, Outcome, Sample, Simulation};
use ballbot_core::Ballbot;
use serde_json::{json, Value};

use crate::error::RunError;
use crate::log::{Log, Topic};
use crate::scene::Display;
use crate::spec::{ControllerSpec, Disturbance, Scenario};

/// Angle error (rad) below which the robot counts as settled: both tilts
/// and the heading's distance from the controller's heading target.
pub const SETTLED: f64 = 1e-3;

/// Whether every body angle is within [`SETTLED`] of its target.
fn settled(x: &[f64; STATES], heading: f64) -> bool {
    x[2].abs() < SETTLED && x[3].abs() < SETTLED && (x[4] - heading).abs() < SETTLED
}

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
    /// The simulator's own description of the end.
    pub detail: String,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Time after which the body angles stayed within [`SETTLED`] of their
    /// targets (s); `None` if the run ended outside.
    pub settling_time: Option<f64>,
    /// Largest tilt (deg).
    pub peak_tilt_deg: f64,
    /// Largest applied wheel torque magnitude (N m).
    pub peak_torque: f64,
    /// Final ball position `(x, y)` (m).
    pub final_position: [f64; 2],
    /// Final state.
    pub final_state: [f64; STATES],
    /// Control samples taken.
    pub samples: usize,
    /// The log written, and its size in bytes.
    pub log: Option<(std::path::PathBuf, u64)>,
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
}

/// Where a disturbance is in its life.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Pending,
    Active,
    Done,
}

/// The controllers a scenario can run.
enum Active {
    Off,
    Schedule(Vec<(f64, [f64; INPUTS])>),
    Pid(Box<BallbotPid<f64>>),
    Lqr(Box<StateFeedback<f64, STATES, INPUTS>>),
}

impl Active {
    fn new(spec: &ControllerSpec) -> Self {
        match spec {
            ControllerSpec::None => Self::Off,
            ControllerSpec::TorqueSchedule(s) => Self::Schedule(s.clone()),
            ControllerSpec::Pid(p) => Self::Pid(p.clone()),
            ControllerSpec::Lqr { gain, target } => {
                Self::Lqr(Box::new(StateFeedback::new(**gain).with_reference(*target)))
            }
        }
    }

    /// Controller internals for the log.
    fn terms(&self, x: &[f64; STATES]) -> Value {
        match self {
            Self::Off | Self::Schedule(_) => json!({}),
            Self::Pid(p) => {
                let [tx, ty, h] = p.axis_terms();
                json!({ "psi_x_pid": tx, "psi_y_pid": ty, "psi_z_pid": h })
            }
            Self::Lqr(k) => {
                let e: Vec<f64> = x.iter().zip(&k.x_ref).map(|(a, b)| a - b).collect();
                json!({ "state_error": e })
            }
        }
    }
}

impl Controller<f64, STATES, INPUTS> for Active {
    fn update(&mut self, t: f64, dt: f64, x: &[f64; STATES]) -> [f64; INPUTS] {
        match self {
            Self::Off => [0.0; INPUTS],
            Self::Schedule(steps) => {
                // The last step that has started (a small tolerance absorbs
                // the rounding of sample times).
                steps.iter().rev().find(|(t0, _)| *t0 <= t + 1e-9).map_or([0.0; INPUTS], |(_, tau)| *tau)
            }
            Self::Pid(p) => p.update(t, dt, x),
            Self::Lqr(k) => k.update(t, dt, x),
        }
    }
}

fn state_message(model: &Ballbot<f64>, t: f64, x: &[f64; STATES]) -> Value {
    let (kinetic, potential) = model.energy(x);
    let names = ["x", "y", "psi_x", "psi_y", "psi_z"];
    let half = |off: usize| -> Value {
        names
            .iter()
            .enumerate()
            .map(|(i, n)| ((*n).to_owned(), json!(x[off + i])))
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    json!({
        "t": t,
        "q": half(0),
        "q_dot": half(5),
        "tilt_deg": model.tilt(x).to_degrees(),
        "wheel_speeds": model.wheel_speeds(x),
        "energy": { "kinetic": kinetic, "potential": potential, "total": kinetic + potential },
    })
}

fn event(t: f64, kind: &str, detail: String) -> Value {
    json!({ "t": t, "kind": kind, "detail": detail })
}

/// Every `period` seconds on the control grid of `dt`: the sample stride.
fn stride(period: f64, dt: f64) -> usize {
    ((period / dt).round() as usize).max(1)
}

struct Recorder<'a> {
    log: Option<Log>,
    model: &'a Ballbot<f64>,
    display: Display,
    state_every: usize,
    scene_every: usize,
    saturated: [bool; INPUTS],
}

impl Recorder<'_> {
    fn write(&mut self, topic: Topic, t: f64, msg: &Value) -> Result<(), RunError> {
        match &mut self.log {
            Some(log) => log.write(topic, t, msg),
            None => Ok(()),
        }
    }

    fn event(&mut self, t: f64, kind: &str, detail: String) -> Result<(), RunError> {
        self.write(Topic::Events, t, &event(t, kind, detail))
    }

    fn scene(&mut self, t: f64, x: &[f64; STATES]) -> Result<(), RunError> {
        if self.log.is_none() {
            return Ok(());
        }
        for tf in self.display.transforms(t, x) {
            self.write(Topic::Transforms, t, &tf)?;
        }
        let scene = self.display.scene(t);
        self.write(Topic::Scene, t, &scene)
    }

    fn sample(&mut self, k: usize, s: &Sample<f64, STATES, INPUTS>, ctrl: &Active) -> Result<(), RunError> {
        if k % self.state_every == 0 {
            self.write(Topic::State, s.t, &state_message(self.model, s.t, &s.x))?;
            let control = json!({
                "t": s.t, "command": s.command, "applied": s.applied, "saturated": s.saturated, "terms": ctrl.terms(&s.x),
            });
            self.write(Topic::Control, s.t, &control)?;
        }
        if k % self.scene_every == 0 {
            self.scene(s.t, &s.x)?;
        }
        let before = self.saturated;
        for (w, (&was, &now)) in before.iter().zip(&s.saturated).enumerate() {
            if was != now {
                let kind = if now { "saturation_start" } else { "saturation_end" };
                self.event(s.t, kind, format!("wheel {} torque {:.3} N m", w + 1, s.command[w]))?;
            }
        }
        self.saturated = s.saturated;
        Ok(())
    }
}

/// The metadata record of a log: the scenario text and resolved settings.
fn metadata(sc: &Scenario) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("scenario".to_owned(), sc.text.clone());
    m.insert("name".to_owned(), sc.name.clone());
    m.insert("description".to_owned(), sc.description.clone());
    let p = sc.params.to_array();
    let params: serde_json::Map<String, Value> = ballbot_core::BallbotParams::<f64>::NAMES
        .iter()
        .zip(p)
        .map(|(n, v)| ((*n).to_owned(), json!(v)))
        .collect();
    m.insert("parameters".to_owned(), Value::Object(params).to_string());
    m.insert("ballbot_version".to_owned(), env!("CARGO_PKG_VERSION").to_owned());
    m.insert(
        "time".to_owned(),
        "log time = simulation time in nanoseconds since the start of the run".to_owned(),
    );
    m
}

/// Runs `scenario`. Errors only when the log cannot be written; how the
/// simulation ended is in the summary.
pub fn run(scenario: &Scenario, mut options: RunOptions<'_>) -> Result<RunSummary, RunError> {
    let model = Ballbot::new(scenario.params).expect("validated with the scenario");
    let log = match options.log {
        Some(path) => Some(Log::create(path, metadata(scenario))?),
        None => None,
    };
    let dt = scenario.control_period;
    let mut rec = Recorder {
        log,
        model: &model,
        display: Display::new(&model),
        state_every: stride(scenario.output.state_period, dt),
        scene_every: stride(scenario.output.scene_period, dt),
        saturated: [false; INPUTS],
    };
    let settings = ClosedLoop {
        control_period: dt,
        integrator: scenario.integrator,
        input_limit: [scenario.torque_limit; INPUTS],
        max_tilt: scenario.max_tilt,
        duration: scenario.duration,
    };
    let mut sim = Simulation::new(settings, scenario.x0).expect("validated with the scenario");
    let mut ctrl = Active::new(&scenario.controller);
    let heading = scenario.controller.heading_target();
    let mut phases = vec![Phase::Pending; scenario.disturbances.len()];
    let (mut peak_tilt, mut peak_torque, mut last_unsettled) = (0.0f64, 0.0f64, 0.0f64);
    rec.event(0.0, "start", format!("{}: {}", scenario.name, scenario.description))?;
    let mut k = 0usize;
    let progress_every = stride(0.05, dt);
    let outcome = loop {
        let t = sim.t();
        if options.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            break RunOutcome::Interrupted { t };
        }
        // A time is due at the first sample at or after it (to half a period).
        let due = |t_x: f64| t + 0.5 * dt > t_x;
        let mut force = [0.0; 3];
        for (d, phase) in scenario.disturbances.iter().zip(phases.iter_mut()) {
            match (*d, *phase) {
                (Disturbance::Impulse { t: t0, impulse }, Phase::Pending) if due(t0) => {
                    *phase = Phase::Done;
                    let jump = model.velocity_jump_at_com(sim.state(), &impulse);
                    for (v, j) in sim.state_mut()[5..].iter_mut().zip(jump) {
                        *v += j;
                    }
                    rec.event(t, "impulse", format!("{impulse:?} N s at the body's centre of mass"))?;
                }
                (Disturbance::Push { t: t0, duration, force: f }, Phase::Pending) if due(t0) => {
                    *phase = Phase::Active;
                    rec.event(t, "push_start", format!("{f:?} N for {duration} s"))?;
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
        let x_before = *sim.state();
        let step = if force == [0.0; 3] {
            sim.step(&model, &mut ctrl)
        } else {
            sim.step(&Pushed { model: &model, force }, &mut ctrl)
        };
        match step {
            Ok(sample) => {
                rec.display.advance(&model, &x_before, sim.state(), dt);
                peak_tilt = peak_tilt.max(model.tilt(&sample.x));
                peak_torque = sample.applied.iter().fold(peak_torque, |m, u| m.max(u.abs()));
                if !settled(&sample.x, heading) {
                    last_unsettled = sample.t;
                }
                rec.sample(k, &sample, &ctrl)?;
                k += 1;
                if k % progress_every == 0 {
                    if let Some(p) = options.progress.as_mut() {
                        p(sim.t());
                    }
                }
            }
            Err(Outcome::Completed) => break RunOutcome::Completed,
            Err(Outcome::Fell { t, .. }) => break RunOutcome::Fell { t },
            Err(Outcome::NonFinite { t } | Outcome::IntegrationFailed { t, .. }) => {
                break RunOutcome::Diverged { t }
            }
            Err(Outcome::InvalidSettings(why)) => unreachable!("validated with the scenario: {why}"),
        }
    };
    let x_end = *sim.state();
    let t_end = sim.t();
    let detail = describe(&outcome, &model, &x_end);
    if x_end.iter().all(|v| v.is_finite()) {
        rec.write(Topic::State, t_end, &state_message(&model, t_end, &x_end))?;
        rec.scene(t_end, &x_end)?;
    }
    let kind = if matches!(outcome, RunOutcome::Fell { .. }) { "fall" } else { "end" };
    rec.event(t_end, kind, detail.clone())?;
    let log = match rec.log.take() {
        Some(log) => Some(log.finish()?),
        None => None,
    };
    let settled = settled(&x_end, heading) && outcome == RunOutcome::Completed;
    Ok(RunSummary {
        outcome,
        detail,
        t_end,
        settling_time: settled.then_some(last_unsettled),
        peak_tilt_deg: peak_tilt.to_degrees(),
        peak_torque,
        final_position: [x_end[0], x_end[1]],
        final_state: x_end,
        samples: k,
        log,
    })
}

fn describe(outcome: &RunOutcome, model: &Ballbot<f64>, x: &[f64; STATES]) -> String {
    match outcome {
        RunOutcome::Completed => "completed".to_owned(),
        RunOutcome::Fell { t } => {
            format!("fell at t = {t:.3} s (tilt {:.1} deg)", model.tilt(x).to_degrees())
        }
        RunOutcome::Diverged { t } => format!("the simulation diverged at t = {t:.3} s"),
        RunOutcome::Interrupted { t } => format!("interrupted at t = {t:.3} s"),
    }
}
