//! Faults around `ballbot run` and `ballbot plot`: signals during a run, a
//! full disk, two runs on one path, output paths that must not be replaced,
//! corrupt logs. Each fault leaves either the previous file untouched or a
//! complete valid log, never a temporary file, and an exit code that says
//! which.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::{bin, scenarios, stderr};

/// Long enough to mean a hang, never a speed limit.
const HANG: Duration = Duration::from_secs(120);

/// A fresh, empty folder for one test, removed with everything in it when
/// dropped.
fn folder(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("ballbot-faults-{name}-")).tempdir().unwrap()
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

/// The shipped `lqr` scenario made to run for a day, in `dir`.
fn endless(dir: &Path) -> PathBuf {
    let file = dir.join("endless.toml");
    let text = std::fs::read_to_string(scenarios().join("lqr.toml")).unwrap();
    assert!(text.contains("duration = 10.0"));
    std::fs::write(&file, text.replace("duration = 10.0", "duration = 86400.0")).unwrap();
    file
}

/// Waits for `child`, killing it and failing if it hangs.
fn wait(mut child: Child, what: &str) -> Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > HANG {
            let _ = child.kill();
            panic!("{what}: still running after {HANG:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

/// Waits until `dir` holds something that `keep` does not name (a run's
/// temporary file), failing on a hang.
fn wait_for_new_file(dir: &Path, keep: &[&str], child: &mut Child) {
    let start = Instant::now();
    while names(dir).iter().all(|n| keep.contains(&n.as_str())) {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before writing its log");
        assert!(start.elapsed() < HANG, "no log file appeared in {HANG:?}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The messages of a complete MCAP log, read with the mcap crate; fails on
/// anything short of a whole valid file.
fn read_log(path: &Path) -> Vec<(String, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a complete log has a summary");
    let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            (m.channel.topic.clone(), serde_json::from_slice(&m.data).unwrap())
        })
        .collect();
    assert_eq!(summary.stats.unwrap().message_count, msgs.len() as u64);
    msgs
}

#[test]
fn signals_end_a_run_with_a_complete_log_and_their_own_exit_code() {
    for (signal, code) in [("INT", 130), ("TERM", 143), ("HUP", 129)] {
        let dir_folder = folder(&format!("signal-{signal}"));
        let dir = dir_folder.path();
        let scenario = endless(dir);
        let log = dir.join("out.mcap");
        let mut child = bin()
            .arg("run")
            .arg(&scenario)
            .arg("-o")
            .arg(&log)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        wait_for_new_file(dir, &["endless.toml"], &mut child);
        let sent =
            Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status().unwrap();
        assert!(sent.success());
        let out = wait(child, signal);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {}", stderr(&out));
        assert_eq!(names(dir), ["endless.toml", "out.mcap"], "SIG{signal}: a temporary file was left");
        let msgs = read_log(&log);
        let (_, end) = msgs.iter().rev().find(|(t, _)| t == "/ballbot/events").unwrap();
        assert_eq!(end["kind"], "end", "SIG{signal}");
        assert!(end["detail"].as_str().unwrap().starts_with("interrupted"), "SIG{signal}: {end}");
    }
}

/// Processor time `pid` has used (s), from `/proc/PID/stat` (Linux).
fn cpu_seconds(pid: u32) -> f64 {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
    // The fields after the command's closing parenthesis; utime and stime
    // are the 12th and 13th of them, in clock ticks (100 a second).
    let fields: Vec<&str> = stat.rsplit_once(')').map_or("", |(_, rest)| rest).split_whitespace().collect();
    let ticks = |i: usize| fields.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// A signal stops `ballbot batch` with its own exit code, keeping no
/// summary; sent once the batch is running (its process has used 0.2 s of
/// processor time: resolving takes milliseconds).
#[test]
fn signals_stop_a_batch_with_their_own_exit_code() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir_folder = folder(&format!("batch-signal-{signal}"));
        let scenario = endless(dir_folder.path());
        let mut child = bin()
            .arg("batch")
            .args([&scenario, &scenario, &scenario])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while cpu_seconds(child.id()) < 0.2 {
            assert!(child.try_wait().unwrap().is_none(), "the batch of a day ended");
            assert!(start.elapsed() < HANG, "the batch did not start in {HANG:?}");
            std::thread::sleep(Duration::from_millis(10));
        }
        let sent =
            Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status().unwrap();
        assert!(sent.success());
        let out = wait(child, signal);
        assert_eq!(out.status.code(), Some(code), "SIG{signal}: {}", stderr(&out));
        assert!(out.stdout.is_empty(), "SIG{signal}: a summary was printed");
        assert!(stderr(&out).contains("interrupted: no summary kept"), "SIG{signal}: {}", stderr(&out));
    }
}

/// A tmpfs of `kib` KiB mounted at a fresh folder, unmounted on drop; `None`
/// where this machine does not let the test mount one.
struct Tmpfs(tempfile::TempDir);

impl Tmpfs {
    fn mount(name: &str, kib: u32) -> Option<Self> {
        let dir = folder(name);
        let ok = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={kib}k"), "ballbot-test"])
            .arg(dir.path())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        ok.then_some(Self(dir))
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.0.path()).status();
    }
}

/// The assertions on a run that met a full disk writing `log`, which held
/// `before`: named as such, the old log untouched, no temporary file.
fn assert_full_disk(message: &str, dir: &Path, log: &Path, before: &[u8]) {
    assert!(message.contains("no space left on device (disk full)"), "{message}");
    assert!(message.contains(&log.display().to_string()), "{message}");
    assert_eq!(names(dir), ["out.mcap"], "a temporary file was left");
    assert_eq!(std::fs::read(log).unwrap(), before, "the previous log was changed");
}

#[test]
fn a_full_disk_ends_the_run_naming_it_and_keeps_the_previous_log() {
    // A complete short log, then a 10 s run that cannot fit beside it.
    let short_folder = folder("short");
    let short = short_folder.path();
    let text = std::fs::read_to_string(scenarios().join("lqr.toml")).unwrap();
    let scenario = short.join("lqr.toml");
    std::fs::write(&scenario, &text).unwrap();
    let short_scenario = short.join("short.toml");
    std::fs::write(&short_scenario, text.replace("duration = 10.0", "duration = 0.05")).unwrap();
    match Tmpfs::mount("tmpfs", 192) {
        Some(fs) => {
            let log = fs.0.path().join("out.mcap");
            let out = bin().arg("run").arg(&short_scenario).arg("-o").arg(&log).output().unwrap();
            assert!(out.status.success(), "{}", stderr(&out));
            let before = std::fs::read(&log).unwrap();
            read_log(&log);
            let out = bin().arg("run").arg(&scenario).arg("-o").arg(&log).output().unwrap();
            assert_eq!(out.status.code(), Some(4), "{}", stderr(&out));
            assert_full_disk(&stderr(&out), fs.0.path(), &log, &before);
        }
        None => {
            // No mount here: the same run through the library, with a log
            // writer that fails after as many bytes as the tmpfs would hold.
            eprintln!("cannot mount a tmpfs here: full disk injected through the library");
            let dir_folder = folder("injected");
            let dir = dir_folder.path();
            let log = dir.join("out.mcap");
            let run = |file: &Path, fail_after| {
                let s = ballbot_scenario::Scenario::from_path(file).unwrap();
                let options = ballbot_scenario::RunOptions {
                    log: Some(&log),
                    fail_log_after: fail_after,
                    ..Default::default()
                };
                ballbot_scenario::run(&s, options)
            };
            run(&short_scenario, None).unwrap();
            let before = std::fs::read(&log).unwrap();
            let e = run(&scenario, Some(192 * 1024 - before.len() as u64)).unwrap_err();
            assert!(matches!(e, ballbot_scenario::RunError::Log { .. }), "{e}");
            assert_full_disk(&e.to_string(), dir, &log, &before);
        }
    }
}

#[test]
fn two_runs_on_one_path_leave_one_whole_log_of_either() {
    let dir_folder = folder("race");
    let dir = dir_folder.path();
    let (a, b) = (scenarios().join("thesis-pid.toml"), scenarios().join("lqr.toml"));
    // Each run's log on its own, for comparison (the runs are deterministic).
    let (ref_a, ref_b) = (dir.join("a.mcap"), dir.join("b.mcap"));
    for (s, log) in [(&a, &ref_a), (&b, &ref_b)] {
        assert!(bin().arg("run").arg(s).arg("-o").arg(log).output().unwrap().status.success());
    }
    let (ref_a, ref_b) = (std::fs::read(&ref_a).unwrap(), std::fs::read(&ref_b).unwrap());
    let same = dir.join("same").join("same.mcap");
    std::fs::create_dir(same.parent().unwrap()).unwrap();
    for round in 0..3 {
        let spawn =
            |s: &Path| bin().arg("run").arg(s).arg("-o").arg(&same).stdout(Stdio::null()).spawn().unwrap();
        let keep: Vec<String> = names(same.parent().unwrap());
        let keep: Vec<&str> = keep.iter().map(String::as_str).collect();
        let mut first = spawn(&a);
        // The second starts while the first is writing.
        wait_for_new_file(same.parent().unwrap(), &keep, &mut first);
        let second = spawn(&b);
        let (sa, sb): (ExitStatus, ExitStatus) = (wait(first, "first").status, wait(second, "second").status);
        assert!(sa.success() && sb.success(), "round {round}: {sa} {sb}");
        assert_eq!(names(same.parent().unwrap()), ["same.mcap"], "round {round}: a temporary file was left");
        read_log(&same);
        let got = std::fs::read(&same).unwrap();
        assert!(got == ref_a || got == ref_b, "round {round}: the log is neither run's whole log");
    }
}

/// Runs `scenario` with `-o target` and asserts it is refused with exit 2
/// before simulating (the scenario runs for a day), naming `why`.
fn assert_refused(scenario: &Path, target: &Path, why: &str) {
    let child = bin()
        .arg("run")
        .arg(scenario)
        .arg("-o")
        .arg(target)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let out = wait(child, why);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{why}: {err}");
    assert!(err.contains(why) && err.contains("nothing was written"), "expected `{why}` in: {err}");
}

#[test]
fn output_paths_that_are_not_regular_files_are_refused_before_the_run() {
    let dir_folder = folder("targets");
    let dir = dir_folder.path();
    let scenario = endless(dir);
    let text = std::fs::read(&scenario).unwrap();
    let adir = dir.join("adir");
    std::fs::create_dir(&adir).unwrap();
    let kept = dir.join("kept.mcap");
    std::fs::write(&kept, b"not to be replaced").unwrap();
    let link = dir.join("link.mcap");
    std::os::unix::fs::symlink(&kept, &link).unwrap();
    let fifo = dir.join("fifo.mcap");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let hard = dir.join("hard.toml");
    std::fs::hard_link(&scenario, &hard).unwrap();
    let before = names(dir);
    assert_refused(&scenario, &adir, "it is a folder");
    assert_refused(&scenario, &link, "it is a symbolic link");
    assert_refused(&scenario, &fifo, "it is a FIFO");
    assert_refused(&scenario, &scenario, "an input of this run");
    assert_refused(&scenario, &hard, "an input of this run");
    assert_refused(&scenario, Path::new("/dev/null"), "it is a device");
    assert_refused(&scenario, &dir.join("somedir/"), "ends in a path separator");
    // An empty -o is clap's to refuse.
    let out = bin().arg("run").arg(&scenario).args(["-o", ""]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(names(dir), before, "something was written");
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
    assert_eq!(std::fs::read(&kept).unwrap(), b"not to be replaced");
    assert_eq!(std::fs::read(&scenario).unwrap(), text);
    assert!(names(&adir).is_empty());
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
    assert!(std::fs::symlink_metadata("/dev/null").unwrap().file_type().is_char_device());
}

#[test]
fn check_rejects_an_output_path_that_names_no_file_with_its_location() {
    let dir_folder = folder("output-path");
    let dir = dir_folder.path();
    let text = std::fs::read_to_string(scenarios().join("lqr.toml")).unwrap();
    let file = dir.join("bad.toml");
    let (itself, folder) = (file.display().to_string(), dir.display().to_string());
    for (path, why) in [
        ("", "the log path is empty"),
        ("somedir/", "ends in a path separator"),
        ("runs/..", "names a folder"),
        // What `run` refuses, `check` refuses too.
        (itself.as_str(), "an input of this run"),
        (folder.as_str(), "it is a folder"),
    ] {
        std::fs::write(&file, text.replace("[output]\n", &format!("[output]\npath = \"{path}\"\n"))).unwrap();
        let line = text.lines().position(|l| l == "[output]").unwrap() + 2;
        let out = bin().arg("check").arg(&file).output().unwrap();
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{path:?}: {err}");
        assert!(
            err.starts_with(&format!("error: {}:{line}:8: ", file.display())) && err.contains(why),
            "{path:?}: {err}"
        );
    }
}

#[test]
fn plot_reports_a_corrupt_log_as_bad_input() {
    let dir_folder = folder("corrupt");
    let dir = dir_folder.path();
    let log = dir.join("cart-arc.mcap");
    assert!(bin()
        .arg("run")
        .arg(scenarios().join("cart-arc.toml"))
        .arg("-o")
        .arg(&log)
        .output()
        .unwrap()
        .status
        .success());
    let good = std::fs::read(&log).unwrap();
    let bad = dir.join("bad.mcap");
    // Byte 1004 makes a chunk claim petabytes; the others are spread over the file.
    let offsets = [1004].into_iter().chain((0..good.len()).step_by(good.len() / 23));
    for offset in offsets {
        let mut bytes = good.clone();
        bytes[offset] ^= 0xff;
        std::fs::write(&bad, &bytes).unwrap();
        let child = bin()
            .arg("plot")
            .arg(&bad)
            .arg("-o")
            .arg(dir.join("bad.svg"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let out = wait(child, &format!("plot with byte {offset} flipped"));
        let err = stderr(&out);
        assert!(matches!(out.status.code(), Some(0 | 2)), "byte {offset}: {:?} {err}", out.status);
        if offset == 1004 {
            assert_eq!(out.status.code(), Some(2), "{err}");
            assert!(err.contains("bad.mcap") && err.contains("corrupt"), "{err}");
        }
    }
}

#[test]
fn a_closed_stdout_does_not_change_the_outcome() {
    for json in [false, true] {
        let mut child = bin()
            .args(["run", "--no-log"])
            .args(json.then_some("--json"))
            .arg(scenarios().join("cart-arc.toml"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // The reader goes away before the summary is printed (`ballbot run | head -c 0`).
        drop(child.stdout.take());
        let out = wait(child, "closed stdout");
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(0), "json {json}: {err}");
        assert!(!err.contains("panicked"), "json {json}: {err}");
    }
    // Likewise a closed stderr for an error message.
    let mut child = bin()
        .arg("run")
        .arg(scenarios().join("missing.toml"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    assert_eq!(wait(child, "closed stderr").status.code(), Some(2));
}

/// Coordinates of the ballbot's `q`.
const Q: usize = ballbot_core::models::ballbot::STATES / 2;

/// `(t (s), q)` samples of a crafted state channel.
type States = Vec<(f64, [f64; Q])>;

/// A valid log of `/ballbot/state` messages `(t (s), q)` at rest, written
/// by the library's own log writer with the metadata a run writes, so only
/// the values are unusual.
fn crafted_log(path: &Path, states: &States) {
    use ballbot_scenario::model::LoggedModel;
    let model = ballbot_core::Ballbot::new(ballbot_core::BallbotParams::<f64>::default()).unwrap();
    let (topic, schema_name, schema) = model.state_channel();
    let metadata = std::collections::BTreeMap::from([
        ("name".to_owned(), "extreme".to_owned()),
        ("model".to_owned(), "ballbot".to_owned()),
        ("parameters".to_owned(), "{}".to_owned()),
        ("wheel_azimuths_deg".to_owned(), "[90.0, 0.0, 270.0, 180.0]".to_owned()),
    ]);
    let mut log =
        ballbot_scenario::log::Log::create(path, (topic, schema_name, &schema), &[], metadata, None).unwrap();
    for (t, q) in states {
        let names = &ballbot_core::models::ballbot::STATE_NAMES[..Q];
        let named = |v: &[f64; Q]| -> serde_json::Map<String, serde_json::Value> {
            names.iter().zip(v).map(|(n, v)| ((*n).to_owned(), serde_json::json!(v))).collect()
        };
        let msg = serde_json::json!({ "t": t, "q": named(q), "q_dot": named(&[0.0; Q]) });
        log.write(ballbot_scenario::log::Topic::State, *t, &msg).unwrap();
    }
    log.finish().unwrap();
}

#[test]
fn plot_draws_or_refuses_extreme_values_without_hanging() {
    let dir_folder = folder("extreme");
    let dir = dir_folder.path();
    let log = dir.join("extreme.mcap");
    let huge = f64::MAX / 2.0;
    let cases: Vec<(&str, States)> = vec![
        // A span far below the values' resolution: ticks cannot advance.
        ("offset", vec![(0.0, [1e20; Q]), (1.0, [1e20 + 1e5; Q])]),
        ("tiny", vec![(0.0, [1e-300; Q]), (1.0, [2e-300; Q])]),
        // A span that overflows.
        ("wide", vec![(0.0, [-huge; Q]), (1.0, [huge; Q])]),
        // Log times near the end of the u64 nanosecond range.
        ("late", vec![(1.8e10, [0.0; Q]), (1.8e10 + 1e-3, [1.0; Q])]),
        ("one sample", vec![(0.5, [0.1; Q])]),
    ];
    for (name, states) in cases {
        crafted_log(&log, &states);
        let child = bin()
            .arg("plot")
            .arg(&log)
            .arg("-o")
            .arg(dir.join("extreme.svg"))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let out = wait(child, name);
        let err = stderr(&out);
        if name == "wide" {
            assert_eq!(out.status.code(), Some(2), "{name}: {err}");
            assert!(err.contains("extreme.mcap") && err.contains("more than an axis can hold"), "{err}");
        } else {
            assert!(out.status.success(), "{name}: {err}");
            assert!(std::fs::read_to_string(dir.join("extreme.svg")).unwrap().contains("<svg"), "{name}");
        }
        let _ = std::fs::remove_file(dir.join("extreme.svg"));
    }
}

#[test]
fn inputs_that_are_no_regular_file_are_bad_input_not_a_hang() {
    let dir_folder = folder("inputs");
    let dir = dir_folder.path();
    let fifo = dir.join("fifo.toml");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let inputs = [
        (fifo.as_path(), "it is a FIFO"),
        (dir, "it is a folder"),
        (Path::new("/dev/zero"), "it is a device"),
    ];
    for (input, why) in inputs {
        let commands: [&[&str]; 4] =
            [&["check"], &["run", "--no-log"], &["plot", "-o", "out.svg"], &["sweep", "-o", "out.parquet"]];
        for args in commands {
            let child = bin()
                .args(args)
                .arg(input)
                .current_dir(dir)
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let what = format!("{args:?} {}", input.display());
            let out = wait(child, &what);
            let err = stderr(&out);
            assert_eq!(out.status.code(), Some(2), "{what}: {err}");
            assert!(err.contains(&*input.to_string_lossy()) && err.contains(why), "{what}: {err}");
        }
    }
    assert!(!dir.join("out.svg").exists() && !dir.join("out.parquet").exists());
}
