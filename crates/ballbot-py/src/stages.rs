//! The stages between the plant and the controller, from Python: the DC
//! motor that `simulate(motor=...)` drives each wheel through.

use std::path::PathBuf;

use ballbot_core::display::Num;
use ballbot_core::sim::actuators::{DcMotor, DcMotors, DriveMode};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::robots::load;

/// A geared DC motor behind its driver, the same on every wheel (the
/// numbers of a robot file's ``[motor]`` table, SI units, at the wheel
/// unless named otherwise): ``torque_constant`` (N m/A at the motor, also
/// its back-EMF constant, V s/rad), ``resistance`` (ohm), ``gear_ratio``
/// (motor turns per wheel turn), ``gear_efficiency`` (0 to 1),
/// ``current_limit`` (A) and ``voltage_limit`` (V, the supply; ``inf`` for
/// none), ``viscous_friction`` (N m s/rad), ``coulomb_friction`` (N m) and
/// ``friction_speed`` (rad/s, its smoothing), and ``drive``: ``"current"``
/// (a fast current loop) or ``"voltage"`` (set at each sample and held).
/// A number that describes no motor raises ``ValueError`` naming it.
#[pyclass(name = "DcMotor", module = "ballbot", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyDcMotor {
    pub(crate) motors: DcMotors<f64>,
}

fn drive_mode(drive: &str) -> PyResult<DriveMode> {
    match drive {
        "current" => Ok(DriveMode::Current),
        "voltage" => Ok(DriveMode::Voltage),
        other => {
            Err(PyValueError::new_err(format!("drive must be \"current\" or \"voltage\", got {other:?}")))
        }
    }
}

fn checked(motor: DcMotor<f64>, mode: DriveMode) -> PyResult<PyDcMotor> {
    motor
        .validate()
        .map_err(|e| PyValueError::new_err(format!("{} = {}: {}", e.field, Num(e.value), e.reason)))?;
    Ok(PyDcMotor { motors: DcMotors { motor, mode } })
}

#[pymethods]
impl PyDcMotor {
    #[new]
    #[pyo3(signature = (
        *,
        torque_constant,
        resistance,
        gear_ratio,
        gear_efficiency = 1.0,
        current_limit = f64::INFINITY,
        voltage_limit = f64::INFINITY,
        viscous_friction = 0.0,
        coulomb_friction = 0.0,
        friction_speed = 0.1,
        drive = "current",
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        torque_constant: f64,
        resistance: f64,
        gear_ratio: f64,
        gear_efficiency: f64,
        current_limit: f64,
        voltage_limit: f64,
        viscous_friction: f64,
        coulomb_friction: f64,
        friction_speed: f64,
        drive: &str,
    ) -> PyResult<Self> {
        let motor = DcMotor {
            torque_constant,
            resistance,
            gear_ratio,
            gear_efficiency,
            current_limit,
            voltage_limit,
            viscous_friction,
            coulomb_friction,
            friction_speed,
        };
        checked(motor, drive_mode(drive)?)
    }

    /// The motor of the robot file's ``[motor]`` table (a shipped name or
    /// a path), driven as ``drive`` says; ``ValueError`` for a robot
    /// without one.
    #[staticmethod]
    #[pyo3(signature = (name_or_path, drive = "current"))]
    fn from_robot(name_or_path: PathBuf, drive: &str) -> PyResult<Self> {
        let robot = load(&name_or_path)?;
        let motor = robot
            .motor
            .ok_or_else(|| PyValueError::new_err(format!("robot `{}` has no [motor] table", robot.name)))?;
        checked(motor, drive_mode(drive)?)
    }

    /// The numbers as a dict, in the robot file's order, and ``drive``.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, value) in DcMotor::<f64>::NAMES.iter().zip(self.motors.motor.to_array()) {
            d.set_item(*name, value)?;
        }
        d.set_item("drive", self.drive())?;
        Ok(d)
    }

    /// ``"current"`` or ``"voltage"``.
    #[getter]
    fn drive(&self) -> &'static str {
        match self.motors.mode {
            DriveMode::Current => "current",
            DriveMode::Voltage => "voltage",
        }
    }

    /// The stall torque at the wheel with the supply across the motor,
    /// within the current limit (N m).
    #[getter]
    fn stall_torque(&self) -> f64 {
        self.motors.motor.stall_torque()
    }

    fn __repr__(&self) -> String {
        let m = &self.motors.motor;
        format!(
            "DcMotor(torque_constant={}, resistance={}, gear_ratio={}, gear_efficiency={}, current_limit={}, \
             voltage_limit={}, viscous_friction={}, coulomb_friction={}, friction_speed={}, drive={:?})",
            Num(m.torque_constant),
            Num(m.resistance),
            Num(m.gear_ratio),
            Num(m.gear_efficiency),
            Num(m.current_limit),
            Num(m.voltage_limit),
            Num(m.viscous_friction),
            Num(m.coulomb_friction),
            Num(m.friction_speed),
            self.drive()
        )
    }
}
