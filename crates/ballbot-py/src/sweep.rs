//! `ballbot.sweep`: a sweep file's cases on the closed-loop batch engine,
//! on every core, without the GIL; the results as numpy columns, and
//! written (resumably) to a Parquet or CSV file when asked.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Instant;

use ballbot_scenario::sweep::record::Value;
use ballbot_scenario::sweep::{journal, run_sweep, Job, Row, Sweep, SweepError, SweepOptions, DEFAULT_CHUNK};
use ballbot_scenario::Spec;
use numpy::PyArray1;
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyTuple};

use crate::convert::fs_path;
use crate::errors::scenario_error;
use crate::signals::{interrupted, Signals, SigtermStops};

const _: () = assert!(DEFAULT_CHUNK == 512, "the default chunk in `sweep_local`'s signature");

/// The columns of `rows`: ``case`` and ``seed`` (int64 and uint64 arrays),
/// each swept path and each recorded number (float64 arrays, NaN where a
/// case has none), ``outcome`` and ``error`` (lists of str, None for no
/// error).
fn columns<'py>(py: Python<'py>, sweep: &Sweep, rows: &[Row]) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let index: Vec<i64> = rows.iter().map(|r| r.case.index as i64).collect();
    d.set_item("case", PyArray1::from_vec(py, index))?;
    d.set_item("seed", PyArray1::from_vec(py, rows.iter().map(|r| r.case.seed).collect::<Vec<u64>>()))?;
    for (k, path) in sweep.paths().into_iter().enumerate() {
        d.set_item(
            path,
            PyArray1::from_vec(py, rows.iter().map(|r| r.case.values[k]).collect::<Vec<f64>>()),
        )?;
    }
    for (k, q) in sweep.record.iter().enumerate() {
        if q.is_text() {
            let text: Vec<&str> = rows
                .iter()
                .map(|r| match &r.recorded[k] {
                    Value::Text(s) => s.as_str(),
                    Value::Number(_) => "",
                })
                .collect();
            d.set_item(q.name(), text)?;
        } else {
            let numbers: Vec<f64> = rows
                .iter()
                .map(|r| match r.recorded[k] {
                    Value::Number(x) => x.unwrap_or(f64::NAN),
                    Value::Text(_) => f64::NAN,
                })
                .collect();
            d.set_item(q.name(), PyArray1::from_vec(py, numbers))?;
        }
    }
    d.set_item("error", rows.iter().map(|r| r.error.clone()).collect::<Vec<Option<String>>>())?;
    Ok(d)
}

/// ``ballbot.sweep``'s local engine: runs every case of the sweep ``sweep``
/// (a sweep file's path, or the name of a shipped sweep,
/// ``docs/sweeps.md``) on the closed-loop batch engine on every core, ``chunk`` cases at a time, without the GIL. With
/// ``output`` (a ``.parquet`` or ``.csv`` path; missing folders are made),
/// writes the results there as ``ballbot sweep`` does, journalled beside
/// it so that an interrupted sweep resumes: the same call again runs only
/// the cases missing and writes the same file.
///
/// Returns a dict: ``columns`` (``case``, ``seed``, one per swept path,
/// one per recorded quantity, ``error``; numbers as numpy arrays with NaN
/// where a case has none, text as lists), ``cases``, ``resumed`` (cases
/// read back from the journal), ``invalid``, ``outcomes`` (a dict of counts
/// by outcome) and ``output``. A bad sweep file raises ``ScenarioError``
/// at its line and column; an output that cannot take the results (a
/// folder, a symbolic link, the sweep file itself, another extension)
/// ``ValueError`` before anything runs; a file that cannot be written
/// ``OSError``. Ctrl-C stops it, keeping the chunks done in the journal,
/// and raises ``KeyboardInterrupt``.
#[pyfunction]
// The default as a literal, which Python's signature can show.
#[pyo3(name = "_sweep_local", signature = (sweep, output = None, *, chunk = 512))]
pub fn sweep_local<'py>(
    py: Python<'py>,
    sweep: &Bound<'py, PyAny>,
    output: Option<&Bound<'py, PyAny>>,
    chunk: u64,
) -> PyResult<Bound<'py, PyDict>> {
    if chunk == 0 {
        return Err(PyValueError::new_err("chunk = 0: expected at least one case at a time"));
    }
    let file = fs_path(sweep, "sweep")?;
    let plan = py.detach(|| Sweep::load(&file)).map_err(|e| scenario_error(py, e))?;
    let output: Option<PathBuf> = output.map(|o| fs_path(o, "output")).transpose()?;
    let isa = crate::simd::chosen_py()?;
    let sigterm = SigtermStops::install(py)?;
    let (result, signals) = py.detach(|| {
        let mut signals = Signals::new();
        let (started, terminal) = (Instant::now(), std::io::stderr().is_terminal());
        let mut progress = |done: u64, cases: u64| {
            if terminal && started.elapsed().as_secs_f64() > 1.0 {
                eprint!("\r{}", progress_line(done, cases, started.elapsed().as_secs_f64()));
            }
        };
        let options = SweepOptions { isa, chunk, progress: &mut progress };
        let result = run_sweep(&plan, output.as_deref(), options, &mut signals);
        (result.map(|s| (s.rows, s.resumed)), signals)
    });
    let raised = signals.into_raised();
    sigterm.finish(py, raised.as_ref())?;
    let (rows, resumed) = result.map_err(|e| sweep_error(e, raised))?;
    result_dict(py, &plan, rows, resumed, output)
}

/// `done` of `cases` after `elapsed` seconds, with the time left at that
/// rate: the line a sweep shows on a terminal.
fn progress_line(done: u64, cases: u64, elapsed: f64) -> String {
    let left = if done == 0 { f64::NAN } else { elapsed * (cases - done) as f64 / done as f64 };
    format!("{done}/{cases} cases, {elapsed:.0} s, eta {left:.0} s   ")
}

/// What `ballbot.sweep` returns for `rows` of `plan`.
fn result_dict<'py>(
    py: Python<'py>,
    plan: &Sweep,
    rows: Vec<Row>,
    resumed: u64,
    output: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("columns", columns(py, plan, &rows)?)?;
    d.set_item("cases", plan.cases())?;
    d.set_item("resumed", resumed)?;
    d.set_item("invalid", rows.iter().filter(|r| r.error.is_some()).count())?;
    let outcomes = PyDict::new(py);
    for row in &rows {
        let n: u64 = outcomes.get_item(&row.outcome)?.map_or(Ok(0), |v| v.extract())?;
        outcomes.set_item(&row.outcome, n + 1)?;
    }
    d.set_item("outcomes", outcomes)?;
    d.set_item("output", output)?;
    Ok(d)
}

/// A sweep file read and checked (``docs/sweeps.md``): what the Ray engine
/// hands its workers. ``Sweep.load(name_or_path)`` reads a file or a
/// shipped sweep; ``cases``, ``paths`` and ``record`` describe it;
/// ``run_cases(start, end)`` runs cases ``start`` to ``end - 1`` on this
/// process's cores without the GIL and returns their rows encoded
/// exactly (``bytes``, for ``SweepJob.add``). Pickles as its texts, so a
/// worker without the files rebuilds it (a robot file named by path must
/// be where the base scenario says).
#[pyclass(module = "ballbot", name = "Sweep", frozen)]
pub struct PySweep {
    pub(crate) sweep: Sweep,
}

#[pymethods]
impl PySweep {
    /// The sweep file at ``name_or_path``, or the shipped sweep of that name.
    #[staticmethod]
    fn load(py: Python<'_>, name_or_path: &Bound<'_, PyAny>) -> PyResult<Self> {
        let file = fs_path(name_or_path, "name_or_path")?;
        let sweep = py.detach(|| Sweep::load(&file)).map_err(|e| scenario_error(py, e))?;
        Ok(Self { sweep })
    }

    /// Rebuilds a pickled sweep from its texts.
    #[staticmethod]
    #[allow(clippy::too_many_arguments)]
    fn _from_parts(
        py: Python<'_>,
        file: &str,
        text: &str,
        base_file: &str,
        base_name: &str,
        base_text: &str,
        base_origin: Option<PathBuf>,
        base_overrides: Vec<(String, String)>,
    ) -> PyResult<Self> {
        let mut found = Spec::parse(base_file, base_name, base_text).map_err(|e| scenario_error(py, e))?;
        found.origin = base_origin;
        for (path, value) in &base_overrides {
            found.set_toml(path, value).map_err(|e| scenario_error(py, e))?;
        }
        let sweep = Sweep::with_base(file, text, found).map_err(|e| scenario_error(py, e))?;
        Ok(Self { sweep })
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
        let s = &slf.get().sweep;
        let f = &s.found;
        let overrides: Vec<(String, String)> =
            f.overrides().iter().map(|o| (o.path.clone(), o.value.clone())).collect();
        let parts = (&s.file, &s.text, &f.file, &f.name, &f.text, f.origin.clone(), overrides);
        Ok((slf.getattr("_from_parts")?, parts.into_pyobject(slf.py())?))
    }

    /// Grid points times draws.
    #[getter]
    fn cases(&self) -> u64 {
        self.sweep.cases()
    }

    /// The swept paths, grid axes first.
    #[getter]
    fn paths(&self) -> Vec<&str> {
        self.sweep.paths()
    }

    /// The recorded quantities' names.
    #[getter]
    fn record(&self) -> Vec<&'static str> {
        self.sweep.record.iter().map(|q| q.name()).collect()
    }

    /// The sweep file's name.
    #[getter]
    fn file(&self) -> &str {
        &self.sweep.file
    }

    /// The rows of cases ``start`` to ``end - 1``, encoded exactly.
    fn run_cases<'py>(&self, py: Python<'py>, start: u64, end: u64) -> PyResult<Bound<'py, PyBytes>> {
        if start > end || end > self.sweep.cases() {
            return Err(PyValueError::new_err(format!(
                "cases {start} to {end}: expected 0 <= start <= end <= {}",
                self.sweep.cases()
            )));
        }
        let isa = crate::simd::chosen_py()?;
        let (rows, signals) = py.detach(|| {
            let mut signals = Signals::new();
            (self.sweep.run_cases(start..end, isa, &mut signals), signals)
        });
        let rows = rows.map_err(|_| signals.into_raised().unwrap_or_else(interrupted))?;
        Ok(PyBytes::new(py, journal::encode(&rows).as_bytes()))
    }

    fn __repr__(&self) -> String {
        format!("Sweep({:?}, cases={})", self.sweep.file, self.sweep.cases())
    }
}

/// A sweep under way on another engine (Ray): ``SweepJob(sweep, output)``
/// opens it (an output checked and its journal read back as ``ballbot
/// sweep`` does; ``output=None`` keeps the rows in memory), ``missing(chunk)``
/// lists the ``(start, end)`` runs of cases not yet done, ``add(rows)``
/// keeps a worker's rows (journalled; a case done twice keeps its first),
/// ``done`` counts them, and ``finish()`` writes the results and returns
/// what ``ballbot.sweep`` returns.
#[pyclass(module = "ballbot", name = "SweepJob")]
pub struct PySweepJob {
    job: Option<Job>,
    output: Option<PathBuf>,
}

impl PySweepJob {
    fn job(&mut self) -> PyResult<&mut Job> {
        self.job.as_mut().ok_or_else(|| PyValueError::new_err("the sweep job has finished"))
    }
}

/// The Python error of `e`.
fn sweep_error(e: SweepError, raised: Option<PyErr>) -> PyErr {
    match e {
        SweepError::Interrupted { .. } => raised.unwrap_or_else(interrupted),
        SweepError::Refused { .. } => PyValueError::new_err(e.to_string()),
        SweepError::Write { .. } => PyOSError::new_err(e.to_string()),
    }
}

#[pymethods]
impl PySweepJob {
    #[new]
    #[pyo3(signature = (sweep, output = None))]
    fn new(sweep: &Bound<'_, PySweep>, output: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let plan = sweep.get().sweep.clone();
        let output: Option<PathBuf> = output.map(|o| fs_path(o, "output")).transpose()?;
        let job = Job::open(plan, output.as_deref()).map_err(|e| sweep_error(e, None))?;
        Ok(Self { job: Some(job), output })
    }

    /// The runs of cases not yet done, each at most ``chunk`` long.
    fn missing(&mut self, chunk: u64) -> PyResult<Vec<(u64, u64)>> {
        if chunk == 0 {
            return Err(PyValueError::new_err("chunk = 0: expected at least one case at a time"));
        }
        Ok(self.job()?.missing(chunk).into_iter().map(|r| (r.start, r.end)).collect())
    }

    /// Keeps the rows ``Sweep.run_cases`` returned.
    fn add(&mut self, rows: &[u8]) -> PyResult<()> {
        let job = self.job()?;
        let text = std::str::from_utf8(rows).map_err(|e| PyValueError::new_err(format!("rows: {e}")))?;
        let rows = journal::decode(text, job.sweep()).map_err(PyValueError::new_err)?;
        job.add(rows).map_err(|e| sweep_error(e, None))
    }

    /// Cases done so far.
    #[getter]
    fn done(&mut self) -> PyResult<u64> {
        Ok(self.job()?.done())
    }

    /// Writes the results file; the dict ``ballbot.sweep`` returns.
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let job = self.job.take().ok_or_else(|| PyValueError::new_err("the sweep job has finished"))?;
        let plan = job.sweep().clone();
        let summary = py.detach(|| job.finish()).map_err(|e| sweep_error(e, None))?;
        result_dict(py, &plan, summary.rows, summary.resumed, self.output.clone())
    }
}
