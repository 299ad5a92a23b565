//! The vector instruction set of this process's batches, for Python: the
//! batch engine's choice ([`ballbot_batch::simd`]), read when the module is
//! imported.

use ballbot_batch::simd::{chosen, Isa};
use pyo3::exceptions::PyImportError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// [`chosen`], its error as Python's `ImportError` (which importing the
/// module raises).
pub fn chosen_py() -> PyResult<Isa> {
    chosen().map_err(PyImportError::new_err)
}

/// The vector instruction set batch stepping uses: a dict of `lanes`
/// (robots per evaluation), `isa` (its name) and `detected` (the names of
/// every set this CPU has, narrowest first; each a value of the
/// environment variable `BALLBOT_SIMD`, read when the module was imported).
#[pyfunction]
pub fn simd(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let isa = chosen_py()?;
    let info = PyDict::new(py);
    info.set_item("lanes", isa.lanes())?;
    info.set_item("isa", isa.name())?;
    info.set_item("detected", Isa::detected().iter().map(|i| i.name()).collect::<Vec<_>>())?;
    Ok(info)
}
