//! `lqr` and `dlqr`: the core's Riccati solvers on numpy matrices.

use ballbot_core::control::{dlqr as core_dlqr, lqr as core_lqr, RiccatiError, RiccatiSolution};
use ballbot_core::linalg::Mat;
use numpy::ndarray::ArrayViewD;
use numpy::prelude::*;
use numpy::{PyArray2, PyReadonlyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use super::sizes::{with_sizes, SizedOp};
use crate::convert::{check_shape, matrix_from_view, pair, real_array};

/// Continuous (`x_dot = A x + B u`) or discrete (`x[k+1] = A x[k] + B u[k]`) time.
#[derive(Clone, Copy)]
enum Time {
    Continuous,
    Discrete,
}

/// The LQR problem with its matrices read but not yet sized.
struct Lqr<'a> {
    time: Time,
    a: ArrayViewD<'a, f64>,
    b: ArrayViewD<'a, f64>,
    q: ArrayViewD<'a, f64>,
    r: ArrayViewD<'a, f64>,
    n: Option<ArrayViewD<'a, f64>>,
}

impl SizedOp for Lqr<'_> {
    type Output = (Vec<Vec<f64>>, Vec<Vec<f64>>);

    fn run<const N: usize, const M: usize>(self) -> PyResult<Self::Output> {
        let a: Mat<f64, N, N> = matrix_from_view(&self.a, "A")?;
        let b: Mat<f64, N, M> = matrix_from_view(&self.b, "B")?;
        let q: Mat<f64, N, N> = matrix_from_view(&self.q, "Q")?;
        let r: Mat<f64, M, M> = matrix_from_view(&self.r, "R")?;
        let n: Option<Mat<f64, N, M>> = self.n.as_ref().map(|n| matrix_from_view(n, "N")).transpose()?;
        let solution: Result<RiccatiSolution<f64, N, M>, RiccatiError> = match self.time {
            Time::Continuous => core_lqr(&a, &b, &q, &r, n.as_ref()),
            Time::Discrete => core_dlqr(&a, &b, &q, &r, n.as_ref()),
        };
        let s = solution.map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok((s.k.iter().map(|row| row.to_vec()).collect(), s.x.iter().map(|row| row.to_vec()).collect()))
    }
}

fn lqr_common<'py>(
    py: Python<'py>,
    time: Time,
    matrices: [&Bound<'py, PyAny>; 4],
    cross: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    let [a, b, q, r] = matrices;
    let arrays: [PyReadonlyArrayDyn<'py, f64>; 4] =
        [real_array(a, "A")?, real_array(b, "B")?, real_array(q, "Q")?, real_array(r, "R")?];
    let cross = cross.map(|n| real_array(n, "N")).transpose()?;
    let a_shape = arrays[0].shape();
    check_shape("A", a_shape, &[None, None])?;
    let states = a_shape[0];
    check_shape("A", a_shape, &[Some(states), Some(states)])?;
    check_shape("B", arrays[1].shape(), &[Some(states), None])?;
    let inputs = arrays[1].shape()[1];
    let [a, b, q, r] = arrays.each_ref().map(|m| m.as_array());
    let op = Lqr { time, a, b, q, r, n: cross.as_ref().map(|n| n.as_array()) };
    let (k, x) = with_sizes(states, inputs, op)?;
    let to_array =
        |m: Vec<Vec<f64>>| PyArray2::from_vec2(py, &m).map_err(|e| PyValueError::new_err(e.to_string()));
    pair(py, to_array(k)?.into_any(), to_array(x)?.into_any())
}

/// Continuous-time LQR: the gain ``K`` of ``u = -K x`` minimising
/// ``integral of x'Qx + u'Ru + 2x'Nu`` for ``dx/dt = A x + B u``, and the
/// stabilising solution ``S`` of the Riccati equation. Returns ``(K, S)``.
///
/// Solved by the core's structure-preserving doubling algorithm; up to 12
/// states and 6 inputs. Raises ``ValueError`` naming a matrix of the wrong
/// shape, a non-symmetric ``Q`` or ``R``, an ``R`` that is not positive
/// definite, or a problem without a stabilising solution.
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, N = None))]
#[allow(non_snake_case)]
pub fn lqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    N: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    lqr_common(py, Time::Continuous, [A, B, Q, R], N)
}

/// Discrete-time LQR for ``x[k+1] = A x[k] + B u[k]`` minimising
/// ``sum of x'Qx + u'Ru + 2x'Nu``; returns ``(K, S)`` as ``lqr`` does.
#[pyfunction]
#[pyo3(signature = (A, B, Q, R, N = None))]
#[allow(non_snake_case)]
pub fn dlqr<'py>(
    py: Python<'py>,
    A: &Bound<'py, PyAny>,
    B: &Bound<'py, PyAny>,
    Q: &Bound<'py, PyAny>,
    R: &Bound<'py, PyAny>,
    N: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyTuple>> {
    lqr_common(py, Time::Discrete, [A, B, Q, R], N)
}
