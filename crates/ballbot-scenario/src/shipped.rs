//! The shipped scenarios (`scenarios/*.toml`) and the names that stand for
//! them wherever a scenario file goes (`ballbot run lqr`).

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use crate::error::ScenarioError;

/// The folder of the shipped scenarios: `./scenarios` if the working
/// directory has one, else the repository's.
pub fn dir() -> PathBuf {
    let local = PathBuf::from("scenarios");
    if local.is_dir() {
        local
    } else {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios")
    }
}

/// The names of the shipped scenarios (the file stems in [`dir`]), sorted.
pub fn names() -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir())
        .into_iter()
        .flatten()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter_map(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .collect();
    names.sort();
    names
}

/// The scenario file that `name_or_path` stands for: the path itself if
/// anything is there (reading it may still fail), else the shipped
/// scenario of that name (`NAME` or `NAME.toml`); an error naming both
/// when it is neither.
pub fn find(name_or_path: &Path) -> Result<PathBuf, ScenarioError> {
    match std::fs::symlink_metadata(name_or_path) {
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        _ => return Ok(name_or_path.to_owned()),
    }
    let text = name_or_path.to_string_lossy();
    let is_name = !text.is_empty() && !text.contains(std::path::is_separator);
    if is_name {
        let stem = text.strip_suffix(".toml").unwrap_or(&text);
        let shipped = dir().join(format!("{stem}.toml"));
        if shipped.is_file() {
            return Ok(shipped);
        }
    }
    Err(ScenarioError {
        file: text.into_owned(),
        location: None,
        message: format!(
            "no such file, and no shipped scenario of that name: expected a scenario file or one of {}",
            names().join(", ")
        ),
    })
}
