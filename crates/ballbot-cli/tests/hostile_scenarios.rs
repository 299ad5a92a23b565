//! Hostile values in shipped scenarios through the `ballbot` binary: what
//! `check` rejects `run` rejects too (exit 2, nothing written), and what
//! both accept runs to an outcome with a log of finite numbers.

use std::path::PathBuf;
use std::process::{Command, Stdio};

mod common;
use common::{bin, scenarios};

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ballbot-hostile-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// The shipped scenario `name` with `from` replaced by `to`, written to a
/// file of its own.
fn edited(name: &str, from: &str, to: &str, file: &str) -> PathBuf {
    let text = std::fs::read_to_string(scenarios().join(name)).unwrap();
    assert!(text.contains(from), "{name} has no {from:?}");
    let out = tmp(file);
    std::fs::write(&out, text.replacen(from, to, 1)).unwrap();
    out
}

/// Each reproduction: scenario, edit, words of the error.
const REJECTED: &[(&str, &str, &str, &str)] = &[
    (
        "pid-thesis-gains.toml",
        "max_tilt_deg = 60.0",
        "max_tilt_deg = 5e-324",
        "max_tilt_deg = 5e-324 is 0 rad",
    ),
    (
        "pid-thesis-gains.toml",
        "max_tilt_deg = 60.0",
        "max_tilt_deg = 1e-322",
        "max_tilt_deg = 1e-322 is 0 rad",
    ),
    (
        "push-recovery.toml",
        "impulse = [0.0, -3.0, 0.0]",
        "impulse = [0.0, -1e300, 0.0]",
        "impulse (N s) [0, -1e300, 0]",
    ),
    (
        "torque-wheels-1-2.toml",
        "tau = [0.1, 0.1, 0.0, 0.0]",
        "tau = [0.1, 0.1, 1e308, 0.0]",
        "tau contains 1e308 N m",
    ),
    ("lqr.toml", "duration = 10.0", "duration = 1.7e308", "makes inf control samples: at most 100000000"),
    ("lqr.toml", "dt = 0.0005", "dt = 1e-300", "dt = 1e-300 s makes 1e297 RK4 steps"),
    ("lqr.toml", "duration = 10.0", "duration = 10.0005", "use 10 s or 10.001 s"),
];

#[test]
fn check_and_run_reject_the_same_hostile_values_and_write_nothing() {
    for (i, (name, from, to, words)) in REJECTED.iter().enumerate() {
        let file = edited(name, from, to, &format!("rejected-{i}.toml"));
        let check = bin().arg("check").arg(&file).output().unwrap();
        let stderr = String::from_utf8_lossy(&check.stderr);
        assert_eq!(check.status.code(), Some(2), "check {to}: {stderr}");
        assert!(stderr.contains(words) && stderr.contains(&format!("rejected-{i}.toml:")), "{to}: {stderr}");
        let log = tmp(&format!("rejected-{i}.mcap"));
        let run = bin().arg("run").arg(&file).arg("-o").arg(&log).output().unwrap();
        assert_eq!(run.status.code(), Some(2), "run {to}: {}", String::from_utf8_lossy(&run.stderr));
        assert!(!log.exists() && !log.with_extension("mcap.partial").exists(), "{to}: wrote a log");
    }
}

#[test]
fn a_stop_request_ends_a_run_inside_a_long_control_period() {
    // A one-second period of a million RK4 steps; Ctrl-C lands in the first.
    let file = edited("lqr.toml", "rate = 1000.0", "rate = 1.0", "long-period.toml");
    let text = std::fs::read_to_string(&file).unwrap().replace("dt = 0.0005", "dt = 1e-6");
    std::fs::write(&file, text).unwrap();
    let log = tmp("long-period.mcap");
    let child = bin()
        .args(["run", "--json", "-o"])
        .arg(&log)
        .arg(&file)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(500));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["t_end"], 0.0, "{summary}");
    assert!(log.exists() && !log.with_extension("mcap.partial").exists());
}
