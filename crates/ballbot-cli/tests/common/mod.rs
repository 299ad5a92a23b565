//! Helpers shared by the command-line tests: the binary and the shipped
//! scenarios, and a command's output as text.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `ballbot` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ballbot"))
}

/// The shipped scenarios' folder.
pub fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
}

/// A command's standard error, as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A command's standard output, as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}
