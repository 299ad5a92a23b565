//! LQR design and the controller objects `simulate` accepts.

use std::any::Any;

use ballbot_core::control::{
    dlqr as core_dlqr, lqr as core_lqr, BallbotPid as CoreBallbotPid, Controller, Linearize, Pid,
    PidGains as CorePidGains, PositionLoop, RiccatiError, RiccatiSolution,
    StateFeedback as CoreStateFeedback, WheelMixer,
};
use ballbot_core::linalg::Mat;
use ballbot_core::models::ballbot::{INPUTS, MAX_WHEELS, STATES};
use numpy::ndarray::ArrayViewD;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::ballbot::PyBallbot;
use crate::convert::{
    actual_shape, array1, array2, check_shape, matrix_from_view, pair, positive, real_array, vector,
};
use ballbot_core::display::Num;

/// An operation generic over the state and input counts, run for sizes
/// known only at run time by [`with_sizes`].
trait SizedOp {
    type Output;
    fn run<const N: usize, const M: usize>(self) -> PyResult<Self::Output>;
}

/// Runs `op` monomorphised for `n` states and `m` inputs: 1 to 12 states,
/// 1 to 6 inputs (a ballbot's wheels), no more inputs than states.
fn with_sizes<O: SizedOp>(n: usize, m: usize, op: O) -> PyResult<O::Output> {
    macro_rules! table {
        ($($n:literal: [$($m:literal)*])*) => {
            match (n, m) {
                $($(($n, $m) => op.run::<$n, $m>(),)*)*
                _ => Err(PyValueError::new_err(format!(
                    "{n} states and {m} inputs are not supported: 1 to 12 states, 1 to 6 inputs, \
                     no more inputs than states"
                ))),
            }
        };
    }
    table! {
        1: [1] 2: [1 2] 3: [1 2 3] 4: [1 2 3 4] 5: [1 2 3 4 5] 6: [1 2 3 4 5 6] 7: [1 2 3 4 5 6]
        8: [1 2 3 4 5 6] 9: [1 2 3 4 5 6] 10: [1 2 3 4 5 6] 11: [1 2 3 4 5 6] 12: [1 2 3 4 5 6]
    }
}

// The table covers the ballbot's state and every wheel count.
const _: () = assert!(MAX_WHEELS <= 6 && STATES <= 12);

/// Continuous (`x_dot = A x + B u`) or discrete (`x[k+1] = A x[k] + B u[k]`) time.
#[derive(Clone, Copy)]
enum Time {
    Continuous,
    Discrete,
}

/// The LQR problem with its matrices read but not yet sized.
struct Lqr<'a> {
    time: Time,
    a: ArrayViewD<'a, f64>,
    b: ArrayViewD<'a, f64>,
    q: ArrayViewD<'a, f64>,
    r: ArrayViewD<'a, f64>,
    n: Option<ArrayViewD<'a, f64>>,
}

impl SizedOp for Lqr<'_> {
    type Output = (Vec<Vec<f64>>, Vec<Vec<f64>>);

    fn run<const N: usize, const M: usize>(self) -> PyResult<Self::Output> {
        let a: Mat<f64, N, N> = matrix_from_view(&self.a, "A")?;
        let b: Mat<f64, N, M> = matrix_from_view(&self.b, "B")?;
        let q: Mat<f64, N, N> = matrix_from_view(&self.q, "Q")?;
        let r: Mat<f64, M, M> = matrix_from_view(&self.r, "R")?;
        let n: Option<Mat<f64, N, M>> = self.n.as_ref().map(|n| matrix_from_view(n, "N")).transpose()?;
        let solution: Result<RiccatiSolution<f64, N, M>, RiccatiError> = match self.time {
            Time::Continuous => core_lqr(&a, &b, &q, &r, n.as_ref()),
            Time::Discrete => core_dlqr(&a, &b, &q, &r, n.as_ref()),
        };
        let s = solution.map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok((s.k.iter().map(|row| row.to_vec()).collect(), s.x.iter().map(|row| row.to_vec()).collect()))
    }
}

fn lqr_common<'py>(
    py: Python<'py>,
    time: Time,
    matrices: [&Bound<'py, PyAny>; 4],
    cross: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let [a, b, q, r] = matrices;
    let arrays: [PyReadonlyArrayDyn<'py, f64>; 4] =
        [real_array(a, "A")?, real_array(b, "B")?, real_array(q, "Q")?, real_array(r, "R")?];
    let cross = cross.map(|n| real_array(n, "N")).transpose()?;
    let a_shape = arrays[0].shape();
    check_shape("A", a_shape, &[None, None])?;
    let states = a_shape[0];
    check_shape("A", a_shape, &[Some(states), Some(states)])?;
    check_shape("B", arrays[1].shape(), &[Some(states), None])?;
    let inputs = arrays[1].shape()[1];
    let [a, b, q, r] = arrays.each_ref().map(|m| m.as_array());
    let op = Lqr { time, a, b, q, r, n: cross.as_ref().map(|n| n.as_array()) };
    let (k, x) = with_sizes(states, inputs, op)?;
    let to_array =
        |m: Vec<Vec<f64>>| PyArray2::from_vec2(py, &m).map_err(|e| PyValueError::new_err(e.to_string()));
    pair(py, to_array(k)?.into_any(), to_array(x)?.into_any())
}

/// Continuous-time LQR: the gain ``K`` of ``u = -K x`` minimising
/// ``integral of x'Qx + u'Ru + 2x'Nu`` for ``dx/dt = A x + B u``, and the
/// stabilising solution ``S`` of the Riccati equation. Returns ``(K, S)``.
///
/// Solved by the core's structure-preserving doubling algorithm; up to 12
/// states and 6 inputs. Raises ``ValueError`` naming a matrix of the wrong
/// shape, a non-symmetric ``Q`` or ``R``, an ``R`` that is not positive
/// definite, or a problem without a stabilising solution.
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, N = None))]
#[allow(non_snake_case)]
pub fn lqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    N: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    lqr_common(py, Time::Continuous, [A, B, Q, R], N)
}

/// Discrete-time LQR for ``x[k+1] = A x[k] + B u[k]`` minimising
/// ``sum of x'Qx + u'Ru + 2x'Nu``; returns ``(K, S)`` as ``lqr`` does.
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, N = None))]
#[allow(non_snake_case)]
pub fn dlqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    N: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    lqr_common(py, Time::Discrete, [A, B, Q, R], N)
}

/// State feedback ``u = u_ref - K (x - x_ref)``: an LQR controller with the
/// gain ``K`` of ``lqr``, regulating to (or holding) the state ``x_ref``.
///
/// ``gain`` has shape ``(inputs, states)``; ``x_ref`` (default zero) one
/// entry per state, ``u_ref`` (default zero) one per input.
#[pyclass(module = "ballbot", frozen)]
pub struct StateFeedback {
    gain: Vec<Vec<f64>>,
    x_ref: Vec<f64>,
    u_ref: Vec<f64>,
}

/// The core controller of a [`StateFeedback`] with its sizes fixed.
fn sized_feedback<const N: usize, const M: usize>(
    c: &StateFeedback,
) -> PyResult<CoreStateFeedback<f64, N, M>> {
    let (m, n) = (c.gain.len(), c.x_ref.len());
    if (n, m) != (N, M) {
        return Err(PyValueError::new_err(format!(
            "the StateFeedback gain has shape ({m}, {n}); this model needs ({M}, {N})"
        )));
    }
    let gain = core::array::from_fn(|i| core::array::from_fn(|j| c.gain[i][j]));
    let mut out = CoreStateFeedback::new(gain).with_reference(core::array::from_fn(|j| c.x_ref[j]));
    out.u_ref = core::array::from_fn(|i| c.u_ref[i]);
    Ok(out)
}

/// `StateFeedback.update` at a state of any supported size.
struct Command<'a> {
    controller: &'a StateFeedback,
    x: ArrayViewD<'a, f64>,
}

impl SizedOp for Command<'_> {
    type Output = Vec<f64>;

    fn run<const N: usize, const M: usize>(self) -> PyResult<Vec<f64>> {
        check_shape("x", self.x.shape(), &[Some(N)])?;
        let x: [f64; N] = core::array::from_fn(|i| self.x[[i]]);
        Ok(sized_feedback::<N, M>(self.controller)?.command(&x).to_vec())
    }
}

#[pymethods]
impl StateFeedback {
    #[new]
    #[pyo3(signature = (gain, x_ref = None, u_ref = None))]
    fn new(
        gain: &Bound<'_, PyAny>,
        x_ref: Option<&Bound<'_, PyAny>>,
        u_ref: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let g = real_array(gain, "gain")?;
        if g.ndim() != 2 {
            return Err(PyValueError::new_err(format!(
                "gain must have shape (inputs, states), got {}",
                actual_shape(g.shape())
            )));
        }
        let (m, n) = (g.shape()[0], g.shape()[1]);
        let reference = |v: Option<&Bound<'_, PyAny>>, name: &str, len: usize| -> PyResult<Vec<f64>> {
            match v {
                None => Ok(vec![0.0; len]),
                Some(v) => {
                    let a = real_array(v, name)?;
                    check_shape(name, a.shape(), &[Some(len)])?;
                    Ok(a.as_array().iter().copied().collect())
                }
            }
        };
        let view = g.as_array();
        let controller = Self {
            gain: (0..m).map(|i| (0..n).map(|j| view[[i, j]]).collect()).collect(),
            x_ref: reference(x_ref, "x_ref", n)?,
            u_ref: reference(u_ref, "u_ref", m)?,
        };
        let all = controller.gain.iter().flatten().chain(&controller.x_ref).chain(&controller.u_ref);
        if !all.into_iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err("gain, x_ref and u_ref must be finite"));
        }
        with_sizes(n, m, Check)?;
        Ok(controller)
    }

    /// The gain ``K`` ``(inputs, states)``.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray2::from_vec2(py, &self.gain).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The reference state.
    #[getter]
    fn x_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.x_ref)
    }

    /// The feed-forward input that holds the reference.
    #[getter]
    fn u_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.u_ref)
    }

    /// The command at state ``x``; ``t`` (s) and ``dt`` (s) are unused.
    fn update<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        dt: f64,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let _ = (t, dt);
        let xs = real_array(x, "x")?;
        let u =
            with_sizes(self.x_ref.len(), self.u_ref.len(), Command { controller: self, x: xs.as_array() })?;
        Ok(array1(py, &u))
    }

    /// Nothing to forget: state feedback has no internal state.
    fn reset(&self) {}

    fn __repr__(&self) -> String {
        format!("StateFeedback(gain of shape ({}, {}))", self.gain.len(), self.x_ref.len())
    }
}

/// Checks that the sizes are supported.
struct Check;

impl SizedOp for Check {
    type Output = ();
    fn run<const N: usize, const M: usize>(self) -> PyResult<()> {
        Ok(())
    }
}

/// Gains and limits of one PID axis.
///
/// ``kp`` (output per unit error), ``ki`` (per unit error and second),
/// ``kd`` (per unit error rate, s); ``derivative_filter``: time constant of
/// the low-pass on the derivative (s, 0 for none); ``output_limit``: largest
/// output magnitude (inf for none; the integral holds while the output is
/// pinned there).
#[pyclass(module = "ballbot", frozen, eq)]
#[derive(Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Proportional gain.
    #[pyo3(get)]
    kp: f64,
    /// Integral gain (1/s).
    #[pyo3(get)]
    ki: f64,
    /// Derivative gain (s).
    #[pyo3(get)]
    kd: f64,
    /// Derivative low-pass time constant (s).
    #[pyo3(get)]
    derivative_filter: f64,
    /// Output limit.
    #[pyo3(get)]
    output_limit: f64,
}

impl From<CorePidGains<f64>> for PidGains {
    fn from(g: CorePidGains<f64>) -> Self {
        Self {
            kp: g.kp,
            ki: g.ki,
            kd: g.kd,
            derivative_filter: g.derivative_filter,
            output_limit: g.output_limit,
        }
    }
}

impl From<PidGains> for CorePidGains<f64> {
    fn from(g: PidGains) -> Self {
        Self {
            kp: g.kp,
            ki: g.ki,
            kd: g.kd,
            derivative_filter: g.derivative_filter,
            output_limit: g.output_limit,
        }
    }
}

#[pymethods]
impl PidGains {
    #[new]
    #[pyo3(signature = (kp, ki = 0.0, kd = 0.0, *, derivative_filter = 0.0, output_limit = f64::INFINITY))]
    fn new(kp: f64, ki: f64, kd: f64, derivative_filter: f64, output_limit: f64) -> PyResult<Self> {
        for (name, v) in [("kp", kp), ("ki", ki), ("kd", kd)] {
            if !v.is_finite() {
                return Err(PyValueError::new_err(format!("{name} must be finite, got {}", Num(v))));
            }
        }
        if !(derivative_filter >= 0.0 && derivative_filter.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "derivative_filter must be finite and not negative, got {}",
                Num(derivative_filter)
            )));
        }
        if output_limit.is_nan() || output_limit <= 0.0 {
            return Err(PyValueError::new_err(format!(
                "output_limit must be positive (inf for none), got {}",
                Num(output_limit)
            )));
        }
        Ok(Self { kp, ki, kd, derivative_filter, output_limit })
    }

    fn __repr__(&self) -> String {
        format!(
            "PidGains(kp={:?}, ki={:?}, kd={:?}, derivative_filter={:?}, output_limit={:?})",
            self.kp, self.ki, self.kd, self.derivative_filter, self.output_limit
        )
    }
}

/// How a [`BallbotPid`] is designed on a model.
#[derive(Clone, Copy)]
pub enum PidDesign {
    /// Given gains.
    Gains {
        /// Of both tilt loops.
        tilt: CorePidGains<f64>,
        /// Of the heading loop.
        heading: CorePidGains<f64>,
    },
    /// `CoreBallbotPid::pole_placement`.
    PolePlacement {
        /// Tilt bandwidth (rad/s).
        tilt: f64,
        /// Heading bandwidth (rad/s).
        heading: f64,
    },
    /// `CoreBallbotPid::position_hold`.
    PositionHold {
        /// Tilt bandwidth (rad/s).
        tilt: f64,
        /// Heading bandwidth (rad/s).
        heading: f64,
        /// Position bandwidth (rad/s).
        position: f64,
        /// Largest lean (rad).
        max_lean: f64,
    },
}

/// The loops of a ballbot PID, whatever its wheel count.
#[derive(Clone, Copy)]
pub struct Loops {
    tilt_x: Pid<f64>,
    tilt_y: Pid<f64>,
    heading: Pid<f64>,
    heading_target: f64,
    position: Option<PositionLoop<f64>>,
}

/// A core [`CoreBallbotPid`] of any wheel count.
pub trait AnyPid: Send + Sync {
    /// The loops, copied.
    fn loops(&self) -> Loops;
    /// Replaces the loops.
    fn set_loops(&mut self, loops: Loops);
    /// Wheel torque per unit axis torque, one row per wheel.
    fn mixer(&self) -> Vec<[f64; 3]>;
    /// The wheel torques (N m) at the state `x`, advancing the integrators.
    fn update(&mut self, t: f64, dt: f64, x: &[f64; STATES]) -> Vec<f64>;
    /// Clears the integrators and filters.
    fn reset(&mut self);
    /// The core controller, to downcast to its wheel count.
    fn as_any(&self) -> &dyn Any;
}

impl<const W: usize> AnyPid for CoreBallbotPid<f64, W> {
    fn loops(&self) -> Loops {
        Loops {
            tilt_x: self.tilt_x,
            tilt_y: self.tilt_y,
            heading: self.heading,
            heading_target: self.heading_target,
            position: self.position,
        }
    }
    fn set_loops(&mut self, loops: Loops) {
        let Loops { tilt_x, tilt_y, heading, heading_target, position } = loops;
        (self.tilt_x, self.tilt_y, self.heading) = (tilt_x, tilt_y, heading);
        (self.heading_target, self.position) = (heading_target, position);
    }
    fn mixer(&self) -> Vec<[f64; 3]> {
        self.mixer.matrix.to_vec()
    }
    fn update(&mut self, t: f64, dt: f64, x: &[f64; STATES]) -> Vec<f64> {
        Controller::update(self, t, dt, x).to_vec()
    }
    fn reset(&mut self) {
        Controller::reset(self);
    }
    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The controller `design` on `model`, a model of the ballbot's states and
/// `W` wheel torques; `None` if its wheels cannot act on all three angles.
pub fn design_pid<S: Linearize<f64, STATES, W> + ?Sized, const W: usize>(
    model: &S,
    design: PidDesign,
) -> Option<Box<dyn AnyPid>> {
    let pid = match design {
        PidDesign::Gains { tilt, heading } => {
            CoreBallbotPid::new(tilt, heading, WheelMixer::for_model(model)?)
        }
        PidDesign::PolePlacement { tilt, heading } => CoreBallbotPid::pole_placement(model, tilt, heading)?,
        PidDesign::PositionHold { tilt, heading, position, max_lean } => {
            CoreBallbotPid::position_hold(model, tilt, heading, position, max_lean)?
        }
    };
    Some(Box::new(pid))
}

/// The ballbot's PID balance controller: one PID loop per body angle
/// (``psi_x``, ``psi_y``, heading ``psi_z``; outputs in N m about those
/// axes) mixed to the wheel torques by the model's geometry (whatever its
/// wheel count), optionally below a position loop that leans the body to
/// hold the ball at ``position_target``.
///
/// ``BallbotPid(model, tilt, heading)`` uses the given gains for both tilt
/// loops and the heading loop; ``pole_placement`` and ``position_hold``
/// design them from the linearised model. It drives models with the wheel
/// count of the one it was designed on.
#[pyclass(module = "ballbot")]
pub struct BallbotPid {
    inner: Box<dyn AnyPid>,
}

/// The controller `design` on `model`, any model class with the ballbot's
/// 10 states and one torque per wheel.
fn design_on(model: &Bound<'_, PyAny>, design: PidDesign) -> PyResult<BallbotPid> {
    let designed = if let Ok(m) = model.cast::<PyBallbot>() {
        m.get().robot().design_pid(design)
    } else if let Ok(m) = model.cast::<crate::thesis::PyThesisBallbot>() {
        design_pid::<_, INPUTS>(m.get().core(), design)
    } else {
        return Err(PyTypeError::new_err(format!(
            "model must be a ballbot model (Ballbot or ThesisBallbot), got {}",
            model.get_type().name()?
        )));
    };
    designed.map(|inner| BallbotPid { inner }).ok_or_else(no_mixer)
}

fn no_mixer() -> PyErr {
    PyValueError::new_err("the model's wheels cannot produce torque about all three body axes")
}

#[pymethods]
impl BallbotPid {
    #[new]
    fn new(
        model: &Bound<'_, PyAny>,
        tilt: PyRef<'_, PidGains>,
        heading: PyRef<'_, PidGains>,
    ) -> PyResult<Self> {
        design_on(model, PidDesign::Gains { tilt: (*tilt).into(), heading: (*heading).into() })
    }

    /// PID gains by pole placement on ``model`` linearised at the upright:
    /// each angle loop gets a triple pole at ``-bandwidth`` (rad/s). The
    /// tilt bandwidth should exceed the unstable eigenvalue (6.84 rad/s for
    /// the default robot; ``ballbot.robots()`` lists each robot's). No
    /// position loop: the ball drifts.
    #[staticmethod]
    fn pole_placement(
        model: &Bound<'_, PyAny>,
        tilt_bandwidth: f64,
        heading_bandwidth: f64,
    ) -> PyResult<Self> {
        let tilt = positive("tilt_bandwidth", tilt_bandwidth)?;
        let heading = positive("heading_bandwidth", heading_bandwidth)?;
        design_on(model, PidDesign::PolePlacement { tilt, heading })
    }

    /// Position-holding gains: PD tilt loops at a double pole
    /// ``tilt_bandwidth``, the heading loop of ``pole_placement``, and a PD
    /// position loop at a double pole ``position_bandwidth`` (rad/s; about
    /// a tenth of the tilt one) leaning at most ``max_lean`` (rad).
    #[staticmethod]
    fn position_hold(
        model: &Bound<'_, PyAny>,
        tilt_bandwidth: f64,
        heading_bandwidth: f64,
        position_bandwidth: f64,
        max_lean: f64,
    ) -> PyResult<Self> {
        let design = PidDesign::PositionHold {
            tilt: positive("tilt_bandwidth", tilt_bandwidth)?,
            heading: positive("heading_bandwidth", heading_bandwidth)?,
            position: positive("position_bandwidth", position_bandwidth)?,
            max_lean: positive("max_lean", max_lean)?,
        };
        design_on(model, design)
    }

    /// Gains of the ``psi_x`` loop.
    #[getter]
    fn tilt_x(&self) -> PidGains {
        self.inner.loops().tilt_x.gains.into()
    }

    /// Gains of the ``psi_y`` loop.
    #[getter]
    fn tilt_y(&self) -> PidGains {
        self.inner.loops().tilt_y.gains.into()
    }

    /// Gains of the heading (``psi_z``) loop.
    #[getter]
    fn heading(&self) -> PidGains {
        self.inner.loops().heading.gains.into()
    }

    /// Gains ``(x, y)`` of the position loop (m to rad), or None.
    #[getter]
    fn position(&self) -> Option<(PidGains, PidGains)> {
        self.inner.loops().position.map(|p| (p.x.gains.into(), p.y.gains.into()))
    }

    /// Heading set-point (rad).
    #[getter]
    fn get_heading_target(&self) -> f64 {
        self.inner.loops().heading_target
    }

    #[setter]
    fn set_heading_target(&mut self, value: f64) -> PyResult<()> {
        if !value.is_finite() {
            return Err(PyValueError::new_err(format!("heading_target must be finite, got {}", Num(value))));
        }
        let mut loops = self.inner.loops();
        loops.heading_target = value;
        self.inner.set_loops(loops);
        Ok(())
    }

    /// Ball position set-point ``(x, y)`` (m) of the position loop, or None
    /// without one.
    #[getter]
    fn get_position_target(&self) -> Option<(f64, f64)> {
        self.inner.loops().position.map(|p| (p.target[0], p.target[1]))
    }

    #[setter]
    fn set_position_target(&mut self, value: (f64, f64)) -> PyResult<()> {
        let mut loops = self.inner.loops();
        let Some(position) = &mut loops.position else {
            return Err(PyValueError::new_err(
                "position_target needs a position loop (build the controller with position_hold)",
            ));
        };
        if !(value.0.is_finite() && value.1.is_finite()) {
            return Err(PyValueError::new_err(format!("position_target must be finite, got {value:?}")));
        }
        position.target = [value.0, value.1];
        self.inner.set_loops(loops);
        Ok(())
    }

    /// Wheel torque per unit axis torque, ``(wheels, 3)``: rows are wheels,
    /// columns the ``psi_x``, ``psi_y``, ``psi_z`` axes.
    #[getter]
    fn mixer<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        array2(py, &self.inner.mixer())
    }

    /// The wheel torques ``(wheels,)`` (N m) for the measured state ``x``
    /// at time ``t`` (s), ``dt`` (s) after the previous update; advances
    /// the integrators.
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        dt: f64,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = vector::<STATES>(x, "x")?;
        positive("dt", dt)?;
        Ok(array1(py, &self.inner.update(t, dt, &x)))
    }

    /// Clears the integrators and filters.
    fn reset(&mut self) {
        self.inner.reset();
    }

    fn __repr__(&self) -> String {
        let loop_kind = if self.inner.loops().position.is_some() { "with" } else { "without" };
        format!("BallbotPid({} wheels, {loop_kind} position loop)", self.inner.mixer().len())
    }
}

/// A controller `simulate` can run.
pub enum Control<'py, const N: usize, const M: usize> {
    /// A core controller, run without the GIL.
    Native(Box<dyn Controller<f64, N, M> + Send>),
    /// A Python callable `controller(t, x) -> tau`.
    Callable(Bound<'py, PyAny>),
}

/// Zero input: the open-loop plant.
struct Open;

impl<const N: usize, const M: usize> Controller<f64, N, M> for Open {
    fn update(&mut self, _t: f64, _dt: f64, _x: &[f64; N]) -> [f64; M] {
        [0.0; M]
    }
}

/// A ballbot PID as a controller for `N` states and `M` inputs, when those
/// are the ballbot's states and the PID's wheels.
fn pid_for_sizes<const N: usize, const M: usize>(
    pid: &dyn AnyPid,
) -> PyResult<Box<dyn Controller<f64, N, M> + Send>> {
    let wrong = || {
        PyValueError::new_err(format!(
            "the BallbotPid drives a model with {STATES} states and {} inputs (its wheels); this one has {N} and {M}",
            pid.mixer().len()
        ))
    };
    let core = pid.as_any().downcast_ref::<CoreBallbotPid<f64, M>>().ok_or_else(wrong)?;
    let boxed: Box<dyn Controller<f64, STATES, M> + Send> = Box::new(*core);
    let any: Box<dyn Any> = Box::new(boxed);
    any.downcast::<Box<dyn Controller<f64, N, M> + Send>>().map(|c| *c).map_err(|_| wrong())
}

/// The `controller` argument of `simulate`. Native controllers are copied,
/// so a run never changes the object passed in.
pub fn controller_arg<'py, const N: usize, const M: usize>(
    controller: Option<&Bound<'py, PyAny>>,
) -> PyResult<Control<'py, N, M>> {
    let Some(c) = controller else {
        return Ok(Control::Native(Box::new(Open)));
    };
    if let Ok(feedback) = c.cast::<StateFeedback>() {
        return Ok(Control::Native(Box::new(sized_feedback::<N, M>(feedback.get())?)));
    }
    if let Ok(pid) = c.cast::<BallbotPid>() {
        return Ok(Control::Native(pid_for_sizes(&*pid.try_borrow()?.inner)?));
    }
    if c.is_callable() {
        return Ok(Control::Callable(c.clone()));
    }
    Err(PyTypeError::new_err(format!(
        "controller must be None, a StateFeedback, a BallbotPid or a callable (t, x) -> tau, got {}",
        c.get_type().name()?
    )))
}
