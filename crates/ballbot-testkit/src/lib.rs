//! What the workspace's tests share across crates (a dev-dependency only),
//! so that no test reaches into another crate's test folder: the property
//! tests' configuration, and (feature `fuzz`) the scenario fuzzers' harness.

#[cfg(feature = "fuzz")]
pub mod fuzz;
mod proptest_config;

pub use proptest_config::config;
