//! Closed-loop simulation from Python: the core's `simulate` with the
//! controller given as a native object or a Python callable.

use ballbot_core::control::Controller;
use ballbot_core::sim::{self as core_sim, ClosedLoop, PlantIntegrator, Sample};
use numpy::PyUntypedArrayMethods;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::control::{controller_arg, Control};
use crate::convert::{array1, array2, positive, real_array, vector};
use crate::errors::Outcome;
use crate::model::{dopri5_options, Method, Model};

/// Most samples a run records (each holds a state, a time and a torque).
const MAX_SAMPLES: f64 = 1e8;
/// Most RK4 steps per control period.
const MAX_SUBSTEPS: f64 = 1e6;

/// The keyword arguments of `simulate`, before checking.
pub struct RunOptions<'a, 'py> {
    /// Simulated time (s).
    pub t_final: f64,
    /// RK4 step (s); `None` for one step per control period.
    pub dt: Option<f64>,
    /// Controller sample rate (Hz).
    pub control_rate: f64,
    /// Torque limit (N m): a number or one per input; `None` for none.
    pub torque_limit: Option<&'a Bound<'py, PyAny>>,
    /// `"rk4"` or `"rk45"`.
    pub method: &'a str,
    /// Fall threshold (rad); `None` for the core's 60 degrees.
    pub max_tilt: Option<f64>,
    /// Relative tolerance of `"rk45"`.
    pub rtol: f64,
    /// Absolute tolerance of `"rk45"`.
    pub atol: f64,
}

impl RunOptions<'_, '_> {
    /// The core settings, every argument checked under its Python name.
    fn settings<const M: usize>(&self) -> PyResult<ClosedLoop<f64, M>> {
        if !(self.t_final >= 0.0 && self.t_final.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "t_final must be finite and not negative, got {}",
                self.t_final
            )));
        }
        let period = 1.0 / positive("control_rate", self.control_rate)?;
        let samples = (self.t_final * self.control_rate).ceil();
        if samples > MAX_SAMPLES {
            return Err(PyValueError::new_err(format!(
                "t_final * control_rate = {samples} samples; at most {MAX_SAMPLES} are recorded"
            )));
        }
        let max_tilt = match self.max_tilt {
            Some(tilt) if tilt > 0.0 => tilt,
            Some(tilt) => {
                return Err(PyValueError::new_err(format!(
                    "max_tilt must be positive (inf to never stop), got {tilt}"
                )))
            }
            None => ClosedLoop::<f64, M>::new(self.t_final).max_tilt,
        };
        let integrator = match (Method::parse(self.method)?, self.dt) {
            (Method::Rk4, None) => PlantIntegrator::Rk4 { substeps: 1 },
            (Method::Rk4, Some(dt)) => {
                let steps = (period / positive("dt", dt)?).round();
                if steps > MAX_SUBSTEPS {
                    return Err(PyValueError::new_err(format!(
                        "dt = {dt:e} s makes more than {MAX_SUBSTEPS} RK4 steps per control period"
                    )));
                }
                if steps < 1.0 || (steps * dt - period).abs() > 1e-9 * period {
                    return Err(PyValueError::new_err(format!(
                        "dt must divide the control period 1/control_rate = {period} s into whole steps, got {dt}"
                    )));
                }
                PlantIntegrator::Rk4 { substeps: steps as usize }
            }
            (Method::Rk45, None) => PlantIntegrator::Dopri5(dopri5_options(self.rtol, self.atol)?),
            (Method::Rk45, Some(_)) => {
                return Err(PyValueError::new_err(
                    "dt is the RK4 step; method='rk45' chooses its own steps (set rtol and atol)",
                ))
            }
        };
        let input_limit = match self.torque_limit {
            None => [f64::INFINITY; M],
            Some(limit) => torque_limits::<M>(limit)?,
        };
        Ok(ClosedLoop { control_period: period, integrator, input_limit, max_tilt, duration: self.t_final })
    }
}

/// One limit for every input, or one each; each positive (infinite for none).
fn torque_limits<const M: usize>(limit: &Bound<'_, PyAny>) -> PyResult<[f64; M]> {
    let is_scalar = real_array(limit, "torque_limit")?.ndim() == 0;
    let limits = if is_scalar { [limit.extract::<f64>()?; M] } else { vector::<M>(limit, "torque_limit")? };
    match limits.iter().find(|l| l.is_nan() || **l <= 0.0) {
        Some(bad) => {
            Err(PyValueError::new_err(format!("torque_limit must be positive (inf for none), got {bad}")))
        }
        None => Ok(limits),
    }
}

/// What a run recorded: the sample times, the state at each, the applied input.
struct Record<const N: usize, const M: usize> {
    times: Vec<f64>,
    states: Vec<[f64; N]>,
    torques: Vec<[f64; M]>,
}

impl<const N: usize, const M: usize> Record<N, M> {
    fn with_capacity(samples: usize) -> Self {
        Self {
            times: Vec::with_capacity(samples + 1),
            states: Vec::with_capacity(samples + 1),
            torques: Vec::with_capacity(samples),
        }
    }

    fn push(&mut self, s: &Sample<f64, N, M>) {
        self.times.push(s.t);
        self.states.push(s.x);
        self.torques.push(s.applied);
    }
}

/// A Python callable `controller(t, x) -> tau` as a core controller. A
/// raised exception is kept and the command made non-finite, which stops
/// the run at that sample.
struct Callback<'py, const N: usize, const M: usize> {
    function: Bound<'py, PyAny>,
    error: Option<PyErr>,
}

impl<const N: usize, const M: usize> Callback<'_, N, M> {
    fn call(&self, t: f64, x: &[f64; N]) -> PyResult<[f64; M]> {
        let state = array1(self.function.py(), x);
        let tau = self.function.call1((t, state))?;
        vector::<M>(&tau, "the controller's return value")
    }
}

impl<const N: usize, const M: usize> Controller<f64, N, M> for Callback<'_, N, M> {
    fn update(&mut self, t: f64, _dt: f64, x: &[f64; N]) -> [f64; M] {
        match self.call(t, x) {
            Ok(tau) => tau,
            Err(e) => {
                self.error.get_or_insert(e);
                [f64::NAN; M]
            }
        }
    }
}

/// `simulate` of every model class.
pub fn simulate<'py, S: Model<N, M>, const N: usize, const M: usize>(
    py: Python<'py>,
    model: &S,
    x0: &Bound<'py, PyAny>,
    controller: Option<&Bound<'py, PyAny>>,
    options: RunOptions<'_, 'py>,
) -> PyResult<Bound<'py, PyTuple>> {
    let x0 = vector::<N>(x0, "x0")?;
    let settings = options.settings::<M>()?;
    let period = settings.control_period;
    let samples = (settings.duration / period).ceil() as usize;
    let mut record = Record::<N, M>::with_capacity(samples);
    let (outcome, x_end) = match controller_arg::<N, M>(controller)? {
        Control::Native(mut c) => py.detach(|| {
            core_sim::simulate(model, c.as_mut(), settings, x0, |s: &Sample<f64, N, M>| record.push(s))
        }),
        Control::Callable(function) => {
            let mut callback = Callback::<N, M> { function, error: None };
            let run = core_sim::simulate(model, &mut callback, settings, x0, |s| record.push(s));
            if let Some(e) = callback.error {
                return Err(e);
            }
            run
        }
    };
    // The run stops at a sample, so it ends at a whole number of periods.
    let end = record.times.len() as f64 * period;
    let outcome = Outcome::from_core(&outcome, end)?;
    if outcome.is_failure() {
        return Err(outcome.into_err(py));
    }
    record.times.push(end);
    record.states.push(x_end);
    let items = [
        array1(py, &record.times).into_any(),
        array2(py, &record.states)?.into_any(),
        array2(py, &record.torques)?.into_any(),
        Bound::new(py, outcome)?.into_any(),
    ];
    PyTuple::new(py, items)
}
