//! How runs end (`Outcome`), the exceptions that carry a failed one, and
//! those of input files that cannot be read or are malformed.

use std::io::ErrorKind;
use std::path::Path;

use ballbot_core::integrate::IntegrationError as CoreIntegrationError;
use ballbot_core::sim::{Divergence, Outcome as CoreOutcome};
use pyo3::exceptions::{
    PyFileNotFoundError, PyIsADirectoryError, PyOSError, PyPermissionError, PyRuntimeError, PyValueError,
};
use pyo3::prelude::*;

pyo3::create_exception!(
    ballbot,
    IntegrationError,
    PyRuntimeError,
    "An integration failed: the state became non-finite, or the adaptive \
     integrator gave up. The ``outcome`` attribute holds the ``Outcome``."
);

pyo3::create_exception!(
    ballbot,
    ScenarioError,
    PyValueError,
    "A scenario file that cannot be run: malformed, or asking for something \
     impossible. ``path`` is the file, ``line`` and ``column`` (from 1) where \
     in it (None when the problem has no place), ``message`` what is wrong and \
     what was expected; ``str()`` is ``path:line:column: message``."
);

/// The `ScenarioError` of `error`, its place as attributes.
pub fn scenario_error(py: Python<'_>, error: ballbot_scenario::ScenarioError) -> PyErr {
    let err = ScenarioError::new_err(error.to_string());
    let (line, column) = error.location.map(|l| (l.line, l.column)).unzip();
    let value = err.value(py);
    let set = value
        .setattr("path", &error.file)
        .and_then(|()| value.setattr("line", line))
        .and_then(|()| value.setattr("column", column))
        .and_then(|()| value.setattr("message", &error.message));
    match set {
        Ok(()) => err,
        Err(e) => e,
    }
}

/// The `OSError` (with `message`) of an input file at `path` that cannot be
/// opened: `FileNotFoundError` for nothing there, `IsADirectoryError` for a
/// folder, `PermissionError`; None for a file that opens (what is wrong is
/// in it) and for a FIFO or device, which is never opened (it may block).
pub fn unreadable(path: &Path, message: &str) -> Option<PyErr> {
    let kind = match std::fs::metadata(path) {
        Err(io) => io.kind(),
        Ok(meta) if meta.is_dir() => return Some(PyIsADirectoryError::new_err(message.to_owned())),
        Ok(meta) if meta.is_file() => std::fs::File::open(path).err()?.kind(),
        Ok(_) => return None,
    };
    Some(match kind {
        ErrorKind::NotFound => PyFileNotFoundError::new_err(message.to_owned()),
        ErrorKind::PermissionDenied => PyPermissionError::new_err(message.to_owned()),
        _ => PyOSError::new_err(message.to_owned()),
    })
}

/// A diverged run's cause: the state or the command stopped being finite.
const NON_FINITE: &str = "non_finite";
/// A diverged run's cause: the adaptive integrator gave up.
const INTEGRATION: &str = "integration";

/// How a simulation or an integration ended.
///
/// ``kind`` is the core's outcome, as the scenario summary and the command
/// line name it: ``"completed"``, ``"fell"`` (the tilt passed the limit),
/// ``"diverged"`` or ``"interrupted"``; a diverged run's ``cause`` is
/// ``"non_finite"`` (the state or the command stopped being finite) or
/// ``"integration"`` (the adaptive integrator gave up), else None; ``t`` is
/// the time of that event (s), the end time for a completed run; ``tilt``
/// the tilt at a fall (rad), else None.
#[pyclass(module = "ballbot", frozen, eq, from_py_object)]
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    /// One of the four kinds above.
    #[pyo3(get)]
    pub kind: &'static str,
    /// Why a run diverged: `non_finite` or `integration`.
    #[pyo3(get)]
    pub cause: Option<&'static str>,
    /// Time of the event (s).
    #[pyo3(get)]
    pub t: f64,
    /// Tilt at a fall (rad).
    #[pyo3(get)]
    pub tilt: Option<f64>,
    /// A sentence saying what happened.
    #[pyo3(get)]
    pub message: String,
}

#[pymethods]
impl Outcome {
    /// True for a run that simulated its whole duration.
    #[getter]
    fn completed(&self) -> bool {
        self.kind == "completed"
    }

    fn __repr__(&self) -> String {
        let tilt = self.tilt.map_or_else(|| "None".to_string(), |v| format!("{v:?}"));
        let cause = self.cause.map_or_else(|| "None".to_string(), |c| format!("{c:?}"));
        format!("Outcome(kind={:?}, cause={cause}, t={:?}, tilt={tilt})", self.kind, self.t)
    }

    fn __str__(&self) -> String {
        self.message.clone()
    }
}

impl Outcome {
    /// The outcome of a closed-loop run that ended at `end` (s).
    pub fn from_core(outcome: &CoreOutcome<f64>, end: f64) -> Self {
        let message = outcome.to_string();
        let (t, tilt, cause) = match *outcome {
            CoreOutcome::Completed => (end, None, None),
            CoreOutcome::Fell { t, tilt } => (t, Some(tilt), None),
            CoreOutcome::Diverged { t, cause: Divergence::NonFinite } => (t, None, Some(NON_FINITE)),
            CoreOutcome::Diverged { t, cause: Divergence::Integration(_) } => (t, None, Some(INTEGRATION)),
            CoreOutcome::Interrupted { t } => (t, None, None),
        };
        Self { kind: outcome.name(), cause, t, tilt, message }
    }

    /// A state that stopped being finite at `t` (s).
    pub fn non_finite(t: f64, message: String) -> Self {
        Self::diverged(t, NON_FINITE, message)
    }

    /// A run that diverged at `t` (s) for `cause`.
    fn diverged(t: f64, cause: &'static str, message: String) -> Self {
        Self { kind: "diverged", cause: Some(cause), t, tilt: None, message }
    }

    /// True for outcomes that are raised rather than returned.
    pub fn is_failure(&self) -> bool {
        self.kind == "diverged"
    }

    /// The `IntegrationError` carrying this outcome.
    pub fn into_err(self, py: Python<'_>) -> PyErr {
        let err = IntegrationError::new_err(self.message.clone());
        match Py::new(py, self) {
            Ok(outcome) => match err.value(py).setattr("outcome", outcome) {
                Ok(()) => err,
                Err(e) => e,
            },
            Err(e) => e,
        }
    }
}

/// A core integrator error as a Python exception: bad options are a
/// `ValueError`, a failed integration an `IntegrationError`.
pub fn integration_error(py: Python<'_>, error: CoreIntegrationError) -> PyErr {
    let message = error.to_string();
    match error {
        CoreIntegrationError::InvalidOptions(_) => PyValueError::new_err(message),
        CoreIntegrationError::NonFinite { t } => Outcome::diverged(t, NON_FINITE, message).into_err(py),
        CoreIntegrationError::MaxSteps { t, .. } | CoreIntegrationError::StepTooSmall { t, .. } => {
            Outcome::diverged(t, INTEGRATION, message).into_err(py)
        }
    }
}
