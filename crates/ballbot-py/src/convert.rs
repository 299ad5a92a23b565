//! Conversions between Python array-likes and the core's fixed-size arrays.
//!
//! Inputs may be float64 arrays of any layout, arrays of another real dtype
//! (cast safely to float64), or nested sequences of numbers. Anything else
//! raises `TypeError`; a wrong shape raises `ValueError` naming the shape
//! that was expected.

use numpy::ndarray::ArrayViewD;
use numpy::prelude::*;
use numpy::{BorrowError, PyArray1, PyArray2, PyArrayDyn, PyReadonlyArrayDyn, PyUntypedArray};
use pyo3::exceptions::{PyMemoryError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

/// `(2, 3)` for a shape, `(n, 10)` with `n` for a free first dimension.
pub(crate) fn shape_str(shape: &[Option<usize>]) -> String {
    let dims: Vec<String> =
        shape.iter().map(|d| d.map_or_else(|| "n".to_string(), |d| d.to_string())).collect();
    match dims.as_slice() {
        [one] => format!("({one},)"),
        _ => format!("({})", dims.join(", ")),
    }
}

/// `(3, 4)` for an array's shape.
pub(crate) fn actual_shape(shape: &[usize]) -> String {
    shape_str(&shape.iter().map(|&d| Some(d)).collect::<Vec<_>>())
}

use ballbot_core::display::Num;

/// The `ValueError` of an array `name` that another call is writing: a
/// `step_batch(..., out=...)` running without the GIL on another thread
/// (numpy's borrow checking tells).
pub(crate) fn in_use(name: &str) -> PyErr {
    PyValueError::new_err(format!(
        "{name} is in use by another call that writes it (a step_batch with out= on another thread?); \
         give each thread its own array"
    ))
}

/// A read-only view of a float64 array, or the error of one in use.
pub(crate) fn read<'py>(
    a: &Bound<'py, PyArrayDyn<f64>>,
    name: &str,
) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    a.try_readonly().map_err(|e| match e {
        BorrowError::AlreadyBorrowed => in_use(name),
        _ => PyValueError::new_err(format!("{name} cannot be read: {e}")),
    })
}

/// `obj` as a float64 array, cast from another real dtype if needed.
pub(crate) fn real_array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<PyReadonlyArrayDyn<'py, f64>> {
    if let Ok(a) = obj.cast::<PyArrayDyn<f64>>() {
        return read(a, name);
    }
    let py = obj.py();
    let array = match obj.cast::<PyUntypedArray>() {
        Ok(a) => a.clone(),
        Err(_) => {
            let np = py.import("numpy")?;
            let converted = np.call_method1("asarray", (obj,)).map_err(|e| {
                PyTypeError::new_err(format!("{name} must be a real array or a sequence of numbers: {e}"))
            })?;
            converted.cast_into::<PyUntypedArray>()?
        }
    };
    let dtype = array.dtype();
    // Booleans, integers and floats cast to float64; complex numbers,
    // strings and objects do not.
    if !matches!(dtype.kind(), b'b' | b'i' | b'u' | b'f') || dtype.itemsize() > 8 {
        return Err(PyTypeError::new_err(format!(
            "{name} must be a real (float64) array, got dtype {dtype}"
        )));
    }
    let cast = array.call_method1("astype", ("float64",))?;
    read(&cast.cast_into::<PyArrayDyn<f64>>()?, name)
}

/// Checks that `shape` matches `want` (`None` = any length).
pub(crate) fn check_shape(name: &str, shape: &[usize], want: &[Option<usize>]) -> PyResult<()> {
    let ok = shape.len() == want.len() && shape.iter().zip(want).all(|(s, w)| w.is_none_or(|w| w == *s));
    if ok {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must have shape {}, got {}",
            shape_str(want),
            actual_shape(shape)
        )))
    }
}

/// A vector of exactly `N` numbers.
pub(crate) fn vector<const N: usize>(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<[f64; N]> {
    let a = real_array(obj, name)?;
    let view = a.as_array();
    check_shape(name, view.shape(), &[Some(N)])?;
    Ok(core::array::from_fn(|i| view[[i]]))
}

/// An `R x C` matrix from a view whose shape is not yet checked.
pub(crate) fn matrix_from_view<const R: usize, const C: usize>(
    view: &ArrayViewD<'_, f64>,
    name: &str,
) -> PyResult<[[f64; C]; R]> {
    check_shape(name, view.shape(), &[Some(R), Some(C)])?;
    Ok(core::array::from_fn(|i| core::array::from_fn(|j| view[[i, j]])))
}

/// A finite, positive number.
pub(crate) fn positive(name: &str, value: f64) -> PyResult<f64> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(PyValueError::new_err(format!("{name} must be positive and finite, got {}", Num(value))))
    }
}

/// An empty vector with room for `len` items, or `MemoryError` naming `what`.
pub(crate) fn try_vec<T>(len: usize, what: &str) -> PyResult<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(len).map_err(|_| {
        let bytes = len as f64 * core::mem::size_of::<T>() as f64;
        PyMemoryError::new_err(format!("cannot allocate {} bytes for {what}", Num(bytes)))
    })?;
    Ok(v)
}

/// A new 1-D array.
pub(crate) fn array1<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// A new 2-D array from fixed-size rows.
pub(crate) fn array2<'py, const C: usize>(
    py: Python<'py>,
    rows: &[[f64; C]],
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), C])
}

/// A `(a, b)` tuple of two arrays.
pub(crate) fn pair<'py>(
    py: Python<'py>,
    a: Bound<'py, PyAny>,
    b: Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, [a, b])
}

/// The file path `value` gives (a ``str``, ``bytes`` or ``os.PathLike``,
/// as ``os.fspath`` takes it; bytes decoded as ``os.fsdecode`` does); a
/// ``TypeError`` naming `what` for anything else.
pub(crate) fn fs_path(value: &Bound<'_, PyAny>, what: &str) -> PyResult<std::path::PathBuf> {
    let os = value.py().import("os")?;
    let path = os.call_method1("fspath", (value,)).map_err(|_| {
        let kind = value.get_type().name().map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyTypeError::new_err(format!("{what}: expected a path (str, bytes or os.PathLike), got {kind}"))
    })?;
    let text: String = os.call_method1("fsdecode", (path,))?.extract()?;
    Ok(text.into())
}
