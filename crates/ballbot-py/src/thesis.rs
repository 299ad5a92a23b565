//! The thesis's own ballbot model as a Python class.

use ballbot_core::generated::thesis::PARAM_LEN;
use ballbot_core::models::ballbot::{INPUTS, STATES, STATE_NAMES};
use ballbot_core::{ThesisBallbot, ThesisParams};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array1, vector};
use crate::model::{Methods, ModelClass};
use crate::params::as_dict;
use crate::wrapped::Model;

crate::model_class! {
    /// The thesis's own ballbot model (2021): its Appell derivation done
    /// literally, reproducing every printed coefficient, with its errors
    /// (no gravity slope at the upright, inertias on the wrong diagonal,
    /// ``I_rot = 2.38`` kg m^2). For reproducing the thesis's numbers; the
    /// physical robot is ``Ballbot``.
    ///
    /// The same state ``x`` (10,) and torques ``tau`` (4,) as ``Ballbot``.
    /// Keyword parameters, SI units, defaulting to the thesis's section 1.4:
    ///
    // BEGIN generated parameter list (codegen: ballbot_codegen/params.py)
    /// - ``ball_radius`` = 0.25 m (> 0): Ball radius ``r_ball``. Its only role in the thesis's
    ///   equations, ``I_ball / r_ball^2`` with ``I_ball = 2/3 m_ball r_ball^2``, cancels it
    /// - ``body_offset`` = 0.35 m (> 0): Distance from the ball centre to the motor mounts along the
    ///   body axis ``d_torobot``
    /// - ``motor_offset`` = 0.15 m (> 0): Distance from the body axis to the back of each motor
    ///   ``d_toengine``
    /// - ``motor_tilt`` = 2.2492 rad (in (0, pi)): Motor tilt against the body's base plane ``alpha``
    /// - ``motor_length`` = 0.08 m (> 0): Distance from the back of a motor to its wheel centre
    ///   ``d_engine``
    /// - ``wheel_radius`` = 0.035 m (> 0): Omniwheel radius ``r_wheel``
    /// - ``ball_mass`` = 1.5 kg (> 0): Ball mass ``m_ball``
    /// - ``body_mass`` = 10 kg (> 0): Body mass ``m_robot``
    /// - ``body_length`` = 0.5 m (> 0): Body (solid cylinder) length ``l_robot``
    /// - ``body_radius`` = 0.15 m (> 0): Body (solid cylinder) radius ``r_robot``
    /// - ``body_com_height`` = 0.75 m (> 0): Distance from the ball centre to the body's centre of
    ///   mass ``d_cm``
    /// - ``wheel_mass`` = 0.06 kg (> 0): Mass of one omniwheel ``m_wheel``
    /// - ``wheel_width`` = 0.03 m (> 0): Omniwheel width ``l_wheel``
    /// - ``gear_ratio`` = 2.7 (> 0): Gear ratio of each motor ``i``
    /// - ``rotor_inertia`` = 2.38 kg m^2 (>= 0): Rotor inertia of each motor ``I_rot`` (the thesis's
    ///   2.38)
    /// - ``gravity`` = 9.806 m/s^2 (>= 0): Gravitational acceleration ``g``
    // END generated parameter list
    ///
    /// An unphysical value raises ``ValueError`` naming it.
    PyThesisBallbot(model: ThesisBallbot<f64>, "ThesisBallbot") {
        // BEGIN generated constructor (codegen: ballbot_codegen/params.py)
        #[new]
        #[pyo3(signature = (
            *,
            ball_radius = 0.25,
            body_offset = 0.35,
            motor_offset = 0.15,
            motor_tilt = 2.2492,
            motor_length = 0.08,
            wheel_radius = 0.035,
            ball_mass = 1.5,
            body_mass = 10.0,
            body_length = 0.5,
            body_radius = 0.15,
            body_com_height = 0.75,
            wheel_mass = 0.06,
            wheel_width = 0.03,
            gear_ratio = 2.7,
            rotor_inertia = 2.38,
            gravity = 9.806,
        ))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            ball_radius: f64,
            body_offset: f64,
            motor_offset: f64,
            motor_tilt: f64,
            motor_length: f64,
            wheel_radius: f64,
            ball_mass: f64,
            body_mass: f64,
            body_length: f64,
            body_radius: f64,
            body_com_height: f64,
            wheel_mass: f64,
            wheel_width: f64,
            gear_ratio: f64,
            rotor_inertia: f64,
            gravity: f64,
        ) -> PyResult<Self> {
            Self::build(
                [
                    ball_radius,
                    body_offset,
                    motor_offset,
                    motor_tilt,
                    motor_length,
                    wheel_radius,
                    ball_mass,
                    body_mass,
                    body_length,
                    body_radius,
                    body_com_height,
                    wheel_mass,
                    wheel_width,
                    gear_ratio,
                    rotor_inertia,
                    gravity,
                ],
            )
        }
        // END generated constructor

        /// The parameters as a dict of keyword name to value (SI units).
        #[getter]
        fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            as_dict(py, &ThesisParams::<f64>::NAMES, &self.model.params().to_array())
        }

        /// Kinetic and potential energy ``(T, V)`` (J) as the thesis's model
        /// defines them (its ``H_i`` and its gravity term).
        fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
            Ok(self.model.energy(&vector::<STATES>(x, "x")?))
        }

        /// Wheel rates from the thesis's rolling constraints (rad/s).
        fn wheel_speeds<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
        ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
            Ok(array1(py, &self.model.wheel_speeds(&vector::<STATES>(x, "x")?)))
        }

        /// Pickling and copying rebuild the model from its parameters.
        fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
            Ok((PyTuple::empty(py), self.params(py)?))
        }
    }
}

impl PyThesisBallbot {
    /// The model of the parameters in `ThesisParams::to_array` order.
    fn build(scalars: [f64; PARAM_LEN]) -> PyResult<Self> {
        let model = ThesisBallbot::new(ThesisParams::from_array(&scalars))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { model })
    }

    /// The core model.
    pub fn core(&self) -> &ThesisBallbot<f64> {
        &self.model
    }
}

/// The thesis's model has the ballbot's coordinates.
impl Model<STATES, INPUTS> for ThesisBallbot<f64> {
    fn state_names(&self) -> &'static [&'static str; STATES] {
        &STATE_NAMES
    }
}

impl ModelClass for PyThesisBallbot {
    fn methods(&self) -> &dyn Methods {
        &self.model
    }
}

crate::impl_methods!(impl<> for ThesisBallbot<f64>, STATES, INPUTS);
