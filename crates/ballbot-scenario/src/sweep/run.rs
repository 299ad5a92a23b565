//! Running a whole sweep on this machine: its cases in chunks on the
//! closed-loop batch engine, every chunk journalled as it ends, the
//! results file written once all are done.

use std::fmt;
use std::path::{Path, PathBuf};

use ballbot_batch::{Isa, Stop};

use super::cases::Row;
use super::file::Sweep;
use super::journal::{self, Journal};
use super::results::{self, Format};
use crate::output::{io_message, prepare};
use crate::RunError;

/// Cases per chunk by default: enough to fill every lane of every core
/// many times over, few enough that an interruption loses little.
pub const DEFAULT_CHUNK: u64 = 512;

/// How a sweep runs.
pub struct SweepOptions<'a> {
    /// The SIMD lanes.
    pub isa: Isa,
    /// Cases run together (and journalled) at a time.
    pub chunk: u64,
    /// Told `(cases done, cases in all)` after each chunk.
    pub progress: &'a mut dyn FnMut(u64, u64),
}

/// How a sweep ended.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SweepSummary {
    /// Cases in all.
    pub cases: u64,
    /// Cases read back from the journal of an earlier, interrupted run.
    pub resumed: u64,
    /// Cases whose values made no runnable scenario.
    pub invalid: u64,
    /// Cases by outcome name.
    pub outcomes: Vec<(String, u64)>,
}

/// Why a sweep gave no results file.
#[derive(Debug)]
pub enum SweepError {
    /// The results path cannot take the results (a folder, a symbolic
    /// link, an input of the sweep, an unknown format): refused before
    /// anything ran.
    Refused {
        /// The path.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// A file could not be made or written (the journal's rows are kept).
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// Asked to stop: the cases done so far are in the journal.
    Interrupted {
        /// Cases done.
        done: u64,
        /// Cases in all.
        cases: u64,
        /// The journal.
        journal: PathBuf,
    },
}

impl From<RunError> for SweepError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Output { path, message } => Self::Refused { path, message },
            RunError::Log { path, message } => Self::Write { path, message },
            RunError::Invalid(message) => Self::Refused { path: PathBuf::new(), message },
        }
    }
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Refused { path, message } => {
                write!(f, "refusing to write results {}: {message}; nothing was run", path.display())
            }
            Self::Write { path, message } => write!(f, "cannot write {}: {message}", path.display()),
            Self::Interrupted { done, cases, journal } => write!(
                f,
                "interrupted after {done} of {cases} cases, kept in {}: the same command resumes from there",
                journal.display()
            ),
        }
    }
}

impl std::error::Error for SweepError {}

/// Runs `sweep` (read from `inputs`: its file and the base scenario's, which
/// the output must not replace) into `output`, resuming from the journal
/// beside it if one of the same sweep is there.
pub fn run_sweep(
    sweep: &Sweep,
    output: &Path,
    inputs: &[&Path],
    options: SweepOptions<'_>,
    stop: &mut dyn Stop,
) -> Result<SweepSummary, SweepError> {
    let format =
        Format::of(output).map_err(|message| SweepError::Refused { path: output.to_owned(), message })?;
    let journal_path = journal::path_for(output);
    prepare(output, inputs)?;
    prepare(&journal_path, inputs)?;
    let log_error =
        |path: &Path, e: std::io::Error| SweepError::Write { path: path.to_owned(), message: io_message(&e) };
    let (mut journal, mut rows) =
        Journal::open(&journal_path, sweep).map_err(|e| log_error(&journal_path, e))?;
    let cases = sweep.cases();
    let resumed = rows.len() as u64;
    (options.progress)(resumed, cases);
    let chunk = options.chunk.max(1);
    let mut start = 0;
    while start < cases {
        // The next run of cases the journal lacks, at most a chunk long.
        while start < cases && rows.contains_key(&start) {
            start += 1;
        }
        let mut end = start;
        while end < cases && end - start < chunk && !rows.contains_key(&end) {
            end += 1;
        }
        if start == end {
            break;
        }
        let done = sweep.run_cases(start..end, options.isa, stop).map_err(|_| SweepError::Interrupted {
            done: rows.len() as u64,
            cases,
            journal: journal_path.clone(),
        })?;
        journal.append(&done).map_err(|e| log_error(&journal_path, e))?;
        rows.extend(done.into_iter().map(|r| (r.case.index, r)));
        (options.progress)(rows.len() as u64, cases);
        start = end;
    }
    let rows: Vec<Row> = rows.into_values().collect();
    results::write(output, sweep, &rows, format).map_err(|e| log_error(output, e))?;
    journal.remove().map_err(|e| log_error(&journal_path, e))?;
    Ok(summarise(&rows, cases, resumed))
}

fn summarise(rows: &[Row], cases: u64, resumed: u64) -> SweepSummary {
    let mut outcomes: Vec<(String, u64)> = Vec::new();
    for row in rows {
        match outcomes.iter_mut().find(|(n, _)| *n == row.outcome) {
            Some((_, count)) => *count += 1,
            None => outcomes.push((row.outcome.clone(), 1)),
        }
    }
    let invalid = rows.iter().filter(|r| r.error.is_some()).count() as u64;
    SweepSummary { cases, resumed, invalid, outcomes }
}
