//! # ballbot-py
//!
//! The extension module `ballbot._ballbot` behind the Python package
//! `ballbot`: the core's models, integrators and controllers on numpy
//! arrays, batch stepping on every core without the GIL (in the widest
//! vector instructions the CPU has, [`simd`]), and the errors
//! that carry a failed run's outcome. The Python side (`python/ballbot`)
//! re-exports it and adds the Gymnasium environments.
//!
//! The batches themselves are `ballbot-batch`'s. A model class is the core
//! model, its [`wrapped::Model`] impl (with the model's lanes form for
//! batches, `ballbot_batch::Vectorised`) and [`model_class!`],
//! which supplies every method written against the core's traits; see
//! `ballbot.rs`.

pub mod ballbot;
pub mod cart;
pub mod control;
mod convert;
pub mod episodes;
pub mod errors;
pub mod integrator;
pub mod model;
mod params;
pub mod robots;
pub mod scenario;
pub mod sensor_batch;
pub mod signals;
pub mod sim;
pub mod simd;
pub mod stages;
pub mod sweep;
pub mod thesis;
pub mod wrapped;

use pyo3::prelude::*;

/// The PID `design` on `model` if it is a ballbot model class (see
/// [`control::DesignOn`]): here, where the model classes and the
/// controllers both are known, so that neither module knows the other.
fn design_pid_on(
    model: &Bound<'_, PyAny>,
    design: control::PidDesign,
) -> Option<Option<Box<dyn control::AnyPid>>> {
    if let Ok(m) = model.cast::<ballbot::PyBallbot>() {
        Some(m.get().robot().design_pid(design))
    } else if let Ok(m) = model.cast::<thesis::PyThesisBallbot>() {
        Some(control::design_pid::<_, { ballbot_core::models::ballbot::INPUTS }>(m.get().core(), design))
    } else {
        None
    }
}

/// The MPC of `args` on a physical ballbot object; `None` for another.
fn build_mpc_on(
    model: &Bound<'_, PyAny>,
    args: control::MpcArgs,
) -> Option<PyResult<Box<dyn control::AnyMpc>>> {
    model.cast::<ballbot::PyBallbot>().ok().map(|m| m.get().robot().mpc(args))
}

/// The extension module.
#[pymodule]
fn _ballbot(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // Load numpy's C API now: loading it later, on first use, runs Python
    // code that a pending KeyboardInterrupt would break, and rust-numpy
    // panics when it cannot load it.
    numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    // BALLBOT_SIMD is read once, now: a set this CPU lacks fails the import.
    simd::chosen_py()?;
    m.add_class::<ballbot::PyBallbot>()?;
    m.add_class::<thesis::PyThesisBallbot>()?;
    m.add_class::<cart::PyCart>()?;
    m.add_class::<control::StateFeedback>()?;
    m.add_class::<control::PidGains>()?;
    m.add_class::<control::BallbotPid>()?;
    control::set_models(design_pid_on);
    m.add_class::<control::Reference>()?;
    m.add_class::<control::Mpc>()?;
    control::set_mpc_models(build_mpc_on);
    m.add_class::<errors::Outcome>()?;
    m.add_class::<stages::PyDcMotor>()?;
    m.add_class::<stages::PyImu>()?;
    m.add_class::<stages::PyEncoders>()?;
    m.add_class::<stages::PyComplementary>()?;
    m.add_class::<stages::PyKalman>()?;
    m.add_class::<sensor_batch::PySensorBatch>()?;
    m.add_class::<episodes::PyEpisodeBatch>()?;
    m.add("IntegrationError", m.py().get_type::<errors::IntegrationError>())?;
    m.add("ScenarioError", m.py().get_type::<errors::ScenarioError>())?;
    m.add_function(wrap_pyfunction!(control::lqr, m)?)?;
    m.add_function(wrap_pyfunction!(control::dlqr, m)?)?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<scenario::PyPlan>()?;
    m.add_function(wrap_pyfunction!(scenario::run_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::read_log, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(sweep::sweep_local, m)?)?;
    m.add_class::<sweep::PySweep>()?;
    m.add_class::<sweep::PySweepJob>()?;
    m.add_function(wrap_pyfunction!(robots::robots, m)?)?;
    m.add_function(wrap_pyfunction!(robots::robot, m)?)?;
    m.add_function(wrap_pyfunction!(simd::simd, m)?)?;
    Ok(())
}
