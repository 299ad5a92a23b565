//! Scenario files, closed-loop runs and MCAP logs for ballbot.
//!
//! The one place that turns a scenario file into a run and a log: the CLI
//! (`ballbot run`) and the Python package (`ballbot.run_scenario`) both call
//! [`Scenario::from_path`] and [`run()`], so the same file gives the same log
//! from either.
//!
//! ```no_run
//! use ballbot_scenario::{run, RunOptions, Scenario};
//! let scenario = Scenario::from_path("scenarios/lqr.toml".as_ref())?;
//! let summary = run(&scenario, RunOptions { log: Some("lqr.mcap".as_ref()), ..Default::default() })?;
//! if let Some(tilt) = summary.peak_tilt_deg {
//!     println!("{}: peak tilt {tilt:.1} deg", summary.outcome.name());
//! }
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod batch;
pub mod controller;
pub mod error;
pub mod log;
pub mod model;
pub mod output;
pub mod plant;
pub mod reader;
pub mod record;
pub mod run;
pub mod scene;
pub mod sensing;
pub mod shipped;
pub mod spec;
pub mod stability;
pub mod sweep;

pub use ballbot_core::sim::Divergence;
pub use batch::{run_batch, BatchResult};
pub use error::{Location, RunError, ScenarioError};
pub use record::trace::{Observer, Trace};
pub use run::{run, RunOptions, RunOutcome, RunSummary};
pub use spec::{
    design_lqr, ControllerKind, DesignError, LqrStates, ModelKind, ModelSpec, OperatingPoint, Override,
    Scenario, Spec, Weights,
};
