//! `Reference` and `Mpc`: the core's references for motion and its
//! model-predictive controller, which `simulate` runs without the GIL.

use std::any::Any;
use std::sync::{Arc, OnceLock};

use ballbot_core::control::reference::{
    Circle, Figure8, Line, Reference as CoreReference, ReferenceError, Shape, Target, VelocityCommand,
    VelocityCommands, Waypoints,
};
use ballbot_core::control::{Controller, Mpc as CoreMpc, MpcSettings, QpStatus};
use ballbot_core::models::ballbot::{Ballbot, STATES};
use numpy::PyArray2;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{array1, real_array, vector};

// The most waypoints or velocity commands a reference takes: the scenarios'.
use ballbot_scenario::spec::MAX_POINTS;

/// A reference any thread can sample.
#[derive(Clone)]
pub struct Shared(Arc<dyn CoreReference<f64> + Send + Sync>);

impl CoreReference<f64> for Shared {
    fn at(&self, t: f64) -> Target<f64> {
        self.0.at(t)
    }
}

fn refused(e: ReferenceError) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// Most times a velocity callback is called: a million, a joystick script
/// of 17 minutes at 1 kHz.
const MAX_CALLS: f64 = 1e6;

/// The commands a velocity callback gives every `period` up to `duration`:
/// one at 0, then one at each sample where its answer changes.
fn sampled(callback: &Bound<'_, PyAny>, period: f64, duration: f64) -> PyResult<Vec<VelocityCommand<f64>>> {
    if !(period.is_finite() && period > 0.0) {
        return Err(PyValueError::new_err(format!("period = {period}: expected a positive time (s)")));
    }
    if !(duration.is_finite() && duration >= 0.0) {
        return Err(PyValueError::new_err(format!(
            "duration = {duration}: expected a finite time from 0 (s)"
        )));
    }
    let calls = (duration / period).floor() + 1.0;
    if calls > MAX_CALLS {
        return Err(PyValueError::new_err(format!(
            "duration / period = {calls:e} calls of the callback, at most {MAX_CALLS:e}"
        )));
    }
    let mut commands: Vec<VelocityCommand<f64>> = Vec::new();
    for k in 0..calls as usize {
        let t = k as f64 * period;
        let answer = callback.call1((t,))?;
        let [vx, vy, rate] = vector::<3>(&answer, &format!("the callback's answer at t = {t}"))?;
        let command = VelocityCommand { t, velocity: [vx, vy], heading_rate: rate };
        if commands.last().is_some_and(|c| c.velocity == command.velocity && c.heading_rate == rate) {
            continue;
        }
        if commands.len() == MAX_POINTS {
            return Err(PyValueError::new_err(format!(
                "the callback's command changes more than {MAX_POINTS} times by t = {t} s; \
                 sample it less often (a longer period)"
            )));
        }
        commands.push(command);
    }
    Ok(commands)
}

/// What a ballbot follows: the ball's position, velocity and acceleration
/// on the floor and the body's heading over time, from rest at the origin.
///
/// Made by ``line``, ``circle`` and ``figure8`` (shapes at a cruise speed,
/// within an acceleration limit), ``waypoints`` (straight moves from rest
/// to rest) or ``velocity`` (a joystick's commands); every limit holds
/// along the whole trajectory, and a bad number raises ``ValueError``
/// naming it. ``at(t)`` samples it; ``Mpc`` follows it.
#[pyclass(module = "ballbot", frozen)]
pub struct Reference {
    pub(crate) inner: Shared,
    repr: String,
}

impl Reference {
    fn of(r: impl CoreReference<f64> + Send + Sync + 'static, repr: String) -> Self {
        Self { inner: Shared(Arc::new(r)), repr }
    }
}

/// Rows of `columns` numbers from an array of shape `(n, columns)`.
fn rows(obj: &Bound<'_, PyAny>, name: &str, columns: usize) -> PyResult<Vec<Vec<f64>>> {
    let a = real_array(obj, name)?;
    let a = a.as_array();
    if a.ndim() != 2 || a.shape()[1] != columns {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (n, {columns}), got {:?}",
            a.shape()
        )));
    }
    if a.shape()[0] > MAX_POINTS {
        return Err(PyValueError::new_err(format!(
            "{name}: {} rows given, at most {MAX_POINTS}",
            a.shape()[0]
        )));
    }
    Ok(a.outer_iter().map(|r| r.iter().copied().collect()).collect())
}

#[pymethods]
impl Reference {
    /// A straight line along ``direction`` (rad from +x) at ``speed``
    /// (m/s), reached at ``max_accel`` (m/s^2), facing ``heading`` (rad).
    #[staticmethod]
    #[pyo3(signature = (speed, max_accel, *, direction = 0.0, heading = 0.0))]
    fn line(speed: f64, max_accel: f64, direction: f64, heading: f64) -> PyResult<Self> {
        let shape = Shape::new(Line, speed, max_accel, direction, heading).map_err(refused)?;
        Ok(Self::of(shape, format!("Reference.line(speed={speed:?}, max_accel={max_accel:?})")))
    }

    /// A circle of ``radius`` (m) turning left, leaving the origin along
    /// ``direction``.
    #[staticmethod]
    #[pyo3(signature = (radius, speed, max_accel, *, direction = 0.0, heading = 0.0))]
    fn circle(radius: f64, speed: f64, max_accel: f64, direction: f64, heading: f64) -> PyResult<Self> {
        let path = Circle::new(radius).map_err(refused)?;
        let shape = Shape::new(path, speed, max_accel, direction, heading).map_err(refused)?;
        Ok(Self::of(shape, format!("Reference.circle({radius:?}, speed={speed:?}, max_accel={max_accel:?})")))
    }

    /// A figure-eight ``2 size`` wide (the lemniscate of Gerono, turned by
    /// -45 degrees), from its crossing.
    #[staticmethod]
    #[pyo3(signature = (size, speed, max_accel, *, direction = 0.0, heading = 0.0))]
    fn figure8(size: f64, speed: f64, max_accel: f64, direction: f64, heading: f64) -> PyResult<Self> {
        let path = Figure8::new(size).map_err(refused)?;
        let shape = Shape::new(path, speed, max_accel, direction, heading).map_err(refused)?;
        Ok(Self::of(shape, format!("Reference.figure8({size:?}, speed={speed:?}, max_accel={max_accel:?})")))
    }

    /// Straight moves through ``points`` (shape ``(n, 2)``, m, 2 to 256),
    /// each from rest to rest along a minimum-jerk profile within
    /// ``max_speed`` and ``max_accel``.
    #[staticmethod]
    #[pyo3(signature = (points, max_speed, max_accel, *, heading = 0.0))]
    fn waypoints(points: &Bound<'_, PyAny>, max_speed: f64, max_accel: f64, heading: f64) -> PyResult<Self> {
        let points: Vec<[f64; 2]> = rows(points, "points", 2)?.into_iter().map(|r| [r[0], r[1]]).collect();
        let route =
            Waypoints::<f64, MAX_POINTS>::new(&points, max_speed, max_accel, heading).map_err(refused)?;
        Ok(Self::of(
            route,
            format!("Reference.waypoints(<{} points>, max_speed={max_speed:?})", points.len()),
        ))
    }

    /// Velocity commands, rows ``(t, vx, vy, heading_rate)`` in time order
    /// (s, m/s, rad/s), each reached along a minimum-jerk blend within
    /// ``max_accel`` and ``max_heading_accel``. ``commands`` may instead be
    /// a callback ``f(t) -> (vx, vy, heading_rate)``, a joystick script:
    /// it is called every ``period`` (s) from 0 to ``duration`` (s) when
    /// the reference is made, and each change it makes is a command.
    #[staticmethod]
    #[pyo3(signature = (
        commands, max_speed, max_accel, *, max_heading_accel = 4.0, heading = 0.0, period = None, duration = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn velocity(
        commands: &Bound<'_, PyAny>,
        max_speed: f64,
        max_accel: f64,
        max_heading_accel: f64,
        heading: f64,
        period: Option<f64>,
        duration: Option<f64>,
    ) -> PyResult<Self> {
        let (commands, given) = if commands.is_callable() {
            let (Some(period), Some(duration)) = (period, duration) else {
                return Err(PyTypeError::new_err("a velocity callback needs period= and duration= (s)"));
            };
            (sampled(commands, period, duration)?, "callback")
        } else {
            if period.is_some() || duration.is_some() {
                return Err(PyTypeError::new_err(
                    "period= and duration= sample a velocity callback; commands given as rows carry their times",
                ));
            }
            let rows = rows(commands, "commands", 4)?;
            (
                rows.into_iter()
                    .map(|r| VelocityCommand { t: r[0], velocity: [r[1], r[2]], heading_rate: r[3] })
                    .collect(),
                "commands",
            )
        };
        let joystick = VelocityCommands::<f64, MAX_POINTS>::new(
            &commands,
            max_speed,
            max_accel,
            max_heading_accel,
            heading,
        )
        .map_err(refused)?;
        Ok(Self::of(
            joystick,
            format!("Reference.velocity(<{} {given}>, max_speed={max_speed:?})", commands.len()),
        ))
    }

    /// The reference at ``t`` (s): a dict of ``position``, ``velocity``,
    /// ``acceleration`` (arrays of 2), ``heading`` and ``heading_rate``.
    fn at<'py>(&self, py: Python<'py>, t: f64) -> PyResult<Bound<'py, PyDict>> {
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t must be finite, got {t}")));
        }
        let g = self.inner.at(t);
        let d = PyDict::new(py);
        d.set_item("position", array1(py, &g.position))?;
        d.set_item("velocity", array1(py, &g.velocity))?;
        d.set_item("acceleration", array1(py, &g.acceleration))?;
        d.set_item("heading", g.heading)?;
        d.set_item("heading_rate", g.heading_rate)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        self.repr.clone()
    }
}

/// The MPC of any wheel count, behind one type.
pub trait AnyMpc: Send + Sync {
    /// Plans from `x` at `t` (s).
    fn solve(&mut self, t: f64, x: &[f64; STATES]) -> QpStatus;
    /// The last plan's torques, one row per step.
    fn plan(&self) -> Vec<Vec<f64>>;
    /// `(solves, infeasible, relaxed, limited, worst iterations)`.
    fn stats(&self) -> (usize, usize, usize, usize, usize);
    /// A copy as `Box<Box<dyn Controller<f64, STATES, W> + Send>>`, for
    /// `simulate` to run.
    fn controller(&self) -> Box<dyn Any>;
    /// The wheel count.
    fn wheels(&self) -> usize;
}

type Planner<const W: usize> = CoreMpc<f64, Shared, Vec<f64>, Vec<usize>, W>;

impl<const W: usize> AnyMpc for Planner<W> {
    fn solve(&mut self, t: f64, x: &[f64; STATES]) -> QpStatus {
        CoreMpc::solve(self, t, x)
    }
    fn plan(&self) -> Vec<Vec<f64>> {
        CoreMpc::plan(self).chunks(W).map(<[f64]>::to_vec).collect()
    }
    fn stats(&self) -> (usize, usize, usize, usize, usize) {
        let s = CoreMpc::stats(self);
        (s.solves, s.infeasible, s.relaxed, s.limited, s.worst_iterations)
    }
    fn controller(&self) -> Box<dyn Any> {
        let copy: Box<dyn Controller<f64, STATES, W> + Send> = Box::new(self.clone());
        Box::new(copy)
    }
    fn wheels(&self) -> usize {
        W
    }
}

/// What `Mpc(...)` was given, before the wheel count is known.
#[derive(Clone)]
pub struct MpcArgs {
    /// Steps.
    pub horizon: usize,
    /// Step (s).
    pub period: f64,
    /// State weights.
    pub q: [f64; STATES],
    /// Torque weights, one per wheel.
    pub r: Vec<f64>,
    /// N m.
    pub torque_limit: f64,
    /// rad.
    pub max_lean: f64,
    /// Iterations.
    pub max_iterations: usize,
    /// Followed (or the origin held).
    pub reference: Shared,
    /// Where the reference starts (m) and the heading linearised at (rad).
    pub origin: [f64; 2],
    /// rad.
    pub heading: f64,
    /// The feedback about the plan between solves, rows per wheel.
    pub inner: Option<Vec<Vec<f64>>>,
}

/// The MPC of `args` on `model`.
pub fn build_mpc<const W: usize>(model: &Ballbot<f64, W>, args: MpcArgs) -> PyResult<Box<dyn AnyMpc>> {
    let r = <[f64; W]>::try_from(args.r.as_slice()).map_err(|_| {
        PyValueError::new_err(format!("r must have {W} entries (one per wheel), got {}", args.r.len()))
    })?;
    let settings = MpcSettings {
        horizon: args.horizon,
        period: args.period,
        q: args.q,
        r,
        torque_limit: args.torque_limit,
        max_lean: args.max_lean,
        max_iterations: args.max_iterations,
    };
    let storage = vec![0.0; Planner::<W>::storage_len(args.horizon)];
    let indices = vec![0; Planner::<W>::index_len(args.horizon)];
    let mpc = CoreMpc::new(model, settings, args.reference, args.origin, args.heading, storage, indices)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mpc = match args.inner {
        None => mpc,
        Some(rows) => {
            let fits =
                rows.len() == W && rows.iter().all(|r| r.len() == STATES && r.iter().all(|v| v.is_finite()));
            if !fits {
                return Err(PyValueError::new_err(format!(
                    "inner must be a finite gain of shape ({W}, {STATES})"
                )));
            }
            mpc.with_inner(core::array::from_fn(|i| core::array::from_fn(|j| rows[i][j])))
        }
    };
    Ok(Box::new(mpc))
}

/// Builds an MPC on a model object; `None` for an object that is no
/// physical ballbot.
pub type BuildOn = fn(&Bound<'_, PyAny>, MpcArgs) -> Option<PyResult<Box<dyn AnyMpc>>>;

/// How an MPC is built on the model classes (set at the module's
/// initialisation, as [`super::set_models`] is for the PID).
static MODELS: OnceLock<BuildOn> = OnceLock::new();

/// Sets how an MPC is built on the model classes.
pub fn set_mpc_models(build_on: BuildOn) {
    let _ = MODELS.set(build_on);
}

/// Linear model-predictive control of a physical ballbot (``Ballbot``, any
/// wheel count): the model linearised upright at ``heading`` and
/// discretised at ``period`` (s), a plan of ``horizon`` steps weighing the
/// state's error from the reference by ``q`` and the torques by ``r``
/// (diagonals), the discrete LQR's cost at the end, every torque within
/// ``torque_limit`` (N m) and both tilts within ``max_lean`` (rad) at every
/// step; solved by a dual active-set QP method in at most
/// ``max_iterations`` iterations. It holds the origin at rest, or follows
/// ``reference`` placed at ``origin`` (m, default the origin). ``simulate`` runs it (a copy)
/// at its control rate: it plans every ``period`` and holds the plan in
/// between, corrected by the state feedback ``inner`` (shape ``(wheels,
/// 10)``, the LQR's gain) about the plan when given. When no plan keeps the
/// lean limit it plans within the torque limit alone; when the iteration
/// bound stops a solve the discrete LQR stands in. Never NaN.
#[pyclass(module = "ballbot")]
pub struct Mpc {
    pub(crate) inner: Box<dyn AnyMpc>,
}

#[pymethods]
impl Mpc {
    #[new]
    #[pyo3(signature = (model, *, horizon, period, q, r, torque_limit, max_lean = 0.35, max_iterations = 1000, reference = None, origin = None, heading = 0.0, inner = None))]
    #[allow(clippy::too_many_arguments)] // the Python signature, keyword-only
    fn new(
        model: &Bound<'_, PyAny>,
        horizon: usize,
        period: f64,
        q: &Bound<'_, PyAny>,
        r: &Bound<'_, PyAny>,
        torque_limit: f64,
        max_lean: f64,
        max_iterations: usize,
        reference: Option<PyRef<'_, Reference>>,
        origin: Option<(f64, f64)>,
        heading: f64,
        inner: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        if !(1..=100).contains(&horizon) {
            return Err(PyValueError::new_err(format!("horizon must be 1 to 100 steps, got {horizon}")));
        }
        let q = vector::<STATES>(q, "q")?;
        let r_rows = real_array(r, "r")?;
        let r = r_rows.as_array();
        if r.ndim() != 1 {
            return Err(PyValueError::new_err(format!(
                "r must be one weight per wheel, got shape {:?}",
                r.shape()
            )));
        }
        let inner = inner.map(|g| -> PyResult<Vec<Vec<f64>>> {
            let g = real_array(g, "inner")?;
            let g = g.as_array();
            if g.ndim() != 2 {
                return Err(PyValueError::new_err(format!(
                    "inner must be a matrix, got shape {:?}",
                    g.shape()
                )));
            }
            Ok(g.outer_iter().map(|row| row.iter().copied().collect()).collect())
        });
        let args = MpcArgs {
            horizon,
            period,
            q,
            r: r.iter().copied().collect(),
            torque_limit,
            max_lean,
            max_iterations,
            reference: reference
                .map_or_else(|| Shared(Arc::new(Target::rest([0.0; 2], heading))), |r| r.inner.clone()),
            origin: origin.map_or([0.0; 2], |(x, y)| [x, y]),
            heading,
            inner: inner.transpose()?,
        };
        let Some(built) = MODELS.get().and_then(|on| on(model, args)) else {
            return Err(PyTypeError::new_err(format!(
                "model must be a physical ballbot (Ballbot), got {}",
                model.get_type().name()?
            )));
        };
        Ok(Self { inner: built? })
    }

    /// Plans from the state ``x`` at ``t`` (s): ``"optimal"``,
    /// ``"infeasible"`` (no plan keeps the lean limit; the plan within the
    /// torque limit alone is held) or ``"iteration_limit"``.
    fn solve(&mut self, t: f64, x: &Bound<'_, PyAny>) -> PyResult<&'static str> {
        let x = vector::<STATES>(x, "x")?;
        if !t.is_finite() {
            return Err(PyValueError::new_err(format!("t must be finite, got {t}")));
        }
        Ok(match self.inner.solve(t, &x) {
            QpStatus::Optimal => "optimal",
            QpStatus::Infeasible => "infeasible",
            QpStatus::IterationLimit => "iteration_limit",
        })
    }

    /// The last plan's torques (N m), shape ``(horizon, wheels)``.
    #[getter]
    fn plan<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(PyArray2::from_vec2(py, &self.inner.plan())?)
    }

    /// The solves so far: a dict of ``solves``, ``infeasible``, ``relaxed``,
    /// ``limited`` and ``worst_iterations``.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let (solves, infeasible, relaxed, limited, worst) = self.inner.stats();
        let d = PyDict::new(py);
        d.set_item("solves", solves)?;
        d.set_item("infeasible", infeasible)?;
        d.set_item("relaxed", relaxed)?;
        d.set_item("limited", limited)?;
        d.set_item("worst_iterations", worst)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!("Mpc(<{} wheels>)", self.inner.wheels())
    }
}

/// The MPC as a controller of `N` states and `M` inputs, when those are the
/// ballbot's and its wheels'.
pub fn mpc_for_sizes<const N: usize, const M: usize>(
    mpc: &dyn AnyMpc,
) -> PyResult<Box<dyn Controller<f64, N, M> + Send>> {
    let wheels = mpc.wheels();
    mpc.controller().downcast::<Box<dyn Controller<f64, N, M> + Send>>().map(|c| *c).map_err(|_| {
        PyValueError::new_err(format!(
            "the Mpc drives a model with {STATES} states and {wheels} inputs (its wheels); this one has {N} and {M}"
        ))
    })
}
