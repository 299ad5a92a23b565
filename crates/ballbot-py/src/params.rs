//! The model classes' parameters as Python dicts.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The dict `{name: value}`.
pub(crate) fn as_dict<'py>(py: Python<'py>, names: &[&str], values: &[f64]) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (name, value) in names.iter().zip(values) {
        dict.set_item(*name, *value)?;
    }
    Ok(dict)
}
