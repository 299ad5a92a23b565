//! Ctrl-C during long native work.
//!
//! Python runs its signal handlers (SIGINT raises `KeyboardInterrupt`)
//! only when the interpreter gets control. Native work that runs without
//! the GIL polls [`Signals`] now and then: every [`POLL`] of work it
//! re-attaches to the interpreter and lets the handlers run; an exception
//! they raise stops the work, and the caller raises it once the work has
//! stopped in a documented state.

use std::time::Instant;

pub use ballbot_batch::schedule::POLL;
use ballbot_batch::Stop;
use pyo3::exceptions::PySystemExit;
use pyo3::prelude::*;
use pyo3::types::PyCFunction;

/// Work units (one RK4 step of one robot, about 0.5 us) between two reads
/// of the clock: the clock costs a few percent of a step.
const WORK_PER_CLOCK: usize = 256;

/// Signal checks of one long native call.
#[derive(Debug)]
pub struct Signals {
    work: usize,
    next: Instant,
    raised: Option<PyErr>,
}

impl Default for Signals {
    fn default() -> Self {
        Self::new()
    }
}

impl Signals {
    /// Checks that start [`POLL`] from now.
    pub fn new() -> Self {
        Self { work: 0, next: Instant::now() + POLL, raised: None }
    }

    /// Counts `work` units done since the last call; true once a signal
    /// handler has raised, after which the work should stop. Cheap enough
    /// to call after every step.
    pub fn poll(&mut self, work: usize) -> bool {
        if self.raised.is_some() {
            return true;
        }
        self.work = self.work.saturating_add(work);
        if self.work < WORK_PER_CLOCK {
            return false;
        }
        self.work = 0;
        if Instant::now() < self.next {
            return false;
        }
        self.check_now()
    }

    /// Runs the pending signal handlers now; true if one raised.
    pub fn check_now(&mut self) -> bool {
        if self.raised.is_none() {
            self.raised = Python::attach(|py| py.check_signals()).err();
            self.next = Instant::now() + POLL;
        }
        self.raised.is_some()
    }

    /// The exception a signal handler raised, if one did.
    pub fn into_raised(self) -> Option<PyErr> {
        self.raised
    }
}

/// The `KeyboardInterrupt` of work stopped by a signal whose handler's
/// exception went missing (it cannot: [`Signals`] stops only on one).
pub(crate) fn interrupted() -> PyErr {
    pyo3::exceptions::PyKeyboardInterrupt::new_err("interrupted")
}

/// The exit status of a process ended by SIGTERM (128 + 15), as the CLI's.
const TERMINATED: i32 = 143;

/// Python's signals stop a batch (Ctrl-C).
impl Stop for Signals {
    fn poll(&mut self, work: usize) -> bool {
        Signals::poll(self, work)
    }

    fn check_now(&mut self) -> bool {
        Signals::check_now(self)
    }
}

/// SIGTERM for the length of a run, handled as `ballbot run` handles it.
/// Its default action ends a Python process at once, leaving a log half
/// written; while the guard is installed SIGTERM raises `SystemExit(143)`
/// from the signal check instead, which stops the run with its log
/// completed, and [`Self::finish`] then sends SIGTERM again to the process
/// with the default action back, which ends it as it would have ended.
/// Installed only where SIGTERM has its default action (a program's own
/// handler is left alone) and on the main thread (only there can Python
/// set a handler).
pub(crate) struct SigtermStops<'py> {
    previous: Option<Bound<'py, PyAny>>,
}

impl<'py> SigtermStops<'py> {
    /// Installs the handler where it can be.
    pub(crate) fn install(py: Python<'py>) -> PyResult<Self> {
        let signal = py.import("signal")?;
        let threading = py.import("threading")?;
        let on_main = threading.call_method0("current_thread")?.is(&threading.call_method0("main_thread")?);
        let term = signal.getattr("SIGTERM")?;
        let previous = signal.call_method1("getsignal", (&term,))?;
        if !on_main || !previous.eq(signal.getattr("SIG_DFL")?)? {
            return Ok(Self { previous: None });
        }
        let handler = PyCFunction::new_closure(py, None, None, |_args, _kwargs| -> PyResult<()> {
            Err(PySystemExit::new_err(TERMINATED))
        })?;
        signal.call_method1("signal", (&term, handler))?;
        Ok(Self { previous: Some(previous) })
    }

    /// Puts the default action back; if the run was stopped by SIGTERM
    /// (`raised` is its `SystemExit`), ends the process with it.
    pub(crate) fn finish(self, py: Python<'py>, raised: Option<&PyErr>) -> PyResult<()> {
        let Some(previous) = self.previous else { return Ok(()) };
        let signal = py.import("signal")?;
        let term = signal.getattr("SIGTERM")?;
        signal.call_method1("signal", (&term, previous))?;
        if raised.is_some_and(|e| e.is_instance_of::<PySystemExit>(py)) {
            let os = py.import("os")?;
            os.call_method1("kill", (os.call_method0("getpid")?, term))?;
        }
        Ok(())
    }
}
