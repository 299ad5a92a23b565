//! Fuzzing the sweep reader: mutations of the shipped sweeps (the harness
//! of `fuzz_scenarios`, on `sweeps/*.toml`), each parsed; a sweep that
//! reads has at most `MAX_CASES` cases, and its first and last cases make
//! scenarios that resolve, or errors naming the case's path; a refused one
//! is an error naming the file (and a place within it). No panic, no hang.
//! A fixed seed and case count; `BALLBOT_FUZZ_SEED` and
//! `BALLBOT_FUZZ_SWEEP_CASES` change them.

use std::path::Path;
use std::sync::mpsc;

use ballbot_scenario::sweep::file::{shipped_names, shipped_text};
use ballbot_scenario::sweep::{Sweep, MAX_CASES};
use ballbot_testkit::fuzz::check::{message_problem, quiet_panics, HANG_TIMEOUT};
use ballbot_testkit::fuzz::{case_rng, env_number, mutate::Corpus, DEFAULT_SEED};

/// Cases of the test command's run (a few seconds in a debug build: each
/// sweep resolves its base scenario and every path at its ends).
const DEFAULT_CASES: u64 = 300;

fn corpus() -> Corpus {
    let texts = shipped_names()
        .into_iter()
        .map(|name| (format!("sweeps/{name}.toml"), shipped_text(name).unwrap().to_owned()));
    Corpus::from_texts(texts)
}

/// What a sweep read from `text` must satisfy.
fn read(sweep: &Sweep) -> Result<(), String> {
    let cases = sweep.cases();
    if cases == 0 || cases > MAX_CASES {
        return Err(format!("read with {cases} cases"));
    }
    for index in [0, cases - 1] {
        let case = sweep.case(index);
        if case.values.len() != sweep.paths().len() || case.values.iter().any(|v| !v.is_finite()) {
            return Err(format!("case {index}: values {:?}", case.values));
        }
        // A case may make no runnable scenario (a draw beyond a rule): it
        // is then an error, as the sweep's row says.
        if let Err(e) = sweep.spec(&case).and_then(|s| s.resolve().map(|_| ())) {
            if e.message.trim().is_empty() {
                return Err(format!("case {index}: an empty error"));
            }
        }
    }
    Ok(())
}

fn refused(e: &ballbot_scenario::ScenarioError, text: &[u8]) -> Result<(), String> {
    match message_problem("case.toml", (&e.file, e.location, &e.message), &e.to_string(), text) {
        Some(why) => Err(why),
        None => Ok(()),
    }
}

/// One case in a worker thread: `Ok(read)`, or the broken promise.
fn check(bytes: Vec<u8>) -> Result<bool, String> {
    let (send, receive) = mpsc::channel();
    std::thread::spawn(move || {
        let outcome = std::panic::catch_unwind(|| {
            let Ok(text) = std::str::from_utf8(&bytes) else { return Ok(false) };
            match Sweep::parse("case.toml", text, Path::new("")) {
                Ok(sweep) => read(&sweep).map(|()| true),
                Err(e) => refused(&e, &bytes).map(|()| false),
            }
        });
        let _ = send.send(outcome.unwrap_or_else(|_| Err("panic".to_owned())));
    });
    receive.recv_timeout(HANG_TIMEOUT).unwrap_or_else(|_| Err("hang".to_owned()))
}

#[test]
fn mutated_sweep_files_read_or_name_the_problem() {
    let seed = env_number("BALLBOT_FUZZ_SEED", DEFAULT_SEED);
    let cases = env_number("BALLBOT_FUZZ_SWEEP_CASES", DEFAULT_CASES);
    let corpus = corpus();
    quiet_panics();
    let (mut read, mut findings) = (0, Vec::new());
    for index in 0..cases {
        let mut rng = case_rng(seed, index);
        let (file, bytes) = corpus.case(&mut rng);
        match check(bytes.clone()) {
            Ok(ok) => read += u64::from(ok),
            Err(why) => {
                findings
                    .push(format!("case {index} (from {file}): {why}\n{}", String::from_utf8_lossy(&bytes)));
                if why == "hang" {
                    break;
                }
            }
        }
    }
    drop(std::panic::take_hook());
    assert!(findings.is_empty(), "seed {seed}:\n{}", findings.join("\n\n"));
    assert!(read > 0 && read < cases, "mutations too tame or too wild: {read} of {cases} read");
}

#[test]
fn every_shipped_sweep_reads_and_its_first_case_runs_as_alone() {
    use ballbot_scenario::{run, RunOptions};
    let names = shipped_names();
    for robot in ["kugle", "rezero", "thesis"] {
        for kind in ["roa-lqr", "roa-pid", "roa-thesis-gains", "roa-mpc", "mc-sim2real"] {
            assert!(names.contains(&format!("{kind}-{robot}").as_str()), "no sweep {kind}-{robot}");
        }
    }
    for name in names {
        let sweep = Sweep::load(Path::new(name)).unwrap_or_else(|e| panic!("{e}"));
        let rows =
            sweep.run_cases(0..1, ballbot_batch::simd::chosen().unwrap(), &mut ballbot_batch::Never).unwrap();
        let alone =
            run(&sweep.spec(&rows[0].case).unwrap().resolve().unwrap(), RunOptions::default()).unwrap();
        assert_eq!(rows[0].outcome, alone.outcome.name(), "{name}");
        assert!(rows[0].error.is_none(), "{name}: {:?}", rows[0].error);
    }
}
