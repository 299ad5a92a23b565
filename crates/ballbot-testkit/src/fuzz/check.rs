//! What every fuzz case must satisfy, and the checks that say so.
//!
//! In-process ([`Oracle::check`]): the scenario file parses to a scenario
//! or to an error naming the file (and line:column when it has a place);
//! an accepted scenario stays within the run limits; its run ends
//! completed, fallen or diverged (interrupted only when the harness asked)
//! or with a clean error; no panic, no hang; the output directory holds
//! exactly the log the summary names, and that log is a complete MCAP file
//! whose every message is JSON valid against its channel's schema.

use std::cell::RefCell;
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc};
use std::time::Duration;

use ballbot_core::sim::{PlantIntegrator, MAX_SUBSTEPS};
use ballbot_scenario::{
    run, Location, RunError, RunOptions, RunOutcome, RunSummary, Scenario, ScenarioError,
};

/// Most control samples an accepted scenario may ask for: the core's
/// [`ballbot_core::sim::MAX_SAMPLES`], as a float to compare ratios with.
pub const MAX_SAMPLES: f64 = ballbot_core::sim::MAX_SAMPLES as f64;
/// Simulated time after which the harness stops a run through its cancel
/// flag (s): long runs are legal, but the cases must stay cheap.
pub const SIMULATED_BUDGET: f64 = 2.0;
/// Wall time after which a run still going is asked to stop: caps the
/// cost of a legal but slow case (a million RK4 steps per control sample
/// take seconds each in a debug build), and is no verdict on it.
pub const WALL_BUDGET: Duration = Duration::from_secs(5);
/// Wall time a run asked to stop may take to return before it counts as
/// hung.
pub const HANG_TIMEOUT: Duration = Duration::from_secs(120);
/// Longest run of digits a message may print (1e300 is no 301-digit number).
pub const LONGEST_DIGITS: usize = 20;

/// A broken promise, with what shows it.
#[derive(Clone, Debug)]
pub struct Finding {
    /// What kind of failure (`panic`, `hang`, `schema`, ...).
    pub kind: &'static str,
    /// What happened, in words.
    pub detail: String,
    /// True when a worker thread is stuck: no further case can run.
    pub fatal: bool,
}

impl Finding {
    /// A finding of `kind`.
    pub fn new(kind: &'static str, detail: impl Into<String>) -> Self {
        Self { kind, detail: detail.into(), fatal: false }
    }

    /// The finding with its numbers blanked: two cases with the same
    /// signature show the same defect.
    pub fn signature(&self) -> String {
        let detail = self.detail.replace("inf", "0").replace("NaN", "0");
        let mut s = String::new();
        let mut token = String::new();
        let number_char = |c: char| c.is_ascii_digit() || ".eE+-".contains(c);
        for c in detail.chars().chain(std::iter::once(' ')) {
            if number_char(c) {
                token.push(c);
                continue;
            }
            if token.chars().any(|c| c.is_ascii_digit()) {
                s.push('#');
            } else {
                s += &token;
            }
            token.clear();
            s.push(c);
        }
        format!("{}: {}", self.kind, s.trim_end())
    }
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.kind, self.detail)
    }
}

/// How a case that kept every promise ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Verdict {
    /// The file was rejected with a clean error.
    Rejected,
    /// The run completed its duration.
    Completed,
    /// The robot fell.
    Fell,
    /// The simulation diverged.
    Diverged,
    /// The harness stopped the run (simulated or wall budget).
    Stopped,
    /// The run ended with a clean error.
    RunError,
}

/// What the worker thread reports.
enum Report {
    Rejected(ScenarioError),
    Accepted { duration: f64, period: f64, substeps: Option<usize> },
    Ran(Result<RunSummary, RunError>),
    Panicked(String),
}

thread_local! {
    /// The last panic on this thread, with its place.
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Records panics for [`Oracle`] instead of printing them; call once.
pub fn quiet_panics() {
    std::panic::set_hook(Box::new(|info| {
        let message = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_default();
        let place = info.location().map_or_else(String::new, |l| format!(" at {}:{}", l.file(), l.line()));
        LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("{message}{place}")));
    }));
}

/// Runs cases in a scratch directory and checks them.
pub struct Oracle {
    dir: PathBuf,
    validators: HashMap<Vec<u8>, jsonschema::Validator>,
}

impl Oracle {
    /// An oracle working in `dir` (created, and emptied before each case).
    pub fn new(dir: PathBuf) -> Self {
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        Self { dir, validators: HashMap::new() }
    }

    /// Where a case's scenario file is written.
    pub fn scenario_path(&self) -> PathBuf {
        self.dir.join("scenario.toml")
    }

    fn out_dir(&self) -> PathBuf {
        self.dir.join("out")
    }

    /// Parses and runs the scenario file `bytes`; checks every promise.
    pub fn check(&mut self, bytes: &[u8]) -> Result<Verdict, Finding> {
        let path = self.scenario_path();
        let out = self.out_dir();
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out)
            .map_err(|e| Finding::new("harness", format!("{}: {e}", out.display())))?;
        std::fs::write(&path, bytes)
            .map_err(|e| Finding::new("harness", format!("{}: {e}", path.display())))?;
        let log = out.join("log.mcap");
        let cancel = Arc::new(AtomicBool::new(false));
        let (tx, rx) = mpsc::channel();
        {
            let (path, log, cancel) = (path.clone(), log.clone(), Arc::clone(&cancel));
            std::thread::Builder::new()
                .name("fuzz-case".to_owned())
                .spawn(move || work(&path, &log, &cancel, &tx))
                .map_err(|e| Finding::new("harness", e.to_string()))?;
        }
        let mut stopped_by_us = false;
        let mut receive = |phase: &str| -> Result<Report, Finding> {
            match rx.recv_timeout(WALL_BUDGET) {
                Ok(r) => return Ok(r),
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    return Err(Finding::new("harness", format!("worker gone while {phase}")))
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {}
            }
            cancel.store(true, Ordering::Relaxed);
            stopped_by_us = true;
            rx.recv_timeout(HANG_TIMEOUT).map_err(|_| Finding {
                kind: "hang",
                detail: format!(
                    "still {phase} {} s after being asked to stop",
                    (WALL_BUDGET + HANG_TIMEOUT).as_secs()
                ),
                fatal: true,
            })
        };
        let (duration, period) = match receive("parsing")? {
            Report::Rejected(e) => return check_error(&e, &path, bytes).map(|()| Verdict::Rejected),
            Report::Panicked(m) => return Err(Finding::new("panic", format!("while parsing: {m}"))),
            Report::Accepted { duration, period, substeps } => {
                within_limits(duration, period, substeps)?;
                (duration, period)
            }
            Report::Ran(_) => unreachable!("the worker reports the scenario before the run"),
        };
        let result = match receive("running")? {
            Report::Ran(r) => r,
            Report::Panicked(m) => {
                let left = files(&out);
                return Err(Finding::new("panic", format!("while running: {m}; left {left:?}")));
            }
            Report::Rejected(_) | Report::Accepted { .. } => unreachable!("one report per phase"),
        };
        let stopped = stopped_by_us || cancel.load(Ordering::Relaxed);
        let summary = match result {
            Ok(s) => s,
            Err(e) => {
                let left = files(&out);
                if !left.is_empty() {
                    return Err(Finding::new("leftover", format!("run error `{e}` left {left:?}")));
                }
                return Ok(Verdict::RunError);
            }
        };
        let verdict = match summary.outcome {
            RunOutcome::Completed => Verdict::Completed,
            RunOutcome::Fell { .. } => Verdict::Fell,
            RunOutcome::Diverged { .. } => Verdict::Diverged,
            RunOutcome::Interrupted { .. } if stopped => Verdict::Stopped,
            RunOutcome::Interrupted { t } => {
                return Err(Finding::new("outcome", format!("interrupted at t = {t} s without being asked")))
            }
        };
        // Durations are whole numbers of periods or the run stops at the
        // duration exactly (defect 10): never simulate past it.
        if summary.t_end > duration * (1.0 + 1e-9) + 1e-12 {
            return Err(Finding::new(
                "duration",
                format!(
                    "simulated to t = {} s, past the duration {duration} s (period {period} s)",
                    summary.t_end
                ),
            ));
        }
        let left = files(&out);
        let expected: Vec<String> = summary.log.iter().map(|_| "log.mcap".to_owned()).collect();
        if left != expected {
            return Err(Finding::new(
                "leftover",
                format!("after a run that ended {:?}: {left:?}", summary.outcome),
            ));
        }
        match &summary.log {
            Some((p, size)) => {
                let bytes =
                    std::fs::read(p).map_err(|e| Finding::new("log", format!("{}: {e}", p.display())))?;
                if bytes.len() as u64 != *size || *p != log {
                    return Err(Finding::new("log", format!("summary says {p:?} of {size} B")));
                }
                self.validate_log(&bytes)?;
            }
            None => return Err(Finding::new("log", "no log written though one was asked for")),
        }
        Ok(verdict)
    }

    /// Checks that `bytes` is a complete MCAP file whose every message is
    /// JSON valid against its channel's JSON Schema; returns the message count.
    pub fn validate_log(&mut self, bytes: &[u8]) -> Result<usize, Finding> {
        let bad = |what: String| Finding::new("log", what);
        mcap::Summary::read(bytes)
            .map_err(|e| bad(format!("summary unreadable: {e}")))?
            .ok_or_else(|| bad("no summary section".to_owned()))?;
        let stream = mcap::MessageStream::new(bytes).map_err(|e| bad(format!("not an MCAP file: {e}")))?;
        let mut count = 0;
        for message in stream {
            let m = message.map_err(|e| bad(format!("record {count}: {e}")))?;
            let topic = &m.channel.topic;
            let schema = m.channel.schema.as_ref().ok_or_else(|| bad(format!("{topic}: no schema")))?;
            if schema.encoding != "jsonschema" || m.channel.message_encoding != "json" {
                return Err(bad(format!(
                    "{topic}: encodings {} / {}",
                    schema.encoding, m.channel.message_encoding
                )));
            }
            if !self.validators.contains_key(&*schema.data) {
                let doc: serde_json::Value = serde_json::from_slice(&schema.data)
                    .map_err(|e| bad(format!("{topic}: schema is not JSON: {e}")))?;
                let v =
                    jsonschema::validator_for(&doc).map_err(|e| bad(format!("{topic}: bad schema: {e}")))?;
                self.validators.insert(schema.data.to_vec(), v);
            }
            let validator = &self.validators[&*schema.data];
            let value: serde_json::Value = serde_json::from_slice(&m.data)
                .map_err(|e| Finding::new("schema", format!("{topic}: not JSON: {e}")))?;
            if let Err(e) = validator.validate(&value) {
                return Err(Finding::new(
                    "schema",
                    format!("{topic} ({}) at {}: {e}", schema.name, e.instance_path),
                ));
            }
            count += 1;
        }
        Ok(count)
    }
}

/// The steps an accepted scenario asks for, or `None` when its integrator
/// is adaptive.
pub fn substeps(scenario: &Scenario) -> Option<usize> {
    match scenario.integrator {
        PlantIntegrator::Rk4 { substeps } => Some(substeps),
        PlantIntegrator::Dopri5(_) => None,
    }
}

/// An accepted scenario must stay within the run limits.
pub fn within_limits(duration: f64, period: f64, substeps: Option<usize>) -> Result<(), Finding> {
    let samples = duration / period;
    if samples.is_nan() || samples > MAX_SAMPLES {
        return Err(Finding::new(
            "limits",
            format!("accepted duration / control period = {samples:e} samples (at most {MAX_SAMPLES:e})"),
        ));
    }
    match substeps {
        Some(n) if n > MAX_SUBSTEPS => Err(Finding::new(
            "limits",
            format!("accepted {n:e} RK4 steps per control period (at most {MAX_SUBSTEPS:e})"),
        )),
        _ => Ok(()),
    }
}

/// The worker: parse, report, run, report.
fn work(path: &Path, log: &Path, cancel: &AtomicBool, tx: &mpsc::Sender<Report>) {
    let caught = |f: &mut dyn FnMut() -> Report| {
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).unwrap_or_else(|_| {
            Report::Panicked(LAST_PANIC.with(|p| p.borrow_mut().take()).unwrap_or_default())
        })
    };
    let mut scenario = None;
    let report = caught(&mut || match Scenario::from_path(path) {
        Err(e) => Report::Rejected(e),
        Ok(s) => {
            let report =
                Report::Accepted { duration: s.duration, period: s.control_period, substeps: substeps(&s) };
            scenario = Some(s);
            report
        }
    });
    let go = matches!(report, Report::Accepted { .. });
    if tx.send(report).is_err() || !go {
        return;
    }
    let Some(scenario) = scenario else { return };
    // The receiver has already judged an over-long scenario; do not run it.
    if within_limits(scenario.duration, scenario.control_period, substeps(&scenario)).is_err() {
        return;
    }
    let report = caught(&mut || {
        let mut progress = |t: f64| {
            if t >= SIMULATED_BUDGET {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let options = RunOptions {
            log: Some(log),
            cancel: Some(cancel),
            progress: Some(&mut progress),
            ..Default::default()
        };
        Report::Ran(run(&scenario, options))
    });
    let _ = tx.send(report);
}

/// A scenario error must name the file, and its place when it has one.
fn check_error(e: &ScenarioError, path: &Path, bytes: &[u8]) -> Result<(), Finding> {
    let file = path.display().to_string();
    match message_problem(&file, (&e.file, e.location, &e.message), &e.to_string(), bytes) {
        Some(why) => Err(Finding::new("message", why)),
        None => Ok(()),
    }
}

/// What is wrong with an error about the file `file` of `bytes`, given as
/// `(its file, its place, its message)` and shown as `shown`, if anything:
/// it must name the file first and its place (when it has one, inside the
/// file) right after, say something, and print no number of more than
/// [`LONGEST_DIGITS`] digits (1e300 is no 301-digit number).
pub fn message_problem(
    file: &str,
    (named, location, message): (&str, Option<Location>, &str),
    shown: &str,
    bytes: &[u8],
) -> Option<String> {
    if named != file || !shown.starts_with(&format!("{file}:")) {
        return Some(format!("does not name the file: {shown}"));
    }
    if let Some(l) = location {
        let lines = bytes.iter().filter(|&&b| b == b'\n').count() + 1;
        if l.line == 0
            || l.column == 0
            || l.line > lines
            || !shown.starts_with(&format!("{file}:{}:{}: ", l.line, l.column))
        {
            return Some(format!("names no place in the file: {shown}"));
        }
    }
    if message.trim().is_empty() {
        return Some(format!("says nothing: {shown}"));
    }
    let longest = message.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0);
    (longest > LONGEST_DIGITS).then(|| format!("prints a {longest}-digit number: {shown}"))
}

/// Names of the files under `dir`, relative and sorted.
pub fn files(dir: &Path) -> Vec<String> {
    fn walk(base: &Path, dir: &Path, out: &mut Vec<String>) {
        for entry in std::fs::read_dir(dir).into_iter().flatten().flatten() {
            let p = entry.path();
            if p.is_dir() {
                walk(base, &p, out);
            } else {
                out.push(p.strip_prefix(base).unwrap_or(&p).display().to_string());
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// Shortens `bytes` while `fails` still holds, by removing one line at a
/// time until no line can go; at most `attempts` calls of `fails`.
pub fn minimize(bytes: &[u8], attempts: usize, mut fails: impl FnMut(&[u8]) -> bool) -> Vec<u8> {
    let mut best = bytes.to_vec();
    let mut left = attempts;
    let mut progress = true;
    while progress && left > 0 {
        progress = false;
        let count = best.split(|&b| b == b'\n').count();
        for i in (0..count).rev() {
            if left == 0 {
                break;
            }
            let lines: Vec<&[u8]> = best.split(|&b| b == b'\n').collect();
            if i >= lines.len() {
                continue;
            }
            let candidate: Vec<u8> = lines
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, l)| *l)
                .collect::<Vec<_>>()
                .join(&b'\n');
            left -= 1;
            if fails(&candidate) {
                best = candidate;
                progress = true;
            }
        }
    }
    best
}
