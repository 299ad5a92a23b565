//! Resolved scenarios run together on the closed-loop batch engine
//! (`ballbot-batch`): each case's summary is the one [`crate::run`] gives
//! it alone without a log, bit for bit.

use ballbot_batch::closed::{run_closed, Case, Lane, Period};
use ballbot_batch::{Isa, Stop, Stopped, Vectorised};
use ballbot_core::sim::{PlantIntegrator, Sample};

use crate::error::RunError;
use crate::model::LoggedModel;
use crate::plant::Plant;
use crate::run::{Logging, Next, Run, RunOutcome, RunSummary};
use crate::spec::Scenario;

/// What each case of a batch gave: its summary, or why it could not run.
pub type BatchResult = Result<RunSummary, RunError>;

/// Runs every scenario of `plans` without a log, a vector of them at a time
/// in `isa`'s lanes on every core, polling `stop` between control periods;
/// the results in the order of `plans`, each equal to [`crate::run`] of
/// that scenario alone with default options. [`Stopped`] if `stop` said to
/// stop (no result is kept then).
pub fn run_batch(plans: &[&Scenario], isa: Isa, stop: &mut dyn Stop) -> Result<Vec<BatchResult>, Stopped> {
    let mut results: Vec<Option<BatchResult>> = plans.iter().map(|_| None).collect();
    // The plans of each model type run as one batch, the others waiting.
    macro_rules! group {
        ($variant:ident) => {{
            let (index, cases): (Vec<usize>, Vec<_>) = plans
                .iter()
                .enumerate()
                .filter_map(|(i, plan)| match &plan.plant {
                    Plant::$variant(model) => Some((i, ScenarioCase { scenario: plan, model })),
                    _ => None,
                })
                .unzip();
            if !cases.is_empty() {
                for (i, result) in index.into_iter().zip(run_closed(&cases, isa, stop)?) {
                    results[i] = Some(result);
                }
            }
        }};
    }
    group!(Ballbot3);
    group!(Ballbot4);
    group!(Ballbot5);
    group!(Ballbot6);
    group!(Thesis);
    group!(Cart);
    Ok(results
        .into_iter()
        .map(|r| r.unwrap_or_else(|| Err(RunError::Invalid("a plan of no model".into()))))
        .collect())
}

/// A scenario as one case of a batch, on its model.
struct ScenarioCase<'s, P, const N: usize, const M: usize> {
    scenario: &'s Scenario,
    model: &'s P,
}

/// A scenario's run as one lane of a batch.
struct ScenarioLane<'a, P, const N: usize, const M: usize> {
    run: Run<'a, 'a, P, N, M>,
    /// The period begun: its sample and push force (N).
    begun: Option<(Sample<f64, N, M>, [f64; 3])>,
    ended: Option<Result<RunOutcome, RunError>>,
}

impl<'s, P, const N: usize, const M: usize> Case<N, M> for ScenarioCase<'s, P, N, M>
where
    P: LoggedModel<N, M> + Vectorised<N, M>,
{
    type Plant = P;
    type Run<'a>
        = ScenarioLane<'a, P, N, M>
    where
        Self: 'a;
    type Result = BatchResult;

    fn plant(&self) -> &P {
        self.model
    }

    fn work(&self) -> usize {
        let samples = (self.scenario.duration / self.scenario.control_period) as usize;
        match self.scenario.integrator {
            PlantIntegrator::Rk4 { substeps } => samples.saturating_mul(substeps),
            PlantIntegrator::Dopri5(_) => samples,
        }
    }

    fn start(&self) -> Result<ScenarioLane<'_, P, N, M>, BatchResult> {
        let ctrl = self.scenario.designed_on(self.model).controller(self.scenario).map_err(Err)?;
        let run =
            Run::start(self.model, ctrl, self.scenario, Logging::default(), Vec::new(), None).map_err(Err)?;
        Ok(ScenarioLane { run, begun: None, ended: None })
    }

    fn finish(lane: ScenarioLane<'_, P, N, M>) -> BatchResult {
        match lane.ended {
            Some(Ok(outcome)) => lane.run.finish(outcome),
            Some(Err(e)) => Err(e),
            None => Err(RunError::Invalid("a batch finished a run before its end".into())),
        }
    }
}

impl<P: LoggedModel<N, M>, const N: usize, const M: usize> Lane<N, M> for ScenarioLane<'_, P, N, M> {
    fn begin(&mut self) -> Period<M> {
        if self.ended.is_some() {
            return Period::Ended;
        }
        match self.run.begin() {
            Ok(Next::Period(sample, force)) => {
                let period = match self.run.sim.rk4_steps() {
                    Some((h, substeps)) if force == [0.0; 3] && self.run.integrates_plainly() => {
                        Period::Rk4 { t: sample.t, h, substeps, applied: sample.applied }
                    }
                    _ => Period::Alone,
                };
                self.begun = Some((sample, force));
                period
            }
            Ok(Next::Ended(outcome)) => {
                self.ended = Some(Ok(outcome));
                Period::Ended
            }
            Err(e) => {
                self.ended = Some(Err(e));
                Period::Ended
            }
        }
    }

    fn state(&self) -> [f64; N] {
        *self.run.sim.state()
    }

    fn end(&mut self, integrated: Option<[f64; N]>) {
        let Some((sample, force)) = self.begun.take() else { return };
        match integrated {
            Some(x) => self.run.sim.advance(x),
            None => {
                if let Some(outcome) = self.run.integrate(&sample, force) {
                    self.ended = Some(Ok(outcome));
                    return;
                }
            }
        }
        match self.run.record(&sample) {
            Ok(None) => {}
            Ok(Some(outcome)) => self.ended = Some(Ok(outcome)),
            Err(e) => self.ended = Some(Err(e)),
        }
    }
}
