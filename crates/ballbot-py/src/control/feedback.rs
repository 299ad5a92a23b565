//! `StateFeedback`: the LQR controller `u = u_ref - K (x - x_ref)`.

use ballbot_core::control::StateFeedback as CoreStateFeedback;
use numpy::ndarray::ArrayViewD;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use super::sizes::{with_sizes, SizedOp};
use crate::convert::{actual_shape, array1, check_shape, real_array};

/// State feedback ``u = u_ref - K (x - x_ref)``: an LQR controller with the
/// gain ``K`` of ``lqr``, regulating to (or holding) the state ``x_ref``.
///
/// ``gain`` has shape ``(inputs, states)``; ``x_ref`` (default zero) one
/// entry per state, ``u_ref`` (default zero) one per input. ``wrapped``
/// names the state that is an angle of a whole turn (for a ballbot the
/// heading, ``robot.STATE_NAMES.index("psi_z")``), whose error is then
/// taken the short way round, in (-pi, pi].
#[pyclass(module = "ballbot", frozen)]
pub struct StateFeedback {
    gain: Vec<Vec<f64>>,
    x_ref: Vec<f64>,
    u_ref: Vec<f64>,
    wrapped: Option<usize>,
}

/// The core controller of a [`StateFeedback`] with its sizes fixed.
pub(super) fn sized_feedback<const N: usize, const M: usize>(
    c: &StateFeedback,
) -> PyResult<CoreStateFeedback<f64, N, M>> {
    let (m, n) = (c.gain.len(), c.x_ref.len());
    if (n, m) != (N, M) {
        return Err(PyValueError::new_err(format!(
            "the StateFeedback gain has shape ({m}, {n}); this model needs ({M}, {N})"
        )));
    }
    let gain = core::array::from_fn(|i| core::array::from_fn(|j| c.gain[i][j]));
    let mut out = CoreStateFeedback::new(gain).with_reference(core::array::from_fn(|j| c.x_ref[j]));
    out.u_ref = core::array::from_fn(|i| c.u_ref[i]);
    out.wrapped = c.wrapped;
    Ok(out)
}

/// `StateFeedback.update` at a state of any supported size.
struct Command<'a> {
    controller: &'a StateFeedback,
    x: ArrayViewD<'a, f64>,
}

impl SizedOp for Command<'_> {
    type Output = Vec<f64>;

    fn run<const N: usize, const M: usize>(self) -> PyResult<Vec<f64>> {
        check_shape("x", self.x.shape(), &[Some(N)])?;
        let x: [f64; N] = core::array::from_fn(|i| self.x[[i]]);
        Ok(sized_feedback::<N, M>(self.controller)?.command(&x).to_vec())
    }
}

#[pymethods]
impl StateFeedback {
    #[new]
    #[pyo3(signature = (gain, x_ref = None, u_ref = None, *, wrapped = None))]
    fn new(
        gain: &Bound<'_, PyAny>,
        x_ref: Option<&Bound<'_, PyAny>>,
        u_ref: Option<&Bound<'_, PyAny>>,
        wrapped: Option<usize>,
    ) -> PyResult<Self> {
        let g = real_array(gain, "gain")?;
        if g.ndim() != 2 {
            return Err(PyValueError::new_err(format!(
                "gain must have shape (inputs, states), got {}",
                actual_shape(g.shape())
            )));
        }
        let (m, n) = (g.shape()[0], g.shape()[1]);
        let reference = |v: Option<&Bound<'_, PyAny>>, name: &str, len: usize| -> PyResult<Vec<f64>> {
            match v {
                None => Ok(vec![0.0; len]),
                Some(v) => {
                    let a = real_array(v, name)?;
                    check_shape(name, a.shape(), &[Some(len)])?;
                    Ok(a.as_array().iter().copied().collect())
                }
            }
        };
        let view = g.as_array();
        let controller = Self {
            gain: (0..m).map(|i| (0..n).map(|j| view[[i, j]]).collect()).collect(),
            x_ref: reference(x_ref, "x_ref", n)?,
            u_ref: reference(u_ref, "u_ref", m)?,
            wrapped,
        };
        if let Some(j) = wrapped.filter(|&j| j >= n) {
            return Err(PyValueError::new_err(format!(
                "wrapped = {j}: the gain has {n} states (0 to {})",
                n - 1
            )));
        }
        let all = controller.gain.iter().flatten().chain(&controller.x_ref).chain(&controller.u_ref);
        if !all.into_iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err("gain, x_ref and u_ref must be finite"));
        }
        with_sizes(n, m, Check)?;
        Ok(controller)
    }

    /// The gain ``K`` ``(inputs, states)``.
    #[getter]
    fn gain<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray2::from_vec2(py, &self.gain).map_err(|e| PyValueError::new_err(e.to_string()))
    }

    /// The reference state.
    #[getter]
    fn x_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.x_ref)
    }

    /// The feed-forward input that holds the reference.
    #[getter]
    fn u_ref<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array1(py, &self.u_ref)
    }

    /// The state whose error wraps to (-pi, pi], if any.
    #[getter]
    fn wrapped(&self) -> Option<usize> {
        self.wrapped
    }

    /// The command at state ``x``; ``t`` (s) and ``dt`` (s) are unused.
    fn update<'py>(
        &self,
        py: Python<'py>,
        t: f64,
        dt: f64,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let _ = (t, dt);
        let xs = real_array(x, "x")?;
        let u =
            with_sizes(self.x_ref.len(), self.u_ref.len(), Command { controller: self, x: xs.as_array() })?;
        Ok(array1(py, &u))
    }

    /// Nothing to forget: state feedback has no internal state.
    fn reset(&self) {}

    fn __repr__(&self) -> String {
        format!("StateFeedback(gain of shape ({}, {}))", self.gain.len(), self.x_ref.len())
    }
}

/// Checks that the sizes are supported.
struct Check;

impl SizedOp for Check {
    type Output = ();
    fn run<const N: usize, const M: usize>(self) -> PyResult<()> {
        Ok(())
    }
}
