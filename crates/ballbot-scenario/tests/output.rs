//! Writing and reading logs under faults, through the library as the CLI
//! and Python use it: full disks at any point, two runs on one path,
//! targets that must not be replaced, corrupt files.

use std::path::Path;

use ballbot_scenario::log::Messages;
use ballbot_scenario::output::{check_output, path_text_problem};
use ballbot_scenario::{run, RunError, RunOptions, Scenario};

fn scenario(name: &str) -> Scenario {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios").join(name);
    Scenario::from_path(&file).unwrap()
}

/// A fresh, empty folder for one test, removed with everything in it when
/// dropped.
fn folder(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("ballbot-output-{name}-")).tempdir().unwrap()
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Runs `s` with its log at `log`, writes failing after `fail_after` bytes.
fn logged(s: &Scenario, log: &Path, fail_after: Option<u64>) -> Result<u64, RunError> {
    run(s, RunOptions { log: Some(log), fail_log_after: fail_after, ..Default::default() })
        .map(|summary| summary.log.unwrap().1)
}

#[test]
fn a_full_disk_at_any_point_names_it_and_keeps_the_previous_log() {
    let s = scenario("cart-arc.toml");
    let dir_folder = folder("full");
    let dir = dir_folder.path();
    let log = dir.join("out.mcap");
    let size = logged(&s, &log, None).unwrap();
    let complete = std::fs::read(&log).unwrap();
    std::fs::write(&log, b"the previous log").unwrap();
    for fail_after in [0, 1, 8, 100, 1000, 10_000, size / 2, size - 1] {
        let e = logged(&s, &log, Some(fail_after)).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, RunError::Log { .. }), "{fail_after}: {text}");
        assert!(text.contains("no space left on device (disk full)"), "{fail_after}: {text}");
        assert!(text.contains(&log.display().to_string()), "{text}");
        assert_eq!(names(dir), ["out.mcap"], "{fail_after}: a temporary file was left");
        assert_eq!(std::fs::read(&log).unwrap(), b"the previous log", "{fail_after}");
    }
    // Room for exactly the log: it is written whole.
    assert_eq!(logged(&s, &log, Some(size)).unwrap(), size);
    assert_eq!(std::fs::read(&log).unwrap(), complete);
}

#[test]
fn logs_get_the_permissions_of_a_newly_created_file() {
    use std::os::unix::fs::PermissionsExt;
    let dir_folder = folder("mode");
    let dir = dir_folder.path();
    let log = dir.join("out.mcap");
    logged(&scenario("cart-straight.toml"), &log, None).unwrap();
    let plain = dir.join("plain");
    std::fs::File::create(&plain).unwrap();
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode();
    assert_eq!(mode(&log), mode(&plain));
}

#[test]
fn two_runs_on_one_path_at_once_leave_one_whole_log_of_either() {
    let (a, b) = (scenario("cart-arc.toml"), scenario("cart-straight.toml"));
    let dir_folder = folder("race");
    let dir = dir_folder.path();
    let (ref_a, ref_b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    logged(&a, &ref_a, None).unwrap();
    logged(&b, &ref_b, None).unwrap();
    let (ref_a, ref_b) = (std::fs::read(&ref_a).unwrap(), std::fs::read(&ref_b).unwrap());
    let same_dir = dir.join("same");
    std::fs::create_dir(&same_dir).unwrap();
    let same = same_dir.join("same.mcap");
    for round in 0..4 {
        std::thread::scope(|scope| {
            let ta = scope.spawn(|| logged(&a, &same, None));
            let tb = scope.spawn(|| logged(&b, &same, None));
            ta.join().unwrap().unwrap();
            tb.join().unwrap().unwrap();
        });
        assert_eq!(names(&same_dir), ["same.mcap"], "round {round}");
        let got = std::fs::read(&same).unwrap();
        assert!(got == ref_a || got == ref_b, "round {round}: neither run's whole log");
    }
}

#[test]
fn targets_that_are_not_regular_files_are_refused_and_kept() {
    let s = scenario("cart-straight.toml");
    let dir_folder = folder("targets");
    let dir = dir_folder.path();
    let kept = dir.join("kept");
    std::fs::write(&kept, b"kept").unwrap();
    let link = dir.join("link.mcap");
    std::os::unix::fs::symlink(&kept, &link).unwrap();
    let fifo = dir.join("fifo.mcap");
    assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let sub = dir.join("sub");
    std::fs::create_dir(&sub).unwrap();
    let before = names(dir);
    for (target, why) in [
        (&sub, "it is a folder"),
        (&link, "it is a symbolic link"),
        (&fifo, "it is a FIFO"),
        (&dir.join("sub/"), "ends in a path separator"),
        (&dir.join("sub/.."), "names a folder"),
    ] {
        let e = logged(&s, target, None).unwrap_err();
        assert!(matches!(e, RunError::Output { .. }), "{}: {e}", target.display());
        assert!(e.to_string().contains(why), "{}: {e}", target.display());
    }
    assert_eq!(names(dir), before);
    assert!(names(&sub).is_empty());
    assert_eq!(std::fs::read(&link).unwrap(), b"kept");
    // Checked without a run: a device, and the run's own input.
    let e = check_output(Path::new("/dev/null"), &[]).unwrap_err();
    assert!(e.to_string().contains("it is a device"), "{e}");
    let e = check_output(&kept, &[&kept]).unwrap_err();
    assert!(e.to_string().contains("an input of this run"), "{e}");
    assert!(check_output(&kept, &[]).is_ok() && check_output(&dir.join("new.mcap"), &[&kept]).is_ok());
    for text in ["", "a/", "a/.", "..", "/"] {
        assert!(path_text_problem(text).is_some(), "{text:?}");
    }
    for text in ["a", "runs/a.mcap", "./a.mcap", "/tmp/x"] {
        assert_eq!(path_text_problem(text), None, "{text:?}");
    }
}

#[test]
fn the_scenario_output_path_must_name_a_file() {
    let base = "description = \"t\"\n[model]\nkind = \"cart\"\n[simulation]\nduration = 1.0\n\
                integrator = { kind = \"rk4\", dt = 0.001 }\n[output]\n";
    for (path, column) in [("", 8), ("runs/", 8)] {
        let text = format!("{base}path = \"{path}\"\n");
        let e = Scenario::parse("s.toml", "s", &text).unwrap_err();
        let at = e.location.unwrap();
        assert_eq!((at.line, at.column), (8, column), "{e}");
    }
    let text = format!("{base}path = \"runs/s.mcap\"\n");
    assert_eq!(Scenario::parse("s.toml", "s", &text).unwrap().output.path, Some("runs/s.mcap".into()));
}

/// Reads every message of `bytes`; `Err` at the first problem.
fn read_all(bytes: &[u8]) -> Result<usize, String> {
    let mut n = 0;
    for m in Messages::new(bytes) {
        let m = m.map_err(|e| e.to_string())?;
        serde_json::from_slice::<serde_json::Value>(&m.data).map_err(|e| e.to_string())?;
        n += 1;
    }
    Ok(n)
}

#[test]
fn corrupt_logs_read_as_errors_never_an_abort() {
    let dir_folder = folder("corrupt");
    let dir = dir_folder.path();
    let log = dir.join("cart-arc.mcap");
    logged(&scenario("cart-arc.toml"), &log, None).unwrap();
    let good = std::fs::read(&log).unwrap();
    let summary = mcap::Summary::read(&good).unwrap().unwrap();
    assert_eq!(read_all(&good).unwrap() as u64, summary.stats.unwrap().message_count);
    // The byte that made mcap's reader trust a record of exabytes: here
    // the chunk's CRC is checked before any record in it is read.
    let mut bytes = good.clone();
    bytes[1004] ^= 0xff;
    let e = read_all(&bytes).unwrap_err();
    assert!(e.contains("Chunk CRC failed"), "{e}");
    // A short run's log (the same records, fewer messages): every byte of
    // its first and last KiB (header, schemas, metadata, first chunk;
    // summary and footer) and a stride through the rest, each flipped and
    // set to 0xff; then truncations. A fixed budget of about 3000 reads.
    let text = scenario("cart-arc.toml").text.replace("duration = 4.0", "duration = 0.05");
    let short = Scenario::parse("cart-arc.toml", "cart-arc", &text).unwrap();
    assert_eq!(short.duration, 0.05);
    logged(&short, &log, None).unwrap();
    let good = std::fs::read(&log).unwrap();
    let len = good.len();
    read_all(&good).unwrap();
    let (mut cases, mut errors) = (0usize, 0usize);
    let offsets = (0..1024).chain((1024..len - 1024).step_by(131)).chain(len - 1024..len);
    for offset in offsets {
        for value in [good[offset] ^ 0xff, 0xff] {
            if value == good[offset] {
                continue;
            }
            let mut bytes = good.clone();
            bytes[offset] = value;
            cases += 1;
            errors += usize::from(read_all(&bytes).is_err());
        }
    }
    for cut in (0..len).step_by(251) {
        assert!(read_all(&good[..cut]).is_err(), "a log cut at {cut} bytes read as whole");
    }
    // The data and summary sections and every chunk carry a CRC that the
    // reader checks: each change is caught.
    assert_eq!(errors, cases, "changes read as a valid log");
}
