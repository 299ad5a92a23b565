//! Running a whole sweep on this machine: its cases in chunks on the
//! closed-loop batch engine, every chunk journalled as it ends, the
//! results file written once all are done.

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;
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

/// What a sweep gave.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepSummary {
    /// Cases in all.
    pub cases: u64,
    /// Cases read back from the journal of an earlier, interrupted run.
    pub resumed: u64,
    /// Cases whose values made no runnable scenario.
    pub invalid: u64,
    /// Cases by outcome name.
    pub outcomes: Vec<(String, u64)>,
    /// Every case's row, in case order (as the results file holds them).
    pub rows: Vec<Row>,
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

/// A sweep under way, whichever engine runs its cases: the rows done so
/// far (read back from the journal of an interrupted run), each chunk of
/// new ones journalled as it comes in, the results file written at the end.
/// Without an output, the rows are kept in memory only.
pub struct Job {
    sweep: Sweep,
    rows: BTreeMap<u64, Row>,
    resumed: u64,
    out: Option<(PathBuf, Format, Journal)>,
}

impl Job {
    /// The job of `sweep` into `output` (which must not replace any of
    /// [`Sweep::inputs`]), resuming from the journal beside it if one of
    /// the same sweep is there.
    pub fn open(sweep: Sweep, output: Option<&Path>) -> Result<Self, SweepError> {
        let Some(output) = output else {
            return Ok(Self { sweep, rows: BTreeMap::new(), resumed: 0, out: None });
        };
        let format =
            Format::of(output).map_err(|message| SweepError::Refused { path: output.to_owned(), message })?;
        let journal_path = journal::path_for(output);
        prepare(output, &sweep.inputs())?;
        prepare(&journal_path, &sweep.inputs())?;
        let (journal, rows) =
            Journal::open(&journal_path, &sweep).map_err(|e| write_error(&journal_path, e))?;
        let resumed = rows.len() as u64;
        Ok(Self { sweep, rows, resumed, out: Some((output.to_owned(), format, journal)) })
    }

    /// The sweep.
    pub fn sweep(&self) -> &Sweep {
        &self.sweep
    }

    /// Cases done so far.
    pub fn done(&self) -> u64 {
        self.rows.len() as u64
    }

    /// Cases read back from an earlier run's journal.
    pub fn resumed(&self) -> u64 {
        self.resumed
    }

    /// The runs of cases not yet done, each at most `chunk` long.
    pub fn missing(&self, chunk: u64) -> Vec<Range<u64>> {
        let (cases, chunk) = (self.sweep.cases(), chunk.max(1));
        let mut out = Vec::new();
        let mut start = 0;
        while start < cases {
            while start < cases && self.rows.contains_key(&start) {
                start += 1;
            }
            let mut end = start;
            while end < cases && end - start < chunk && !self.rows.contains_key(&end) {
                end += 1;
            }
            if start < end {
                out.push(start..end);
            }
            start = end;
        }
        out
    }

    /// Keeps `rows` (of cases of this sweep), journalled first; a case
    /// already done keeps its first row (a retried task's is the same).
    pub fn add(&mut self, rows: Vec<Row>) -> Result<(), SweepError> {
        let new: Vec<Row> = rows.into_iter().filter(|r| !self.rows.contains_key(&r.case.index)).collect();
        if let Some((output, _, journal)) = &mut self.out {
            journal.append(&new).map_err(|e| write_error(&journal::path_for(output), e))?;
        }
        self.rows.extend(new.into_iter().map(|r| (r.case.index, r)));
        Ok(())
    }

    /// The error of a stop after the cases done so far.
    pub fn interrupted(&self) -> SweepError {
        SweepError::Interrupted {
            done: self.done(),
            cases: self.sweep.cases(),
            journal: self.out.as_ref().map(|(o, _, _)| journal::path_for(o)).unwrap_or_default(),
        }
    }

    /// Writes the results file (every case must be done) and removes the
    /// journal.
    pub fn finish(self) -> Result<SweepSummary, SweepError> {
        let cases = self.sweep.cases();
        if self.done() != cases {
            return Err(self.interrupted());
        }
        let rows: Vec<Row> = self.rows.into_values().collect();
        if let Some((output, format, journal)) = self.out {
            results::write(&output, &self.sweep, &rows, format).map_err(|e| write_error(&output, e))?;
            let journal_path = journal::path_for(&output);
            journal.remove().map_err(|e| write_error(&journal_path, e))?;
        }
        Ok(summarise(rows, cases, self.resumed))
    }
}

fn write_error(path: &Path, e: std::io::Error) -> SweepError {
    SweepError::Write { path: path.to_owned(), message: io_message(&e) }
}

/// Runs `sweep` on this machine's cores into `output` (see [`Job::open`]),
/// a chunk at a time.
pub fn run_sweep(
    sweep: &Sweep,
    output: Option<&Path>,
    options: SweepOptions<'_>,
    stop: &mut dyn Stop,
) -> Result<SweepSummary, SweepError> {
    let mut job = Job::open(sweep.clone(), output)?;
    (options.progress)(job.done(), sweep.cases());
    for range in job.missing(options.chunk) {
        let rows = sweep.run_cases(range, options.isa, stop).map_err(|_| job.interrupted())?;
        job.add(rows)?;
        (options.progress)(job.done(), sweep.cases());
    }
    job.finish()
}

fn summarise(rows: Vec<Row>, cases: u64, resumed: u64) -> SweepSummary {
    let mut outcomes: Vec<(String, u64)> = Vec::new();
    for row in &rows {
        match outcomes.iter_mut().find(|(n, _)| *n == row.outcome) {
            Some((_, count)) => *count += 1,
            None => outcomes.push((row.outcome.clone(), 1)),
        }
    }
    let invalid = rows.iter().filter(|r| r.error.is_some()).count() as u64;
    SweepSummary { cases, resumed, invalid, outcomes, rows }
}
