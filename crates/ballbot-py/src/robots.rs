//! Robot files from Python: `ballbot.robots()`, `ballbot.robot(...)` and
//! the parameters `Ballbot.from_robot` builds a model from.

use std::path::{Path, PathBuf};

use ballbot_robot::{self as files, Robot};
use ballbot_scenario::stability::unstable_eigenvalue;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::unreadable;

/// The shipped robot named `name_or_path`, else the robot file at that path
/// (relative to the working directory). A name that is neither raises
/// `ValueError` listing the shipped names; a path that cannot be read the
/// `OSError` of why (`FileNotFoundError` for none there, `IsADirectoryError`
/// for a folder); a malformed or
/// unphysical file `ValueError` naming the file, key and rule.
pub fn load(name_or_path: &Path) -> PyResult<Robot> {
    let text = name_or_path.to_str().ok_or_else(|| {
        PyValueError::new_err(format!("the robot path {} is not UTF-8", name_or_path.display()))
    })?;
    files::load(text, Path::new("")).map_err(|e| {
        let message = e.to_string();
        // A shipped robot, or a bare word that is no file: a robot's name
        // (the loader's message lists the shipped ones).
        let named = files::shipped_names().contains(&text)
            || (!text.contains(['/', '\\', '.']) && !name_or_path.exists());
        let unreadable = if named { None } else { unreadable(name_or_path, &message) };
        unreadable.unwrap_or_else(|| PyValueError::new_err(message))
    })
}

/// The description of `robot` as a dict: ``name``, ``wheels``,
/// ``azimuths_deg``, ``zenith_deg``, ``torque_limit`` (N m),
/// ``description``, ``source``, ``unstable_eigenvalue`` (rad/s).
fn describe<'py>(py: Python<'py>, robot: &Robot) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("name", &robot.name)?;
    d.set_item("wheels", robot.wheels())?;
    d.set_item("azimuths_deg", robot.azimuths_deg())?;
    d.set_item("zenith_deg", robot.zenith_deg())?;
    d.set_item("torque_limit", robot.torque_limit)?;
    d.set_item("description", &robot.description)?;
    d.set_item("source", &robot.source)?;
    d.set_item("unstable_eigenvalue", unstable_eigenvalue(robot))?;
    Ok(d)
}

/// The robots shipped with the package (the repository's ``robots/*.toml``),
/// sorted by name, as dicts: ``name``, ``wheels``, ``azimuths_deg`` (deg,
/// from +x toward +y), ``zenith_deg`` (contact zenith, deg),
/// ``torque_limit`` (peak wheel torque, N m), ``description``, ``source``
/// (where the numbers come from), ``unstable_eigenvalue`` (rad/s: how fast
/// the upright robot falls). ``Ballbot.from_robot(name)`` builds one.
#[pyfunction]
pub fn robots(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    let robots = files::shipped().map_err(|e| PyValueError::new_err(e.to_string()))?;
    robots.iter().map(|r| describe(py, r)).collect()
}

/// The description (as in ``robots()``) of the shipped robot
/// ``name_or_path``, else of the robot file at that path (relative to the
/// working directory). An unknown name raises ``ValueError`` listing the
/// shipped ones; a missing file ``FileNotFoundError``; a malformed or
/// unphysical file ``ValueError`` naming the file, key and rule.
#[pyfunction]
pub fn robot<'py>(py: Python<'py>, name_or_path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    describe(py, &load(&name_or_path)?)
}
