//! Errors of scenario files and of runs, with where they happened.

use std::fmt;
use std::ops::Range;
use std::path::PathBuf;

pub use ballbot_robot::Location;

/// A scenario file that cannot be run: unreadable, malformed, or asking for
/// something impossible.
#[derive(Clone, Debug, PartialEq)]
pub struct ScenarioError {
    /// The file (or the name given to text parsed from memory).
    pub file: String,
    /// Where in the file, when the problem has a place.
    pub location: Option<Location>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl ScenarioError {
    /// The error `message` about the value at `span` of `src`: at its line
    /// and column in the file, or, for a value an override set, naming the
    /// override's path instead.
    pub(crate) fn at(src: &Source<'_>, span: Option<Range<usize>>, message: impl Into<String>) -> Self {
        let message = message.into();
        match span.as_ref().and_then(|s| src.override_at(s)) {
            Some(path) => {
                Self { file: src.name.to_owned(), location: None, message: format!("{path}: {message}") }
            }
            None => Self {
                file: src.name.to_owned(),
                location: span.map(|s| Location::of(src.text, s.start)),
                message,
            },
        }
    }
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location {
            Some(Location { line, column }) => write!(f, "{}:{line}:{column}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for ScenarioError {}

/// The text of a scenario, the name it is reported under, and the paths
/// of the overrides set on it.
#[derive(Clone, Copy, Debug)]
pub struct Source<'a> {
    /// File name for messages.
    pub name: &'a str,
    /// The TOML text.
    pub text: &'a str,
    /// The override paths, in the order they were set: the values they set
    /// carry spans past the end of the text (see [`Self::override_span`]).
    pub overrides: &'a [String],
}

impl Source<'_> {
    /// The span the values of override `k` carry: past the end of the
    /// text, one position per override, so that it is never a place in it.
    pub fn override_span(&self, k: usize) -> Range<usize> {
        let start = self.text.len() + 1 + k;
        start..start + 1
    }

    /// The path of the override whose value has `span`, if one has.
    pub fn override_at(&self, span: &Range<usize>) -> Option<&str> {
        let k = span.start.checked_sub(self.text.len() + 1)?;
        self.overrides.get(k).map(String::as_str)
    }
}

/// Why a run could not produce its log. In every case no temporary file is
/// left behind and a file already at the log's path is untouched.
#[derive(Debug)]
pub enum RunError {
    /// The log's path cannot take a log (a directory, a symbolic link, a
    /// FIFO or device, the scenario file itself, or no file name): refused
    /// before anything was simulated or written.
    Output {
        /// The log's path.
        path: PathBuf,
        /// Why it was refused.
        message: String,
    },
    /// The log file could not be created or written.
    Log {
        /// The log's path.
        path: PathBuf,
        /// What went wrong (for a full disk: "no space left on device (disk full)").
        message: String,
    },
    /// The scenario's settings cannot be run (a [`crate::Scenario`]
    /// changed after it was read: reading checks them all).
    Invalid(String),
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Output { path, message } => {
                write!(f, "refusing to write log {}: {message}; nothing was written", path.display())
            }
            Self::Log { path, message } => {
                write!(f, "cannot write log {}: {message}; no log was kept", path.display())
            }
            Self::Invalid(message) => write!(f, "the scenario cannot be run: {message}"),
        }
    }
}

impl std::error::Error for RunError {}
