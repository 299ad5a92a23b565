//! libFuzzer target: a scenario file, parsed and run under the checks of
//! the stable harness (`ballbot-testkit`'s `fuzz`), mutated by
//! its structured mutations half of the time and by libFuzzer's own byte
//! mutations otherwise. See docs/fuzzing.md.

#![no_main]

use std::sync::{Mutex, OnceLock};

use ballbot_testkit::fuzz::check::{quiet_panics, Oracle};
use ballbot_testkit::fuzz::mutate::Corpus;
use libfuzzer_sys::{fuzz_mutator, fuzz_target, fuzzer_mutate};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The shipped scenarios: what the structured mutations borrow from.
fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(ballbot_testkit::fuzz::shipped_corpus)
}

/// One oracle per process, in its own scratch directory.
fn oracle() -> &'static Mutex<Oracle> {
    static ORACLE: OnceLock<Mutex<Oracle>> = OnceLock::new();
    ORACLE.get_or_init(|| {
        // Product panics are caught and reported as findings; the target
        // itself aborts on a finding.
        quiet_panics();
        let dir = std::env::temp_dir().join(format!("ballbot-fuzz-libfuzzer-{}", std::process::id()));
        Mutex::new(Oracle::new(dir))
    })
}

/// Finding kinds not to stop at, from `BALLBOT_FUZZ_IGNORE` (comma
/// separated, e.g. `limits,schema`): libFuzzer's fork mode counts all
/// findings as one crash site, so known ones would hide the rest.
fn ignored(kind: &str) -> bool {
    static IGNORED: OnceLock<Vec<String>> = OnceLock::new();
    IGNORED
        .get_or_init(|| {
            let list = std::env::var("BALLBOT_FUZZ_IGNORE").unwrap_or_default();
            list.split(',').map(|k| k.trim().to_owned()).filter(|k| !k.is_empty()).collect()
        })
        .iter()
        .any(|k| k == kind)
}

fuzz_target!(|data: &[u8]| {
    let mut oracle = oracle().lock().unwrap_or_else(|e| e.into_inner());
    match oracle.check(data) {
        Err(finding) if finding.fatal || !ignored(finding.kind) => {
            eprintln!("finding: {finding}");
            std::process::abort();
        }
        _ => {}
    }
});

fuzz_mutator!(|data: &mut [u8], size: usize, max_size: usize, seed: u32| {
    let mut rng = ChaCha8Rng::seed_from_u64(u64::from(seed));
    if rng.random_bool(0.5) {
        return fuzzer_mutate(data, size, max_size);
    }
    let mutated = corpus().mutate(&data[..size], &mut rng);
    let n = mutated.len().min(max_size);
    data[..n].copy_from_slice(&mutated[..n]);
    n
});
