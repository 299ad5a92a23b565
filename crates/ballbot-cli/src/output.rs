//! Where the CLI writes: every output path (a log, a plot) is relative to
//! the working directory, and its missing folders are created.

use std::path::Path;

use ballbot_scenario::output::{check_output, io_message, path_text_problem};
use ballbot_scenario::RunError;

/// Readies `path` for a file written from `inputs`: creates its missing
/// folders (as `run` does for its default `runs/`), then refuses what
/// [`check_output`] refuses. A path whose text names no file is refused
/// before any folder is made.
pub fn prepare(path: &Path, inputs: &[&Path]) -> Result<(), RunError> {
    if path_text_problem(&path.to_string_lossy()).is_none() {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| RunError::Log {
                path: path.to_owned(),
                message: format!("cannot create the folder {}: {}", dir.display(), io_message(&e)),
            })?;
        }
    }
    check_output(path, inputs)
}
