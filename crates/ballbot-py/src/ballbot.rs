//! The physical omniwheel ballbot, with any wheel count from
//! [`MIN_WHEELS`] to [`MAX_WHEELS`], as a Python class.
//!
//! The wheel count is a type parameter of the core model; the class holds
//! the model chosen at run time behind [`Robot`], built by
//! `with_wheel_count!`, so every method runs the core monomorphised for
//! that count.

use ballbot_core::display::Num;
use ballbot_core::generated::ballbot::PARAM_LEN;
use ballbot_core::models::ballbot::{MAX_WHEELS, MIN_WHEELS, STATES, STATE_NAMES};
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams, ParamError};
use numpy::prelude::*;
use numpy::PyArray1;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::control::{build_mpc, design_pid, AnyMpc, AnyPid, MpcArgs, PidDesign};
use crate::convert::{array1, check_shape, real_array, vector};
use crate::episodes::{episodes, AnyEpisodes, Task};
use crate::model::{Methods, ModelClass};
use crate::params::{as_dict, from_kwargs};
use crate::sensor_batch::{sensor_rows, Rows};
use crate::stages::{PyEncoders, PyImu};
use crate::wrapped::Model;

/// The default robot of `docs/model.md`, the constructor's defaults.
fn defaults() -> BallbotParams<f64> {
    BallbotParams::default()
}

/// A core ballbot of any wheel count, with what the Python class needs
/// beyond [`Methods`].
pub trait Robot: Send + Sync {
    /// The model behind the common methods.
    fn methods(&self) -> &dyn Methods;
    /// The scalar parameters, in `BallbotParams::NAMES` order.
    fn scalars(&self) -> [f64; PARAM_LEN];
    /// The wheel azimuths (rad), one per wheel.
    fn azimuths(&self) -> &[f64];
    /// Whether the wheel set is balanced (upright rest at zero torque).
    fn is_balanced(&self) -> bool;
    /// The rest state at `heading` (rad) that zero torques hold.
    fn trim(&self, heading: f64) -> [f64; STATES];
    /// Kinetic and potential energy (J) of the state `x`.
    fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)>;
    /// Wheel spin rates (rad/s) at the state `x`.
    fn wheel_speeds<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>>;
    /// A PID balance controller designed on this robot; `None` if its
    /// wheels cannot act on all three angles.
    fn design_pid(&self, design: PidDesign) -> Option<Box<dyn AnyPid>>;
    /// An MPC on this robot ([`crate::control::build_mpc`]).
    fn mpc(&self, args: MpcArgs) -> PyResult<Box<dyn AnyMpc>>;
    /// `size` robots stepped together with `imu` and `encoders`
    /// ([`crate::sensor_batch::sensor_rows`]).
    fn sensor_rows(
        &self,
        imu: &PyImu,
        encoders: &PyEncoders,
        steps: (f64, usize),
        size: usize,
    ) -> PyResult<Box<dyn Rows>>;
    /// `size` robots doing `task` ([`crate::episodes::episodes`]).
    fn episodes(
        &self,
        task: Task,
        steps: (f64, usize),
        sensors: Option<(&PyImu, &PyEncoders)>,
        size: usize,
    ) -> PyResult<Box<dyn AnyEpisodes>>;
}

impl<const W: usize> Robot for Ballbot<f64, W> {
    fn methods(&self) -> &dyn Methods {
        self
    }
    fn scalars(&self) -> [f64; PARAM_LEN] {
        self.params().to_array()
    }
    fn azimuths(&self) -> &[f64] {
        &self.params().wheel_azimuths
    }
    fn is_balanced(&self) -> bool {
        Ballbot::is_balanced(self)
    }
    fn trim(&self, heading: f64) -> [f64; STATES] {
        Ballbot::trim(self, heading).to_array()
    }
    fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        Ok(Ballbot::energy(self, &vector::<STATES>(x, "x")?))
    }
    fn wheel_speeds<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(array1(py, &Ballbot::wheel_speeds(self, &vector::<STATES>(x, "x")?)))
    }
    fn design_pid(&self, design: PidDesign) -> Option<Box<dyn AnyPid>> {
        design_pid::<_, W>(self, design)
    }
    fn mpc(&self, args: MpcArgs) -> PyResult<Box<dyn AnyMpc>> {
        build_mpc(self, args)
    }
    fn sensor_rows(
        &self,
        imu: &PyImu,
        encoders: &PyEncoders,
        steps: (f64, usize),
        size: usize,
    ) -> PyResult<Box<dyn Rows>> {
        sensor_rows(self, imu, encoders, steps, size)
    }
    fn episodes(
        &self,
        task: Task,
        steps: (f64, usize),
        sensors: Option<(&PyImu, &PyEncoders)>,
        size: usize,
    ) -> PyResult<Box<dyn AnyEpisodes>> {
        episodes(self, task, steps, sensors, size)
    }
}

crate::impl_methods!(impl<const W: usize> for Ballbot<f64, W>, STATES, W);

/// Why a robot could not be built.
pub enum BuildError {
    /// No model for this many wheels.
    WheelCount(usize),
    /// The core rejected a parameter.
    Param(ParamError),
}

impl BuildError {
    /// The `ValueError` of a robot whose wheel set was given as
    /// `wheel_azimuths_deg = degrees`.
    pub fn to_py(&self, degrees: &[f64]) -> PyErr {
        let shown = shown(degrees);
        PyValueError::new_err(match self {
            Self::WheelCount(n) => format!(
                "wheel_azimuths_deg = {shown} has {n} entries; a ballbot has {MIN_WHEELS} to {MAX_WHEELS} \
                 wheels, one azimuth each"
            ),
            Self::Param(e) if e.field == "wheel_azimuths" => match e.wheel {
                Some(i) => format!(
                    "invalid wheel_azimuths_deg = {shown}: wheel {i} ({} deg) {}",
                    Num(degrees.get(i - 1).copied().unwrap_or_else(|| e.value.to_degrees())),
                    e.reason
                ),
                None => format!("invalid wheel_azimuths_deg = {shown}: {e}"),
            },
            Self::Param(e) => e.to_string(),
        })
    }
}

/// A wheel set (deg) for a message: every entry of a set of up to one more
/// than [`MAX_WHEELS`], the first ones of a longer one.
fn shown(degrees: &[f64]) -> String {
    let most = MAX_WHEELS + 1;
    if degrees.len() <= most {
        return format!("{degrees:?}");
    }
    let first: Vec<String> = degrees[..most].iter().map(|d| format!("{d:?}")).collect();
    format!("[{}, ...]", first.join(", "))
}

/// The core ballbot with the scalar parameters `scalars` (in
/// `BallbotParams::NAMES` order) and wheels at `azimuths` (rad).
pub fn build(scalars: &[f64; PARAM_LEN], azimuths: &[f64]) -> Result<Box<dyn Robot>, BuildError> {
    with_wheel_count!(azimuths.len(), W => {
        let params = BallbotParams::<f64, W>::from_parts(scalars, core::array::from_fn(|i| azimuths[i]));
        Ballbot::new(params).map(|m| Box::new(m) as Box<dyn Robot>).map_err(BuildError::Param)
    }, else Err(BuildError::WheelCount(azimuths.len())))
}

/// A wheel set given in degrees: a 1-D array-like of real numbers, at
/// most [`MAX_WHEELS`] of them (a longer one is refused before it is copied).
pub fn degrees_arg(value: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let a = real_array(value, "wheel_azimuths_deg")?;
    check_shape("wheel_azimuths_deg", a.shape(), &[None])?;
    let view = a.as_array();
    if view.len() > MAX_WHEELS {
        // One more than a message shows, so that it ends in "...".
        let first: Vec<f64> = view.iter().take(MAX_WHEELS + 2).copied().collect();
        return Err(BuildError::WheelCount(view.len()).to_py(&first));
    }
    Ok(view.iter().copied().collect())
}

/// The robot of `scalars` and the wheel set `degrees`, or the
/// `ValueError` naming what is wrong.
pub fn build_deg(scalars: &[f64; PARAM_LEN], degrees: &[f64]) -> PyResult<Box<dyn Robot>> {
    let radians: Vec<f64> = degrees.iter().map(|d| d.to_radians()).collect();
    build(scalars, &radians).map_err(|e| e.to_py(degrees))
}

crate::model_class! {
    /// The omniwheel ballbot: a body balancing on a ball that rolls
    /// without slip or spin, driven by 3 to 6 omniwheels pressed on the
    /// ball at the contact zenith, in the body's x-y plane at the azimuths
    /// ``wheel_azimuths_deg`` (deg, from +x toward +y). The default is the
    /// thesis's four wheels (1 on the body's +y axis, 2 on +x, 3 on -y, 4
    /// on -x); ``Ballbot.from_robot(name)`` builds a robot of
    /// ``ballbot.robots()``.
    ///
    /// State ``x`` (10,): ``(x, y, psi_x, psi_y, psi_z)`` -- the ball
    /// centre on the floor (m), the body's two tilts and its heading (rad,
    /// orientation ``Rx(psi_x) Ry(psi_y) Rz(psi_z)``) -- then their rates
    /// (m/s, rad/s). Input ``tau`` ``(INPUT_SIZE,)``: the wheel torques (N
    /// m), one per wheel in the order of the azimuths.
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
    /// The wheel set: ``wheel_azimuths_deg``, a sequence of 3 to 6
    /// distinct azimuths (deg) whose directions span the plane; default
    /// (90, 0, 270, 180).
    ///
    /// The inertias are independent parameters: changing a mass does not
    /// rescale them. An unphysical value raises ``ValueError`` naming it
    /// (and the wheel, for an azimuth).
    ///
    /// A wheel set whose centroid is off the body axis (irregular
    /// azimuths) has no upright equilibrium at zero torque: ``trim()`` is
    /// the rest state that holds, where to linearise it.
    PyBallbot(robot: Box<dyn Robot>, "Ballbot") {
        // BEGIN generated constructor (codegen: ballbot_codegen/params.py)
        #[new]
        #[pyo3(signature = (
            *,
            wheel_azimuths_deg = None,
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
            wheel_azimuths_deg: Option<&Bound<'_, PyAny>>,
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
                wheel_azimuths_deg,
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

        /// The robot ``name_or_path`` of ``ballbot.robots()`` (or the robot
        /// file at that path, relative to the working directory) with
        /// ``overrides`` of its parameters by keyword name, as for the
        /// constructor (``wheel_azimuths_deg`` among them; None keeps the
        /// robot's wheels).
        ///
        /// An unknown keyword raises ``TypeError`` listing the parameters; an
        /// unphysical value ``ValueError`` naming it (and the wheel); an
        /// unknown name ``ValueError`` listing the shipped robots; a missing
        /// file ``FileNotFoundError``; a malformed file ``ValueError`` naming
        /// the file, key and rule.
        #[staticmethod]
        #[pyo3(signature = (name_or_path, **overrides))]
        fn from_robot(name_or_path: std::path::PathBuf, overrides: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
            let robot = crate::robots::load(&name_or_path)?;
            let mut degrees = None;
            let overrides = overrides.map(|o| o.copy()).transpose()?;
            if let Some(o) = &overrides {
                // None, as in the constructor, keeps the robot's own wheels.
                if let Some(value) = o.get_item(AZIMUTHS_KEYWORD)? {
                    degrees = (!value.is_none()).then(|| degrees_arg(&value)).transpose()?;
                    o.del_item(AZIMUTHS_KEYWORD)?;
                }
            }
            let names = &BallbotParams::<f64>::NAMES;
            let v = from_kwargs("Ballbot.from_robot", names, &[AZIMUTHS_KEYWORD], robot.scalars.to_vec(), overrides.as_ref())?;
            let scalars = core::array::from_fn(|i| v[i]);
            let robot = match degrees {
                Some(degrees) => build_deg(&scalars, &degrees)?,
                None => build(&scalars, &robot.azimuths).map_err(|e| e.to_py(&robot.azimuths_deg()))?,
            };
            Ok(Self { robot })
        }

        /// The parameters as a dict of keyword name to value (SI units);
        /// the wheel set is ``wheel_azimuths``.
        #[getter]
        fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
            as_dict(py, &BallbotParams::<f64>::NAMES, &self.robot.scalars())
        }

        /// The wheel azimuths ``(INPUT_SIZE,)`` (rad), in wheel order.
        #[getter]
        fn wheel_azimuths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
            array1(py, self.robot.azimuths())
        }

        /// True for a balanced wheel set (equally spaced wheels: the upright
        /// at rest is an equilibrium at zero torque).
        #[getter]
        fn is_balanced(&self) -> bool {
            self.robot.is_balanced()
        }

        /// The rest state ``(STATE_SIZE,)`` at ``heading`` (rad) that zero
        /// torques hold: upright for a balanced wheel set, else tilted so
        /// that the centre of mass of body and wheels is over the ball
        /// centre. Linearise an irregular robot here.
        #[pyo3(signature = (heading = 0.0))]
        fn trim<'py>(&self, py: Python<'py>, heading: f64) -> PyResult<Bound<'py, PyArray1<f64>>> {
            if !heading.is_finite() {
                return Err(PyValueError::new_err(format!("heading must be finite, got {}", Num(heading))));
            }
            Ok(array1(py, &self.robot.trim(heading)))
        }

        /// Kinetic and potential energy ``(T, V)`` (J) of state ``x``; with
        /// zero torque and no friction ``T + V`` is conserved.
        fn energy(&self, x: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
            self.robot.energy(x)
        }

        /// Spin rates of the wheels relative to the body ``(INPUT_SIZE,)``
        /// (rad/s) at state ``x``, in wheel order.
        fn wheel_speeds<'py>(
            &self,
            py: Python<'py>,
            x: &Bound<'py, PyAny>,
        ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
            self.robot.wheel_speeds(py, x)
        }

        /// Rebuilds a robot from its ``params`` and ``wheel_azimuths``
        /// (rad) exactly, for pickling and copying.
        #[staticmethod]
        fn _restore(params: &Bound<'_, PyDict>, wheel_azimuths: Vec<f64>) -> PyResult<Self> {
            let defaults = defaults().to_array().to_vec();
            let v = from_kwargs("Ballbot", &BallbotParams::<f64>::NAMES, &[], defaults, Some(params))?;
            let robot = build(&core::array::from_fn(|i| v[i]), &wheel_azimuths)
                .map_err(|e| e.to_py(&wheel_azimuths.iter().map(|r| r.to_degrees()).collect::<Vec<_>>()))?;
            Ok(Self { robot })
        }

        /// Pickling and copying rebuild the model from its parameters and
        /// wheel set, bit for bit.
        fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyTuple>)> {
            let py = slf.py();
            let this = slf.get();
            let args = (this.params(py)?, this.robot.azimuths().to_vec()).into_pyobject(py)?;
            Ok((slf.get_type().getattr("_restore")?, args))
        }

        fn __repr__(&self) -> String {
            let defaults = defaults();
            let mut changed: Vec<String> = BallbotParams::<f64>::NAMES
                .iter()
                .zip(self.robot.scalars().iter().zip(defaults.to_array()))
                .filter(|(_, (v, d))| v.to_bits() != d.to_bits())
                .map(|(name, (v, _))| format!("{name}={v:?}"))
                .collect();
            let azimuths = self.robot.azimuths();
            let same = |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
            if !same(azimuths, &defaults.wheel_azimuths) {
                let degrees: Vec<f64> = azimuths.iter().map(|r| ballbot_robot::units::degrees(*r)).collect();
                changed.push(format!("wheel_azimuths_deg={degrees:?}"));
            }
            format!("Ballbot({})", changed.join(", "))
        }
    }
}

/// The keyword of the wheel set (deg).
const AZIMUTHS_KEYWORD: &str = "wheel_azimuths_deg";

/// The default wheel set (deg), for messages.
const THESIS_DEG: [f64; ballbot_core::models::ballbot::DEFAULT_WHEELS] =
    ballbot_core::models::ballbot::THESIS_AZIMUTHS_DEG;

impl ModelClass for PyBallbot {
    fn methods(&self) -> &dyn Methods {
        self.robot.methods()
    }
}

impl PyBallbot {
    /// The model of the scalar parameters (in `BallbotParams::to_array`
    /// order) on the wheel set `wheel_azimuths_deg` (default the thesis's).
    fn build(wheel_azimuths_deg: Option<&Bound<'_, PyAny>>, scalars: [f64; PARAM_LEN]) -> PyResult<Self> {
        let robot = match wheel_azimuths_deg {
            None => build(&scalars, &defaults().wheel_azimuths).map_err(|e| e.to_py(&THESIS_DEG))?,
            Some(degrees) => build_deg(&scalars, &degrees_arg(degrees)?)?,
        };
        Ok(Self { robot })
    }

    /// The core model.
    pub fn robot(&self) -> &dyn Robot {
        &*self.robot
    }
}

impl<const W: usize> Model<STATES, W> for Ballbot<f64, W> {
    fn trim_state(&self) -> Option<[f64; STATES]> {
        Some(Ballbot::trim(self, 0.0).to_array())
    }

    fn state_names(&self) -> &'static [&'static str; STATES] {
        &STATE_NAMES
    }

    fn body_centre(&self) -> Option<[f64; 3]> {
        Some([0.0, 0.0, self.params().body_com_height])
    }
}
