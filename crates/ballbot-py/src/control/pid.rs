//! `PidGains` and `BallbotPid`: the ballbot's PID balance controller, mixed
//! to any wheel count, and its design on a model.

use std::any::Any;
use std::sync::OnceLock;

use ballbot_core::control::{
    BallbotPid as CoreBallbotPid, Controller, Linearize, Pid, PidGains as CorePidGains, PositionLoop,
    WheelMixer,
};
use ballbot_core::models::ballbot::STATES;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::convert::{array1, array2, positive, vector};
use ballbot_core::display::Num;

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
    pub(super) inner: Box<dyn AnyPid>,
}

/// The PID `design` on the model object, or `None` for an object that is
/// no ballbot model; the inner `None` where its wheels cannot act on all
/// three angles.
pub type DesignOn = fn(&Bound<'_, PyAny>, PidDesign) -> Option<Option<Box<dyn AnyPid>>>;

/// How a PID is designed on the model classes: set by the extension
/// module's initialisation, which knows them ([`set_models`]); this module,
/// which the model classes use, knows none of them.
static MODELS: OnceLock<DesignOn> = OnceLock::new();

/// Sets how a PID is designed on the model classes (at the module's
/// initialisation; a second call changes nothing).
pub fn set_models(design_on: DesignOn) {
    let _ = MODELS.set(design_on);
}

/// The controller `design` on `model`, any model class with the ballbot's
/// 10 states and one torque per wheel.
fn design_on(model: &Bound<'_, PyAny>, design: PidDesign) -> PyResult<BallbotPid> {
    let Some(designed) = MODELS.get().and_then(|on| on(model, design)) else {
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
