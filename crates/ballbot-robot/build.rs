//! Embeds every robot file of the crate's `robots/` folder (the
//! repository's `robots/` links to it), so that a new `robots/NAME.toml`
//! ships with no code change and a packaged crate holds its robots; and
//! validates each with the crate's own reader, so that a file describing
//! no robot fails the build at its line and column instead of failing
//! whoever loads it.

// The reader's modules, included as they are; what the build does not call
// of them (writing, display) is unused here.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::Path;

#[path = "src/error.rs"]
mod error;
#[path = "src/input.rs"]
mod input;
#[path = "src/read.rs"]
mod read;
#[path = "src/robot.rs"]
mod robot;
#[path = "src/units.rs"]
mod units;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    // A folder here makes Cargo rerun this script when any file in it changes.
    println!("cargo:rerun-if-changed={}", dir.display());
    let fail = |message: String| -> ! {
        eprintln!("error: {message}");
        std::process::exit(1)
    };
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| fail(format!("cannot list the robot files in {}: {e}", dir.display())));
    let mut files = Vec::new();
    for entry in entries {
        let path = entry.unwrap_or_else(|e| fail(format!("cannot list {}: {e}", dir.display()))).path();
        if path.extension().is_some_and(|e| e == "toml") {
            files.push(path);
        }
    }
    files.sort();
    let mut out = String::from("/// `(file stem, file text)` of every shipped robot file, sorted by stem.\n");
    out.push_str("const SHIPPED: &[(&str, &str)] = &[\n");
    for path in &files {
        let shown = format!(
            "robots/{}",
            path.file_name().map_or_else(String::new, |n| n.to_string_lossy().into_owned())
        );
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_else(|| fail(format!("{shown}: a robot file's name must be UTF-8")));
        let text =
            input::read_text(path).unwrap_or_else(|why| fail(format!("{shown}: cannot read it: {why}")));
        // The same reader as at run time: the file's own path, so that an
        // editor can jump to the line and column.
        if let Err(e) = read::parse(&path.display().to_string(), &text, Some(stem)) {
            fail(format!("{e}"));
        }
        let canonical = path.canonicalize().unwrap_or_else(|e| fail(format!("{shown}: {e}")));
        let canonical = canonical
            .to_str()
            .unwrap_or_else(|| fail(format!("{shown}: the robot file's path must be UTF-8")));
        writeln!(out, "    ({stem:?}, include_str!({canonical:?})),").unwrap_or_else(|e| fail(e.to_string()));
    }
    out.push_str("];\n");
    let target = Path::new(&std::env::var("OUT_DIR").unwrap_or_else(|e| fail(format!("OUT_DIR: {e}"))))
        .join("robots.rs");
    std::fs::write(&target, out).unwrap_or_else(|e| fail(format!("cannot write {}: {e}", target.display())));
}
