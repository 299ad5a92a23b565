//! Recorders from outside the crate: [`Observer`] sees a run as slices,
//! whatever the model's sizes, and [`Trace`] keeps every control sample in
//! memory (Python's `trace=True` gives it as numpy arrays).

use super::{Record, Recorder, RunOutcome};
use crate::error::RunError;

/// A recorder passed in through [`crate::RunOptions::recorders`]: the run's
/// start, each control sample and its end, for a model of any size.
pub trait Observer {
    /// The run starts from `x0` at t = 0.
    fn start(&mut self, _x0: &[f64]) {}
    /// A control sample at `t` (s): the state, the controller's command and
    /// the torques applied over the period after it (N m).
    fn sample(&mut self, t: f64, x: &[f64], command: &[f64], applied: &[f64]);
    /// The run ended at `t` (s) with `outcome`; `x` is the final state, or
    /// `None` where it is not finite (a diverged run's).
    fn end(&mut self, _outcome: &RunOutcome, _t: f64, _x: Option<&[f64]>) {}
}

/// An [`Observer`] as one of the run's recorders.
pub(crate) struct Observed<'o, 'a>(pub(crate) &'o mut (dyn Observer + 'a));

impl<const N: usize, const M: usize> Recorder<N, M> for Observed<'_, '_> {
    fn record(&mut self, record: &Record<'_, N, M>) -> Result<(), RunError> {
        match record {
            Record::Start { x0 } => self.0.start(&x0[..]),
            Record::Sample(step) => {
                let s = step.sample;
                self.0.sample(s.t, &s.x, &s.command, &s.applied);
            }
            Record::End(e) => self.0.end(&e.outcome, e.t, e.recorded.then_some(&e.x[..])),
            Record::Impulse { .. } | Record::PushStart { .. } | Record::PushEnd { .. } => {}
        }
        Ok(())
    }
}

/// Every control sample of a run, in memory: the sample times and states
/// (and the final state after them, at `t_end`), the commands and the
/// applied torques, row by row.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// The time of each state (s): every sample's, then the end's.
    pub times: Vec<f64>,
    /// The states, one row per time.
    pub states: Vec<Vec<f64>>,
    /// The controller's command at each sample (N m).
    pub commands: Vec<Vec<f64>>,
    /// The torques applied after each sample, after saturation (N m).
    pub applied: Vec<Vec<f64>>,
}

impl Observer for Trace {
    fn sample(&mut self, t: f64, x: &[f64], command: &[f64], applied: &[f64]) {
        self.times.push(t);
        self.states.push(x.to_vec());
        self.commands.push(command.to_vec());
        self.applied.push(applied.to_vec());
    }

    fn end(&mut self, _outcome: &RunOutcome, t: f64, x: Option<&[f64]>) {
        // The final state, unless it is the last sample's (a run that
        // stopped at a sample) or not finite.
        if let Some(x) = x.filter(|_| self.times.last() != Some(&t)) {
            self.times.push(t);
            self.states.push(x.to_vec());
        }
    }
}
