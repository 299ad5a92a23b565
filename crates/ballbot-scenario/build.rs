//! Embeds every scenario file of the crate's `scenarios/` folder (the
//! repository's `scenarios/` links to it), so that the shipped scenarios
//! travel inside the library, the installed `ballbot` binary and the Python
//! wheel, and a shipped name never depends on the working directory or on
//! the source tree still being there. (The crate's tests read every one.)

use std::path::Path;

use ballbot_robot::embed;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    // A folder here makes Cargo rerun this script when any file in it changes.
    println!("cargo:rerun-if-changed={}", dir.display());
    let embedded = embed::toml_files(&dir)
        .and_then(|files| embed::shipped_table("scenario", &files))
        .and_then(|table| embed::write_out("scenarios.rs", &table));
    if let Err(message) = embedded {
        eprintln!("error: {message}");
        std::process::exit(1);
    }
}
