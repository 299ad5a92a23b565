//! Fuzzing the scenario parser and runner in-process: mutations of the
//! shipped scenarios, each parsed and run under a watchdog, every promise
//! of `fuzz::check` checked. A fixed seed and case count by default;
//! `BALLBOT_FUZZ_SEED`, `BALLBOT_FUZZ_CASES` and `BALLBOT_FUZZ_FINDINGS`
//! change them (docs/fuzzing.md).

use std::collections::BTreeMap;
use std::path::Path;
use std::time::Instant;

use ballbot_testkit::fuzz::check::{minimize, quiet_panics, Finding, Oracle, Verdict};
use ballbot_testkit::fuzz::{case_rng, env_number, shipped_corpus, DEFAULT_SEED};

/// Cases of the test command's run: about 80 s in a debug build on two
/// busy cores since the tracking and MPC scenarios, ten times dearer a
/// case than a balance loop's, joined the corpus (docs/fuzzing.md has the
/// measured rates).
const DEFAULT_CASES: u64 = 1000;

/// Attempts to shorten each failing case before it is reported.
const MINIMIZE_ATTEMPTS: usize = 120;

/// The first case that showed a finding, and the finding.
struct Example {
    finding: Finding,
    index: u64,
    seed_file: String,
    bytes: Vec<u8>,
}

#[test]
fn mutated_scenarios_parse_and_run_cleanly() {
    let seed = env_number("BALLBOT_FUZZ_SEED", DEFAULT_SEED);
    let cases = env_number("BALLBOT_FUZZ_CASES", DEFAULT_CASES);
    let corpus = shipped_corpus();
    let dir = std::env::temp_dir().join(format!("ballbot-fuzz-scenarios-{}", std::process::id()));
    let mut oracle = Oracle::new(dir.clone());
    quiet_panics();
    let mut verdicts: BTreeMap<Verdict, u64> = BTreeMap::new();
    let mut findings: BTreeMap<String, Example> = BTreeMap::new();
    let mut hung = false;
    let started = Instant::now();
    let mut done = 0;
    for index in 0..cases {
        let mut rng = case_rng(seed, index);
        let (seed_file, bytes) = corpus.case(&mut rng);
        done += 1;
        match oracle.check(&bytes) {
            Ok(v) => *verdicts.entry(v).or_default() += 1,
            Err(finding) => {
                hung |= finding.fatal;
                let example = Example { finding, index, seed_file: seed_file.to_owned(), bytes };
                findings.entry(example.finding.signature()).or_insert(example);
                if hung {
                    // The stuck worker holds a core: stop here.
                    break;
                }
            }
        }
    }
    let seconds = started.elapsed().as_secs_f64();
    println!(
        "fuzz_scenarios: seed {seed}, {done} cases in {seconds:.1} s ({:.1} cases/s); {verdicts:?}; {} distinct findings",
        done as f64 / seconds,
        findings.len()
    );
    if !hung {
        for (signature, example) in findings.iter_mut() {
            example.bytes = minimize(&example.bytes, MINIMIZE_ATTEMPTS, |b| {
                oracle.check(b).err().is_some_and(|f| !f.fatal && f.signature() == *signature)
            });
        }
    }
    drop(std::panic::take_hook());
    let report = report(&findings, seed);
    if let Ok(out) = std::env::var("BALLBOT_FUZZ_FINDINGS") {
        save(Path::new(&out), &findings, &report);
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(findings.is_empty(), "{report}");
    // The harness must reach the runner, not only the parser.
    let ran: u64 = verdicts.iter().filter(|(v, _)| **v != Verdict::Rejected).map(|(_, n)| n).sum();
    assert!(ran * 10 >= done && ran < done, "mutations too tame or too wild: {verdicts:?}");
}

/// The findings in words, each with its case and shortened reproducer.
fn report(findings: &BTreeMap<String, Example>, seed: u64) -> String {
    let mut s = format!("{} distinct findings (seed {seed}):\n", findings.len());
    for (i, e) in findings.values().enumerate() {
        s += &format!(
            "\n[{}] {} (case {}, from {})\n--- scenario ---\n{}\n--- end ---\n",
            i + 1,
            e.finding,
            e.index,
            e.seed_file,
            String::from_utf8_lossy(&e.bytes)
        );
    }
    s
}

/// Writes each reproducer as `NN-KIND.toml` and the report as `report.txt`
/// into `dir`.
fn save(dir: &Path, findings: &BTreeMap<String, Example>, report: &str) {
    std::fs::create_dir_all(dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    for (i, e) in findings.values().enumerate() {
        let file = dir.join(format!("scenario-{:02}-{}.toml", i + 1, e.finding.kind));
        std::fs::write(&file, &e.bytes).unwrap_or_else(|err| panic!("{}: {err}", file.display()));
    }
    std::fs::write(dir.join("scenario-report.txt"), report)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
}
