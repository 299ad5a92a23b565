//! Fuzzing the robot loader: mutations of the shipped robot files (the
//! harness of `fuzz_scenarios`, on `robots/*.toml`), each loaded by path,
//! and when it loads, used by a short LQR scenario that is parsed and run.
//! Every case ends in a robot and a run, or in an error naming the file
//! (and `line:column` within it); no panic, no hang. A fixed seed and case
//! count; `BALLBOT_FUZZ_SEED` and `BALLBOT_FUZZ_ROBOT_CASES` change them.

mod fuzz;

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use ballbot_core::models::ballbot::{MAX_WHEELS, MIN_WHEELS, STATES};
use ballbot_scenario::robot::{self, Robot, RobotError};
use ballbot_scenario::{run, RunOptions, Scenario};
use fuzz::check::{quiet_panics, HANG_TIMEOUT, LONGEST_DIGITS};
use fuzz::{case_rng, env_number, mutate::Corpus, DEFAULT_SEED};

/// Cases of the test command's run (under ten seconds in a debug build).
const DEFAULT_CASES: u64 = 1000;

/// The shipped robot files as a corpus, with the parameter names to borrow.
fn corpus() -> Corpus {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../robots");
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    let texts = files.iter().map(|p| (p.display().to_string(), std::fs::read_to_string(p).unwrap()));
    let mut corpus = Corpus::from_texts(texts);
    let names: toml::Table = ballbot_core::BallbotParams::<f64>::NAMES
        .iter()
        .map(|n| (n.to_string(), toml::Value::Float(1.0)))
        .collect();
    corpus.add(&names);
    corpus
}

/// The longest run of digits in `text`.
fn longest_digits(text: &str) -> usize {
    text.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0)
}

/// What a loaded robot must satisfy; `Ok(true)` if its scenario ran.
fn loaded(robot: &Robot, dir: &Path) -> Result<bool, String> {
    if !(MIN_WHEELS..=MAX_WHEELS).contains(&robot.wheels()) {
        return Err(format!("loaded with {} wheels", robot.wheels()));
    }
    robot.check().map_err(|e| format!("loaded but fails its check: {e}"))?;
    if !(robot.torque_limit.is_finite() && robot.torque_limit > 0.0) {
        return Err(format!("torque limit {}", robot.torque_limit));
    }
    let ones = |n: usize| vec!["1.0"; n].join(", ");
    let text = format!(
        "description = \"fuzz\"\n[model]\nkind = \"ballbot\"\nrobot = \"case.toml\"\n[initial]\nq = [0.0, 0.0, 0.05, 0.0, 0.0]\n\
         [simulation]\nduration = 0.05\nintegrator = {{ kind = \"rk4\" }}\n[controller]\nkind = \"lqr\"\nstates = \"full\"\n\
         q = [{}]\nr = [{}]\n",
        ones(STATES),
        ones(robot.wheels())
    );
    let file = dir.join("scenario.toml");
    std::fs::write(&file, text).unwrap();
    match Scenario::from_path(&file) {
        // A robot whose LQR design fails is refused by the scenario, cleanly.
        Err(e) if e.file == file.display().to_string() && e.location.is_some() => Ok(false),
        Err(e) => Err(format!("scenario error without its place: {e}")),
        Ok(s) => run(&s, RunOptions::default()).map(|_| true).map_err(|e| format!("run error: {e}")),
    }
}

/// What a refused robot file's error must satisfy.
fn refused(e: &RobotError, file: &Path, text: &[u8]) -> Result<(), String> {
    let shown = e.to_string();
    if e.file != file.display().to_string() || !shown.starts_with(&e.file) || e.message.trim().is_empty() {
        return Err(format!("error without the file: {shown}"));
    }
    if longest_digits(&e.message) > LONGEST_DIGITS {
        return Err(format!("a number of more than {LONGEST_DIGITS} digits: {shown}"));
    }
    if let Some(at) = e.location {
        let lines = String::from_utf8_lossy(text).lines().count().max(1);
        if at.line == 0 || at.column == 0 || at.line > lines + 1 {
            return Err(format!(
                "location {}:{} outside the file of {lines} lines: {shown}",
                at.line, at.column
            ));
        }
    }
    Ok(())
}

/// One case in a worker thread: `Ok(ran)`, or the broken promise.
fn check(bytes: Vec<u8>, dir: PathBuf) -> Result<bool, String> {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || {
        let outcome = std::panic::catch_unwind(|| {
            let file = dir.join("case.toml");
            std::fs::write(&file, &bytes).unwrap();
            match robot::load("case.toml", &dir) {
                Ok(robot) => loaded(&robot, &dir),
                Err(e) => refused(&e, &file, &bytes).map(|()| false),
            }
        });
        let _ = send.send(outcome.unwrap_or_else(|_| Err("panic".to_owned())));
    });
    receive.recv_timeout(HANG_TIMEOUT).unwrap_or_else(|_| Err("hang".to_owned()))
}

#[test]
fn mutated_robot_files_load_or_name_the_problem() {
    let seed = env_number("BALLBOT_FUZZ_SEED", DEFAULT_SEED);
    let cases = env_number("BALLBOT_FUZZ_ROBOT_CASES", DEFAULT_CASES);
    let corpus = corpus();
    let scratch = tempfile::tempdir().unwrap();
    quiet_panics();
    let (mut ran, mut findings) = (0, Vec::new());
    for index in 0..cases {
        let (seed_file, bytes) = corpus.case(&mut case_rng(seed, index));
        let dir = scratch.path().join(index.to_string());
        std::fs::create_dir(&dir).unwrap();
        match check(bytes.clone(), dir) {
            Ok(r) => ran += u64::from(r),
            Err(why) => findings.push(format!(
                "case {index} from {seed_file}: {why}\n--- robot ---\n{}\n---",
                String::from_utf8_lossy(&bytes)
            )),
        }
    }
    drop(std::panic::take_hook());
    println!("fuzz_robots: seed {seed}, {cases} cases, {ran} ran a scenario, {} findings", findings.len());
    assert!(findings.is_empty(), "{}", findings.join("\n"));
    // The mutations must reach the scenario, not only the loader's refusals.
    assert!(ran * 20 >= cases && ran < cases, "mutations too tame or too wild: {ran} of {cases} ran");
}
