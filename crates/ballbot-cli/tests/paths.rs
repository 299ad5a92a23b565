//! What a path on the command line or in a scenario means: shipped
//! scenario names where a scenario file goes, and log paths relative to the
//! working directory whose missing folders are created.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{bin, scenarios, stderr, stdout};

/// `ballbot ARGS` in the folder `cwd`.
fn ballbot(cwd: &Path, args: &[&str]) -> Output {
    bin().args(args).current_dir(cwd).output().unwrap()
}

#[test]
fn shipped_scenario_names_go_wherever_a_scenario_file_does() {
    // A folder with no scenarios of its own: the names are the shipped ones.
    let dir = tempfile::tempdir().unwrap();
    let out = ballbot(dir.path(), &["run", "lqr", "--no-log", "--json"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    let summary: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(summary["scenario"], "lqr");
    let out = ballbot(dir.path(), &["check", "lqr", "cart-arc.toml"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stdout(&out).lines().count(), 2, "{}", stdout(&out));
    // The default log of a run by name goes to runs/NAME.mcap as for a file.
    let out = ballbot(dir.path(), &["run", "cart-arc"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(dir.path().join("runs/cart-arc.mcap").is_file());
}

#[test]
fn a_file_that_exists_wins_over_a_shipped_name() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(scenarios().join("cart-arc.toml")).unwrap();
    std::fs::write(dir.path().join("lqr"), text.replace("description = \"", "description = \"local: "))
        .unwrap();
    let out = ballbot(dir.path(), &["check", "lqr"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(stdout(&out).contains("local: "), "{}", stdout(&out));
}

#[test]
fn neither_a_file_nor_a_shipped_name_is_an_error_naming_both() {
    let dir = tempfile::tempdir().unwrap();
    for command in ["run", "check"] {
        for name in ["nosuch", "nosuch.toml", "sub/lqr.toml"] {
            let out = ballbot(dir.path(), &[command, name]);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{command} {name}: {err}");
            assert!(err.starts_with(&format!("error: {name}: ")), "{command} {name}: {err}");
            assert!(err.contains("no such file"), "{command} {name}: {err}");
            assert!(err.contains("shipped scenario") && err.contains("lqr, "), "{command} {name}: {err}");
        }
    }
}

/// A copy of the shipped `lqr.toml` logging to `path` (as written in the file).
fn logging_to(dir: &Path, path: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenarios().join("lqr.toml")).unwrap();
    let text = text.replace("[output]\n", &format!("[output]\npath = \"{path}\"\n"));
    assert!(text.contains(path), "lqr.toml has an [output] table");
    let file = dir.join("logging.toml");
    std::fs::write(&file, text).unwrap();
    file
}

#[test]
fn a_log_path_in_the_scenario_gets_its_folders_as_the_default_path_does() {
    let scenario_dir = tempfile::tempdir().unwrap();
    let cwd = tempfile::tempdir().unwrap();
    for path in ["runs/my-run.mcap", "deeper/still/my-run.mcap"] {
        let file = logging_to(scenario_dir.path(), path);
        let out = ballbot(cwd.path(), &["run", file.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(0), "{path}: {}", stderr(&out));
        // Relative to the working directory, not to the scenario's folder.
        assert!(cwd.path().join(path).is_file(), "{path}");
        assert!(!scenario_dir.path().join(path).exists(), "{path}");
    }
    // Likewise -o.
    let out = ballbot(cwd.path(), &["run", "cart-arc", "-o", "from-cli/arc.mcap"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert!(cwd.path().join("from-cli/arc.mcap").is_file());
    // A folder that cannot be made is an I/O error naming it.
    std::fs::write(cwd.path().join("blocker"), "").unwrap();
    let file = logging_to(scenario_dir.path(), "blocker/run.mcap");
    let out = ballbot(cwd.path(), &["run", file.to_str().unwrap()]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("cannot create the folder blocker"), "{err}");
}

/// /proc exists but takes no new files, failing with "not found": the
/// message says the folder refuses them, not that it is missing.
#[cfg(target_os = "linux")]
#[test]
fn a_folder_that_takes_no_files_is_not_called_missing() {
    let cwd = tempfile::tempdir().unwrap();
    let out = ballbot(cwd.path(), &["run", "cart-arc", "-o", "/proc/x.mcap"]);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(4), "{err}");
    assert!(err.contains("the folder /proc takes no new files"), "{err}");
    assert!(!err.contains("does not exist"), "{err}");
}
