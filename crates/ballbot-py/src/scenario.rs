//! `ballbot.run_scenario`: the CLI's scenario runner, called from Python.

use std::path::PathBuf;

use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::array1;

/// Runs the scenario file ``path`` exactly as ``ballbot run`` does and
/// returns its summary as a dict; writes the MCAP log to ``log`` if given
/// (the same bytes the CLI writes for the same file).
///
/// Summary keys: ``scenario``, ``outcome`` (``"completed"``, ``"fell"``,
/// ``"diverged"``), ``detail``, ``t_end`` (s), ``settling_time`` (s or
/// None), ``peak_tilt_deg``, ``peak_torque`` (N m), ``final_position``
/// (m), ``final_state``, ``samples``, ``log``, ``log_bytes``. A malformed
/// scenario raises ``ValueError`` naming the file, line and column; a log
/// that cannot be written raises ``OSError``. Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (path, *, log = None))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    path: PathBuf,
    log: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let scenario =
        ballbot_scenario::Scenario::from_path(&path).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let summary = py
        .detach(|| {
            ballbot_scenario::run(
                &scenario,
                ballbot_scenario::RunOptions { log: log.as_deref(), ..Default::default() },
            )
        })
        .map_err(|e| PyOSError::new_err(e.to_string()))?;
    let d = PyDict::new(py);
    d.set_item("scenario", &scenario.name)?;
    d.set_item("outcome", summary.outcome.name())?;
    d.set_item("detail", &summary.detail)?;
    d.set_item("t_end", summary.t_end)?;
    d.set_item("settling_time", summary.settling_time)?;
    d.set_item("peak_tilt_deg", summary.peak_tilt_deg)?;
    d.set_item("peak_torque", summary.peak_torque)?;
    d.set_item("final_position", summary.final_position.to_vec())?;
    d.set_item("final_state", array1(py, &summary.final_state))?;
    d.set_item("samples", summary.samples)?;
    d.set_item("log", summary.log.as_ref().map(|(p, _)| p.clone()))?;
    d.set_item("log_bytes", summary.log.as_ref().map(|(_, n)| *n))?;
    Ok(d)
}
