//! A whole logged run: the shipped `lqr` scenario (10 s at 1 kHz control,
//! two RK4 substeps, state logged at 100 Hz and the 3-D scene at 30 Hz).
//!
//! Run with `cargo bench -p ballbot-scenario`.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use ballbot_scenario::{run, RunOptions, Scenario};
use criterion::{criterion_group, criterion_main, Criterion};
use std::path::Path;

fn benches(c: &mut Criterion) {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/lqr.toml");
    let scenario = Scenario::from_path(&file).unwrap();
    let log = std::env::temp_dir().join("ballbot-bench-lqr.mcap");
    let mut group = c.benchmark_group("scenario");
    group.sample_size(20);
    group.bench_function("lqr_10s_logged", |b| {
        b.iter(|| run(&scenario, RunOptions { log: Some(&log), ..Default::default() }).unwrap())
    });
    group.bench_function("lqr_10s_no_log", |b| b.iter(|| run(&scenario, RunOptions::default()).unwrap()));
    group.finish();
    let bytes = std::fs::metadata(&log).map(|m| m.len()).unwrap_or(0);
    println!("log size: {bytes} bytes");
}

criterion_group!(scenario, benches);
criterion_main!(scenario);
