//! The thesis's own ballbot model as a Python class.

use ballbot_core::models::ballbot::{INPUTS, STATES};
use ballbot_core::{ThesisBallbot, ThesisParams};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array1, vector};
use crate::lanes::Lanes;
use crate::model::{Methods, Model, ModelClass};
use crate::params::{as_dict, from_kwargs};

crate::model_class! {
    /// The thesis's own ballbot model (2021): its Appell derivation done
    /// literally, reproducing every printed coefficient, with its errors
    /// (no gravity slope at the upright, inertias on the wrong diagonal,
    /// ``I_rot = 2.38`` kg m^2). For reproducing the thesis's numbers; the
    /// physical robot is ``Ballbot``.
    ///
    /// The same state ``x`` (10,) and torques ``tau`` (4,) as ``Ballbot``.
    /// Keyword parameters (SI units, the thesis's section 1.4 by default):
    /// ``ball_radius``, ``body_offset`` (d_torobot), ``motor_offset``
    /// (d_toengine), ``motor_tilt`` (alpha, rad), ``motor_length``
    /// (d_engine), ``wheel_radius``, ``ball_mass``, ``body_mass``,
    /// ``body_length``, ``body_radius``, ``body_com_height`` (d_cm),
    /// ``wheel_mass``, ``wheel_width``, ``gear_ratio``, ``rotor_inertia``,
    /// ``gravity``. An unphysical value raises ``ValueError`` naming it.
    PyThesisBallbot(model: ThesisBallbot<f64>, "ThesisBallbot") {
        #[new]
        #[pyo3(signature = (**params))]
        fn new(params: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
            let defaults = ThesisParams::<f64>::default().to_array().to_vec();
            let v = from_kwargs("ThesisBallbot", &ThesisParams::<f64>::NAMES, defaults, params)?;
            let p = ThesisParams::from_array(&core::array::from_fn(|i| v[i]));
            let model = ThesisBallbot::new(p).map_err(|e| PyValueError::new_err(e.to_string()))?;
            Ok(Self { model })
        }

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
    /// The core model.
    pub fn core(&self) -> &ThesisBallbot<f64> {
        &self.model
    }
}

impl Model<STATES, INPUTS> for ThesisBallbot<f64> {
    type Lanes = ThesisBallbot<Lanes>;

    /// The thesis model solves with pivoting LU, whose pivot choice may
    /// differ between robots: batch stepping runs it robot by robot.
    fn lanes(&self) -> Option<ThesisBallbot<Lanes>> {
        None
    }
}

impl ModelClass for PyThesisBallbot {
    fn methods(&self) -> &dyn Methods {
        &self.model
    }
}

crate::impl_methods!(impl<> for ThesisBallbot<f64>, STATES, INPUTS);
