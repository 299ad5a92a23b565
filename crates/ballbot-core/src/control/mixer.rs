//! The wheel mixer: from torques about the body's tilt and heading axes to
//! the four wheel torques, derived from the model's geometry.

use crate::linalg::{inverse, mat_mul, transpose, Mat};
use crate::models::ballbot::{Ballbot, INPUTS};
use crate::real::Real;

/// Maps generalised torques on `(psi_x, psi_y, psi_z)` (N m) to wheel
/// torques (N m).
///
/// The matrix is the pseudo-inverse of the rows of the input matrix
/// `B(q) = dF/dtau` that act on the three angles, at the upright. With the
/// spec's wheel layout this is the thesis's mixing (psi_y to wheels 1 and 3,
/// psi_x to wheels 2 and 4, psi_z to all four) with signs and magnitudes
/// that follow the parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelMixer<T> {
    /// Wheel torque per unit axis torque, `[wheel][axis]`.
    pub matrix: Mat<T, INPUTS, 3>,
}

impl<T: Real> WheelMixer<T> {
    /// The mixer of `model` at the upright, or `None` if its wheels cannot
    /// produce torque about all three axes.
    pub fn for_model(model: &Ballbot<T>) -> Option<Self> {
        let b = model.input_matrix(&[T::zero(); 5]);
        let b_axes: Mat<T, 3, INPUTS> = core::array::from_fn(|i| b[2 + i]);
        let bt = transpose(&b_axes);
        let gram_inv = inverse(&mat_mul(&b_axes, &bt))?;
        Some(Self { matrix: mat_mul(&bt, &gram_inv) })
    }

    /// Wheel torques for the axis torques `(psi_x, psi_y, psi_z)`.
    #[inline]
    pub fn mix(&self, axes: &[T; 3]) -> [T; INPUTS] {
        crate::linalg::mat_vec(&self.matrix, axes)
    }
}
