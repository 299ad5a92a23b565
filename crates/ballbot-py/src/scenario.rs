//! `ballbot.run_scenario`: the CLI's scenario runner, called from Python.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::thread;

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{IntoPyDict, PyBool, PyDict, PyFloat, PyList, PyString, PyTuple};

use crate::convert::{array1, array2, fs_path};
use crate::errors::{scenario_error, unreadable};
use crate::signals::{Signals, SigtermStops, POLL};
use ballbot_core::sim::actuators::{DcMotor, DriveMode};
use ballbot_scenario::Spec;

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
/// ``peak_torque`` (N m), ``final_position`` (m),
/// ``tracking_error_rms`` and ``tracking_error_peak`` (m from the
/// ``[reference]``, None without one), ``final_position_error`` (m from
/// the reference's last position or the position the controller holds,
/// None for a controller that holds none), ``final_state``, ``samples``,
/// ``log``, ``log_bytes``. A missing scenario raises
/// ``FileNotFoundError`` (a folder ``IsADirectoryError``); a malformed one
/// ``ScenarioError`` (a ``ValueError``) with its ``path``, ``line``,
/// ``column`` and ``message``; a ``log`` path that cannot take a log (a
/// folder, a symbolic link, a FIFO or device, the scenario itself) raises
/// ``ValueError`` naming why, refused before anything runs; a
/// log folder that cannot be created, or a log that cannot be written (a
/// full disk), raises ``OSError``, leaving no partial file and any file
/// already at ``log`` untouched. Runs without the GIL.
///
/// Ctrl-C stops the run as the CLI's does: the log is completed, its last
/// event saying ``interrupted at t = ...``; then ``KeyboardInterrupt`` is
/// raised. So does SIGTERM where it has its default action (on the main
/// thread): the log is completed, then the process ends by SIGTERM as it
/// would have at once.
#[pyfunction]
#[pyo3(signature = (path, *, log = None))]
pub fn run_scenario<'py>(
    py: Python<'py>,
    path: &Bound<'py, PyAny>,
    log: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let spec = spec_of(py, &fs_path(path, "path")?)?;
    let plan = spec.resolve().map_err(|e| scenario_error(py, e))?;
    run_plan(py, &plan, spec.origin.as_deref(), log, false)
}

/// The spec of the scenario file ``path``, or of the shipped scenario of
/// that name: a missing one is ``FileNotFoundError``, an unreadable file the
/// ``OSError`` of why, a malformed one ``ScenarioError``.
fn spec_of(py: Python<'_>, path: &Path) -> PyResult<Spec> {
    let source =
        ballbot_scenario::shipped::find(path).map_err(|e| PyFileNotFoundError::new_err(e.to_string()))?;
    source.spec().map_err(|e| {
        // Only the scenario file itself can be unreadable: a robot file it
        // names is reported with its place in the scenario.
        let own = e.location.is_none() && e.file == path.display().to_string();
        let unreadable = source.file().filter(|_| own).and_then(|file| unreadable(file, &e.to_string()));
        unreadable.unwrap_or_else(|| scenario_error(py, e))
    })
}

/// Runs `plan` as `ballbot run` does, writing its log to `log` (not over
/// the scenario file `origin`), with Ctrl-C stopping it; the summary dict,
/// with the run's every control sample under ``trace`` if `trace`.
fn run_plan<'py>(
    py: Python<'py>,
    plan: &ballbot_scenario::Scenario,
    origin: Option<&Path>,
    log: Option<&Bound<'py, PyAny>>,
    trace: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let log = log.map(|l| fs_path(l, "log")).transpose()?;
    if let Some(log) = &log {
        // As `ballbot run` does: the path checked, its missing folders made.
        let inputs: Vec<&Path> = origin.into_iter().collect();
        ballbot_scenario::output::prepare(log, &inputs).map_err(run_error)?;
    }
    let scenario = plan;
    let cancel = AtomicBool::new(false);
    let mut kept = ballbot_scenario::Trace::default();
    // The run goes on a thread of its own while this one, which Python
    // delivers signals to, checks for them.
    let sigterm = SigtermStops::install(py)?;
    let result = py.detach(|| {
        thread::scope(|scope| {
            let (done, finished) = mpsc::channel();
            let (scenario, log, cancel, kept) = (&scenario, log.as_deref(), &cancel, &mut kept);
            let worker = thread::Builder::new()
                .spawn_scoped(scope, move || {
                    let recorders: Vec<&mut dyn ballbot_scenario::Observer> =
                        if trace { vec![kept] } else { vec![] };
                    let options = ballbot_scenario::RunOptions {
                        log,
                        cancel: Some(cancel),
                        recorders,
                        ..Default::default()
                    };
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
    });
    sigterm.finish(py, result.as_ref().ok().and_then(|(_, raised)| raised.as_ref()))?;
    let (run, raised) = result?;
    let summary = run
        .ok_or_else(|| PyRuntimeError::new_err("the run's thread ended without a result"))?
        .map_err(run_error)?;
    if let Some(e) = raised {
        return Err(e);
    }
    let d = summary_dict(py, &summary)?;
    if trace {
        let table = |r: &[Vec<f64>], width: usize| rows(py, r, width, "the run's trace");
        let (states, inputs) = (plan.x0.len(), kept.applied.first().map_or(0, Vec::len));
        let t = PyDict::new(py);
        t.set_item("t", array1(py, &kept.times))?;
        t.set_item("x", table(&kept.states, states)?)?;
        t.set_item("command", table(&kept.commands, inputs)?)?;
        t.set_item("applied", table(&kept.applied, inputs)?)?;
        d.set_item("trace", t)?;
    }
    Ok(d)
}

/// `rows` as an array `(rows, width)` (`(0, width)` for none); rows of
/// another width are a `ValueError` about `what`.
fn rows<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    width: usize,
    what: &str,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, width], false));
    }
    PyArray2::from_vec2(py, rows).map_err(|e| PyValueError::new_err(format!("{what}: {e}")))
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

/// `value` (a Python value of a scenario: ``bool``, ``int``, ``float``,
/// ``str``, a list, tuple or array of them, a dict with ``str`` keys) as a
/// TOML value; `at` names it in errors.
fn toml_value(value: &Bound<'_, PyAny>, at: &str) -> PyResult<toml::Value> {
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if let Ok(f) = value.cast::<PyFloat>() {
        return Ok(toml::Value::Float(f.value()));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let key: String = k.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "{at}: a key {} is no str",
                    k.repr().map_or_else(|_| "?".into(), |r| r.to_string())
                ))
            })?;
            let inner = if at.is_empty() { key.clone() } else { format!("{at}.{key}") };
            table.insert(key, toml_value(&v, &inner)?);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.cast::<PyList>().is_ok() || value.cast::<PyTuple>().is_ok() || value.hasattr("tolist")? {
        let items = if value.hasattr("tolist")? { value.call_method0("tolist")? } else { value.clone() };
        if items.cast::<PyList>().is_err() && items.cast::<PyTuple>().is_err() {
            // A numpy scalar's tolist() is a plain number.
            return toml_value(&items, at);
        }
        let list = items
            .try_iter()?
            .enumerate()
            .map(|(i, item)| toml_value(&item?, &format!("{at}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        return Ok(toml::Value::Array(list));
    }
    if let Ok(i) = value.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    let kind = value.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
    Err(PyTypeError::new_err(format!(
        "{at}: a {kind} is no scenario value: expected a bool, int, float or str, a list of them, or a dict"
    )))
}

/// A scenario read but not yet resolved, with the overrides set on it:
/// ``Scenario.load("lqr")`` (a shipped name, a file's path, TOML text or a
/// dict), ``.with_overrides({"model.params.body_mass": 12.0, "initial.q[2]":
/// 0.1})`` for another one, ``.plan()`` to resolve it (the model built and
/// the controller designed once) and ``.run(log=...)`` to run it as ``ballbot
/// run`` does. An override's bad value or unknown path raises
/// ``ScenarioError`` naming the path and the rule.
#[pyclass(name = "Scenario", module = "ballbot", frozen)]
pub struct PyScenario {
    spec: Spec,
}

#[pymethods]
impl PyScenario {
    /// The scenario `source` stands for: a dict of its tables; TOML text (a
    /// ``str`` with a line break or an ``=``, that names no file); else the
    /// path of a scenario file (``str``, ``bytes`` or ``os.PathLike``) or the
    /// name of a shipped one. Raises as ``run_scenario`` does.
    #[staticmethod]
    fn load(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Self> {
        if source.cast::<PyDict>().is_ok() {
            let toml::Value::Table(table) = toml_value(source, "")? else {
                return Err(PyTypeError::new_err("a scenario dict must be a table"));
            };
            let spec = Spec::from_table("scenario", &table).map_err(|e| scenario_error(py, e))?;
            return Ok(Self { spec });
        }
        let path: PathBuf = fs_path(source, "source").map_err(|_| {
            let kind = source.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
            PyTypeError::new_err(format!(
                "source: expected a path (str, bytes or os.PathLike), a scenario's TOML text or a dict, got {kind}"
            ))
        })?;
        let text = path.to_string_lossy();
        if (text.contains('\n') || text.contains('=')) && std::fs::symlink_metadata(&path).is_err() {
            let spec = Spec::parse("scenario text", "scenario", &text).map_err(|e| scenario_error(py, e))?;
            return Ok(Self { spec });
        }
        Ok(Self { spec: spec_of(py, &path)? })
    }

    /// The same scenario with every ``path: value`` of `overrides` set, in
    /// order (``model.params.body_mass``, ``initial.q[2]``,
    /// ``controller.q[3]``, ``disturbance[0].t``).
    fn with_overrides(&self, py: Python<'_>, overrides: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut spec = self.spec.clone();
        for (path, value) in overrides.iter() {
            let path: String =
                path.extract().map_err(|_| PyTypeError::new_err("an override's path must be a str"))?;
            let value = toml_value(&value, &path)?;
            spec.set(&path, value).map_err(|e| scenario_error(py, e))?;
        }
        Ok(Self { spec })
    }

    /// The scenario resolved: validated, its model built and its controller
    /// designed. Raises ``ScenarioError`` naming the file's line or the
    /// override's path.
    fn plan(&self, py: Python<'_>) -> PyResult<PyPlan> {
        let plan = self.spec.resolve().map_err(|e| scenario_error(py, e))?;
        Ok(PyPlan { plan, origin: self.spec.origin.clone() })
    }

    /// Resolves and runs the scenario as ``run_scenario`` does; its summary,
    /// with ``trace=True`` also every control sample in memory: the summary's
    /// ``trace`` holds ``t`` ``(n + 1,)`` (s: each sample's, then the end's),
    /// ``x`` ``(n + 1, STATE_SIZE)``, ``command`` and ``applied`` ``(n,
    /// INPUT_SIZE)`` (N m) for its ``n`` samples.
    #[pyo3(signature = (*, log = None, trace = false))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        log: Option<&Bound<'py, PyAny>>,
        trace: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        let plan = self.spec.resolve().map_err(|e| scenario_error(py, e))?;
        run_plan(py, &plan, self.spec.origin.as_deref(), log, trace)
    }

    /// Short name (the file stem).
    #[getter]
    fn name(&self) -> &str {
        &self.spec.name
    }

    /// The scenario's TOML text, without the overrides.
    #[getter]
    fn text(&self) -> &str {
        &self.spec.text
    }

    /// The overrides, in order: ``(path, value as TOML text)``.
    #[getter]
    fn overrides(&self) -> Vec<(String, String)> {
        self.spec.overrides().iter().map(|o| (o.path.clone(), o.value.clone())).collect()
    }

    fn __repr__(&self) -> String {
        format!("Scenario({:?}, {} overrides)", self.spec.name, self.spec.overrides().len())
    }
}

/// A resolved scenario, ready to run: what ``Scenario.plan()`` gives.
#[pyclass(name = "Plan", module = "ballbot", frozen)]
pub struct PyPlan {
    plan: ballbot_scenario::Scenario,
    origin: Option<PathBuf>,
}

#[pymethods]
impl PyPlan {
    /// Runs the plan as ``ballbot run`` does; its summary, with ``trace``
    /// as ``Scenario.run`` gives it.
    #[pyo3(signature = (*, log = None, trace = false))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        log: Option<&Bound<'py, PyAny>>,
        trace: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        run_plan(py, &self.plan, self.origin.as_deref(), log, trace)
    }

    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        &self.plan.name
    }

    /// The model kind: ``"ballbot"``, ``"thesis"`` or ``"cart"``.
    #[getter]
    fn model(&self) -> String {
        format!("{:?}", self.plan.model.kind()).to_lowercase()
    }

    /// The model's parameters after the overrides: ``{name: value}`` (SI, rad).
    #[getter]
    fn parameters<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in self.plan.model.parameters() {
            d.set_item(name, value)?;
        }
        Ok(d)
    }

    /// The initial state ``(q, q_dot)``.
    #[getter]
    fn x0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.plan.x0)
    }

    /// Simulated time (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.plan.duration
    }

    /// The controller's sample period (s).
    #[getter]
    fn control_period(&self) -> f64 {
        self.plan.control_period
    }

    /// The per-wheel torque limit (N m; ``inf`` for none).
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.plan.torque_limit
    }

    /// The LQR gain ``K`` of ``u = -K (x - x_ref)``, one row per wheel, as
    /// designed; ``None`` for another controller.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
        match &self.plan.controller {
            ballbot_scenario::spec::ControllerSpec::Lqr { gain, .. } => {
                let rows: Vec<Vec<f64>> = gain.iter().map(|r| r.to_vec()).collect();
                PyArray2::from_vec2(py, &rows).ok()
            }
            _ => None,
        }
    }

    fn __repr__(&self) -> String {
        format!("Plan({:?}, {} model, {} s)", self.plan.name, self.model(), self.plan.duration)
    }
}

/// Runs every plan of ``plans`` (a sequence of ``Plan``, or ``Scenario``
/// resolved here) without a log, together on the closed-loop batch engine:
/// a vector of runs at a time in the SIMD lanes of ``ballbot.simd()``, each
/// with its own robot, initial state, controller and disturbances, on
/// every core. Returns their summaries in order, each equal bit for bit to
/// what ``plan.run()`` gives it alone. A plan that cannot be resolved
/// raises ``ScenarioError``, anything else in ``plans`` ``TypeError``
/// naming its index; both before anything runs. Runs without the GIL;
/// Ctrl-C stops the batch within milliseconds and raises
/// ``KeyboardInterrupt`` (no summary is kept).
#[pyfunction]
pub fn run_batch<'py>(py: Python<'py>, plans: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyList>> {
    let isa = crate::simd::chosen_py()?;
    if plans.cast::<PyString>().is_ok() {
        return Err(PyTypeError::new_err(
            "plans: expected a sequence of Plan or Scenario objects, got a str (Scenario.load(name).plan() gives one)",
        ));
    }
    let items = plans.try_iter().map_err(|_| {
        let kind = plans.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyTypeError::new_err(format!("plans: expected a sequence of Plan or Scenario objects, got {kind}"))
    })?;
    let mut kept: Vec<Py<PyPlan>> = Vec::new();
    for (i, item) in items.enumerate() {
        let item = item?;
        let plan = if let Ok(plan) = item.cast::<PyPlan>() {
            plan.clone().unbind()
        } else if let Ok(scenario) = item.cast::<PyScenario>() {
            Py::new(py, scenario.get().plan(py)?)?
        } else {
            let kind = item.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
            return Err(PyTypeError::new_err(format!(
                "plans[{i}]: expected a Plan or a Scenario, got {kind}"
            )));
        };
        kept.push(plan);
    }
    let refs: Vec<&ballbot_scenario::Scenario> = kept.iter().map(|p| &p.get().plan).collect();
    let (results, signals) = py.detach(|| {
        let mut signals = Signals::new();
        (ballbot_scenario::run_batch(&refs, isa, &mut signals), signals)
    });
    let Ok(results) = results else {
        return Err(signals.into_raised().unwrap_or_else(crate::signals::interrupted));
    };
    let list = PyList::empty(py);
    for result in results {
        list.append(summary_dict(py, &result.map_err(run_error)?)?)?;
    }
    Ok(list)
}

/// Reads the log ``path`` (an MCAP file that ``ballbot run`` or
/// ``run_scenario`` wrote) into numpy arrays, every number exactly as the
/// run had it: ``times`` (n,) and ``states`` (n, state size) of the logged
/// states, named by ``state_names``; ``control_times`` (m,), ``commands``
/// and ``applied`` (m, wheels) of the logged control samples (N m); and
/// ``name``, ``model``, ``robot``, ``scenario`` (the file's text),
/// ``overrides``, ``parameters`` (dict, SI and rad), ``wheel_azimuths_deg``;
/// the stages between plant and controller: ``delay`` (control periods),
/// ``motors`` (the motor's numbers and ``drive``, or ``None`` for ideal
/// actuators) with ``motor_voltages``, ``motor_currents`` and
/// ``motor_torques`` (m, wheels; empty without motors), ``seed``, and the
/// sensors' readings ``imu_times`` (k,), ``gyro`` and ``accel`` (k, 3),
/// ``encoder_times`` (j,) and ``counts`` (j, wheels; int64), each empty
/// without the sensor; ``estimates`` (m, state size), the state the
/// controller read at each control sample when it read an estimator (empty
/// when it read the true state). A missing file raises ``FileNotFoundError``, a file that is no such log
/// ``ValueError`` saying why.
#[pyfunction]
pub fn read_log<'py>(py: Python<'py>, path: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyDict>> {
    let path = fs_path(path, "path")?;
    let bytes = std::fs::read(&path).map_err(|e| {
        let message = format!("cannot read {}: {e}", path.display());
        unreadable(&path, &message).unwrap_or_else(|| PyOSError::new_err(message))
    })?;
    let log = py
        .detach(|| ballbot_scenario::reader::read_log(&bytes))
        .map_err(|why| PyValueError::new_err(format!("{}: {why}", path.display())))?;
    let table = |r: &[Vec<f64>], width: usize| rows(py, r, width, &path.display().to_string());
    let wheels = log.applied.first().map_or(0, Vec::len);
    let d = PyDict::new(py);
    d.set_item("times", array1(py, &log.times))?;
    d.set_item("states", table(&log.states, log.state_names.len())?)?;
    d.set_item("state_names", &log.state_names)?;
    d.set_item("control_times", array1(py, &log.control_times))?;
    d.set_item("commands", table(&log.commands, wheels)?)?;
    d.set_item("applied", table(&log.applied, wheels)?)?;
    d.set_item("name", &log.name)?;
    d.set_item("model", &log.model)?;
    d.set_item("robot", &log.robot)?;
    d.set_item("scenario", &log.scenario)?;
    d.set_item("overrides", &log.overrides)?;
    d.set_item("parameters", log.parameters.into_iter().collect::<Vec<_>>().into_py_dict(py)?)?;
    d.set_item("wheel_azimuths_deg", &log.wheel_azimuths_deg)?;
    d.set_item("delay", log.delay)?;
    let motors = match &log.motors {
        Some(m) => {
            let motor = PyDict::new(py);
            for (name, value) in DcMotor::<f64>::NAMES.iter().zip(m.motor.to_array()) {
                motor.set_item(*name, value)?;
            }
            let drive = match m.mode {
                DriveMode::Current => "current",
                DriveMode::Voltage => "voltage",
            };
            motor.set_item("drive", drive)?;
            Some(motor)
        }
        None => None,
    };
    d.set_item("motors", motors)?;
    d.set_item("motor_voltages", table(&log.motor_voltages, wheels)?)?;
    d.set_item("motor_currents", table(&log.motor_currents, wheels)?)?;
    d.set_item("motor_torques", table(&log.motor_torques, wheels)?)?;
    d.set_item("seed", log.seed)?;
    d.set_item("imu_times", array1(py, &log.imu_times))?;
    d.set_item("gyro", array2(py, &log.gyro)?)?;
    d.set_item("accel", array2(py, &log.accel)?)?;
    d.set_item("encoder_times", array1(py, &log.encoder_times))?;
    let flat: Vec<i64> = log.counts.iter().flatten().copied().collect();
    let width = log.counts.first().map_or(wheels, Vec::len);
    d.set_item("counts", PyArray1::from_vec(py, flat).reshape([log.counts.len(), width])?)?;
    d.set_item("estimates", table(&log.estimates, log.state_names.len())?)?;
    Ok(d)
}
