//! Benchmarks of the hot path: one derivative, one RK4 step and one second
//! of adaptive Dopri5, in f64 and f32, for the default (thesis) four-wheel
//! ballbot, three equally spaced wheels, and three irregular wheels (the
//! general generated path).
//!
//! Run with `cargo bench -p ballbot-core --bench core`.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use ballbot_core::integrate::{rk4_step, Dopri5Options};
use ballbot_core::models::ballbot::STATES;
use ballbot_core::{Ballbot, BallbotParams, Dynamics, Real};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::hint::black_box;

/// A tilted, moving state: every term of the dynamics is active.
fn state<T: Real>() -> [T; STATES] {
    [0.1, -0.2, 0.05, -0.08, 0.3, 0.2, -0.1, 0.4, -0.3, 0.6].map(T::lit)
}

fn bench_model<T: Real, const W: usize>(c: &mut Criterion, name: &str, model: &Ballbot<T, W>, rtol: f64) {
    let x = state::<T>();
    let tau: [T; W] = core::array::from_fn(|i| T::lit([0.1, -0.05, 0.02, 0.0][i % 4]));
    let mut g = c.benchmark_group(name);
    g.bench_function("derivative", |b| {
        b.iter(|| model.derivative(T::zero(), black_box(&x), black_box(&tau)))
    });
    g.bench_function("rk4_step_1ms", |b| {
        b.iter(|| rk4_step(model, T::zero(), black_box(&x), black_box(&tau), T::lit(1e-3)))
    });
    let opts = Dopri5Options { rtol: T::lit(rtol), atol: T::lit(rtol * 1e-2), ..Dopri5Options::default() };
    g.bench_with_input(BenchmarkId::new("dopri5_1s_rtol", rtol), &opts, |b, opts| {
        b.iter(|| opts.integrate(model, T::zero(), black_box(&x), &tau, T::one()).unwrap())
    });
    g.finish();
}

fn bench_scalar<T: Real>(c: &mut Criterion, name: &str, rtol: f64) {
    let four = BallbotParams::<T>::default();
    bench_model(c, name, &Ballbot::new(four).unwrap(), rtol);
    let three = four.with_wheel_azimuths_deg([90.0, 210.0, 330.0]);
    bench_model(c, &format!("{name}_3_wheels"), &Ballbot::new(three).unwrap(), rtol);
    let irregular = four.with_wheel_azimuths_deg([80.0, 200.0, 325.0]);
    bench_model(c, &format!("{name}_3_irregular_wheels"), &Ballbot::new(irregular).unwrap(), rtol);
}

fn benches(c: &mut Criterion) {
    bench_scalar::<f64>(c, "f64", 1e-8);
    // rtol 1e-8 is below f32's resolution (1.2e-7), and Dopri5 accepts no
    // rtol under 100 epsilon (1.2e-5 in f32): f32 runs at 1e-4.
    bench_scalar::<f32>(c, "f32", 1e-4);
}

criterion_group!(core, benches);
criterion_main!(core);
