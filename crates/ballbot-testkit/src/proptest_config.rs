//! The configuration of every property test of the workspace.

use proptest::prelude::ProptestConfig;
use proptest::test_runner::{RngAlgorithm, RngSeed};

/// The seed of every property test: the test command runs the same cases
/// on every machine and every run.
const SEED: u64 = 0x6261_6c6c_626f_7421;

/// The configuration of every property test: `cases` cases drawn from
/// [`SEED`] with ChaCha, whatever `PROPTEST_RNG_SEED` says.
///
/// Failure persistence is off: with a fixed seed a failure comes back on
/// every rerun, and proptest prints the shrunk counterexample, which then
/// goes into the test file as a named regression test (a readable case, not
/// an opaque seed file). Shrinking stops after 1024 steps, so a failing
/// property ends in bounded time too.
///
/// A longer run is one command away: `PROPTEST_CASES=100000 cargo test -p
/// ballbot-core --release` runs that many cases in every property test (the
/// first `cases` of them the ones the test command runs).
pub fn config(cases: u32) -> ProptestConfig {
    let cases = std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(cases);
    ProptestConfig {
        cases,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(SEED),
        failure_persistence: None,
        max_shrink_iters: 1024,
        ..ProptestConfig::default()
    }
}
