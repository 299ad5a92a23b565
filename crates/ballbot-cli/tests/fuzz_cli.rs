//! Fuzzing `ballbot run`, `check` and `plot` through the binary, with the
//! mutations of the fuzzing harness (`ballbot-testkit`'s `fuzz`) (a smaller budget: each case
//! starts processes), and log paths (`-o` or `output.path`) that cannot take
//! a log. Per case: `check` and `run` agree on whether the file is bad;
//! `run` exits 0, 1, 2 or 3 (130 only when the harness sent SIGINT, 4 only
//! for a bad log path), writes nothing on exit 2 or 4, leaves no other file
//! than its log, never touches the scenario file, and its log is valid
//! against its schemas; `plot` of a damaged copy of the log exits 0 or 2
//! (a corrupt log is bad input). `BALLBOT_FUZZ_SEED`,
//! `BALLBOT_FUZZ_CLI_CASES` and `BALLBOT_FUZZ_FINDINGS` change the run
//! (docs/fuzzing.md).

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use ballbot_scenario::Scenario;
use ballbot_testkit::fuzz::check::{files, minimize, substeps, within_limits, Finding, Oracle, HANG_TIMEOUT};
use ballbot_testkit::fuzz::{case_rng, env_number, shipped_corpus, DEFAULT_SEED};
use rand::seq::IndexedRandom;
use rand::Rng;

/// Cases of the test command's run (docs/fuzzing.md has the measured rate).
const DEFAULT_CASES: u64 = 100;

/// Wall time after which a run still going gets SIGINT, as from Ctrl-C:
/// keeps long (legal) runs cheap.
const WALL_BUDGET: Duration = Duration::from_secs(3);

/// Attempts to shorten each failing case before it is reported.
const MINIMIZE_ATTEMPTS: usize = 40;

/// Log paths that cannot take a log: empty, the working directory, an
/// existing directory (`adir`, made for each case), a missing directory,
/// the scenario itself.
const EDGE_PATHS: [&str; 6] = ["", ".", "adir", "adir/", "missing/log.mcap", "scenario.toml"];

/// The log path of the usual case, `-o out.mcap`.
const LOG: &str = "out.mcap";

/// One case: the scenario file, where the run writes its log, and how the
/// log is damaged for `plot`.
struct Input {
    bytes: Vec<u8>,
    /// The `-o` argument; `None`: the scenario's `output.path`, else
    /// `runs/NAME.mcap`.
    output: Option<&'static str>,
    /// `(byte index, xor mask)` of the damage, if `plot` is tried.
    damage: Option<(usize, u8)>,
}

struct Case {
    /// The case's scratch directory: the scenario and what the run writes.
    dir: PathBuf,
    /// Where the processes' output goes (outside `dir`).
    io: PathBuf,
    oracle: Oracle,
}

/// How a process ended, and whether the harness interrupted it.
struct Ended {
    status: ExitStatus,
    interrupted: bool,
    stdout: String,
    stderr: String,
}

impl Case {
    /// Runs `ballbot ARGS`; `interrupt`: send SIGINT after [`WALL_BUDGET`]
    /// (`run` handles it; `check` and `plot` have no long work to stop).
    fn command(&self, args: &[&str], interrupt: bool) -> Result<Ended, Finding> {
        let harness = |e: std::io::Error| Finding::new("harness", e.to_string());
        let (out, err) = (self.io.join("stdout"), self.io.join("stderr"));
        let mut child = Command::new(env!("CARGO_BIN_EXE_ballbot"))
            .args(args)
            .current_dir(&self.dir)
            .stdin(Stdio::null())
            .stdout(std::fs::File::create(&out).map_err(harness)?)
            .stderr(std::fs::File::create(&err).map_err(harness)?)
            .spawn()
            .map_err(harness)?;
        let started = Instant::now();
        let mut interrupted = false;
        let status = loop {
            if let Some(status) = child.try_wait().map_err(harness)? {
                break status;
            }
            let waited = started.elapsed();
            if interrupt && !interrupted && waited > WALL_BUDGET {
                let sent = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
                interrupted = sent.map_err(harness)?.success();
            } else if waited > WALL_BUDGET + HANG_TIMEOUT {
                let _ = child.kill();
                let _ = child.wait();
                let why = if interrupted { "ignored SIGINT" } else { "did not end" };
                return Err(Finding::new("hang", format!("`ballbot {}` {why}", args[0])));
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        let read = |p: &Path| String::from_utf8_lossy(&std::fs::read(p).unwrap_or_default()).into_owned();
        Ok(Ended { status, interrupted, stdout: read(&out), stderr: read(&err) })
    }

    /// Checks `check`, `run` and `plot` on the scenario file `bytes`.
    fn check(&mut self, input: &Input) -> Result<(), Finding> {
        let bytes = &input.bytes[..];
        let _ = std::fs::remove_dir_all(&self.dir);
        std::fs::create_dir_all(&self.dir).map_err(|e| Finding::new("harness", e.to_string()))?;
        let scenario = self.dir.join("scenario.toml");
        std::fs::write(&scenario, bytes).map_err(|e| Finding::new("harness", e.to_string()))?;
        std::fs::create_dir(self.dir.join("adir")).map_err(|e| Finding::new("harness", e.to_string()))?;
        // An accepted scenario beyond the run limits would run for ever.
        if let Ok(s) = Scenario::from_path(&scenario) {
            within_limits(s.duration, s.control_period, substeps(&s))?;
        }
        let checked = self.command(&["check", "scenario.toml"], false)?;
        let check_code = exit_code("check", &checked)?;
        let ran = match input.output {
            Some(path) => self.command(&["run", "scenario.toml", "-o", path, "--json"], true)?,
            None => self.command(&["run", "scenario.toml", "--json"], true)?,
        };
        let code = exit_code("run", &ran)?;
        // A log path that cannot be written may fail as such (exit 4).
        let may_fail_writing = input.output != Some(LOG);
        if !(matches!(code, 0..=3) || code == 130 && ran.interrupted || code == 4 && may_fail_writing) {
            return Err(Finding::new("exit", format!("run exited {code}: {}", last_line(&ran.stderr))));
        }
        // `check` cannot know of a bad `-o`.
        let bad_flag = input.output.is_some_and(|p| p != LOG);
        if check_code == 2 && code != 2 || code == 2 && check_code != 2 && !bad_flag {
            return Err(Finding::new(
                "check",
                format!("check exited {check_code} but run {code}: {}", last_line(&ran.stderr)),
            ));
        }
        if std::fs::read(&scenario).ok().as_deref() != Some(bytes) {
            return Err(Finding::new("overwrite", "the run changed the scenario file"));
        }
        let mut left = files(&self.dir);
        left.retain(|f| f != "scenario.toml");
        if code == 2 || code == 4 {
            if !left.is_empty() {
                return Err(Finding::new(
                    "leftover",
                    format!("exit {code} ({}) but wrote {left:?}", last_line(&ran.stderr)),
                ));
            }
            if code == 2 && !bad_flag && !ran.stderr.contains("scenario.toml") {
                return Err(Finding::new(
                    "message",
                    format!("does not name the file: {}", ran.stderr.trim()),
                ));
            }
            return Ok(());
        }
        let summary: serde_json::Value = serde_json::from_str(&ran.stdout).map_err(|e| {
            Finding::new("summary", format!("exit {code}, no JSON summary ({e}): {}", last_line(&ran.stderr)))
        })?;
        let log = summary["log"].as_str().map(PathBuf::from);
        let named: Vec<String> = log.iter().map(|p| p.display().to_string()).collect();
        if left != named {
            return Err(Finding::new("leftover", format!("exit {code}, log {named:?}, files {left:?}")));
        }
        let Some(log) = log else { return Ok(()) };
        let bytes = std::fs::read(self.dir.join(&log)).map_err(|e| Finding::new("log", e.to_string()))?;
        if summary["log_bytes"].as_u64() != Some(bytes.len() as u64) {
            return Err(Finding::new(
                "log",
                format!("summary says {} B, file has {}", summary["log_bytes"], bytes.len()),
            ));
        }
        self.oracle.validate_log(&bytes)?;
        if let Some((at, flip)) = input.damage {
            let mut damaged = bytes;
            let i = at % damaged.len();
            damaged[i] ^= flip.max(1);
            std::fs::write(self.dir.join("damaged.mcap"), &damaged)
                .map_err(|e| Finding::new("harness", e.to_string()))?;
            let plotted = self.command(&["plot", "damaged.mcap", "-o", "plot.svg"], false)?;
            let what = format!("byte {i} of {} xor {}", damaged.len(), flip.max(1));
            let code = exit_code("plot", &plotted)
                .map_err(|f| Finding::new(f.kind, format!("{}, log {what}", f.detail)))?;
            if code != 0 && code != 2 {
                let why = last_line(&plotted.stderr);
                return Err(Finding::new(
                    "plot",
                    format!("plot of the log with {what} exited {code}: {why}"),
                ));
            }
        }
        Ok(())
    }
}

/// The scenario `bytes` with `output.path = path`, when they are TOML.
fn with_output_path(bytes: Vec<u8>, path: &str) -> Vec<u8> {
    let Some(mut table) = std::str::from_utf8(&bytes).ok().and_then(|t| t.parse::<toml::Table>().ok()) else {
        return bytes;
    };
    let output = table.entry("output").or_insert_with(|| toml::Table::new().into());
    match output.as_table_mut() {
        Some(t) => {
            t.insert("path".to_owned(), path.into());
            toml::to_string(&table).map_or(bytes, String::into_bytes)
        }
        None => bytes,
    }
}

/// The exit code, or a finding if a signal ended the process.
fn exit_code(command: &str, e: &Ended) -> Result<i32, Finding> {
    e.status.code().ok_or_else(|| {
        let first = e.stderr.trim().lines().next().unwrap_or("");
        Finding::new("signal", format!("`ballbot {command}` ended by {}: {first}", e.status))
    })
}

fn last_line(s: &str) -> &str {
    s.trim().lines().last().unwrap_or("")
}

#[test]
fn mutated_scenarios_through_the_binary() {
    let seed = env_number("BALLBOT_FUZZ_SEED", DEFAULT_SEED);
    let cases = env_number("BALLBOT_FUZZ_CLI_CASES", DEFAULT_CASES);
    let corpus = shipped_corpus();
    let root = std::env::temp_dir().join(format!("ballbot-fuzz-cli-{}", std::process::id()));
    let io = root.join("io");
    std::fs::create_dir_all(&io).unwrap();
    let mut case = Case { dir: root.join("case"), io, oracle: Oracle::new(root.join("oracle")) };
    let mut findings: BTreeMap<String, (Finding, u64, Input)> = BTreeMap::new();
    let started = Instant::now();
    for index in 0..cases {
        // Another stream than the in-process harness's cases.
        let mut rng = case_rng(seed, index | 1 << 63);
        let (_, bytes) = corpus.case(&mut rng);
        let (bytes, output) = match rng.random_range(0..20) {
            0..=9 => (bytes, Some(LOG)),
            10..=12 => (bytes, Some(*EDGE_PATHS.choose(&mut rng).expect("paths"))),
            13..=16 => (bytes, None),
            _ => (with_output_path(bytes, EDGE_PATHS.choose(&mut rng).expect("paths")), None),
        };
        let damage = rng.random_bool(0.5).then(|| (rng.random::<u32>() as usize, rng.random()));
        let input = Input { bytes, output, damage };
        if let Err(f) = case.check(&input) {
            findings.entry(f.signature()).or_insert((f, index, input));
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "fuzz_cli: seed {seed}, {cases} cases in {seconds:.1} s ({:.2} cases/s); {} distinct findings",
        cases as f64 / seconds,
        findings.len()
    );
    let mut report = String::new();
    for (i, (signature, (f, index, input))) in findings.iter_mut().enumerate() {
        if f.kind != "hang" {
            let (output, damage) = (input.output, input.damage);
            input.bytes = minimize(&input.bytes, MINIMIZE_ATTEMPTS, |b| {
                let candidate = Input { bytes: b.to_vec(), output, damage };
                case.check(&candidate).err().is_some_and(|g| g.signature() == *signature)
            });
        }
        let how = match input.output {
            Some(path) => format!("run scenario.toml -o '{path}'"),
            None => "run scenario.toml".to_owned(),
        };
        report += &format!(
            "\n[{}] {f} (case {index}; `{how}`, damage {:?})\n--- scenario ---\n{}\n--- end ---\n",
            i + 1,
            input.damage,
            String::from_utf8_lossy(&input.bytes)
        );
        if let Ok(dir) = std::env::var("BALLBOT_FUZZ_FINDINGS") {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(Path::new(&dir).join(format!("cli-{:02}-{}.toml", i + 1, f.kind)), &input.bytes)
                .unwrap();
        }
    }
    if let Ok(dir) = std::env::var("BALLBOT_FUZZ_FINDINGS") {
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(Path::new(&dir).join("cli-report.txt"), &report).unwrap();
    }
    let _ = std::fs::remove_dir_all(&root);
    assert!(findings.is_empty(), "{} distinct findings (seed {seed}):\n{report}", findings.len());
}
