//! Embeds every robot file of the crate's `robots/` folder (the
//! repository's `robots/` links to it), so that a new `robots/NAME.toml`
//! ships with no code change, and a packaged crate holds its robots.

use std::fmt::Write as _;
use std::path::Path;

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    // A folder here makes Cargo rerun this script when any file in it changes.
    println!("cargo:rerun-if-changed={}", dir.display());
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot list the robot files in {}: {e}", dir.display()))
        .map(|entry| entry.expect("a readable entry of robots/").path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let mut out = String::from("/// `(file stem, file text)` of every shipped robot file, sorted by stem.\n");
    out.push_str("pub(crate) const SHIPPED: &[(&str, &str)] = &[\n");
    for path in &files {
        let stem = path.file_stem().and_then(|s| s.to_str()).expect("a robot file name in UTF-8");
        let path = path.canonicalize().expect("a robot file path");
        let path = path.to_str().expect("a robot file path in UTF-8");
        writeln!(out, "    ({stem:?}, include_str!({path:?})),").unwrap();
    }
    out.push_str("];\n");
    let target = Path::new(&std::env::var("OUT_DIR").expect("OUT_DIR set by Cargo")).join("robots.rs");
    std::fs::write(&target, out).unwrap_or_else(|e| panic!("cannot write {}: {e}", target.display()));
}
