//! The balance loop's LQR design, shared by the firmware (which solves it
//! at start-up with the `lqr` feature) and by `build.rs` (which solves it
//! on the build machine in the same f32 arithmetic and embeds the gain
//! without it). Uses `core` and `ballbot-core` alone.

use ballbot_core::control::{linearize, lqr, RiccatiError};
use ballbot_core::linalg::{identity, Mat};
use ballbot_core::models::ballbot::STATES;
use ballbot_core::{Ballbot, Real};

/// The LQR gain `K` (`W` x `STATES`) of `u = -K x` for the model
/// linearised upright at rest, with `Q = I` and `R = I`, and the number of
/// doubling iterations the Riccati solver took.
pub fn design_gain<T: Real, const W: usize>(
    model: &Ballbot<T, W>,
) -> Result<(Mat<T, W, STATES>, usize), RiccatiError> {
    let lin = linearize(model, &[T::zero(); STATES], &[T::zero(); W]);
    let q: Mat<T, STATES, STATES> = identity();
    let r: Mat<T, W, W> = identity();
    let solution = lqr(&lin.a, &lin.b, &q, &r, None)?;
    Ok((solution.k, solution.iterations))
}
