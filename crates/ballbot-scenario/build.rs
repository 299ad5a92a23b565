//! Embeds every scenario file of the crate's `scenarios/` folder (the
//! repository's `scenarios/` links to it), so that the shipped scenarios
//! travel inside the library, the installed `ballbot` binary and the Python
//! wheel, and a shipped name never depends on the working directory or on
//! the source tree still being there. (The crate's tests read every one.)

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios");
    // A folder here makes Cargo rerun this script when any file in it changes.
    println!("cargo:rerun-if-changed={}", dir.display());
    let fail = |message: String| -> ! {
        eprintln!("error: {message}");
        std::process::exit(1)
    };
    let entries = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| fail(format!("cannot list the scenario files in {}: {e}", dir.display())));
    let mut files = Vec::new();
    for entry in entries {
        let path = entry.unwrap_or_else(|e| fail(format!("cannot list {}: {e}", dir.display()))).path();
        if path.extension().is_some_and(|e| e == "toml") {
            files.push(path);
        }
    }
    files.sort();
    let mut out = String::from("/// `(file stem, file text)` of every shipped scenario, sorted by stem.\n");
    out.push_str("const SHIPPED: &[(&str, &str)] = &[\n");
    for path in &files {
        let stem = path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or_else(|| fail(format!("{}: a scenario file's name must be UTF-8", path.display())));
        let canonical = path.canonicalize().unwrap_or_else(|e| fail(format!("{}: {e}", path.display())));
        let canonical = canonical
            .to_str()
            .unwrap_or_else(|| fail(format!("{}: the scenario file's path must be UTF-8", path.display())));
        writeln!(out, "    ({stem:?}, include_str!({canonical:?})),").unwrap_or_else(|e| fail(e.to_string()));
    }
    out.push_str("];\n");
    let out_dir = std::env::var("OUT_DIR").unwrap_or_else(|e| fail(format!("OUT_DIR: {e}")));
    let target = Path::new(&out_dir).join("scenarios.rs");
    std::fs::write(&target, out).unwrap_or_else(|e| fail(format!("cannot write {}: {e}", target.display())));
}
