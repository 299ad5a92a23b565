//! Running a scenario: the closed loop and its disturbances, handing what
//! happens to the recorders ([`crate::record`]).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use ballbot_core::sim::actuators::{Actuators, MotorStage, MotorState};
use ballbot_core::sim::delay::Delay;
use ballbot_core::sim::estimators::Estimator;
use ballbot_core::sim::{Divergence, Sample, Simulation};

use crate::controller::Logged;
use crate::error::RunError;
use crate::model::{LoggedModel, PeriodInput, PeriodPlant};
use crate::plant::{each_ballbot, Plant};
use crate::record::channels::LogRecorder;
use crate::record::summary::SummaryRecorder;
use crate::record::trace::{Observed, Observer};
use crate::record::{stride, End, Progress, Record, Recorder, Step};
use crate::sensing::Sensing;
use crate::spec::{Disturbance, Scenario};

pub use crate::model::SETTLED;
pub use crate::record::summary::RunSummary;

pub use crate::record::RunOutcome;

/// Options of one run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Recorders of the caller's (an in-memory [`crate::Trace`], ...), handed
    /// every sample after the log and the summary.
    pub recorders: Vec<&'a mut dyn Observer>,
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

/// Runs `scenario`. Errors when the log cannot be written, or when the
/// scenario was changed after reading into settings that cannot run
/// (nothing is written then); how the simulation ended is in the summary.
pub fn run(scenario: &Scenario, options: RunOptions<'_>) -> Result<RunSummary, RunError> {
    each_ballbot!(&scenario.plant,
        m => run_model(m, scenario.designed_on(m).controller(scenario)?, scenario, options),
        Plant::Thesis(m) => run_model(m, scenario.designed_on(m).controller(scenario)?, scenario, options),
        Plant::Cart(m) => run_model(m, scenario.designed_on(m).controller(scenario)?, scenario, options),
    )
}

/// Sets up the simulation and the recorders of `scenario` on `model`, runs
/// it, and completes the log and the summary.
fn run_model<P: LoggedModel<N, M>, const N: usize, const M: usize>(
    model: &P,
    ctrl: Box<dyn Logged<N, M>>,
    scenario: &Scenario,
    options: RunOptions<'_>,
) -> Result<RunSummary, RunError> {
    let dt = scenario.control_period;
    let mut progress = options.progress.map(|report| Progress { every: stride(0.05, dt), report });
    let mut observed: Vec<Observed<'_, '_>> = options.recorders.into_iter().map(Observed).collect();
    let mut others: Vec<&mut dyn Recorder<N, M>> = Vec::new();
    others.extend(progress.as_mut().map(|p| p as &mut dyn Recorder<N, M>));
    others.extend(observed.iter_mut().map(|o| o as &mut dyn Recorder<N, M>));
    let log = Logging { path: options.log, fail_after: options.fail_log_after };
    let mut run = Run::start(model, ctrl, scenario, log, others, options.cancel)?;
    let outcome = run.run_out()?;
    run.finish(outcome)
}

/// Where a disturbance is in its life.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Pending,
    Active,
    Done,
}

/// Where a run's log goes.
#[derive(Clone, Copy, Default)]
pub(crate) struct Logging<'a> {
    /// The MCAP file (none: no log).
    pub path: Option<&'a Path>,
    /// As [`RunOptions::fail_log_after`].
    pub fail_after: Option<u64>,
}

/// What the next control period of a run holds.
pub(crate) enum Next<const N: usize, const M: usize> {
    /// The controller's sample, and the total force (N) of the pushes
    /// active over the period.
    Period(Sample<f64, N, M>, [f64; 3]),
    /// The run ended.
    Ended(RunOutcome),
}

/// A simulation in progress, its controller and disturbances, and the
/// recorders of what happens in it (the log and the summary, then the
/// caller's), advanced a control period at a time: [`Run::begin`], then
/// [`Run::integrate`] (or [`Simulation::advance`] with the period
/// integrated elsewhere), then [`Run::record`].
pub(crate) struct Run<'a, 'r, P, const N: usize, const M: usize> {
    model: &'a P,
    ctrl: Box<dyn Logged<N, M>>,
    pub(crate) sim: Simulation<f64, N, M>,
    /// The control period (s).
    dt: f64,
    disturbances: Vec<(Disturbance, Phase)>,
    log: LogRecorder<'a, N, M>,
    summary: SummaryRecorder<'a, P>,
    others: Vec<&'r mut dyn Recorder<N, M>>,
    cancel: Option<&'a AtomicBool>,
    /// Samples recorded.
    k: usize,
    /// A sample a recorder did not admit, which ended the run there.
    refused: Option<(f64, [f64; N])>,
    /// The motors on the wheels; `None`: ideal actuators.
    motors: Option<MotorStage<f64, M>>,
    /// The delay of the applied torques and their saturation flags.
    delay: Delay<([f64; M], [bool; M])>,
    /// What is held over the period begun: the applied torques, or the
    /// motors' drive.
    drive: [f64; M],
    /// The motors' operating point at the sample begun.
    motor_states: Option<[MotorState<f64>; M]>,
    /// The sensors, if the scenario has any.
    sensing: Option<Sensing<M>>,
    /// What the controller reads, if not the true state.
    estimator: Option<Box<dyn Estimator<f64, N, M> + Send>>,
    /// The estimate the controller read at the sample begun.
    estimate: Option<[f64; N]>,
}

impl<'a, 'r, P: LoggedModel<N, M>, const N: usize, const M: usize> Run<'a, 'r, P, N, M> {
    /// The run of `scenario` on `model` under `ctrl` at its start (recorded).
    pub(crate) fn start(
        model: &'a P,
        ctrl: Box<dyn Logged<N, M>>,
        scenario: &'a Scenario,
        log: Logging<'_>,
        others: Vec<&'r mut dyn Recorder<N, M>>,
        cancel: Option<&'a AtomicBool>,
    ) -> Result<Self, RunError> {
        let x0 = <[f64; N]>::try_from(scenario.x0.as_slice()).map_err(|_| {
            RunError::Invalid(format!("the initial state has {} entries: expected {N}", scenario.x0.len()))
        })?;
        let sim =
            Simulation::new(scenario.closed_loop::<M>(), x0).map_err(|e| RunError::Invalid(e.to_string()))?;
        // The readings at the start read the plant under zero input.
        let motors = scenario.motors.map(MotorStage::new);
        let at_rest = PeriodInput { u: &[0.0; M], force: [0.0; 3], motors: motors.as_ref() };
        let plant = PeriodPlant { model, period: at_rest };
        let sensing =
            Sensing::start(&scenario.sensors, scenario.seed, scenario.plant_step(), model, &plant, &x0)?;
        let mut run = Run {
            model,
            ctrl,
            sim,
            dt: scenario.control_period,
            disturbances: scenario.disturbances.iter().map(|d| (*d, Phase::Pending)).collect(),
            log: LogRecorder::new(model, scenario, log.path, log.fail_after)?,
            summary: SummaryRecorder::new(
                model,
                &scenario.name,
                scenario.controller.angle_targets(),
                scenario.controller.position_target(),
            ),
            others,
            cancel,
            k: 0,
            refused: None,
            motors,
            delay: Delay::new(scenario.delay, ([0.0; M], [false; M]))
                .map_err(|e| RunError::Invalid(e.to_string()))?,
            drive: [0.0; M],
            motor_states: None,
            sensing,
            estimator: None,
            estimate: None,
        };
        run.estimator = scenario.designed_on(model).estimator(
            &scenario.estimator,
            &scenario.sensors,
            scenario.plant_step(),
            &x0,
        )?;
        if let (Some(sensing), Some(estimator)) = (&mut run.sensing, &mut run.estimator) {
            sensing.feed(&mut **estimator);
        }
        run.emit(Record::Start { x0: &x0 })?;
        Ok(run)
    }

    /// Hands `record` to every recorder, in order.
    fn emit(&mut self, record: Record<'_, N, M>) -> Result<(), RunError> {
        self.log.record(&record)?;
        self.summary.record(&record)?;
        self.others.iter_mut().try_for_each(|r| r.record(&record))
    }

    /// Whether every recorder admits the state `x` at `t`, with the
    /// controller at a sample (all are asked).
    fn admitted(&mut self, t: f64, x: &[f64; N], at_sample: bool) -> bool {
        let controller = at_sample.then_some(&*self.ctrl);
        let mut ok = self.log.admits(t, x, controller);
        ok &= self.summary.admits(t, x, controller);
        self.others.iter_mut().fold(ok, |ok, r| r.admits(t, x, controller) & ok)
    }

    fn cancelled(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
    }

    /// Starts, ends and applies the disturbances due at the sample at `t`
    /// (s): a time is due at the first sample at or after it (to half a
    /// period). Returns the total force (N) of the pushes active over the
    /// coming period.
    fn disturb(&mut self, t: f64) -> Result<[f64; 3], RunError> {
        let half = 0.5 * self.dt;
        let due = |t_x: f64| t + half > t_x;
        let mut force = [0.0; 3];
        for i in 0..self.disturbances.len() {
            let (d, phase) = self.disturbances[i];
            let (record, phase) = match (d, phase) {
                (Disturbance::Impulse { t: t0, impulse }, Phase::Pending) if due(t0) => {
                    let applied = self.model.apply_impulse(self.sim.state_mut(), &impulse);
                    (applied.then_some(Record::Impulse { t, impulse }), Phase::Done)
                }
                (Disturbance::Push { t: t0, duration, force }, Phase::Pending) if due(t0) => {
                    (Some(Record::PushStart { t, force, duration }), Phase::Active)
                }
                (Disturbance::Push { t: t0, duration, .. }, Phase::Active) if due(t0 + duration) => {
                    (Some(Record::PushEnd { t }), Phase::Done)
                }
                _ => (None, phase),
            };
            self.disturbances[i].1 = phase;
            if let Some(record) = record {
                self.emit(record)?;
            }
            if let (Disturbance::Push { force: f, .. }, Phase::Active) = (d, phase) {
                force = core::array::from_fn(|i| force[i] + f[i]);
            }
        }
        Ok(force)
    }

    /// The first half of the next period: the disturbances due, then the
    /// controller's sample; or how the run ended.
    pub(crate) fn begin(&mut self) -> Result<Next<N, M>, RunError> {
        let t = self.sim.t();
        if self.cancelled() {
            return Ok(Next::Ended(RunOutcome::Interrupted { t }));
        }
        if self.sensing.as_ref().is_some_and(Sensing::non_finite) {
            return Ok(Next::Ended(RunOutcome::Diverged { t, cause: Divergence::NonFinite }));
        }
        let force = self.disturb(t)?;
        self.estimate = self.estimator.as_ref().map(|e| e.state());
        if self.estimate.is_some_and(|e| !e.iter().all(|v| v.is_finite())) {
            return Ok(Next::Ended(RunOutcome::Diverged { t, cause: Divergence::NonFinite }));
        }
        let sampled = match &self.estimate {
            Some(estimate) => self.sim.sample_estimated(self.model, &mut *self.ctrl, estimate),
            None => self.sim.sample(self.model, &mut *self.ctrl),
        };
        let mut sample = match sampled {
            Ok(sample) => sample,
            Err(outcome) => return Ok(Next::Ended(outcome)),
        };
        (sample.applied, sample.saturated) = self.delay.pass((sample.applied, sample.saturated));
        self.drive = sample.applied;
        // The firmware knows what it sent, and with motors the torque they
        // give at the wheel speeds it estimates.
        let mut expected = sample.applied;
        if let Some(motors) = &mut self.motors {
            let speeds = self.model.wheel_speeds(&sample.x);
            self.drive = motors.drive(&sample.applied, || speeds);
            let states = motors.operating(t, &self.drive, &speeds);
            if !states.iter().all(|m| m.voltage.is_finite() && m.current.is_finite() && m.torque.is_finite())
            {
                return Ok(Next::Ended(RunOutcome::Diverged { t, cause: Divergence::NonFinite }));
            }
            self.motor_states = Some(states);
            if let Some(estimate) = &self.estimate {
                expected = motors.motors.expected(&sample.applied, &self.model.wheel_speeds(estimate));
            }
        }
        if let Some(estimator) = &mut self.estimator {
            estimator.input(&expected);
        }
        Ok(Next::Period(sample, force))
    }

    /// Whether the periods integrate the plant alone, with the applied
    /// torques held (ideal actuators) and no sensor reading inside them, as
    /// a batch's lanes can together.
    pub(crate) fn integrates_plainly(&self) -> bool {
        self.motors.is_none() && self.sensing.is_none()
    }

    /// Integrates the period of `sample` under `force` (N) here; how the
    /// run ended if it did.
    pub(crate) fn integrate(&mut self, sample: &Sample<f64, N, M>, force: [f64; 3]) -> Option<RunOutcome> {
        let cancel = self.cancel;
        let mut stop = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
        let period = PeriodInput { u: &self.drive, force, motors: self.motors.as_ref() };
        let model = self.model;
        let integrated = match &mut self.sensing {
            None => model.integrate_period(&mut self.sim, &period, &mut stop, None),
            Some(sensing) => {
                let plant = PeriodPlant { model, period };
                let mut observe =
                    |step: usize, x: &[f64; N]| sensing.observe(model, &plant, period.u, step, x);
                let integrated =
                    model.integrate_period(&mut self.sim, &period, &mut stop, Some(&mut observe));
                if let Some(estimator) = &mut self.estimator {
                    sensing.feed(&mut **estimator);
                }
                integrated
            }
        };
        match integrated {
            Ok(true) => None,
            Ok(false) => Some(RunOutcome::Interrupted { t: sample.t }),
            Err(outcome) => Some(outcome),
        }
    }

    /// Records the period of `sample`, integrated; how the run ended if a
    /// recorder refused the sample.
    pub(crate) fn record(&mut self, sample: &Sample<f64, N, M>) -> Result<Option<RunOutcome>, RunError> {
        if !self.admitted(sample.t, &sample.x, true) {
            self.refused = Some((sample.t, sample.x));
            return Ok(Some(RunOutcome::Diverged { t: sample.t, cause: Divergence::NonFinite }));
        }
        let (next, t_next, dt, k) = (*self.sim.state(), self.sim.t(), self.dt, self.k);
        // The recorders are fields beside the controller the record borrows.
        let motors = self.motor_states.as_ref();
        let (imu, encoders) = match &self.sensing {
            Some(s) => (s.imu_readings(), s.encoder_readings()),
            None => (&[][..], &[][..]),
        };
        let estimate = self.estimate.as_ref();
        let record = Record::Sample(Step {
            k,
            sample,
            controller: &*self.ctrl,
            next: &next,
            t_next,
            dt,
            motors,
            imu,
            encoders,
            estimate,
        });
        self.log.record(&record)?;
        self.summary.record(&record)?;
        self.others.iter_mut().try_for_each(|r| r.record(&record))?;
        if let Some(sensing) = &mut self.sensing {
            sensing.recorded();
        }
        self.k += 1;
        Ok(None)
    }

    /// Runs every period to the end; how the run ended.
    pub(crate) fn run_out(&mut self) -> Result<RunOutcome, RunError> {
        loop {
            let (sample, force) = match self.begin()? {
                Next::Period(sample, force) => (sample, force),
                Next::Ended(outcome) => return Ok(outcome),
            };
            if let Some(outcome) = self.integrate(&sample, force) {
                return Ok(outcome);
            }
            if let Some(outcome) = self.record(&sample)? {
                return Ok(outcome);
            }
        }
    }

    /// Records the end, completes the log and gives the summary.
    pub(crate) fn finish(mut self, outcome: RunOutcome) -> Result<RunSummary, RunError> {
        let refused = self.refused;
        let (t, x) = refused.unwrap_or((self.sim.t(), *self.sim.state()));
        let detail = outcome.to_string();
        let recorded = refused.is_none() && x.iter().all(|v| v.is_finite()) && self.admitted(t, &x, false);
        self.emit(Record::End(End { outcome, detail: &detail, t, x: &x, recorded }))?;
        let Run { log, summary, .. } = self;
        let log = log.finish()?;
        summary.finish(log).ok_or_else(|| RunError::Invalid("the run recorded no end".into()))
    }
}
