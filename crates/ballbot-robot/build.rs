//! Embeds every robot file of the crate's `robots/` folder (the
//! repository's `robots/` links to it), so that a new `robots/NAME.toml`
//! ships with no code change and a packaged crate holds its robots; and
//! validates each with the crate's own reader, so that a file describing
//! no robot fails the build at its line and column instead of failing
//! whoever loads it.

// The reader's modules, included as they are; what the build does not call
// of them (writing, display) is unused here.
#![allow(dead_code)]

use std::path::Path;

#[path = "src/embed.rs"]
mod embed;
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

/// Lists, checks and embeds the robot files; the first problem, in words.
fn embed_robots() -> Result<(), String> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    // A folder here makes Cargo rerun this script when any file in it changes.
    println!("cargo:rerun-if-changed={}", dir.display());
    let files = embed::toml_files(&dir)?;
    for (stem, path) in &files {
        let text =
            input::read_text(path).map_err(|why| format!("{}: cannot read it: {why}", path.display()))?;
        // The same reader as at run time, the file's own path in the
        // message so that an editor can jump to the line and column.
        read::parse(&path.display().to_string(), &text, Some(stem)).map_err(|e| e.to_string())?;
    }
    embed::write_out("robots.rs", &embed::shipped_table("robot file", &files)?)
}

fn main() {
    if let Err(message) = embed_robots() {
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}
