//! `ballbot sweep SWEEP.toml -o RESULTS.parquet`: every case of a sweep on
//! this machine's cores, with progress and an ETA on a terminal; resumable.

use std::io::IsTerminal;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ballbot_scenario::sweep::{run_sweep, Sweep, SweepError, SweepOptions, DEFAULT_CHUNK};

use crate::{exit, fail, interrupted_code, progress, stop_on_signals, Cancelled};

/// Where a sweep's cases run.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Engine {
    /// Every core of this machine.
    Local,
    /// Ray tasks, through the Python package.
    Ray,
}

/// Runs the sweep on Ray through the Python package (`python -m
/// ballbot.sweeps`), which prints its progress and summary; its exit code.
pub fn on_ray(
    file: &Path,
    output: &Path,
    chunk: Option<u64>,
    address: Option<&str>,
) -> std::process::ExitCode {
    let python = std::env::var_os("BALLBOT_PYTHON").unwrap_or_else(|| "python3".into());
    let mut command = std::process::Command::new(&python);
    command.args(["-m", "ballbot.sweeps"]).arg(file).arg("-o").arg(output).args(["--engine", "ray"]);
    if let Some(chunk) = chunk {
        command.arg("--chunk").arg(chunk.to_string());
    }
    if let Some(address) = address {
        command.arg("--address").arg(address);
    }
    let shown = python.to_string_lossy();
    // The package first, so that its absence is named as such.
    let probe = std::process::Command::new(&python).args(["-c", "import ballbot.sweeps"]).output();
    match probe {
        Err(e) => {
            return fail(
                exit::USAGE,
                format!(
                    "the Ray engine runs in the Python package, through {shown}, which could not be started: {e} \
                     (set BALLBOT_PYTHON to the interpreter that has `ballbot[ray]`)"
                ),
            )
        }
        Ok(p) if !p.status.success() => {
            let why = String::from_utf8_lossy(&p.stderr);
            return fail(
                exit::USAGE,
                format!(
                    "the Ray engine runs in the Python package, which {shown} cannot import ({}): \
                     pip install 'ballbot[ray]', or set BALLBOT_PYTHON to the interpreter that has it",
                    why.trim().lines().last().unwrap_or("no message")
                ),
            );
        }
        Ok(_) => {}
    }
    // Ctrl-C reaches both processes; the Python side keeps the journal and
    // says so, and this one waits for it.
    let _ = signal_hook::flag::register(signal_hook::consts::SIGINT, Arc::new(AtomicBool::new(false)));
    match command.status() {
        Ok(status) => match status.code() {
            Some(code) => std::process::ExitCode::from(u8::try_from(code).unwrap_or(exit::IO)),
            None => std::process::ExitCode::from(exit::INTERRUPTED),
        },
        Err(e) => fail(exit::IO, format!("cannot run {shown}: {e}")),
    }
}

/// Runs the sweep file `file` into `output`, `chunk` cases at a time.
pub fn command(file: &Path, output: &Path, chunk: Option<u64>) -> std::process::ExitCode {
    let cancel = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    if let Err(e) = stop_on_signals(&cancel, &signal) {
        return fail(exit::IO, format!("cannot handle signals: {e}"));
    }
    let sweep = match Sweep::load(file) {
        Ok(s) => s,
        Err(e) => return fail(exit::USAGE, e),
    };
    let isa = match ballbot_batch::simd::chosen() {
        Ok(isa) => isa,
        Err(e) => return fail(exit::USAGE, e),
    };
    let started = Instant::now();
    let bar = progress::counter(sweep.cases(), "cases");
    let terminal = std::io::stderr().is_terminal();
    let mut shown = |done: u64, _cases: u64| {
        if terminal && bar.is_hidden() && started.elapsed() > Duration::from_secs(1) {
            progress::show(&bar);
        }
        bar.set_position(done);
    };
    let options = SweepOptions { isa, chunk: chunk.unwrap_or(DEFAULT_CHUNK), progress: &mut shown };
    let result = run_sweep(&sweep, Some(output), options, &mut Cancelled(&cancel));
    bar.finish_and_clear();
    match result {
        Ok(summary) => {
            let outcomes: Vec<String> =
                summary.outcomes.iter().map(|(name, n)| format!("{n} {name}")).collect();
            let resumed = match summary.resumed {
                0 => String::new(),
                n => format!(", {n} of them from an earlier run"),
            };
            outln!(
                "{}: {} cases ({}){resumed} in {:.1} s; wrote {}",
                sweep.file,
                summary.cases,
                outcomes.join(", "),
                started.elapsed().as_secs_f64(),
                output.display()
            );
            std::process::ExitCode::SUCCESS
        }
        Err(e @ SweepError::Interrupted { .. }) => {
            errln!("{e}");
            std::process::ExitCode::from(interrupted_code(signal.load(Ordering::SeqCst)))
        }
        Err(e @ SweepError::Refused { .. }) => fail(exit::USAGE, e),
        Err(e @ SweepError::Write { .. }) => fail(exit::IO, e),
    }
}
