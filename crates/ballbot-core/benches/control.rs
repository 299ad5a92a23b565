//! Benchmarks of controller design and closed-loop simulation for the
//! default ballbot: the 10-state CARE and DARE, one controller step, and
//! 10 s of closed loop at 1 kHz control with one RK4 substep.
//!
//! Run with `cargo bench -p ballbot-core --bench control`.

// criterion_group! generates an undocumented function.
#![allow(missing_docs)]

use ballbot_core::control::{
    discretize_zoh, linearize, solve_care, solve_dare, BallbotPid, Controller, StateFeedback,
};
use ballbot_core::linalg::{identity, Mat};
use ballbot_core::sim::{simulate, ClosedLoop};
use ballbot_core::{Ballbot, BallbotParams};
use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let model = Ballbot::new(BallbotParams::<f64>::default()).unwrap();
    let lin = linearize(&model, &[0.0; 10], &[0.0; 4]);
    let (ad, bd) = discretize_zoh(&lin.a, &lin.b, 1e-3);
    let q: Mat<f64, 10, 10> = identity();
    let r: Mat<f64, 4, 4> = identity();
    c.bench_function("care_10x4", |b| {
        b.iter(|| solve_care(black_box(&lin.a), &lin.b, &q, &r, None).unwrap())
    });
    c.bench_function("dare_10x4_1khz", |b| b.iter(|| solve_dare(black_box(&ad), &bd, &q, &r, None).unwrap()));
    let k = solve_care(&lin.a, &lin.b, &q, &r, None).unwrap().k;
    let x = [0.1, 0.0, 0.05, -0.02, 0.1, 0.0, 0.3, 0.1, 0.0, -0.2];
    let mut lqr = StateFeedback::new(k);
    c.bench_function("lqr_step", |b| b.iter(|| lqr.update(0.0, 1e-3, black_box(&x))));
    let mut pid = BallbotPid::position_hold(&model, 8.0, 4.0, 0.7, 0.15).unwrap();
    c.bench_function("pid_step", |b| b.iter(|| pid.update(0.0, 1e-3, black_box(&x))));
    let mut x0 = [0.0; 10];
    x0[2] = 0.25;
    x0[3] = -0.25;
    c.bench_function("closed_loop_lqr_10s_1khz_rk4", |b| {
        b.iter(|| simulate(&model, &mut lqr, ClosedLoop::new(10.0), black_box(x0), |_| {}).unwrap())
    });
}

criterion_group!(control, benches);
criterion_main!(control);
