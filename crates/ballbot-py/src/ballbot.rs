//! The physical four-omniwheel ballbot as a Python class.

use ballbot_core::generated::ballbot::PARAM_LEN;
use ballbot_core::models::ballbot::{INPUTS, STATES};
use ballbot_core::{Ballbot, BallbotParams, Real};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array1, vector};
use crate::lanes::Lanes;
use crate::model::Model;

/// The default robot of `docs/model.md`, the constructor's defaults.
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
    /// Keyword parameters, SI units, defaulting to the robot of docs/model.md:
    ///
    // BEGIN generated parameter list (codegen: ballbot_codegen/params.py)
    /// - ``ball_radius`` = 0.25 m (> 0): Ball radius ``r_b``
    /// - ``ball_mass`` = 1.5 kg (> 0): Ball mass ``m_b``
    /// - ``ball_inertia_factor`` = 0.666667 (> 0, <= 2/3): Ball inertia factor ``k_b``:
    ///   ``I_b = k_b m_b r_b^2`` (2/3 thin shell, 2/5 solid)
    /// - ``body_mass`` = 10 kg (> 0): Body mass ``m_r``, the wheels and motors excluded
    /// - ``body_com_height`` = 0.75 m: Distance ``l`` from the ball centre to the body's centre of
    ///   mass
    /// - ``body_inertia_x`` = 0.264583 kg m^2 (> 0): Body central inertia about its x axis ``I_rx``
    /// - ``body_inertia_y`` = 0.264583 kg m^2 (> 0): Body central inertia about its y axis ``I_ry``
    /// - ``body_inertia_z`` = 0.1125 kg m^2 (> 0): Body central inertia about its z axis ``I_rz``
    /// - ``wheel_radius`` = 0.035 m (> 0): Omniwheel radius ``r_w``
    /// - ``wheel_mass`` = 0.06 kg (> 0): Mass of one omniwheel ``m_w``, at its centre
    /// - ``wheel_spin_inertia`` = 0.000210252 kg m^2 (> 0): Spin inertia of one wheel about its axle,
    ///   with the reflected rotor, ``J_ws = m_w r_w^2 / 2 + gear^2 I_rot``
    /// - ``wheel_transverse_inertia`` = 2.2875e-05 kg m^2 (> 0): Transverse inertia of one wheel about
    ///   its centre ``J_wt``
    /// - ``contact_zenith`` = 0.678446 rad (in (0, pi/2)): Contact zenith angle ``theta_c`` between
    ///   the body's z axis and the line from the ball centre to a wheel contact
    /// - ``gravity`` = 9.81 m/s^2 (>= 0): Gravitational acceleration ``g``
    ///
    /// Also: each body inertia at most the sum of the other two (the triangle inequality of a rigid
    /// body); the wheel set: at least 3 wheels at distinct azimuths that span the plane.
    // END generated parameter list
    ///
    /// The inertias are independent parameters: changing a mass does not
    /// rescale them. An unphysical value raises ``ValueError`` naming it.
    PyBallbot(Ballbot<f64>, STATES, INPUTS, "Ballbot") {
        // BEGIN generated constructor (codegen: ballbot_codegen/params.py)
        #[new]
        #[pyo3(signature = (
            *,
            ball_radius = 0.25,
            ball_mass = 1.5,
            ball_inertia_factor = 0.6666666666666666,
            body_mass = 10.0,
            body_com_height = 0.75,
            body_inertia_x = 0.26458333333333334,
            body_inertia_y = 0.26458333333333334,
            body_inertia_z = 0.11249999999999999,
            wheel_radius = 0.035,
            wheel_mass = 0.06,
            wheel_spin_inertia = 0.00021025200000000002,
            wheel_transverse_inertia = 2.2875e-05,
            contact_zenith = 0.6784461321644878,
            gravity = 9.81,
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
            Self::build(
                [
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
                ],
            )
        }
        // END generated constructor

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
    /// The model of the scalar parameters (in `BallbotParams::to_array`
    /// order) on the thesis's wheels.
    fn build(scalars: [f64; PARAM_LEN]) -> PyResult<Self> {
        let params = BallbotParams::from_parts(&scalars, defaults().wheel_azimuths);
        let model = Ballbot::new(params).map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { model })
    }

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
