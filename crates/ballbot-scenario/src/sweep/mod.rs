//! Sweeps: many closed-loop runs of one base scenario, over a grid of its
//! numbers (a region of attraction) and Monte Carlo draws of them
//! (robustness), each case a scenario made of the base and overrides by
//! path, run on the closed-loop batch engine; one results row per case.
//! `docs/sweeps.md` describes the file.

pub mod cases;
pub mod draw;
pub mod file;
pub mod journal;
pub mod record;
pub mod results;
pub mod run;

pub use cases::{Case, Row};
pub use file::{Sweep, MAX_CASES};
pub use results::{Format, Results};
pub use run::{run_sweep, Job, SweepError, SweepOptions, SweepSummary, DEFAULT_CHUNK};
