//! Running code generic over the state and input counts for sizes known
//! only at run time.

use ballbot_core::models::ballbot::{MAX_WHEELS, STATES};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

/// An operation generic over the state and input counts, run for sizes
/// known only at run time by [`with_sizes`].
pub(super) trait SizedOp {
    type Output;
    fn run<const N: usize, const M: usize>(self) -> PyResult<Self::Output>;
}

/// Runs `op` monomorphised for `n` states and `m` inputs: 1 to 12 states,
/// 1 to 6 inputs (a ballbot's wheels), no more inputs than states.
pub(super) fn with_sizes<O: SizedOp>(n: usize, m: usize, op: O) -> PyResult<O::Output> {
    macro_rules! table {
        ($($n:literal: [$($m:literal)*])*) => {
            match (n, m) {
                $($(($n, $m) => op.run::<$n, $m>(),)*)*
                _ => Err(PyValueError::new_err(format!(
                    "{n} states and {m} inputs are not supported: 1 to 12 states, 1 to 6 inputs, \
                     no more inputs than states"
                ))),
            }
        };
    }
    table! {
        1: [1] 2: [1 2] 3: [1 2 3] 4: [1 2 3 4] 5: [1 2 3 4 5] 6: [1 2 3 4 5 6] 7: [1 2 3 4 5 6]
        8: [1 2 3 4 5 6] 9: [1 2 3 4 5 6] 10: [1 2 3 4 5 6] 11: [1 2 3 4 5 6] 12: [1 2 3 4 5 6]
    }
}

// The table covers the ballbot's state and every wheel count.
const _: () = assert!(MAX_WHEELS <= 6 && STATES <= 12);
