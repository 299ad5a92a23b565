//! The shipped robots (the crate's `robots/*.toml`, embedded at build time
//! and validated there) and [`load`], which takes a shipped name or a path.

use std::path::Path;

use crate::error::RobotError;
use crate::input::{did_you_mean, read_text};
use crate::read::parse;
use crate::robot::Robot;

include!(concat!(env!("OUT_DIR"), "/robots.rs"));

/// The robot of a scenario that names none: the thesis's four-wheel robot
/// (`BallbotParams::default`).
pub const DEFAULT: &str = "thesis";

/// The file a shipped robot is reported as.
fn shipped_file(stem: &str) -> String {
    format!("robots/{stem}.toml")
}

/// Every shipped robot, sorted by name. The build has validated each file
/// with this reader, so this fails only if that check was bypassed; the
/// error then names the file.
pub fn shipped() -> Result<Vec<Robot>, RobotError> {
    SHIPPED.iter().map(|(stem, text)| parse(&shipped_file(stem), text, Some(stem))).collect()
}

/// The names of the shipped robots, sorted.
pub fn shipped_names() -> Vec<&'static str> {
    SHIPPED.iter().map(|(stem, _)| *stem).collect()
}

/// The text of the shipped robot file `name`, if one ships.
pub fn shipped_text(name: &str) -> Option<&'static str> {
    SHIPPED.iter().find(|(stem, _)| *stem == name).map(|(_, text)| *text)
}

/// The shipped robot `name_or_path`, else the robot file at that path
/// (relative to `base`, for example the folder of the scenario naming it).
/// Only the robot asked for is read.
pub fn load(name_or_path: &str, base: &Path) -> Result<Robot, RobotError> {
    if let Some(text) = shipped_text(name_or_path) {
        return parse(&shipped_file(name_or_path), text, Some(name_or_path));
    }
    let path = base.join(name_or_path);
    let file = path.display().to_string();
    let error = |message: String| RobotError { file: file.clone(), location: None, message };
    std::fs::metadata(&path).map_err(|e| {
        let looks_like_name = !name_or_path.contains(['/', '\\', '.']);
        if looks_like_name && e.kind() == std::io::ErrorKind::NotFound {
            let names = shipped_names();
            let guess = did_you_mean(name_or_path, names.iter().copied())
                .map_or_else(String::new, |g| format!("did you mean `{g}`? "));
            error(format!(
                "no robot `{name_or_path}`: {guess}expected a shipped robot ({}) or the path of a robot file",
                names.join(", ")
            ))
        } else {
            error(format!("cannot read the robot file: {e}"))
        }
    })?;
    let text = read_text(&path).map_err(|why| error(format!("cannot read the robot file: {why}")))?;
    parse(&file, &text, None)
}
