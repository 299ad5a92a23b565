//! The wheel mixer: from commands about the body's tilt and heading axes to
//! the four wheel torques, derived from the model's geometry.

use super::linearize::{linearize, Linearize};
use crate::linalg::{inverse, mat_mul, transpose, Mat};
use crate::models::ballbot::{INPUTS, STATES};
use crate::real::Real;

/// Maps commands on `(psi_x, psi_y, psi_z)` to wheel torques (N m).
///
/// The directions come from the model: the pseudo-inverse of the rows of
/// its linearised input matrix that accelerate the three angles, at the
/// upright. Each column is then scaled so that its largest wheel torque is
/// the command itself, as in the thesis: a command `u` on `psi_y` drives
/// wheels 1 and 3 with `+-u`, on `psi_x` wheels 2 and 4, on `psi_z` all
/// four. The signs and the share of each wheel follow the parameters, not
/// typed-in constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelMixer<T> {
    /// Wheel torque per unit axis command, `[wheel][axis]`.
    pub matrix: Mat<T, INPUTS, 3>,
}

impl<T: Real> WheelMixer<T> {
    /// The mixer of a model with the ballbot's state layout, or `None` if
    /// its wheels cannot act on all three angles.
    pub fn for_model<S: Linearize<T, STATES, INPUTS> + ?Sized>(model: &S) -> Option<Self> {
        let lin = linearize(model, &[T::zero(); STATES], &[T::zero(); INPUTS]);
        let b_axes: Mat<T, 3, INPUTS> = core::array::from_fn(|i| lin.b[7 + i]);
        let bt = transpose(&b_axes);
        let mut matrix = mat_mul(&bt, &inverse(&mat_mul(&b_axes, &bt))?);
        for axis in 0..3 {
            let largest = matrix.iter().fold(T::zero(), |m, row| m.max(row[axis].abs()));
            for row in &mut matrix {
                row[axis] /= largest;
            }
        }
        Some(Self { matrix })
    }

    /// Wheel torques for the axis commands `(psi_x, psi_y, psi_z)`.
    #[inline]
    pub fn mix(&self, axes: &[T; 3]) -> [T; INPUTS] {
        crate::linalg::mat_vec(&self.matrix, axes)
    }
}
