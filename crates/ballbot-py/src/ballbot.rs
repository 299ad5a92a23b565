//! The physical four-omniwheel ballbot as a Python class.

use ballbot_core::models::ballbot::{INPUTS, STATES};
use ballbot_core::{Ballbot, BallbotParams, Real};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array1, vector};
use crate::lanes::Lanes;
use crate::model::Model;

/// The spec's parameters, the constructor's defaults.
fn defaults() -> BallbotParams<f64> {
    BallbotParams::default()
}

crate::model_class! {
    /// The four-omniwheel ballbot: a body balancing on a ball that rolls
    /// without slip or spin, driven by four omniwheels (1 on the body's +y
    /// axis, 2 on +x, 3 on -y, 4 on -x).
    ///
    /// State ``x`` (10,): ``(x, y, psi_x, psi_y, psi_z)`` -- the ball
    /// centre on the floor (m), the body's two tilts and its heading (rad,
    /// orientation ``Rx(psi_x) Ry(psi_y) Rz(psi_z)``) -- then their rates
    /// (m/s, rad/s). Input ``tau`` (4,): the wheel torques (N m).
    ///
    /// Keyword parameters, SI units, defaulting to the spec's robot:
    ///
    /// - ``ball_radius`` ``r_b`` = 0.25 m
    /// - ``ball_mass`` ``m_b`` = 1.5 kg
    /// - ``ball_inertia_factor`` ``k_b`` = 2/3 (``I_b = k_b m_b r_b^2``; 2/3 thin shell, 2/5 solid)
    /// - ``body_mass`` ``m_r`` = 10 kg (wheels excluded)
    /// - ``body_com_height`` ``l`` = 0.75 m (ball centre to the body's centre of mass)
    /// - ``body_inertia_x``, ``body_inertia_y`` ``I_rx``, ``I_ry`` = 0.264583 kg m^2
    /// - ``body_inertia_z`` ``I_rz`` = 0.1125 kg m^2
    /// - ``wheel_radius`` ``r_w`` = 0.035 m
    /// - ``wheel_mass`` ``m_w`` = 0.06 kg (each)
    /// - ``wheel_spin_inertia`` ``J_ws`` = 0.000210252 kg m^2 (with the reflected rotor)
    /// - ``wheel_transverse_inertia`` ``J_wt`` = 2.2875e-05 kg m^2
    /// - ``contact_zenith`` ``theta_c`` = 0.678446 rad (38.8721 deg; in (0, pi/2))
    /// - ``gravity`` ``g`` = 9.81 m/s^2
    ///
    /// The inertias are independent parameters: changing a mass does not
    /// rescale them. An unphysical value raises ``ValueError`` naming it.
    PyBallbot(Ballbot<f64>, STATES, INPUTS, "Ballbot") {
        #[new]
        #[pyo3(signature = (
            *,
            ball_radius = defaults().ball_radius,
            ball_mass = defaults().ball_mass,
            ball_inertia_factor = defaults().ball_inertia_factor,
            body_mass = defaults().body_mass,
            body_com_height = defaults().body_com_height,
            body_inertia_x = defaults().body_inertia_x,
            body_inertia_y = defaults().body_inertia_y,
            body_inertia_z = defaults().body_inertia_z,
            wheel_radius = defaults().wheel_radius,
            wheel_mass = defaults().wheel_mass,
            wheel_spin_inertia = defaults().wheel_spin_inertia,
            wheel_transverse_inertia = defaults().wheel_transverse_inertia,
            contact_zenith = defaults().contact_zenith,
            gravity = defaults().gravity,
        ))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            ball_radius: f64,
            ball_mass: f64,
            ball_inertia_factor: f64,
            body_mass: f64,
            body_com_height: f64,
            body_inertia_x: f64,
            body_inertia_y: f64,
            body_inertia_z: f64,
            wheel_radius: f64,
            wheel_mass: f64,
            wheel_spin_inertia: f64,
            wheel_transverse_inertia: f64,
            contact_zenith: f64,
            gravity: f64,
        ) -> PyResult<Self> {
            let params = BallbotParams {
                ball_radius,
                ball_mass,
                ball_inertia_factor,
                body_mass,
                body_com_height,
                body_inertia_x,
                body_inertia_y,
                body_inertia_z,
                wheel_radius,
                wheel_mass,
                wheel_spin_inertia,
                wheel_transverse_inertia,
                contact_zenith,
                gravity,
                wheel_azimuths: defaults().wheel_azimuths,
            };
            let model = Ballbot::new(params).map_err(|e| PyValueError::new_err(e.to_string()))?;
            Ok(Self { model })
        }

        /// The parameters as a dict of keyword name to value (SI units).
        #[getter]
        fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            let dict = PyDict::new(py);
            let values = self.model.params().to_array();
            for (name, value) in BallbotParams::<f64>::NAMES.iter().zip(values) {
                dict.set_item(*name, value)?;
            }
            Ok(dict)
        }

        /// Kinetic and potential energy ``(T, V)`` (J) of state ``x``; with
        /// zero torque and no friction ``T + V`` is conserved.
        fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
            Ok(self.model.energy(&vector::<STATES>(x, "x")?))
        }

        /// Spin rates of wheels 1 to 4 relative to the body (rad/s) at state ``x``.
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

        fn __repr__(&self) -> String {
            let p = self.model.params();
            let defaults = defaults();
            let changed: Vec<String> = BallbotParams::<f64>::NAMES
                .iter()
                .zip(p.to_array().iter().zip(defaults.to_array()))
                .filter(|(_, (v, d))| v.to_bits() != d.to_bits())
                .map(|(name, (v, _))| format!("{name}={v:?}"))
                .collect();
            format!("Ballbot({})", changed.join(", "))
        }
    }
}

impl PyBallbot {
    /// The core model.
    pub fn core(&self) -> &Ballbot<f64> {
        &self.model
    }
}

impl Model<STATES, INPUTS> for Ballbot<f64> {
    type Lanes = Ballbot<Lanes>;

    fn lanes(&self) -> Option<Ballbot<Lanes>> {
        Ballbot::new(self.params().map(Lanes::lit)).ok()
    }
}
