//! Arrays of scalars built entry by entry on the hot paths.

use crate::Real;

/// `[f(0), f(1), ..., f(N - 1)]`, like `core::array::from_fn` but always
/// inlined: `from_fn` goes through the standard library's `try_from_fn`,
/// which the optimiser can leave as an out-of-line call per array (it did
/// six times in the Python extension's Dopri5 step), each passing its
/// array through memory.
#[inline(always)]
pub(crate) fn from_fn<T: Real, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut out = [T::zero(); N];
    for (i, v) in out.iter_mut().enumerate() {
        *v = f(i);
    }
    out
}
