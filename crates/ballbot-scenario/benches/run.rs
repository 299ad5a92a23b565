//! A whole logged run: the shipped `lqr` scenario (10 s at 1 kHz control,
//! two RK4 substeps, state logged at 100 Hz and the 3-D scene at 30 Hz);
//! and what a sweep pays per case: resolving a scenario with an override
//! (parse, validate, design the LQR gain) beside running the resolved
//! plan of a 1 s full-state LQR case without a log.
//!
//! Run with `cargo bench -p ballbot-scenario`.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use ballbot_scenario::{run, shipped, RunOptions, Spec};
use criterion::{criterion_group, criterion_main, Criterion};

fn spec(name: &str) -> Spec {
    shipped::find(name.as_ref()).and_then(|s| s.spec()).unwrap()
}

/// A 1 s full-state LQR case with a push and a kick, its body mass set.
fn sweep_case() -> Spec {
    let mut s = spec("push-recovery");
    s.set("simulation.duration", 1.0).unwrap();
    s.set("disturbance[0].t", 0.2).unwrap().set("disturbance[1].t", 0.6).unwrap();
    s.set("model.params.body_mass", 11.0).unwrap();
    s
}

fn benches(c: &mut Criterion) {
    let scenario = spec("lqr").resolve().unwrap();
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

    // One case of a sweep: the push-recovery scenario shortened to 1 s (its
    // push and kick within it), a body mass set.
    let case = sweep_case();
    let plan = case.resolve().unwrap();
    let mut group = c.benchmark_group("sweep_case");
    group.bench_function("resolve", |b| b.iter(|| case.resolve().unwrap()));
    group.bench_function("run_1s_no_log", |b| b.iter(|| run(&plan, RunOptions::default()).unwrap()));
    group.bench_function("override_resolve_run_1s", |b| {
        b.iter(|| run(&sweep_case().resolve().unwrap(), RunOptions::default()).unwrap())
    });
    group.finish();
}

criterion_group!(scenario, benches);
criterion_main!(scenario);
