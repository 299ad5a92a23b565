//! The wheel mixer: from commands about the body's tilt and heading axes to
//! the torques of however many wheels the model has, derived from its
//! geometry.

use super::linearize::{linearize, Linearize};
use crate::linalg::{inverse, mat_mul, transpose, Mat};
use crate::models::ballbot::{q, rate, DEFAULT_WHEELS, STATES};
use crate::real::Real;

/// Maps commands on `(psi_x, psi_y, psi_z)` to wheel torques (N m).
///
/// The directions come from the model: the pseudo-inverse of the rows of
/// its linearised input matrix that accelerate the three angles, at the
/// upright, for `W` wheels. Each column is then scaled so that its largest
/// wheel torque is the command itself, as in the thesis: on its four wheels
/// a command `u` on `psi_y` drives wheels 1 and 3 with `+-u`, on `psi_x`
/// wheels 2 and 4, on `psi_z` all four. The signs and the share of each
/// wheel follow the parameters and the wheel set, not typed-in constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WheelMixer<T, const W: usize = DEFAULT_WHEELS> {
    /// Wheel torque per unit axis command, `[wheel][axis]`.
    pub matrix: Mat<T, W, 3>,
}

impl<T: Real, const W: usize> WheelMixer<T, W> {
    /// The mixer of a model with the ballbot's state layout and `W` wheel
    /// torques, or `None` if its wheels cannot act on all three angles.
    pub fn for_model<S: Linearize<T, STATES, W> + ?Sized>(model: &S) -> Option<Self> {
        let lin = linearize(model, &[T::zero(); STATES], &[T::zero(); W]);
        let b_axes: Mat<T, 3, W> = q::ANGLES.map(|angle| lin.b[rate(angle)]);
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
    pub fn mix(&self, axes: &[T; 3]) -> [T; W] {
        crate::linalg::mat_vec(&self.matrix, axes)
    }
}
