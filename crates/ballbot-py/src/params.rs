//! The model classes' parameters as Python dicts, and overrides of them by keyword name.

use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `defaults` with the keyword arguments `kwargs` applied by name; an
/// unknown name raises `TypeError` listing the known ones and `also`, the
/// keywords the caller took out of `kwargs` before.
pub(crate) fn from_kwargs(
    class: &str,
    names: &[&str],
    also: &[&str],
    mut values: Vec<f64>,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<f64>> {
    if let Some(kwargs) = kwargs {
        for (key, value) in kwargs.iter() {
            let key: String = key.extract()?;
            let Some(i) = names.iter().position(|n| *n == key) else {
                return Err(PyTypeError::new_err(format!(
                    "{class}() got an unexpected keyword argument '{key}'; parameters: {}",
                    names.iter().chain(also).copied().collect::<Vec<_>>().join(", ")
                )));
            };
            values[i] = value.extract().map_err(|_| {
                let kind = value.get_type().name().map_or_else(|_| "?".to_string(), |n| n.to_string());
                PyTypeError::new_err(format!("{class}() argument '{key}' must be a number, got {kind}"))
            })?;
        }
    }
    Ok(values)
}

/// The dict `{name: value}`.
pub(crate) fn as_dict<'py>(py: Python<'py>, names: &[&str], values: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, value) in names.iter().zip(values) {
        dict.set_item(*name, *value)?;
    }
    Ok(dict)
}
