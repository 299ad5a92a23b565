//! The shipped scenarios (the crate's `scenarios/*.toml`, embedded at build
//! time) and the names that stand for them wherever a scenario file goes
//! (`ballbot run lqr`, `ballbot.run_scenario("lqr")`). A file at the given
//! path always wins; a name is looked up in what is embedded, never in the
//! working directory.

use std::io::ErrorKind;
use std::path::{Path, PathBuf};

use ballbot_robot::input::did_you_mean;

use crate::error::ScenarioError;
use crate::spec::{Scenario, Spec};

include!(concat!(env!("OUT_DIR"), "/scenarios.rs"));

/// The scenario of `ballbot run` with none named.
pub const DEFAULT: &str = "lqr";

/// The names of the shipped scenarios, sorted.
pub fn names() -> Vec<&'static str> {
    SHIPPED.iter().map(|(stem, _)| *stem).collect()
}

/// The text of the shipped scenario `name`, if one ships.
pub fn text(name: &str) -> Option<&'static str> {
    SHIPPED.iter().find(|(stem, _)| *stem == name).map(|(_, text)| *text)
}

/// Every shipped scenario, sorted by name.
pub fn all() -> Vec<Source> {
    SHIPPED.iter().map(|(name, text)| Source::Shipped { name, text }).collect()
}

/// Where a scenario comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Source {
    /// A file (which may still fail to read).
    File(PathBuf),
    /// A shipped scenario.
    Shipped {
        /// Its name (`lqr`).
        name: &'static str,
        /// Its text, as embedded.
        text: &'static str,
    },
}

impl Source {
    /// The scenario read, not yet resolved. A shipped one is reported as
    /// `scenarios/NAME.toml`.
    pub fn spec(&self) -> Result<Spec, ScenarioError> {
        match self {
            Self::File(path) => Spec::from_path(path),
            Self::Shipped { name, text } => Spec::parse(&format!("scenarios/{name}.toml"), name, text),
        }
    }

    /// The scenario read and resolved.
    pub fn read(&self) -> Result<Scenario, ScenarioError> {
        self.spec()?.resolve()
    }

    /// The file, if the scenario is one: what a run's log must not replace.
    pub fn file(&self) -> Option<&Path> {
        match self {
            Self::File(path) => Some(path),
            Self::Shipped { .. } => None,
        }
    }
}

/// The scenario that `name_or_path` stands for: the path itself if
/// anything is there, else the shipped scenario of that name (`NAME` or
/// `NAME.toml`); an error naming both, with the likely name, when it is
/// neither.
pub fn find(name_or_path: &Path) -> Result<Source, ScenarioError> {
    match std::fs::symlink_metadata(name_or_path) {
        Err(e) if e.kind() == ErrorKind::NotFound => {}
        _ => return Ok(Source::File(name_or_path.to_owned())),
    }
    let given = name_or_path.to_string_lossy();
    let is_name = !given.is_empty() && !given.contains(std::path::is_separator);
    let stem = given.strip_suffix(".toml").unwrap_or(&given);
    if is_name {
        if let Some((name, text)) = SHIPPED.iter().find(|(name, _)| *name == stem) {
            return Ok(Source::Shipped { name, text });
        }
    }
    let guess = is_name
        .then(|| did_you_mean(stem, names()))
        .flatten()
        .map_or_else(String::new, |g| format!("did you mean `{g}`? "));
    Err(ScenarioError {
        file: given.into_owned(),
        location: None,
        message: format!(
            "no such file, and no shipped scenario of that name: {guess}expected a scenario file or one of {}",
            names().join(", ")
        ),
    })
}

/// [`find`] and [`Source::read`] in one: the scenario `name_or_path`
/// stands for, and where it came from.
pub fn load(name_or_path: &Path) -> Result<(Scenario, Source), ScenarioError> {
    let source = find(name_or_path)?;
    Ok((source.read()?, source))
}
