//! `ballbot.run_scenario`: the CLI's scenario runner, called from Python.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread;

use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::array1;
use crate::errors::{scenario_error, unreadable};
use crate::signals::{Signals, POLL};

/// Runs the scenario file ``path`` (or the shipped scenario of that name,
/// as listed by ``ballbot list``) exactly as ``ballbot run`` does and
/// returns its summary as a dict; writes the MCAP log to ``log`` if given
/// (the same bytes the CLI writes for the same file), creating its missing
/// folders. A shipped name is looked up in the scenarios the package
/// embeds, never in the working directory.
///
/// Summary keys: ``scenario``, ``outcome`` (``"completed"``, ``"fell"``,
/// ``"diverged"``), ``detail``, ``t_end`` (s), ``settling_time`` (s or
/// None), ``peak_tilt_deg`` (None for the cart, which has no body angles),
/// ``peak_torque`` (N m), ``final_position`` (m), ``final_state``,
/// ``samples``, ``log``, ``log_bytes``. A missing scenario raises
/// ``FileNotFoundError`` (a folder ``IsADirectoryError``); a malformed one
/// ``ScenarioError`` (a ``ValueError``) with its ``path``, ``line``,
/// ``column`` and ``message``; a ``log`` path that cannot take a log (a folder, a symbolic link, a FIFO
/// or device, the scenario itself), refused before anything runs; a log
/// that cannot be written (a full disk) raises ``OSError``, leaving no
/// partial file and any file already at ``log`` untouched. Runs without the
/// GIL.
///
/// Ctrl-C stops the run as the CLI's does: the log is completed, its last
/// event saying ``interrupted at t = ...``; then ``KeyboardInterrupt`` is
/// raised.
#[pyfunction]
#[pyo3(signature = (path, *, log = None))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    path: PathBuf,
    log: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let source =
        ballbot_scenario::shipped::find(&path).map_err(|e| PyFileNotFoundError::new_err(e.to_string()))?;
    let scenario = source.read().map_err(|e| {
        // Only the scenario file itself can be unreadable: a robot file it
        // names is reported with its place in the scenario.
        let own = e.location.is_none() && e.file == path.display().to_string();
        let unreadable = source.file().filter(|_| own).and_then(|file| unreadable(file, &e.to_string()));
        unreadable.unwrap_or_else(|| scenario_error(py, e))
    })?;
    if let Some(log) = &log {
        // As `ballbot run` does: the path checked, its missing folders made.
        let inputs: Vec<&std::path::Path> = source.file().into_iter().collect();
        ballbot_scenario::output::prepare(log, &inputs).map_err(run_error)?;
    }
    let cancel = AtomicBool::new(false);
    // The run goes on a thread of its own while this one, which Python
    // delivers signals to, checks for them.
    let (run, raised) = py.detach(|| {
        thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            let (scenario, log, cancel) = (&scenario, log.as_deref(), &cancel);
            let worker = thread::Builder::new()
                .spawn_scoped(scope, move || {
                    let options =
                        ballbot_scenario::RunOptions { log, cancel: Some(cancel), ..Default::default() };
                    let _ = done.send(ballbot_scenario::run(scenario, options));
                })
                .map_err(|e| PyRuntimeError::new_err(format!("could not start the run's thread: {e}")))?;
            let mut signals = Signals::new();
            let run = loop {
                match finished.recv_timeout(POLL) {
                    Ok(run) => break Some(run),
                    Err(RecvTimeoutError::Timeout) => {
                        if signals.check_now() {
                            cancel.store(true, Ordering::Relaxed);
                        }
                    }
                    Err(RecvTimeoutError::Disconnected) => break None,
                }
            };
            if let Err(panic) = worker.join() {
                std::panic::resume_unwind(panic);
            }
            PyResult::Ok((run, signals.into_raised()))
        })
    })?;
    let summary = run
        .ok_or_else(|| PyRuntimeError::new_err("the run's thread ended without a result"))?
        .map_err(run_error)?;
    if let Some(e) = raised {
        return Err(e);
    }
    summary_dict(py, &summary)
}

/// The summary as the dict of `ballbot run --json`, with ``final_state`` as
/// a numpy array (its non-finite entries kept, where JSON has ``null``) and
/// ``log`` as a ``pathlib.Path`` (the path exactly, where JSON has text).
fn summary_dict<'py>(
    py: Python<'py>,
    summary: &ballbot_scenario::RunSummary,
) -> PyResult<Bound<'py, PyDict>> {
    let json = serde_json::to_string(summary)
        .map_err(|e| PyRuntimeError::new_err(format!("cannot convert the run's summary: {e}")))?;
    let d = py.import("json")?.call_method1("loads", (json,))?.cast_into::<PyDict>()?;
    d.set_item("final_state", array1(py, &summary.final_state))?;
    d.set_item("log", summary.log.as_ref().map(|(path, _)| path))?;
    Ok(d)
}

/// A run's error as a Python exception: a bad log path or settings are the
/// caller's (`ValueError`), a failed write the system's (`OSError`).
fn run_error(e: ballbot_scenario::RunError) -> PyErr {
    match e {
        ballbot_scenario::RunError::Output { .. } | ballbot_scenario::RunError::Invalid(_) => {
            PyValueError::new_err(e.to_string())
        }
        ballbot_scenario::RunError::Log { .. } => PyOSError::new_err(e.to_string()),
    }
}
