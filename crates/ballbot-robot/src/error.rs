//! Why a robot file cannot be used, and where in it.

use std::fmt;

use crate::input::Location;

/// A robot file that cannot be used: unreadable, malformed, or describing
/// no physical robot.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotError {
    /// The file (`robots/NAME.toml` for a shipped robot), or the robot's
    /// name for an error found after loading.
    pub file: String,
    /// Where in the file, when the problem has a place.
    pub location: Option<Location>,
    /// What is wrong and what was expected.
    pub message: String,
}

impl fmt::Display for RobotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.location {
            Some(Location { line, column }) => write!(f, "{}:{line}:{column}: {}", self.file, self.message),
            None => write!(f, "{}: {}", self.file, self.message),
        }
    }
}

impl std::error::Error for RobotError {}
