//! Closed-loop simulation from Python: the core's `simulate` with the
//! controller given as a native object or a Python callable.

use ballbot_core::control::Controller;
use ballbot_core::sim::actuators::{Actuators, DcMotors, Driven};
use ballbot_core::sim::delay::{Delay, MAX_DELAY};
use ballbot_core::sim::{
    ClosedLoop, Outcome as CoreOutcome, PlantIntegrator, Rk4Step, Sample, Simulation, STOP_STRIDE,
};
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::control::{controller_arg, Control};
use crate::convert::{array1, positive, real_array, try_vec, vector};
use crate::errors::Outcome;
use crate::integrator::{dopri5_options, Method};
use crate::signals::interrupted;
use crate::signals::Signals;
use crate::wrapped::Model;
use ballbot_core::display::Num;

/// Most bytes a run's record may take (its times, states and torques):
/// 4 GiB, 36 million samples of the ballbot. Beyond that, or beyond the
/// memory the process may use, `simulate` raises before simulating.
const MAX_RECORD_BYTES: f64 = 4.0 * (1u64 << 30) as f64;
/// How far (in periods) a duration may be from a whole number of control
/// periods and still count as one: rounding in `t_final * control_rate`.
const WHOLE_PERIODS: f64 = 1e-9;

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
    /// The motors on the wheels; `None` for ideal actuators.
    pub motor: Option<DcMotors<f64>>,
    /// Control periods between a command and its application.
    pub delay: i64,
}

impl RunOptions<'_, '_> {
    /// The core settings, every argument checked under its Python name.
    fn settings<const N: usize, const M: usize>(&self) -> PyResult<ClosedLoop<f64, M>> {
        if !(self.t_final >= 0.0 && self.t_final.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "t_final must be finite and not negative, got {}",
                Num(self.t_final)
            )));
        }
        let period = 1.0 / positive("control_rate", self.control_rate)?;
        let periods = self.t_final / period;
        let samples = periods.round();
        let bytes = samples * Record::<N, M>::SAMPLE_BYTES as f64;
        if bytes > MAX_RECORD_BYTES {
            return Err(PyValueError::new_err(format!(
                "t_final * control_rate = {} samples of {} bytes; at most {} bytes ({} samples) are recorded",
                Num(samples),
                Record::<N, M>::SAMPLE_BYTES,
                Num(MAX_RECORD_BYTES),
                Num((MAX_RECORD_BYTES / Record::<N, M>::SAMPLE_BYTES as f64).floor())
            )));
        }
        if (periods - samples).abs() > WHOLE_PERIODS || (samples == 0.0 && self.t_final > 0.0) {
            let (below, above) = (periods.floor() * period, periods.ceil() * period);
            return Err(PyValueError::new_err(format!(
                "t_final = {} s is not a whole number of control periods 1/control_rate = {} s \
                 (nearest: {} s or {} s)",
                Num(self.t_final),
                Num(period),
                Num(below),
                Num(above)
            )));
        }
        let max_tilt = match self.max_tilt {
            Some(tilt) if tilt > 0.0 => tilt,
            Some(tilt) => {
                return Err(PyValueError::new_err(format!(
                    "max_tilt must be positive (inf to never stop), got {}",
                    Num(tilt)
                )))
            }
            None => ClosedLoop::<f64, M>::new(self.t_final).max_tilt,
        };
        let integrator = match (Method::parse(self.method)?, self.dt) {
            (Method::Rk4, None) => PlantIntegrator::Rk4 { substeps: 1 },
            (Method::Rk4, Some(dt)) => {
                let step = Rk4Step::from_rate(self.control_rate, Some(positive("dt", dt)?))
                    .map_err(|e| PyValueError::new_err(format!("{e} (the period is 1/control_rate)")))?;
                PlantIntegrator::Rk4 { substeps: step.substeps }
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
        // A whole number of periods, so the run ends at `t_final` exactly.
        let duration = samples * period;
        Ok(ClosedLoop { control_period: period, integrator, input_limit, max_tilt, duration })
    }
}

/// The stages between the controller and the plant of a run.
struct Stages<const M: usize> {
    motors: Option<DcMotors<f64>>,
    delay: Delay<([f64; M], [bool; M])>,
}

impl RunOptions<'_, '_> {
    /// The run's stages, `delay` checked.
    fn stages<const M: usize>(&self) -> PyResult<Stages<M>> {
        let bad = || {
            PyValueError::new_err(format!(
                "delay must be a whole number of control periods from 0 to {MAX_DELAY}, got {}",
                self.delay
            ))
        };
        let periods = usize::try_from(self.delay).map_err(|_| bad())?;
        let delay = Delay::new(periods, ([0.0; M], [false; M])).map_err(|_| bad())?;
        Ok(Stages { motors: self.motor, delay })
    }
}

/// One limit for every input, or one each; each positive (infinite for none).
fn torque_limits<const M: usize>(limit: &Bound<'_, PyAny>) -> PyResult<[f64; M]> {
    let given = real_array(limit, "torque_limit")?;
    let limits = match given.as_array().ndim() {
        0 => [given.as_array().iter().copied().next().unwrap_or(f64::NAN); M],
        _ => vector::<M>(limit, "torque_limit")?,
    };
    match limits.iter().find(|l| l.is_nan() || **l <= 0.0) {
        Some(bad) => Err(PyValueError::new_err(format!(
            "torque_limit must be positive (inf for none), got {}",
            Num(*bad)
        ))),
        None => Ok(limits),
    }
}

/// What a run recorded, flat: the sample times, the state at each
/// (`N` numbers a sample), the input applied from each (`M` a sample).
struct Record<const N: usize, const M: usize> {
    times: Vec<f64>,
    states: Vec<f64>,
    torques: Vec<f64>,
}

impl<const N: usize, const M: usize> Record<N, M> {
    /// Bytes of one sample: its time, state and torque.
    const SAMPLE_BYTES: usize = (1 + N + M) * core::mem::size_of::<f64>();

    /// Room for `samples` samples and the final state, or `MemoryError`.
    fn with_capacity(samples: usize) -> PyResult<Self> {
        let what = format!("the record of {samples} samples");
        Ok(Self {
            times: try_vec(samples + 1, &what)?,
            states: try_vec((samples + 1) * N, &what)?,
            torques: try_vec(samples * M, &what)?,
        })
    }

    /// Records a sample; the capacity reserved covers every one a run takes.
    fn push(&mut self, s: &Sample<f64, N, M>) {
        self.times.push(s.t);
        self.states.extend_from_slice(&s.x);
        self.torques.extend_from_slice(&s.applied);
    }
}

/// Runs `sim` to its end, recording every sample; `None` if a signal
/// handler raised.
///
/// The core asks whether to stop at least once a sample: before every
/// Dopri5 step, and before every [`STOP_STRIDE`] RK4 substeps starting with
/// the first. Each ask polls `signals` with `work`, the RK4 steps done since
/// the previous ask, rounded up (see [`poll_work`]).
fn run<S, C, const N: usize, const M: usize>(
    sim: &mut Simulation<f64, N, M>,
    model: &S,
    controller: &mut C,
    stages: &mut Stages<M>,
    record: &mut Record<N, M>,
    signals: &mut Signals,
    work: usize,
) -> Option<CoreOutcome<f64>>
where
    S: Model<N, M>,
    C: Controller<f64, N, M> + ?Sized,
{
    loop {
        let mut sample = match sim.sample(model, controller) {
            Ok(sample) => sample,
            Err(outcome) => return Some(outcome),
        };
        (sample.applied, sample.saturated) = stages.delay.pass((sample.applied, sample.saturated));
        let stop = || signals.poll(work);
        let integrated = match &mut stages.motors {
            None => sim.integrate_held(model, &sample.applied, stop),
            Some(actuators) => {
                let drive = actuators.drive(&sample.applied, || model.wheel_speeds(&sample.x));
                sim.integrate_held(&Driven { plant: model, actuators: &*actuators }, &drive, stop)
            }
        };
        match integrated {
            Ok(true) => record.push(&sample),
            Ok(false) => return None,
            Err(outcome) => return Some(outcome),
        }
    }
}

/// The work, in RK4 steps, between two of the core's asks to stop: up to
/// [`STOP_STRIDE`] substeps for RK4 (the previous sample's, for the first
/// ask of a sample), one step of six evaluations (two RK4 steps, rounded
/// up) for Dopri5.
fn poll_work(integrator: &PlantIntegrator<f64>) -> usize {
    match *integrator {
        PlantIntegrator::Rk4 { substeps } => substeps.min(STOP_STRIDE),
        PlantIntegrator::Dopri5(_) => 2,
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
///
/// Ctrl-C stops the run within milliseconds and raises `KeyboardInterrupt`.
pub fn simulate<'py, S: Model<N, M>, const N: usize, const M: usize>(
    py: Python<'py>,
    model: &S,
    x0: &Bound<'py, PyAny>,
    controller: Option<&Bound<'py, PyAny>>,
    options: RunOptions<'_, 'py>,
) -> PyResult<Bound<'py, PyTuple>> {
    let x0 = vector::<N>(x0, "x0")?;
    let settings = options.settings::<N, M>()?;
    let period = settings.control_period;
    let work = poll_work(&settings.integrator);
    // One more than the periods, for the core's rounding of their count.
    let samples = (settings.duration / period).round() as usize + 1;
    let mut record = Record::<N, M>::with_capacity(samples)?;
    let mut stages = options.stages::<M>()?;
    let mut sim = Simulation::new(settings, x0).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut signals = Signals::new();
    let outcome = match controller_arg::<N, M>(controller)? {
        Control::Native(mut c) => {
            py.detach(|| run(&mut sim, model, c.as_mut(), &mut stages, &mut record, &mut signals, work))
        }
        Control::Callable(function) => {
            let mut callback = Callback::<N, M> { function, error: None };
            let run = run(&mut sim, model, &mut callback, &mut stages, &mut record, &mut signals, work);
            if let Some(e) = callback.error {
                return Err(e);
            }
            run
        }
    };
    let Some(outcome) = outcome else {
        return Err(signals.into_raised().unwrap_or_else(interrupted));
    };
    // The run stops at a sample, so it ends at a whole number of periods.
    let end = record.times.len() as f64 * period;
    let outcome = Outcome::from_core(&outcome, end);
    if outcome.is_failure() {
        return Err(outcome.into_err(py));
    }
    let Record { mut times, mut states, torques } = record;
    let rows = times.len();
    times.push(end);
    states.extend_from_slice(sim.state());
    let items = [
        PyArray1::from_vec(py, times).into_any(),
        PyArray1::from_vec(py, states).reshape([rows + 1, N])?.into_any(),
        PyArray1::from_vec(py, torques).reshape([rows, M])?.into_any(),
        Bound::new(py, outcome)?.into_any(),
    ];
    PyTuple::new(py, items)
}
