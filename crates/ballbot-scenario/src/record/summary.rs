//! What a run did, in numbers: the summary the CLI prints and Python returns.

use std::path::PathBuf;

use serde::ser::SerializeMap;
use serde::{Serialize, Serializer};

use super::RunOutcome;
use super::{Record, Recorder};
use crate::error::RunError;
use crate::model::LoggedModel;

/// What a run did, in numbers. Serialises to the summary of `ballbot run
/// --json` and of Python's `run_scenario`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// The scenario's name.
    pub scenario: String,
    /// How it ended (serialised as its [`RunOutcome::name`]).
    #[serde(serialize_with = "outcome_name")]
    pub outcome: RunOutcome,
    /// A sentence on how it ended.
    pub detail: String,
    /// Simulated time reached (s).
    pub t_end: f64,
    /// Time after which the body angles stayed within
    /// [`SETTLED`](crate::model::SETTLED) of their targets (s); `None` if
    /// the run ended outside them, or for a model without body angles.
    pub settling_time: Option<f64>,
    /// Largest tilt (deg) of the initial state, the samples and the final
    /// state; `None` for a model without body angles (the cart).
    pub peak_tilt_deg: Option<f64>,
    /// Largest applied wheel torque magnitude (N m).
    pub peak_torque: f64,
    /// Final position on the floor `(x, y)` (m).
    pub final_position: [f64; 2],
    /// The RMS of the ball's distance from the reference over the control
    /// samples (m); `None` without a `[reference]`.
    pub tracking_error_rms: Option<f64>,
    /// The largest such distance (m); `None` without a `[reference]`.
    pub tracking_error_peak: Option<f64>,
    /// The ball's distance at the end from where it should be (m): the
    /// reference's position at the last sample, else the position the
    /// controller holds; `None` for a controller that holds none.
    pub final_position_error: Option<f64>,
    /// Final state.
    pub final_state: Vec<f64>,
    /// Control samples taken.
    pub samples: usize,
    /// The log written, and its size in bytes (serialised as `log` and
    /// `log_bytes`, `null` without a log).
    #[serde(flatten, serialize_with = "log_keys")]
    pub log: Option<(PathBuf, u64)>,
}

impl RunSummary {
    /// True if the model has body angles: a balancing robot, with a tilt
    /// and a settling time.
    pub fn has_body_angles(&self) -> bool {
        self.peak_tilt_deg.is_some()
    }
}

fn outcome_name<S: Serializer>(outcome: &RunOutcome, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(outcome.name())
}

/// The log's path (as text, also when it is not valid UTF-8) and size.
fn log_keys<S: Serializer>(log: &Option<(PathBuf, u64)>, s: S) -> Result<S::Ok, S::Error> {
    let mut keys = s.serialize_map(Some(2))?;
    keys.serialize_entry("log", &log.as_ref().map(|(path, _)| path.display().to_string()))?;
    keys.serialize_entry("log_bytes", &log.as_ref().map(|(_, bytes)| bytes))?;
    keys.end()
}

/// How a run ended, for its summary.
struct Ending {
    outcome: RunOutcome,
    detail: String,
    t: f64,
    state: Vec<f64>,
    position: [f64; 2],
    settled: bool,
}

/// Gathers a [`RunSummary`] from the records of a run of `model`.
pub struct SummaryRecorder<'a, P> {
    model: &'a P,
    scenario: String,
    /// The body angles the controller holds (rad).
    angles: [f64; 3],
    /// Whether the model has body angles (tilt, settling).
    body_angles: bool,
    /// Largest tilt (rad) so far.
    peak_tilt: f64,
    /// Largest applied torque magnitude (N m) so far.
    peak_torque: f64,
    /// Time of the last sample not settled (s).
    last_unsettled: f64,
    /// The tracking error's sum of squares (m^2), count and peak (m) over
    /// the samples that had a reference.
    tracking: (f64, usize, f64),
    /// The tracking error at the last sample that had a reference (m).
    last_tracking: Option<f64>,
    /// The position the controller holds without a reference (m).
    goal: Option<[f64; 2]>,
    samples: usize,
    end: Option<Ending>,
}

impl<'a, P> SummaryRecorder<'a, P> {
    /// The summary of the run of the scenario `name` on `model`, whose
    /// controller holds the body angles `angles` (rad) and the ball at
    /// `goal` (m) when it follows no reference.
    pub fn new<const N: usize, const M: usize>(
        model: &'a P,
        name: &str,
        angles: [f64; 3],
        goal: Option<[f64; 2]>,
    ) -> Self
    where
        P: LoggedModel<N, M>,
    {
        Self {
            model,
            scenario: name.to_owned(),
            angles,
            body_angles: model.has_body_angles(),
            peak_tilt: 0.0,
            peak_torque: 0.0,
            last_unsettled: 0.0,
            tracking: (0.0, 0, 0.0),
            last_tracking: None,
            goal,
            samples: 0,
            end: None,
        }
    }

    /// The summary, with the log written (`(path, bytes)`); `None` if the
    /// run's end was not recorded.
    pub fn finish(self, log: Option<(PathBuf, u64)>) -> Option<RunSummary> {
        let end = self.end?;
        let (squares, tracked, peak) = self.tracking;
        let tracked = (tracked > 0).then_some(tracked as f64);
        Some(RunSummary {
            scenario: self.scenario,
            outcome: end.outcome,
            detail: end.detail,
            t_end: end.t,
            settling_time: (self.body_angles && end.settled).then_some(self.last_unsettled),
            peak_tilt_deg: self.body_angles.then(|| self.peak_tilt.to_degrees()),
            peak_torque: self.peak_torque,
            final_position: end.position,
            tracking_error_rms: tracked.map(|n| (squares / n).sqrt()),
            tracking_error_peak: tracked.map(|_| peak),
            final_position_error: self
                .last_tracking
                .or_else(|| self.goal.map(|g| (end.position[0] - g[0]).hypot(end.position[1] - g[1]))),
            final_state: end.state,
            samples: self.samples,
            log,
        })
    }
}

impl<P: LoggedModel<N, M>, const N: usize, const M: usize> Recorder<N, M> for SummaryRecorder<'_, P> {
    fn record(&mut self, record: &Record<'_, N, M>) -> Result<(), RunError> {
        let model = self.model;
        match record {
            Record::Start { x0 } => self.peak_tilt = self.peak_tilt.max(model.tilt(x0)),
            Record::Sample(step) => {
                let s = step.sample;
                self.peak_tilt = self.peak_tilt.max(model.tilt(&s.x));
                self.peak_torque = s.applied.iter().fold(self.peak_torque, |m, u| m.max(u.abs()));
                if self.body_angles && !model.settled(&s.x, &self.angles) {
                    self.last_unsettled = s.t;
                }
                if let Some(g) = step.controller.target(s.t) {
                    let at = model.position(&s.x);
                    let e = (at[0] - g.position[0]).hypot(at[1] - g.position[1]);
                    let (squares, count, peak) = &mut self.tracking;
                    *squares += e * e;
                    *count += 1;
                    *peak = peak.max(e);
                    self.last_tracking = Some(e);
                }
                self.samples = step.k + 1;
            }
            Record::End(e) => {
                // A non-finite final tilt leaves the peak as it was.
                self.peak_tilt = self.peak_tilt.max(model.tilt(e.x));
                self.end = Some(Ending {
                    outcome: e.outcome,
                    detail: e.detail.to_owned(),
                    t: e.t,
                    state: e.x.to_vec(),
                    position: model.position(e.x),
                    // An interrupted run reports the settling it saw.
                    settled: self.body_angles
                        && matches!(e.outcome, RunOutcome::Completed | RunOutcome::Interrupted { .. })
                        && model.settled(e.x, &self.angles),
                });
            }
            Record::Impulse { .. } | Record::PushStart { .. } | Record::PushEnd { .. } => {}
        }
        Ok(())
    }
}
