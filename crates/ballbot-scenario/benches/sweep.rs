//! What a sweep costs per case, timed in one process so that the ratios
//! hold on a noisy machine: `CASES` variants of a 1 s full-state LQR on
//! the thesis robot (the shipped `lqr` shortened, a body mass and a tilt
//! per case), each
//!
//! 1. set by path, resolved and run alone without a log (the loop a user
//!    writes: `spec.set(...); run(&spec.resolve())`);
//! 2. resolved only (parse, validate, design the LQR);
//! 3. run, already resolved, as one closed-loop batch (`run_batch`);
//! 4. against the open-loop batch (`rk4_in_place`, Python's `step_batch`)
//!    stepping as many robot-steps of the same robot.
//!
//! `cargo bench -p ballbot-scenario --bench sweep` times 10,000 cases in
//! the widest instruction set this CPU has, and 2,000 with five times as
//! many RK4 steps per control period; the test command runs it with 8
//! (no `--bench` argument), as a check that it works.

use std::time::Instant;

use ballbot_batch::{rk4_in_place, Isa, Never, Stepped};
use ballbot_core::models::ballbot::q;
use ballbot_scenario::plant::each_ballbot;
use ballbot_scenario::{run, run_batch, shipped, RunOptions, Scenario, Spec};

/// Case `i` of the sweep: body mass and tilt set by path.
fn case(base: &Spec, i: usize) -> Spec {
    let mut s = base.clone();
    let k = (i % 101) as f64 / 100.0;
    s.set("model.params.body_mass", 10.0 + 4.0 * k).unwrap();
    s.set(&format!("initial.q[{}]", q::PSI_X), 0.2 * k - 0.1).unwrap();
    s
}

/// Seconds `f` took.
fn timed<R>(f: impl FnOnce() -> R) -> (R, f64) {
    let start = Instant::now();
    let r = f();
    (r, start.elapsed().as_secs_f64())
}

fn main() {
    let measuring = std::env::args().any(|a| a == "--bench");
    // The shipped step (two RK4 steps per 1 ms period), then a finer one
    // (ten), over which each sample's own work is spread.
    for (dt, cases) in [(5e-4, 10_000), (1e-4, 2_000)] {
        sweep(dt, if measuring { cases } else { 8 });
    }
}

/// The four timings of `cases` cases integrated with RK4 steps of `dt` (s).
fn sweep(dt: f64, cases: usize) {
    let isa = Isa::widest();
    let mut base = shipped::find("lqr".as_ref()).and_then(|s| s.spec()).unwrap();
    base.set("simulation.duration", 1.0).unwrap();
    base.set("simulation.integrator.dt", dt).unwrap();

    let (summaries, alone) = timed(|| {
        (0..cases)
            .map(|i| run(&case(&base, i).resolve().unwrap(), RunOptions::default()).unwrap())
            .collect::<Vec<_>>()
    });
    let (plans, resolving) =
        timed(|| (0..cases).map(|i| case(&base, i).resolve().unwrap()).collect::<Vec<Scenario>>());
    let refs: Vec<&Scenario> = plans.iter().collect();
    let (batch, batched) = timed(|| run_batch(&refs, isa, &mut Never).unwrap());
    for (b, a) in batch.iter().zip(&summaries) {
        assert_eq!(b.as_ref().unwrap(), a, "the batch gave another summary");
    }

    // The same robot-steps open loop: every case's RK4 steps, rows at the
    // cases' initial states under zero torque.
    let (substeps, samples) = match plans[0].integrator {
        ballbot_core::sim::PlantIntegrator::Rk4 { substeps } => {
            (substeps, (plans[0].duration / plans[0].control_period).round() as usize)
        }
        _ => unreachable!("the lqr scenario integrates by RK4"),
    };
    let steps = substeps * samples;
    let h = plans[0].control_period / substeps as f64;
    let robot_steps = (cases * steps) as f64;
    let (open, stepped) = each_ballbot!(&plans[0].plant, m => {
        let mut states: Vec<f64> = plans.iter().flat_map(|p| p.x0.iter().copied()).collect();
        let torques = vec![0.0; cases * m.params().wheel_azimuths.len()];
        timed(|| rk4_in_place(m, &mut states, &torques, h, steps, isa, &mut Never))
    }, _ => unreachable!("the lqr scenario is a ballbot"));
    assert!(matches!(open, Stepped::All { .. }));

    let per_case = |s: f64| 1e6 * s / cases as f64;
    let rate = |s: f64| robot_steps / s / 1e6;
    println!("sweep of {cases} cases of a 1 s full-state LQR ({steps} RK4 steps each), {}:", isa.name());
    println!(
        "  set + resolve + run alone: {:9.1} us a case ({:.2} M robot-steps/s)",
        per_case(alone),
        rate(alone)
    );
    println!("  resolve only:              {:9.1} us a case", per_case(resolving));
    println!(
        "  closed-loop batch:         {:9.1} us a case ({:.2} M robot-steps/s)",
        per_case(batched),
        rate(batched)
    );
    println!(
        "  open-loop batch:           {:9.1} us a case ({:.2} M robot-steps/s)",
        per_case(stepped),
        rate(stepped)
    );
    println!("  resolving's share of set + resolve + run: {:.1} %", 100.0 * resolving / alone);
    println!("  closed-loop batch against open-loop: {:.2}x the time", batched / stepped);
    println!("  one by one against the closed-loop batch: {:.2}x the time", alone / batched);
}
