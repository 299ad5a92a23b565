//! `ballbot`: run scenario files, write MCAP logs for Foxglove, plot them.

mod numbers;
mod plot;
mod progress;
mod table;

/// `println!` that ignores a closed or failing stdout (`ballbot run | head`):
/// what a command did is in its exit code and files, whether or not anyone
/// still reads its summary.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// `eprintln!` that ignores a closed or failing stderr, like [`outln!`].
macro_rules! errln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// `print!` that ignores a closed or failing stdout, like [`outln!`].
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout(), $($t)*);
    }};
}

// After the macros, which it uses.
mod sweep;

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ballbot_core::control::Linearize;
use ballbot_core::models::ballbot::{q, STATES, STATE_NAMES};
use ballbot_core::{BallbotParams, ThesisBallbot, ThesisParams};
use ballbot_robot::{self as robot, Robot};
use ballbot_scenario::plant::Plant;
use ballbot_scenario::shipped;
use ballbot_scenario::spec::TILT_HEADING;
use ballbot_scenario::stability::unstable_eigenvalue;
use ballbot_scenario::{
    design_lqr, run, LqrStates, ModelSpec, RunError, RunOptions, RunOutcome, RunSummary, Scenario,
    ScenarioError, Weights,
};
use clap::{Args, Parser, Subcommand, ValueEnum};

const EXIT_CODES: &str = "\
Exit codes:
  0    the run completed its duration (other commands: success)
  1    the robot fell (tilt beyond the scenario's max_tilt_deg)
  2    bad input: command line, scenario file, a file to plot that is no
       MCAP log or a corrupt one, an unknown image format, or a log or image
       path that must not be replaced (a folder, symbolic link, FIFO,
       device or the run's own input); nothing was written
  3    the simulation diverged (non-finite state or integrator failure)
  4    a file or its folder could not be read, made or written (log,
       plot), e.g. a full disk; no unfinished log is left and a previous
       log at the path is kept
  129  interrupted by SIGHUP       } the run stopped early; its log is
  130  interrupted by SIGINT       } complete up to that point
  143  interrupted by SIGTERM      }
`ballbot batch` exits with its runs' worst: 3 if one diverged, else 1 if
one fell, else 0; interrupted, it keeps no summary.";

const SWEEP_EXIT_CODES: &str = "\
Exit codes:
  0    every case ran (a case that fell or diverged is a result, not a failure)
  2    bad input: the sweep file or its base scenario, or a results path
       that must not be replaced; nothing was run
  4    a file or its folder could not be made or written
  129, 130, 143  interrupted by SIGHUP, SIGINT, SIGTERM: the cases done are
       kept in RESULTS.partial, and the same command resumes from them";

/// Simulate omniwheel ballbots (the robots of `ballbot robots`, or your own
/// robot file) from scenario files.
///
/// With no command, runs the default scenario (scenarios/lqr.toml).
#[derive(Parser)]
#[command(name = "ballbot", version, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scenario, print a summary and write its MCAP log.
    #[command(after_help = EXIT_CODES)]
    Run(RunArgs),
    /// Run several scenarios at once without logs, on the closed-loop
    /// batch engine, and print a summary of each.
    #[command(after_help = EXIT_CODES)]
    Batch {
        /// Scenario files (TOML), or names of shipped scenarios (`ballbot list`).
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Override PATH=VALUE of every scenario (as for `run`), repeatable.
        #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_set)]
        set: Vec<(String, String)>,
        /// Print the summaries as JSON, one line each, in order.
        #[arg(long)]
        json: bool,
    },
    /// Run every case of a sweep file (a grid over a scenario's numbers,
    /// Monte Carlo draws of them) on every core, writing one row per case
    /// to a Parquet (or CSV) file; an interrupted sweep resumes.
    #[command(after_help = SWEEP_EXIT_CODES)]
    Sweep {
        /// The sweep file (TOML; docs/sweeps.md), or the name of a shipped
        /// sweep (`sweeps/`); a file that exists wins.
        sweep: PathBuf,
        /// Results file: .parquet or .csv; missing folders are created.
        #[arg(short, long)]
        output: PathBuf,
        /// Cases run together and journalled at a time (on Ray: per task).
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        chunk: Option<u64>,
        /// Where the cases run: this machine's cores, or Ray (through the
        /// Python package: `pip install 'ballbot[ray]'`; the interpreter is
        /// BALLBOT_PYTHON, else python3).
        #[arg(long, value_enum, default_value_t = sweep::Engine::Local)]
        engine: sweep::Engine,
        /// The Ray cluster to join (default: RAY_ADDRESS, else a local Ray).
        #[arg(long)]
        address: Option<String>,
    },
    /// List the shipped scenarios with their descriptions.
    List {
        /// Folder of scenario files (default: the shipped scenarios).
        dir: Option<PathBuf>,
    },
    /// Validate scenario files without running them.
    Check {
        /// Scenario files (TOML), or names of shipped scenarios (`ballbot list`).
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Override PATH=VALUE of every scenario checked (as for `run`), repeatable.
        #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_set)]
        set: Vec<(String, String)>,
    },
    /// Print the ballbot's LQR gain for weights Q and R.
    Lqr(LqrArgs),
    /// List the shipped robots: wheels, azimuths, unstable tilt eigenvalue.
    Robots {
        /// Print the list as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Plot a log's coordinates and wheel torques over time, or a sweep's
    /// results (SVG or PNG).
    Plot {
        /// An MCAP log written by `ballbot run`, or the .parquet results of
        /// `ballbot sweep` (a success map, success rate and histograms).
        log: PathBuf,
        /// Output image; the extension picks the format (.svg or .png).
        /// Missing folders are created.
        #[arg(short, long)]
        output: PathBuf,
    },
}

#[derive(Args)]
struct RunArgs {
    /// Scenario file, or the name of a shipped scenario (`ballbot list`);
    /// a file that exists wins (default: lqr).
    scenario: Option<PathBuf>,
    /// Log file (default: the scenario's output.path, else runs/NAME.mcap),
    /// relative to the working directory; missing folders are created.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Do not write a log.
    #[arg(long, conflicts_with = "output")]
    no_log: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    json: bool,
    /// Override PATH=VALUE of the scenario (`model.params.body_mass=12`,
    /// `initial.q[2]=0.1`, `controller.q[3]=10`; VALUE in TOML, a bare word
    /// taken as a string), repeatable, applied in order.
    #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_set)]
    set: Vec<(String, String)>,
}

#[derive(Clone, Copy, ValueEnum)]
enum StatesArg {
    /// All 10 states (holds position and heading).
    Full,
    /// The thesis's 6 tilt/heading states (`tilt-heading` also taken).
    #[value(name = "tilt_heading", alias = "tilt-heading")]
    TiltHeading,
}

#[derive(Clone, Copy, ValueEnum)]
enum AtArg {
    /// Upright at rest (the equilibrium of a balanced wheel set).
    Upright,
    /// The robot's trim: its rest state, tilted where the upright is no
    /// equilibrium (the default for such a robot).
    Trim,
}

#[derive(Clone, Copy, ValueEnum)]
enum ModelArg {
    /// The physical ballbot.
    Ballbot,
    /// The thesis's own model.
    Thesis,
}

#[derive(Args)]
struct LqrArgs {
    /// The model to design for.
    #[arg(long, value_enum, default_value = "ballbot")]
    model: ModelArg,
    /// The ballbot's robot: a shipped name (`ballbot robots`) or the path of
    /// a robot file (default: thesis).
    #[arg(long)]
    robot: Option<String>,
    /// Which states the regulator weighs.
    #[arg(long, value_enum, default_value = "tilt_heading")]
    states: StatesArg,
    /// Diagonal of Q, comma-separated, one per state weighed (default: all
    /// ones); a leading minus is read as a number (`--q -1,...`).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    q: Option<Vec<f64>>,
    /// Diagonal of R, comma-separated, one per wheel (default: all ones).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    r: Option<Vec<f64>>,
    /// Design a discrete-time regulator for this control rate (Hz).
    #[arg(long)]
    rate: Option<f64>,
    /// Where to linearise (default: upright, or the trim for a robot with
    /// no upright equilibrium).
    #[arg(long, value_enum)]
    at: Option<AtArg>,
    /// Parameter override NAME=VALUE (SI units; the model's own names), repeatable.
    #[arg(long = "param", value_parser = parse_param)]
    params: Vec<(String, f64)>,
    /// Override by a scenario's path: `model.params.NAME=VALUE` (as
    /// `--param`) or `model.robot=NAME`, repeatable, after `--robot` and
    /// `--param`.
    #[arg(long = "set", value_name = "PATH=VALUE", value_parser = parse_set)]
    set: Vec<(String, String)>,
    /// Print the gain as JSON.
    #[arg(long)]
    json: bool,
}

fn parse_set(s: &str) -> Result<(String, String), String> {
    let (path, value) = s.split_once('=').ok_or("expected PATH=VALUE, as in model.params.body_mass=12")?;
    Ok((path.trim().to_owned(), value.trim().to_owned()))
}

/// The scenario `name_or_path` stands for, with the overrides `set`
/// applied, resolved; and where it came from.
fn resolve(
    name_or_path: &Path,
    set: &[(String, String)],
) -> Result<(Scenario, shipped::Source), ScenarioError> {
    let source = shipped::find(name_or_path)?;
    let mut spec = source.spec()?;
    for (path, value) in set {
        spec.set_toml(path, value)?;
    }
    let scenario = spec.resolve()?;
    for note in &scenario.notes {
        errln!("note: {}: {note}", spec.file);
    }
    Ok((scenario, source))
}

fn parse_param(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s.split_once('=').ok_or("expected NAME=VALUE")?;
    let v: f64 = value.trim().parse().map_err(|e| format!("{value}: {e}"))?;
    Ok((name.trim().to_owned(), v))
}

mod exit {
    pub const FELL: u8 = 1;
    pub const USAGE: u8 = 2;
    pub const DIVERGED: u8 = 3;
    pub const IO: u8 = 4;
    /// 128 + the signal's number when no signal was recorded (SIGINT's).
    pub const INTERRUPTED: u8 = 130;
}

/// The signals that stop a run early with a complete log.
#[cfg(unix)]
const STOP_SIGNALS: &[i32] =
    &[signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP];
#[cfg(not(unix))]
const STOP_SIGNALS: &[i32] = &[signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

/// Sets `cancel` and records the signal's number in `signal` on each of
/// [`STOP_SIGNALS`]. Signals arriving while the log is closed are ignored on
/// purpose: the file is moments from complete.
fn stop_on_signals(cancel: &Arc<AtomicBool>, signal: &Arc<AtomicUsize>) -> std::io::Result<()> {
    for &sig in STOP_SIGNALS {
        // The number first, so that a run seeing `cancel` also sees it.
        signal_hook::flag::register_usize(sig, Arc::clone(signal), sig as usize)?;
        signal_hook::flag::register(sig, Arc::clone(cancel))?;
    }
    Ok(())
}

/// The exit code of a run stopped by `signal` (0: none recorded): 128 + its number.
fn interrupted_code(signal: usize) -> u8 {
    u8::try_from(128 + signal).ok().filter(|_| signal > 0).unwrap_or(exit::INTERRUPTED)
}

/// The exit code of a run that could not write its log.
fn run_error_code(e: &RunError) -> u8 {
    match e {
        RunError::Output { .. } | RunError::Invalid(_) => exit::USAGE,
        RunError::Log { .. } => exit::IO,
    }
}

fn fail(code: u8, message: impl std::fmt::Display) -> ExitCode {
    errln!("error: {message}");
    ExitCode::from(code)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        None => {
            run_command(RunArgs { scenario: None, output: None, no_log: false, json: false, set: vec![] })
        }
        Some(Command::Run(args)) => run_command(args),
        Some(Command::Batch { scenarios, set, json }) => batch_command(&scenarios, &set, json),
        Some(Command::Sweep { sweep, output, chunk, engine: sweep::Engine::Local, address: None }) => {
            sweep::command(&sweep, &output, chunk)
        }
        Some(Command::Sweep { engine: sweep::Engine::Local, .. }) => {
            fail(exit::USAGE, "--address names a Ray cluster: it needs --engine ray")
        }
        Some(Command::Sweep { sweep, output, chunk, engine: sweep::Engine::Ray, address }) => {
            sweep::on_ray(&sweep, &output, chunk, address.as_deref())
        }
        Some(Command::List { dir }) => list(dir.as_deref()),
        Some(Command::Check { files, set }) => check(&files, &set),
        Some(Command::Lqr(args)) => lqr_command(&args),
        Some(Command::Robots { json }) => robots_command(json),
        Some(Command::Plot { log, output }) => match plot::plot(&log, &output) {
            Ok(()) => {
                outln!("wrote {}", output.display());
                ExitCode::SUCCESS
            }
            Err(plot::PlotError::BadInput(e)) => fail(exit::USAGE, e),
            Err(plot::PlotError::Io(e)) => fail(exit::IO, e),
        },
    }
}

fn run_command(args: RunArgs) -> ExitCode {
    // First, so that a signal at any point from here on ends the run cleanly.
    let cancel = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    if let Err(e) = stop_on_signals(&cancel, &signal) {
        return fail(exit::IO, format!("cannot handle signals: {e}"));
    }
    let name_or_path = args.scenario.unwrap_or_else(|| PathBuf::from(shipped::DEFAULT));
    let (scenario, source) = match resolve(&name_or_path, &args.set) {
        Ok(found) => found,
        Err(e) => return fail(exit::USAGE, e),
    };
    // Relative to the working directory, its missing folders created.
    let log = match (args.no_log, args.output.or_else(|| scenario.output.path.clone())) {
        (true, _) => None,
        (false, Some(p)) => Some(p),
        (false, None) => Some(Path::new("runs").join(format!("{}.mcap", scenario.name))),
    };
    // Refuse a path the log must not replace before simulating anything
    // (the library checks again when it opens the log).
    if let Some(log) = &log {
        let inputs: Vec<&Path> = source.file().into_iter().collect();
        if let Err(e) = ballbot_scenario::output::prepare(log, &inputs) {
            return fail(run_error_code(&e), e);
        }
    }
    let started = Instant::now();
    let bar = progress::bar(scenario.duration);
    let terminal = std::io::stderr().is_terminal();
    let mut progress = |t: f64| {
        // Only runs that last over a second get a bar, and only on a terminal.
        if terminal && bar.is_hidden() && started.elapsed() > Duration::from_secs(1) {
            progress::show(&bar);
        }
        bar.set_position((t * 1000.0) as u64);
    };
    let options = RunOptions {
        log: log.as_deref(),
        cancel: Some(&cancel),
        progress: Some(&mut progress),
        ..Default::default()
    };
    let result = run(&scenario, options);
    bar.finish_and_clear();
    let summary = match result {
        Ok(s) => s,
        Err(e) => return fail(run_error_code(&e), e),
    };
    if args.json {
        match serde_json::to_string(&summary) {
            Ok(json) => outln!("{json}"),
            Err(e) => return fail(exit::IO, format!("cannot write the summary as JSON: {e}")),
        }
    } else {
        print_summary(&scenario, &summary, started.elapsed());
    }
    match summary.outcome {
        RunOutcome::Completed => ExitCode::SUCCESS,
        RunOutcome::Fell { .. } => ExitCode::from(exit::FELL),
        RunOutcome::Diverged { .. } => ExitCode::from(exit::DIVERGED),
        RunOutcome::Interrupted { .. } => ExitCode::from(interrupted_code(signal.load(Ordering::SeqCst))),
    }
}

/// The process's stop request, for a batch.
struct Cancelled<'a>(&'a AtomicBool);

impl ballbot_batch::Stop for Cancelled<'_> {
    fn poll(&mut self, _work: usize) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    fn check_now(&mut self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// `ballbot batch SCENARIO...`: every scenario resolved first (any error
/// stops before anything runs), then run together; one summary line each.
fn batch_command(names: &[PathBuf], set: &[(String, String)], json: bool) -> ExitCode {
    let cancel = Arc::new(AtomicBool::new(false));
    let signal = Arc::new(AtomicUsize::new(0));
    if let Err(e) = stop_on_signals(&cancel, &signal) {
        return fail(exit::IO, format!("cannot handle signals: {e}"));
    }
    let isa = match ballbot_batch::simd::chosen() {
        Ok(isa) => isa,
        Err(e) => return fail(exit::USAGE, e),
    };
    let mut plans = Vec::with_capacity(names.len());
    for name in names {
        match resolve(name, set) {
            Ok((plan, _)) => plans.push(plan),
            Err(e) => return fail(exit::USAGE, e),
        }
    }
    let refs: Vec<&Scenario> = plans.iter().collect();
    let Ok(results) = ballbot_scenario::run_batch(&refs, isa, &mut Cancelled(&cancel)) else {
        errln!("interrupted: no summary kept");
        return ExitCode::from(interrupted_code(signal.load(Ordering::SeqCst)));
    };
    let mut worst = ExitCode::SUCCESS;
    let mut rows =
        vec![["scenario", "outcome", "settled (s)", "peak tilt (deg)", "peak torque (N m)", "x, y (m)"]
            .map(str::to_owned)
            .to_vec()];
    for result in results {
        let summary = match result {
            Ok(s) => s,
            Err(e) => return fail(run_error_code(&e), e),
        };
        worst = match (&summary.outcome, worst == ExitCode::from(exit::DIVERGED)) {
            (RunOutcome::Diverged { .. }, _) => ExitCode::from(exit::DIVERGED),
            (RunOutcome::Fell { .. }, false) => ExitCode::from(exit::FELL),
            _ => worst,
        };
        if json {
            match serde_json::to_string(&summary) {
                Ok(line) => outln!("{line}"),
                Err(e) => return fail(exit::IO, format!("cannot write the summary as JSON: {e}")),
            }
            continue;
        }
        let or_dash = |v: Option<f64>, digits: usize| v.map_or("-".to_owned(), |v| format!("{v:.digits$}"));
        rows.push(vec![
            summary.scenario.clone(),
            summary.detail.clone(),
            or_dash(summary.settling_time, 3),
            or_dash(summary.peak_tilt_deg, 2),
            format!("{:.3}", summary.peak_torque),
            format!("{:.4}, {:.4}", summary.final_position[0], summary.final_position[1]),
        ]);
    }
    if !json {
        for line in table::lines(&rows) {
            outln!("{line}");
        }
    }
    worst
}

fn print_summary(scenario: &Scenario, s: &RunSummary, wall: Duration) {
    outln!("scenario      {}: {}", scenario.name, scenario.description);
    outln!("outcome       {} ({:.3} s simulated in {:.2} s)", s.detail, s.t_end, wall.as_secs_f64());
    // A model without body angles (the cart) has no tilt to settle.
    if let Some(peak_tilt) = s.peak_tilt_deg {
        match s.settling_time {
            Some(t) => {
                outln!("settling time {t:.3} s (body angles within 1e-3 rad of their targets after it)")
            }
            None => {
                outln!("settling time not settled (body angles not held within 1e-3 rad of their targets)")
            }
        }
        outln!("peak tilt     {peak_tilt:.2} deg");
    }
    outln!("peak torque   {:.3} N m", s.peak_torque);
    outln!("final position x = {:.4} m, y = {:.4} m", s.final_position[0], s.final_position[1]);
    if let (Some(rms), Some(peak)) = (s.tracking_error_rms, s.tracking_error_peak) {
        outln!("tracking error {:.1} mm RMS, {:.1} mm peak (from the reference)", rms * 1e3, peak * 1e3);
    }
    if let Some((path, bytes)) = &s.log {
        outln!("log           {} ({:.1} kB; open it in Foxglove)", path.display(), *bytes as f64 / 1e3);
    }
}

/// `ballbot list [DIR]`: the shipped scenarios, or the scenario files in
/// `dir`, with their descriptions.
fn list(dir: Option<&Path>) -> ExitCode {
    let sources: Vec<shipped::Source> = match dir {
        None => shipped::all(),
        Some(dir) => {
            let mut entries: Vec<PathBuf> = match std::fs::read_dir(dir) {
                Ok(rd) => rd
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                    .collect(),
                Err(e) => return fail(exit::IO, format!("cannot read {}: {e}", dir.display())),
            };
            if entries.is_empty() {
                return fail(
                    exit::USAGE,
                    format!("{}: no scenario files (*.toml) in this folder", dir.display()),
                );
            }
            entries.sort();
            entries.into_iter().map(shipped::Source::File).collect()
        }
    };
    let mut code = ExitCode::SUCCESS;
    let mut rows = Vec::new();
    for source in sources {
        match source.read() {
            Ok(s) => rows.push(vec![s.name, s.description]),
            Err(e) => {
                errln!("error: {e}");
                code = ExitCode::from(exit::USAGE);
            }
        }
    }
    for line in table::lines(&rows) {
        outln!("{line}");
    }
    code
}

fn check(files: &[PathBuf], set: &[(String, String)]) -> ExitCode {
    let mut code = ExitCode::SUCCESS;
    for f in files {
        match resolve(f, set) {
            Ok((s, _)) => outln!("{}: ok ({})", f.display(), s.description),
            Err(e) => {
                errln!("error: {e}");
                code = ExitCode::from(exit::USAGE);
            }
        }
    }
    code
}

/// Applies `NAME=VALUE` overrides to a parameter array of the given names.
fn overrides(names: &[&str], values: &mut [f64], params: &[(String, f64)]) -> Result<(), String> {
    for (name, v) in params {
        let i = names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| format!("unknown parameter `{name}`: expected one of {}", names.join(", ")))?;
        values[i] = *v;
    }
    Ok(())
}

/// `ballbot robots`: every shipped robot in an aligned table, or as JSON.
fn robots_command(json: bool) -> ExitCode {
    let robots = match robot::shipped() {
        Ok(robots) => robots,
        Err(e) => return fail(exit::USAGE, e.to_string()),
    };
    let azimuths = |r: &Robot| {
        let deg: Vec<String> = r.azimuths_deg().iter().map(|d| format!("{d}")).collect();
        deg.join(", ")
    };
    if json {
        let list: Vec<_> = robots
            .iter()
            .map(|r| {
                serde_json::json!({
                    "name": r.name,
                    "wheels": r.wheels(),
                    "azimuths_deg": r.azimuths_deg(),
                    "zenith_deg": r.zenith_deg(),
                    "unstable_eigenvalue": unstable_eigenvalue(r),
                    "torque_limit": r.torque_limit,
                    "description": r.description,
                    "source": r.source,
                })
            })
            .collect();
        outln!("{}", serde_json::Value::Array(list));
        return ExitCode::SUCCESS;
    }
    let header = ["name", "wheels", "azimuths (deg)", "unstable (rad/s)", "description"];
    let rows: Vec<Vec<String>> = std::iter::once(header.map(str::to_owned).to_vec())
        .chain(robots.iter().map(|r| {
            vec![
                r.name.clone(),
                r.wheels().to_string(),
                azimuths(r),
                format!("{:.4}", unstable_eigenvalue(r)),
                r.description.clone(),
            ]
        }))
        .collect();
    for line in table::lines(&rows) {
        outln!("{line}");
    }
    ExitCode::SUCCESS
}

/// An LQR gain (one row per wheel) and the state `x0` it regulates to.
type Design = (Vec<[f64; STATES]>, [f64; STATES]);

/// The LQR gain of `model` for the command's weights, at its upright or at
/// `rest` (the trim of a robot whose upright is no equilibrium) as `--at`
/// says, by default at `rest` if there is one.
fn design<const W: usize>(
    model: &dyn Linearize<f64, STATES, W>,
    rest: Option<[f64; STATES]>,
    args: &LqrArgs,
) -> Result<Design, String> {
    let at = match (args.at, rest) {
        (Some(AtArg::Upright), _) | (_, None) => [0.0; STATES],
        (Some(AtArg::Trim), Some(rest)) => rest,
        (None, Some(rest)) => {
            errln!(
                "note: the robot has no upright equilibrium (its wheels' centroid is off the body axis): \
                 designed at its trim, psi_x = {} rad, psi_y = {} rad (--at trim says so; --at upright refuses)",
                ballbot_core::display::Num(rest[q::PSI_X]),
                ballbot_core::display::Num(rest[q::PSI_Y])
            );
            rest
        }
    };
    let (states, weighed): (_, Vec<usize>) = match args.states {
        StatesArg::Full => (LqrStates::Full, (0..STATES).collect()),
        StatesArg::TiltHeading => (LqrStates::TiltHeading, TILT_HEADING.to_vec()),
    };
    let diagonal = |given: &Option<Vec<f64>>, flag: &str, of: String, n: usize| match given {
        Some(d) if d.len() != n => Err(format!(
            "{flag} has {} entries: expected {n}, the diagonal of {of} (comma-separated)",
            d.len()
        )),
        Some(d) => Ok(Weights::Diagonal(d.clone())),
        None => Ok(Weights::Diagonal(vec![1.0; n])),
    };
    let names: Vec<&str> = weighed.iter().map(|&i| STATE_NAMES[i]).collect();
    let q = diagonal(&args.q, "--q", format!("Q, one per state: {}", names.join(", ")), names.len())?;
    let r = diagonal(&args.r, "--r", format!("R, one per wheel of the robot's {W}"), W)?;
    let period = match args.rate {
        Some(hz) if hz.is_finite() && hz > 0.0 => Some(1.0 / hz),
        Some(hz) => return Err(format!("--rate {hz}: expected a positive rate in Hz")),
        None => None,
    };
    design_lqr(model, states, &q, &r, &at, period).map(|k| (k.to_vec(), at)).map_err(|e| e.to_string())
}

/// The gain for the command's model: the robot (with overrides) or the thesis's model.
/// What `lqr --set` says: the robot it chooses, and parameter values in order.
type ModelSets = (Option<String>, Vec<(String, f64)>);

/// `lqr --set`'s paths as the robot they choose and the parameter values
/// they set, in order.
fn lqr_sets(set: &[(String, String)]) -> Result<ModelSets, String> {
    let (mut robot, mut params) = (None, Vec::new());
    for (path, value) in set {
        if path == "model.robot" {
            robot = Some(value.trim_matches('"').to_owned());
        } else if let Some(name) = path.strip_prefix("model.params.") {
            let v = value.parse().map_err(|_| format!("--set {path}={value}: expected a number"))?;
            params.push((name.to_owned(), v));
        } else {
            return Err(format!(
                "--set {path}: lqr designs for a model, so it takes model.params.NAME and model.robot"
            ));
        }
    }
    Ok((robot, params))
}

fn lqr_gain(args: &LqrArgs) -> Result<Design, String> {
    let (set_robot, set_params) = lqr_sets(&args.set)?;
    let params: Vec<(String, f64)> = args.params.iter().cloned().chain(set_params).collect();
    match args.model {
        ModelArg::Ballbot => {
            let name = set_robot.as_deref().or(args.robot.as_deref()).unwrap_or(robot::DEFAULT);
            let mut robot = robot::load(name, Path::new("")).map_err(|e| format!("--robot: {e}"))?;
            overrides(&BallbotParams::<f64>::NAMES, &mut robot.scalars, &params)?;
            let plant = Plant::build(&ModelSpec::Ballbot(robot.clone())).map_err(|e| robot.explain(&e))?;
            let rest = plant.rest(0.0);
            ballbot_scenario::each_ballbot!(&plant, m => design(m, rest, args), _ => Err("not a ballbot".to_owned()))
        }
        ModelArg::Thesis => {
            if args.robot.is_some() || set_robot.is_some() {
                return Err(
                    "--robot chooses the ballbot's robot; --model thesis has its own parameters".into()
                );
            }
            let mut v = ThesisParams::<f64>::default().to_array();
            overrides(&ThesisParams::<f64>::NAMES, &mut v, &params)?;
            let model = ThesisBallbot::new(ThesisParams::from_array(&v)).map_err(|e| e.to_string())?;
            design(&model, None, args)
        }
    }
}

fn lqr_command(args: &LqrArgs) -> ExitCode {
    let (gain, x0) = match lqr_gain(args) {
        Ok(design) => design,
        Err(e) => return fail(exit::USAGE, e),
    };
    let names = STATE_NAMES;
    let law = if x0 == [0.0; STATES] { "u = -K x" } else { "u = -K (x - x0)" };
    if args.json {
        let inputs: Vec<String> = (1..=gain.len()).map(|i| format!("tau_{i}")).collect();
        let doc = serde_json::json!({
            "states": names,
            "inputs": inputs,
            "gain": gain,
            "law": law,
            "x0": x0,
            "discrete_rate_hz": args.rate,
        });
        outln!("{doc}");
    } else {
        let kind = match args.rate {
            Some(hz) => format!("discrete-time at {hz} Hz"),
            None => "continuous-time".to_owned(),
        };
        outln!("LQR gain K ({kind}), {law}, torques in N m:");
        out!("{:>7}", "");
        for n in names {
            out!(" {n:>10}");
        }
        outln!();
        for (i, row) in gain.iter().enumerate() {
            out!("tau_{:<3}", i + 1);
            for v in row {
                out!(" {:>10}", numbers::unsigned_zero(format!("{v:.4}")));
            }
            outln!();
        }
        if x0 != [0.0; STATES] {
            out!("x0     ");
            for v in x0 {
                out!(" {:>10}", numbers::unsigned_zero(format!("{v:.4}")));
            }
            outln!();
        }
    }
    ExitCode::SUCCESS
}
