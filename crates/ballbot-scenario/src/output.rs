//! Where a log may be written: checks of its path made before anything is
//! simulated or written, and the names of the I/O failures that end a log.

use std::fs::Metadata;
use std::io;
use std::path::Path;

use ballbot_robot::input::describe;

use crate::error::RunError;

/// Why the path text `text` cannot name a log file, if it cannot: it is
/// empty, ends in a path separator, or ends in `.` or `..`.
pub fn path_text_problem(text: &str) -> Option<&'static str> {
    match text.rsplit(std::path::is_separator).next() {
        _ if text.is_empty() => Some("the log path is empty: expected a file name such as runs/NAME.mcap"),
        Some("") => Some("the log path ends in a path separator: expected a file, not a folder"),
        Some("." | "..") => Some("the log path names a folder: expected a file"),
        _ => None,
    }
}

/// Whether `target` (the metadata of a regular file) is the file at `input`.
fn same_file(target: &Metadata, target_path: &Path, input: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let _ = target_path;
        std::fs::metadata(input).is_ok_and(|m| m.dev() == target.dev() && m.ino() == target.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = target;
        matches!((target_path.canonicalize(), input.canonicalize()), (Ok(a), Ok(b)) if a == b)
    }
}

/// Checks that a log can be written at `path` without replacing anything
/// but a regular file: the path names a file, and what is there now, if
/// anything, is a regular file (not a folder, symbolic link, FIFO, socket or
/// device) and none of `inputs` (the run's own files, such as its scenario).
///
/// Errors are [`RunError::Output`] (a bad path, to refuse up front) or, when
/// the path cannot even be inspected, [`RunError::Log`].
pub fn check_output(path: &Path, inputs: &[&Path]) -> Result<(), RunError> {
    let refuse = |message: String| Err(RunError::Output { path: path.to_owned(), message });
    if let Some(why) = path_text_problem(&path.to_string_lossy()) {
        return refuse(why.to_owned());
    }
    match std::fs::symlink_metadata(path) {
        Ok(meta) if !meta.file_type().is_file() => {
            refuse(format!("it is {}; a log replaces only a regular file", describe(meta.file_type())))
        }
        Ok(meta) => match inputs.iter().find(|input| same_file(&meta, path, input)) {
            Some(input) => refuse(format!("it is {}, an input of this run", input.display())),
            None => Ok(()),
        },
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(RunError::Log { path: path.to_owned(), message: io_message(&e) }),
    }
}

/// An I/O error in words, naming a full disk as such.
pub fn io_message(e: &io::Error) -> String {
    #[cfg(unix)]
    match e.raw_os_error() {
        Some(libc::ENOSPC) => return "no space left on device (disk full)".to_owned(),
        Some(libc::EDQUOT) => return "disk quota exceeded (disk full for this user)".to_owned(),
        Some(libc::EFBIG) => return "file too large (the file size limit was reached)".to_owned(),
        _ => {}
    }
    e.to_string()
}

/// The error a full disk gives (ENOSPC where the platform has it).
pub(crate) fn disk_full() -> io::Error {
    #[cfg(unix)]
    {
        io::Error::from_raw_os_error(libc::ENOSPC)
    }
    #[cfg(not(unix))]
    {
        io::Error::new(io::ErrorKind::Other, "no space left on device (disk full)")
    }
}

/// Readies `path` for a file written from `inputs`, as every front end
/// does: creates its missing folders (as `ballbot run` does for its
/// default `runs/`), then refuses what [`check_output`] refuses. A path
/// whose text names no file is refused before any folder is made.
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
