//! Where the CLI writes: every output path (a log, a plot) is relative to
//! the working directory, and its missing folders are created.

use std::path::Path;

use ballbot_scenario::output::io_message;

/// Creates the missing folders of `path`, as `run` does for its default
/// `runs/`.
pub fn create_parent(path: &Path) -> Result<(), String> {
    match path.parent() {
        Some(dir) if !dir.as_os_str().is_empty() => std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create the folder {}: {}", dir.display(), io_message(&e))),
        _ => Ok(()),
    }
}
