//! A sweep's cases: each a scenario made of the base and its overrides,
//! run on the closed-loop batch engine, and the row it gives.

use std::ops::Range;

use ballbot_batch::{Isa, Stop, Stopped};
use ballbot_core::sim::noise::Noise;

use super::draw::case_seed;
use super::file::{Sweep, SEED_PATH};
use super::record::{Value, INVALID};
use crate::error::ScenarioError;
use crate::spec::{Scenario, Spec};
use crate::{run_batch, RunError};

/// One case: its index, noise seed and the value of each swept path.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Its index, from 0: the grid point `index / count` (the last axis
    /// varying fastest) and its draw `index % count`.
    pub index: u64,
    /// The noise seed its scenario runs with (`simulation.seed`).
    pub seed: u64,
    /// The value of each path of [`Sweep::paths`], in order.
    pub values: Vec<f64>,
}

/// A case's results: its case and what the sweep records of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The case.
    pub case: Case,
    /// How it ended (a [`crate::RunOutcome`] name, or
    /// [`super::record::INVALID`]).
    pub outcome: String,
    /// The values of [`Sweep::record`], in order.
    pub recorded: Vec<Value>,
    /// Why the case could not run, for an invalid one.
    pub error: Option<String>,
}

impl Sweep {
    /// Case `index` (below [`Self::cases`]). The `k`-th draw of every grid
    /// point is the same parameter set and noise seed (common random
    /// numbers, so that grid points differ only by the grid).
    pub fn case(&self, index: u64) -> Case {
        let (mut point, draw) = (index / self.count, index % self.count);
        let mut noise = Noise::new(self.seed);
        let mut grid: Vec<f64> = self
            .axes
            .iter()
            .rev()
            .map(|axis| {
                let n = axis.values.len() as u64;
                let v = axis.values[(point % n) as usize];
                point /= n;
                v
            })
            .collect();
        grid.reverse();
        let drawn =
            self.draws.iter().enumerate().map(|(k, d)| d.value(d.dist.sample(&mut noise, k as u64, draw)));
        let values: Vec<f64> = grid.into_iter().chain(drawn).collect();
        let seed = match self.paths().iter().position(|p| *p == SEED_PATH) {
            Some(k) => values[k] as u64,
            None => case_seed(&mut noise, draw),
        };
        Case { index, seed, values }
    }

    /// The scenario of `case`: the base with each swept path set to its
    /// value and the noise seed to the case's.
    pub fn spec(&self, case: &Case) -> Result<Spec, ScenarioError> {
        let mut spec = self.base.clone();
        for (k, (path, value)) in self.paths().into_iter().zip(&case.values).enumerate() {
            spec.set(path, self.typed(k, *value))?;
        }
        if !self.sweeps_seed() {
            spec.set(SEED_PATH, toml::Value::Integer(case.seed as i64))?;
        }
        Ok(spec)
    }

    /// `value` as the TOML value path `k` takes: a whole number where the
    /// base scenario has one there (or for the seed), else a float.
    pub(crate) fn typed(&self, k: usize, value: f64) -> toml::Value {
        if self.whole[k] && value.fract() == 0.0 && value.abs() < 9.0e15 {
            toml::Value::Integer(value as i64)
        } else {
            toml::Value::Float(value)
        }
    }

    /// The rows of the cases `range`, run together on the batch engine in
    /// `isa`'s lanes on every core, polling `stop`.
    pub fn run_cases(&self, range: Range<u64>, isa: Isa, stop: &mut dyn Stop) -> Result<Vec<Row>, Stopped> {
        let cases: Vec<Case> = range.map(|i| self.case(i)).collect();
        // Each case's scenario resolved (its model built, its controller
        // designed) on every core, in order.
        let resolve = |c: &Case| self.spec(c).and_then(|s| s.resolve()).map_err(|e| e.to_string());
        let threads = ballbot_batch::schedule::cores().min(cases.len()).max(1);
        let per = cases.len().div_ceil(threads).max(1);
        let resolved: Vec<Result<Scenario, String>> = std::thread::scope(|scope| {
            let parts: Vec<_> = cases
                .chunks(per)
                .map(|part| scope.spawn(move || part.iter().map(resolve).collect::<Vec<_>>()))
                .collect();
            parts
                .into_iter()
                .flat_map(|p| p.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic)))
                .collect()
        });
        let runnable: Vec<&Scenario> = resolved.iter().filter_map(|r| r.as_ref().ok()).collect();
        let mut results = run_batch(&runnable, isa, stop)?.into_iter();
        Ok(cases
            .into_iter()
            .zip(resolved.iter())
            .map(|(case, resolved)| {
                let outcome = match resolved {
                    Ok(_) => results.next().unwrap_or_else(|| Err(RunError::Invalid("no result".into()))),
                    Err(e) => Err(RunError::Invalid(e.clone())),
                };
                match outcome {
                    Ok(summary) => Row {
                        case,
                        outcome: summary.outcome.name().to_owned(),
                        recorded: self.record.iter().map(|q| q.of(&summary)).collect(),
                        error: None,
                    },
                    Err(e) => Row {
                        case,
                        outcome: INVALID.to_owned(),
                        recorded: self.record.iter().map(|q| q.invalid()).collect(),
                        error: Some(e.to_string()),
                    },
                }
            })
            .collect())
    }
}
