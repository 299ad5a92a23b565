//! Arrays of scalars built entry by entry on the hot paths.

use crate::Real;

/// `[f(0), f(1), ..., f(N - 1)]`.
///
/// With the feature `always-inline`, a loop over a zeroed array, always
/// inlined: `core::array::from_fn` goes through the standard library's
/// `try_from_fn`, which the optimiser left as an out-of-line call per array
/// (six in the Python extension's Dopri5 step), each passing its array
/// through memory. Without it, `core::array::from_fn` itself: at
/// `opt-level = "s"` the zeroing stays (a `memclr` call per array, 445
/// instructions of a Cortex-M4F control step).
#[inline(always)]
pub(crate) fn from_fn<T: Real, const N: usize>(f: impl FnMut(usize) -> T) -> [T; N] {
    #[cfg(feature = "always-inline")]
    {
        let mut f = f;
        let mut out = [T::zero(); N];
        for (i, v) in out.iter_mut().enumerate() {
            *v = f(i);
        }
        out
    }
    #[cfg(not(feature = "always-inline"))]
    core::array::from_fn(f)
}
