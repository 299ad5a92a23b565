//! The two-wheeled cart as a Python class.

use ballbot_core::generated::cart::PARAM_LEN;
use ballbot_core::models::cart::{INPUTS, STATES, STATE_NAMES};
use ballbot_core::{Cart, CartParams, CartState, ContactModel};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array1, vector};
use crate::model::{Methods, ModelClass};
use crate::params::as_dict;
use crate::wrapped::Model;

/// `(f, g)` of the affine form as numpy arrays.
type Affine<'py> = (Bound<'py, numpy::PyArray1<f64>>, Bound<'py, numpy::PyArray2<f64>>);

fn contact_name(c: ContactModel) -> &'static str {
    match c {
        ContactModel::Free => "free",
        ContactModel::NoSlip => "no_slip",
    }
}

crate::model_class! {
    /// The two-wheeled cart: heading ``alpha`` and axle centre ``(x, y)``
    /// on the floor, wheel 1 on the right, wheel 2 on the left.
    ///
    /// State ``x`` (6,): ``(alpha, x, y)`` (rad, m, m) then their rates.
    /// Input ``tau`` (2,): the wheel torques (N m), each pushing the cart
    /// forward with ``tau_i / r`` at its wheel. ``contact="no_slip"`` (a
    /// differential drive: the wheels do not slide along the axle; start
    /// from states with zero lateral speed, see ``rolling``) or ``"free"``
    /// (omniwheels: nothing resists sideways motion).
    ///
    /// Keyword parameters, SI units, defaulting to a small cart:
    ///
    // BEGIN generated parameter list (codegen: ballbot_codegen/params.py)
    /// - ``mass`` = 2 kg (> 0): Total mass ``m``
    /// - ``inertia`` = 0.02 kg m^2 (> 0): Moment of inertia about the vertical axis through the centre
    ///   of mass ``I``
    /// - ``com_x`` = 0.03 m: Centre of mass ahead of the axle centre, along the cart's x axis, ``c_x``
    /// - ``com_y`` = 0 m: Centre of mass left of the axle centre, along the axle, ``c_y``
    /// - ``half_track`` = 0.1 m (> 0): Distance from the axle centre to each wheel, half the track,
    ///   ``l``
    /// - ``wheel_radius`` = 0.035 m (> 0): Wheel radius ``r``
    /// - ``wheel_friction`` = 0 N m s/rad (>= 0): Viscous friction of each wheel ``b_w``: a torque
    ///   ``-b_w omega_i`` against its rolling rate
    /// - ``yaw_friction`` = 0 N m s/rad (>= 0): Viscous yaw friction ``b_a``: a torque
    ///   ``-b_a alpha_dot`` about the vertical
    ///
    /// Also: the centre of mass between the wheels, ``|com_y| < half_track`` (else the cart tips over
    /// a wheel).
    // END generated parameter list
    ///
    /// An unphysical value raises ``ValueError`` naming it.
    PyCart(model: Cart<f64>, "Cart") {
        // BEGIN generated constructor (codegen: ballbot_codegen/params.py)
        #[new]
        #[pyo3(signature = (
            *,
            contact = "no_slip",
            mass = 2.0,
            inertia = 0.02,
            com_x = 0.03,
            com_y = 0.0,
            half_track = 0.1,
            wheel_radius = 0.035,
            wheel_friction = 0.0,
            yaw_friction = 0.0,
        ))]
        #[allow(clippy::too_many_arguments)]
        fn new(
            contact: &str,
            mass: f64,
            inertia: f64,
            com_x: f64,
            com_y: f64,
            half_track: f64,
            wheel_radius: f64,
            wheel_friction: f64,
            yaw_friction: f64,
        ) -> PyResult<Self> {
            Self::build(
                contact,
                [
                    mass,
                    inertia,
                    com_x,
                    com_y,
                    half_track,
                    wheel_radius,
                    wheel_friction,
                    yaw_friction,
                ],
            )
        }
        // END generated constructor

        /// The parameters as a dict of keyword name to value (SI units).
        #[getter]
        fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            as_dict(py, &CartParams::<f64>::NAMES, &self.model.params().to_array())
        }

        /// ``"no_slip"`` or ``"free"``.
        #[getter]
        fn contact(&self) -> &'static str {
            contact_name(self.model.contact())
        }

        /// A state rolling without slip: heading ``alpha`` (rad), axle
        /// centre ``(x, y)`` (m), ``forward_speed`` (m/s), ``turn_rate`` (rad/s).
        #[staticmethod]
        #[pyo3(signature = (alpha = 0.0, x = 0.0, y = 0.0, forward_speed = 0.0, turn_rate = 0.0))]
        fn rolling<'py>(
            py: Python<'py>,
            alpha: f64,
            x: f64,
            y: f64,
            forward_speed: f64,
            turn_rate: f64,
        ) -> Bound<'py, numpy::PyArray1<f64>> {
            array1(py, &CartState::rolling(alpha, x, y, forward_speed, turn_rate).to_array())
        }

        /// Kinetic energy (J); the cart has no potential energy.
        fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
            Ok(self.model.kinetic_energy(&vector::<STATES>(x, "x")?))
        }

        /// Rolling rates of wheels 1 (right) and 2 (left) (rad/s).
        fn wheel_speeds<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
        ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
            Ok(array1(py, &self.model.wheel_speeds(&vector::<STATES>(x, "x")?)))
        }

        /// The affine form ``x_dot = f(x) + g(x) tau``: ``(f, g)`` at ``x``,
        /// ``f`` (6,) and ``g`` (6, 2).
        fn affine<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
        ) -> PyResult<Affine<'py>> {
            let x = vector::<STATES>(x, "x")?;
            let g = self.model.input_gain(&x);
            Ok((array1(py, &self.model.drift(&x)), crate::convert::array2(py, &g)?))
        }

        /// Pickling and copying rebuild the model from its contact and parameters.
        fn __getnewargs_ex__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
            let kwargs = self.params(py)?;
            kwargs.set_item("contact", self.contact())?;
            Ok((PyTuple::empty(py), kwargs))
        }
    }
}

impl PyCart {
    /// The cart of the contact model named `contact` and the parameters in
    /// `CartParams::to_array` order.
    fn build(contact: &str, scalars: [f64; PARAM_LEN]) -> PyResult<Self> {
        let contact = match contact {
            "no_slip" => ContactModel::NoSlip,
            "free" => ContactModel::Free,
            other => {
                return Err(PyValueError::new_err(format!(
                    "contact must be \"no_slip\" or \"free\", got {other:?}"
                )))
            }
        };
        let model = Cart::new(CartParams::from_array(&scalars), contact)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { model })
    }
}

impl Model<STATES, INPUTS> for Cart<f64> {
    fn state_names(&self) -> &'static [&'static str; STATES] {
        &STATE_NAMES
    }
}

impl ModelClass for PyCart {
    fn methods(&self) -> &dyn Methods {
        &self.model
    }
}

crate::impl_methods!(impl<> for Cart<f64>, STATES, INPUTS);
