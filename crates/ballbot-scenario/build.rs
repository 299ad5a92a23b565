//! Embeds every scenario file of the crate's `scenarios/` folder and every
//! sweep of its `sweeps/` (the repository's `scenarios/` and `sweeps/` link
//! to them), so that the shipped scenarios and sweeps
//! travel inside the library, the installed `ballbot` binary and the Python
//! wheel, and a shipped name never depends on the working directory or on
//! the source tree still being there. (The crate's tests read every one.)

use std::path::Path;

use ballbot_robot::embed;

fn main() {
    for (folder, what, constant, out) in [
        ("scenarios", "scenario", "SHIPPED", "scenarios.rs"),
        ("sweeps", "sweep", "SHIPPED_SWEEPS", "sweeps.rs"),
    ] {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(folder);
        // A folder here makes Cargo rerun this script when any file in it changes.
        println!("cargo:rerun-if-changed={}", dir.display());
        let embedded = embed::toml_files(&dir)
            .and_then(|files| embed::named_table(what, constant, &files))
            .and_then(|table| embed::write_out(out, &table));
        if let Err(message) = embedded {
            eprintln!("error: {message}");
            std::process::exit(1);
        }
    }
}
