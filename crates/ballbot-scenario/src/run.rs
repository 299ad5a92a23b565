//! Running a scenario: the closed loop and its disturbances, handing what
//! happens to the recorders ([`crate::record`]).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use ballbot_core::models::cart;
use ballbot_core::sim::{Divergence, Simulation};

use crate::controller::{ballbot_controller, open_loop, Logged};
use crate::error::RunError;
use crate::model::LoggedModel;
use crate::plant::{each_ballbot, Plant};
use crate::record::channels::LogRecorder;
use crate::record::summary::SummaryRecorder;
use crate::record::trace::{Observed, Observer};
use crate::record::{stride, End, Progress, Record, Recorder, Step};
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
        m => run_model(m, ballbot_controller(&scenario.controller)?, scenario, options),
        Plant::Thesis(m) => run_model(m, ballbot_controller(&scenario.controller)?, scenario, options),
        Plant::Cart(m) => {
            let ctrl = open_loop::<{ cart::STATES }, { cart::INPUTS }>(&scenario.controller)?;
            run_model(m, ctrl, scenario, options)
        },
    )
}

/// Sets up the simulation and the recorders of `scenario` on `model`, runs
/// it, and completes the log and the summary.
fn run_model<P: LoggedModel<N, M>, const N: usize, const M: usize>(
    model: &P,
    mut ctrl: Box<dyn Logged<N, M>>,
    scenario: &Scenario,
    options: RunOptions<'_>,
) -> Result<RunSummary, RunError> {
    let x0 = <[f64; N]>::try_from(scenario.x0.as_slice()).map_err(|_| {
        RunError::Invalid(format!("the initial state has {} entries: expected {N}", scenario.x0.len()))
    })?;
    let sim =
        Simulation::new(scenario.closed_loop::<M>(), x0).map_err(|e| RunError::Invalid(e.to_string()))?;
    let dt = scenario.control_period;
    let mut log = LogRecorder::new(model, scenario, options.log, options.fail_log_after)?;
    let mut summary = SummaryRecorder::new(model, &scenario.name, scenario.controller.angle_targets());
    let mut progress = options.progress.map(|report| Progress { every: stride(0.05, dt), report });
    let mut observed: Vec<Observed<'_, '_>> = options.recorders.into_iter().map(Observed).collect();
    let mut recorders: Vec<&mut dyn Recorder<N, M>> = vec![&mut log, &mut summary];
    recorders.extend(progress.as_mut().map(|p| p as &mut dyn Recorder<N, M>));
    recorders.extend(observed.iter_mut().map(|o| o as &mut dyn Recorder<N, M>));
    Run {
        model,
        sim,
        dt,
        disturbances: scenario.disturbances.iter().map(|d| (*d, Phase::Pending)).collect(),
        recorders,
        cancel: options.cancel,
    }
    .complete(&mut *ctrl)?;
    let log = log.finish()?;
    summary.finish(log).ok_or_else(|| RunError::Invalid("the run recorded no end".into()))
}

/// Where a disturbance is in its life.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Phase {
    Pending,
    Active,
    Done,
}

/// A simulation in progress, its disturbances, and the recorders of what
/// happens in it.
struct Run<'a, 'r, P, const N: usize, const M: usize> {
    model: &'a P,
    sim: Simulation<f64, N, M>,
    /// The control period (s).
    dt: f64,
    disturbances: Vec<(Disturbance, Phase)>,
    recorders: Vec<&'r mut dyn Recorder<N, M>>,
    cancel: Option<&'a AtomicBool>,
}

impl<P: LoggedModel<N, M>, const N: usize, const M: usize> Run<'_, '_, P, N, M> {
    /// Hands `record` to every recorder, in order.
    fn emit(&mut self, record: Record<'_, N, M>) -> Result<(), RunError> {
        self.recorders.iter_mut().try_for_each(|r| r.record(&record))
    }

    /// Whether every recorder admits the state `x` at `t` (all are asked).
    fn admitted(&mut self, t: f64, x: &[f64; N], controller: Option<&dyn Logged<N, M>>) -> bool {
        self.recorders.iter_mut().fold(true, |ok, r| r.admits(t, x, controller) & ok)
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

    /// Runs the simulation to its end under `ctrl`, recording it.
    fn complete(&mut self, ctrl: &mut dyn Logged<N, M>) -> Result<(), RunError> {
        let x0 = *self.sim.state();
        self.emit(Record::Start { x0: &x0 })?;
        let mut k = 0usize;
        // A sample a recorder does not admit ends the run there, unrecorded.
        let mut diverged_at = None;
        let outcome = loop {
            let t = self.sim.t();
            if self.cancelled() {
                break RunOutcome::Interrupted { t };
            }
            let force = self.disturb(t)?;
            let cancel = self.cancel;
            let mut stop = || cancel.is_some_and(|c| c.load(Ordering::Relaxed));
            let step = if force == [0.0; 3] {
                self.sim.step_or_stop(self.model, &mut *ctrl, &mut stop)
            } else {
                self.model.step_pushed(&mut self.sim, &mut *ctrl, force, &mut stop)
            };
            match step {
                Ok(Some(sample)) => {
                    if !self.admitted(sample.t, &sample.x, Some(&*ctrl)) {
                        diverged_at = Some((sample.t, sample.x));
                        break RunOutcome::Diverged { t: sample.t, cause: Divergence::NonFinite };
                    }
                    let (next, t_next, dt) = (*self.sim.state(), self.sim.t(), self.dt);
                    self.emit(Record::Sample(Step {
                        k,
                        sample: &sample,
                        controller: &*ctrl,
                        next: &next,
                        t_next,
                        dt,
                    }))?;
                    k += 1;
                }
                Ok(None) => break RunOutcome::Interrupted { t },
                Err(outcome) => break outcome,
            }
        };
        let (t, x) = diverged_at.unwrap_or((self.sim.t(), *self.sim.state()));
        let detail = outcome.to_string();
        let recorded = diverged_at.is_none() && x.iter().all(|v| v.is_finite()) && self.admitted(t, &x, None);
        self.emit(Record::End(End { outcome, detail: &detail, t, x: &x, recorded }))
    }
}
