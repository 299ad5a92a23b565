//! Helpers shared by the command-line tests: the binary and the shipped
//! scenarios, and a command's output as text.
#![allow(dead_code)] // each test binary uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

/// The `ballbot` binary under test.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ballbot"))
}

/// A folder of the shipped scenarios as files (`NAME.toml`), written from
/// the texts the scenario crate embeds: the tests run the binary on files
/// without reaching into another crate's folders.
pub fn scenarios() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir =
            Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("shipped-scenarios-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for source in ballbot_scenario::shipped::all() {
            if let ballbot_scenario::shipped::Source::Shipped { name, text } = source {
                std::fs::write(dir.join(format!("{name}.toml")), text).unwrap();
            }
        }
        dir
    })
    .clone()
}

/// A command's standard error, as text.
pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A command's standard output, as text.
pub fn stdout(out: &Output) -> String {
    String::from_utf8_lossy(&out.stdout).into_owned()
}
