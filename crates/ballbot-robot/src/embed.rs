//! Embedding a folder of shipped files at build time: the robot crate's
//! `robots/` and the scenario crate's `scenarios/`, each listed by its build
//! script into a table of `include_str!`s, so a new file ships with no code
//! change and travels inside every binary built from the crate.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The `(file stem, path)` of every `*.toml` file in `dir`, sorted by stem;
/// else why not, naming the folder or the file.
pub fn toml_files(dir: &Path) -> Result<Vec<(String, PathBuf)>, String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    let mut files = Vec::new();
    for entry in entries {
        let path = entry.map_err(|e| format!("cannot list {}: {e}", dir.display()))?.path();
        if path.extension().is_some_and(|e| e == "toml") {
            let stem = path
                .file_stem()
                .and_then(|s| s.to_str())
                .ok_or_else(|| format!("{}: a shipped file's name must be UTF-8", path.display()))?;
            files.push((stem.to_owned(), path));
        }
    }
    files.sort();
    Ok(files)
}

/// Rust source of `const SHIPPED: &[(&str, &str)]`, the `(file stem, file
/// text)` of each of `files` (as [`toml_files`] lists them), each text an
/// `include_str!` of the file's canonical path.
pub fn shipped_table(what: &str, files: &[(String, PathBuf)]) -> Result<String, String> {
    named_table(what, "SHIPPED", files)
}

/// [`shipped_table`] as the constant `constant`, for a crate that embeds
/// more than one kind of file.
pub fn named_table(what: &str, constant: &str, files: &[(String, PathBuf)]) -> Result<String, String> {
    let mut out = format!("/// `(file stem, file text)` of every shipped {what}, sorted by stem.\n");
    let _ = writeln!(out, "const {constant}: &[(&str, &str)] = &[");
    for (stem, path) in files {
        let canonical = path.canonicalize().map_err(|e| format!("{}: {e}", path.display()))?;
        let canonical = canonical
            .to_str()
            .ok_or_else(|| format!("{}: a shipped file's path must be UTF-8", path.display()))?;
        let _ = writeln!(out, "    ({stem:?}, include_str!({canonical:?})),");
    }
    out.push_str("];\n");
    Ok(out)
}

/// Writes `source` to `OUT_DIR/name`, where `include!` finds it.
pub fn write_out(name: &str, source: &str) -> Result<(), String> {
    let dir = std::env::var("OUT_DIR").map_err(|e| format!("OUT_DIR: {e}"))?;
    let target = Path::new(&dir).join(name);
    std::fs::write(&target, source).map_err(|e| format!("cannot write {}: {e}", target.display()))
}
