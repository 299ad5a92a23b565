//! The fuzzing harness shared by the scenario crate's tests, the CLI's test
//! and the libFuzzer targets under `fuzz/`: see `docs/fuzzing.md`.

pub mod check;
pub mod mutate;

use ballbot_core::models::cart::CartParams;
use ballbot_core::{BallbotParams, ThesisParams};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Seed of the test command's run.
pub const DEFAULT_SEED: u64 = 11;

/// `name` from the environment as a number, else `default`.
pub fn env_number(name: &str, default: u64) -> u64 {
    match std::env::var(name) {
        Ok(v) => v.trim().parse().unwrap_or_else(|e| panic!("{name}={v}: {e}")),
        Err(_) => default,
    }
}

/// The RNG of case `index` of the run seeded `seed`: each case can be
/// replayed alone.
pub fn case_rng(seed: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    rng
}

/// The shipped scenarios (the format's documented examples included) as a
/// corpus, with every model parameter's name and default to borrow.
pub fn shipped_corpus() -> mutate::Corpus {
    let mut corpus = mutate::Corpus::shipped();
    let names = BallbotParams::<f64>::NAMES
        .iter()
        .chain(&ThesisParams::<f64>::NAMES)
        .chain(&CartParams::<f64>::NAMES);
    let values = BallbotParams::<f64>::default()
        .to_array()
        .into_iter()
        .chain(ThesisParams::<f64>::default().to_array())
        .chain(CartParams::<f64>::default().to_array());
    let params: toml::Table =
        names.zip(values).map(|(n, v)| (n.to_string(), toml::Value::Float(v))).collect();
    corpus.add(&params);
    corpus
}
