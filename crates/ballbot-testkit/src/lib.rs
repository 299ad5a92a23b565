//! What the workspace's tests share across crates (a dev-dependency only),
//! so that no test reaches into another crate's test folder.

mod proptest_config;

pub use proptest_config::config;
