//! The shipped robots are validated when they are embedded: a robot file
//! dropped into the crate's `robots/` that describes no robot fails the
//! build, at its file, line and column, and never reaches a user as a panic.
//! Built here from a copy of the crate with one bad file added (the copy's
//! build shares one target folder across runs, so only the first compiles
//! the dependencies).

use std::path::{Path, PathBuf};
use std::process::Command;

/// The crate's files copied to `to`, its path dependencies made absolute.
fn copy_crate(to: &Path) {
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    for dir in ["src", "robots"] {
        std::fs::create_dir_all(to.join(dir)).unwrap();
        for entry in std::fs::read_dir(here.join(dir)).unwrap() {
            let path = entry.unwrap().path();
            std::fs::copy(&path, to.join(dir).join(path.file_name().unwrap())).unwrap();
        }
    }
    std::fs::copy(here.join("build.rs"), to.join("build.rs")).unwrap();
    let core = here.join("../ballbot-core").canonicalize().unwrap();
    let workspace: toml::Table =
        toml::from_str(&std::fs::read_to_string(here.join("../../Cargo.toml")).unwrap()).unwrap();
    let deps = &workspace["workspace"]["dependencies"];
    let version = |name: &str| {
        deps[name].as_str().map_or_else(|| deps[name]["version"].as_str().unwrap().to_owned(), str::to_owned)
    };
    let manifest = format!(
        r#"[package]
name = "ballbot-robot"
version = "0.1.0"
edition = "2021"

[workspace]

[dependencies]
ballbot-core = {{ path = {core:?} }}
serde = {{ version = "{serde}", features = ["derive"] }}
strsim = "{strsim}"
toml = {{ version = "{toml}", default-features = false, features = ["parse", "serde", "std"] }}

[build-dependencies]
ballbot-core = {{ path = {core:?} }}
serde = {{ version = "{serde}", features = ["derive"] }}
strsim = "{strsim}"
toml = {{ version = "{toml}", default-features = false, features = ["parse", "serde", "std"] }}
"#,
        serde = deps["serde"]["version"].as_str().unwrap(),
        strsim = version("strsim"),
        toml = deps["toml"]["version"].as_str().unwrap(),
    );
    std::fs::write(to.join("Cargo.toml"), manifest).unwrap();
    // The workspace's lock: the same versions, and no registry look-up.
    std::fs::copy(here.join("../../Cargo.lock"), to.join("Cargo.lock")).unwrap();
}

/// Checks the copy at `dir`; its status and stderr.
fn check(dir: &Path) -> (bool, String) {
    let target: PathBuf = Path::new(env!("CARGO_TARGET_TMPDIR")).join("embedded-robots");
    let out = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_owned()))
        .args(["check", "--offline", "--quiet", "--lib"])
        .current_dir(dir)
        .env("CARGO_TARGET_DIR", &target)
        .env_remove("RUSTFLAGS")
        .output()
        .unwrap();
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn a_bad_robot_file_fails_the_build_at_its_place() {
    let dir = tempfile::tempdir().unwrap();
    copy_crate(dir.path());
    let (ok, stderr) = check(dir.path());
    assert!(ok, "the copy of the crate builds as it is:\n{stderr}");

    let kugle = std::fs::read_to_string(dir.path().join("robots/kugle.toml")).unwrap();
    let line = kugle.lines().position(|l| l.starts_with("body_mass")).unwrap() + 1;
    let bad = kugle.replacen("name = \"kugle\"", "name = \"heavy\"", 1).replacen(
        "body_mass = ",
        "body_mass = -",
        1,
    );
    let file = dir.path().join("robots/heavy.toml");
    std::fs::write(&file, bad).unwrap();
    let (ok, stderr) = check(dir.path());
    assert!(!ok, "a robot with a negative body mass must fail the build");
    let column = "body_mass = ".len() + 1;
    let place = format!("{}:{line}:{column}: params.body_mass = -", file.canonicalize().unwrap().display());
    let place_plain = format!("{}:{line}:{column}: params.body_mass = -", file.display());
    assert!(
        stderr.contains(&place) || stderr.contains(&place_plain),
        "expected {place_plain:?} in:\n{stderr}"
    );
    assert!(stderr.contains("must be positive"), "{stderr}");
}
