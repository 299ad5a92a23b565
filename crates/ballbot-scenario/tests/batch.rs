//! The closed-loop batch against running each case alone: for every
//! shipped robot, 256 scenarios with random parameters (each within its
//! rules), initial tilts and rates, LQR weights and torque limits, run as
//! one batch in every instruction set this CPU has, give each case the
//! summary of running it alone, bit for bit; so do pushes and impulses
//! (periods a lane integrates alone), falls and saturation, PID
//! controllers, and a batch that mixes models.

use ballbot_batch::{Isa, Never, Stop};
use ballbot_core::models::ballbot::{q, DOF};
use ballbot_core::BallbotParams;
use ballbot_scenario::plant::each_ballbot;
use ballbot_scenario::{run, run_batch, shipped, BatchResult, RunOptions, RunOutcome, Scenario, Spec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Cases per robot.
const CASES: usize = 256;

/// Simulated time of each case (s): 300 control samples, enough for
/// large tilts to fall and a torque limit to bind.
const DURATION: f64 = 0.3;

fn spec(name: &str) -> Spec {
    let mut spec = shipped::find(name.as_ref()).unwrap().spec().unwrap();
    spec.set("simulation.duration", DURATION).unwrap();
    spec
}

/// The shipped robot's parameters in `name`, by name.
fn nominal(name: &str) -> Vec<(&'static str, f64)> {
    let plan = spec(name).resolve().unwrap();
    let values = each_ballbot!(&plan.plant, m => m.params().to_array(), _ => panic!("{name} is no ballbot"));
    BallbotParams::<f64>::NAMES.into_iter().zip(values).collect()
}

/// `CASES` random variations of `name`: masses, lengths and inertias each
/// scaled by 0.85 to 1.15 (the three body inertias together, which keeps
/// their triangle inequality), tilts up to 0.6 rad and rates up to 1 rad/s
/// (some fall), every fourth case's torque limit at 1 N m (it saturates),
/// and, for an LQR, its weights from 0.3 to 3 times the file's.
fn variations(name: &str, rng: &mut ChaCha8Rng) -> Vec<Scenario> {
    let scaled = ["ball_mass", "ball_radius", "body_mass", "body_com_height", "wheel_radius", "wheel_mass"];
    let inertias = ["body_inertia_x", "body_inertia_y", "body_inertia_z"];
    let params = nominal(name);
    let lqr = name.ends_with("lqr");
    (0..CASES)
        .map(|i| {
            let mut s = spec(name);
            for (param, value) in &params {
                if scaled.contains(param) {
                    s.set(&format!("model.params.{param}"), value * rng.random_range(0.85..1.15)).unwrap();
                }
            }
            let k = rng.random_range(0.85..1.15);
            for (param, value) in params.iter().filter(|(p, _)| inertias.contains(p)) {
                s.set(&format!("model.params.{param}"), value * k).unwrap();
            }
            for tilt in [q::PSI_X, q::PSI_Y] {
                s.set(&format!("initial.q[{tilt}]"), rng.random_range(-0.6..0.6)).unwrap();
            }
            let rates: Vec<f64> = (0..DOF).map(|_| rng.random_range(-1.0..1.0)).collect();
            s.set("initial.q_dot", rates).unwrap();
            if i % 4 == 0 {
                s.set("controller.torque_limit", 1.0).unwrap();
            }
            if lqr {
                for j in 0..2 * DOF {
                    s.set(&format!("controller.q[{j}]"), rng.random_range(0.3..3.0)).unwrap();
                }
            }
            s.resolve().unwrap_or_else(|e| panic!("{name} case {i}: {e}"))
        })
        .collect()
}

/// Every summary the same as running its case alone, to the bit (the
/// `Debug` form of an `f64` is exact).
fn same_as_alone(plans: &[Scenario], what: &str) -> Vec<RunOutcome> {
    let runs: Vec<BatchResult> = plans.iter().map(|p| run(p, RunOptions::default())).collect();
    let alone: Vec<String> = runs.iter().map(|r| format!("{r:?}")).collect();
    let refs: Vec<&Scenario> = plans.iter().collect();
    for isa in Isa::detected() {
        let batch = run_batch(&refs, isa, &mut Never).unwrap();
        assert_eq!(batch.len(), plans.len());
        for (i, (b, a)) in batch.iter().zip(&alone).enumerate() {
            assert_eq!(&format!("{b:?}"), a, "{what} case {i} in {}", isa.name());
        }
    }
    runs.into_iter().map(|r| r.unwrap().outcome).collect()
}

#[test]
fn every_shipped_robot_in_a_batch_runs_as_alone() {
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    for name in ["robot-thesis-lqr", "robot-kugle-lqr", "robot-rezero-lqr", "robot-kugle-pid"] {
        let outcomes = same_as_alone(&variations(name, &mut rng), name);
        // The cases reach both ends: some balance, some fall.
        let fell = outcomes.iter().filter(|o| matches!(o, RunOutcome::Fell { .. })).count();
        assert!(fell > 0 && fell < CASES, "{name}: {fell} of {CASES} fell");
    }
}

#[test]
fn pushes_and_impulses_in_a_batch_run_as_alone() {
    let mut rng = ChaCha8Rng::seed_from_u64(22);
    let plans: Vec<Scenario> = (0..24)
        .map(|i| {
            let mut s = spec("push-recovery");
            s.set("disturbance[0].t", rng.random_range(0.0..0.2)).unwrap();
            s.set("disturbance[0].duration", rng.random_range(0.001..0.1)).unwrap();
            s.set("disturbance[1].t", rng.random_range(0.0..0.3)).unwrap();
            let mut q0 = vec![0.0; DOF];
            q0[q::PSI_X] = 0.01 * i as f64;
            s.set("initial.q", q0).unwrap();
            s.resolve().unwrap()
        })
        .collect();
    same_as_alone(&plans, "push-recovery");
}

/// Plans of every model type, interleaved, keep their order; a Dopri5
/// case integrates alone.
#[test]
fn a_batch_of_mixed_models_keeps_its_order() {
    let names = ["cart-straight", "lqr", "thesis-lqr", "robot-kugle-lqr", "thesis-pid", "cart-arc", "pid"];
    let mut plans: Vec<Scenario> = names.iter().map(|n| spec(n).resolve().unwrap()).collect();
    let mut adaptive = spec("lqr");
    adaptive.set_toml("simulation.integrator", r#"{ kind = "dopri5" }"#).unwrap();
    plans.push(adaptive.resolve().unwrap());
    same_as_alone(&plans, "mixed");
}

/// An empty batch has no results; a stopped one none either.
#[test]
fn an_empty_batch_and_a_stopped_one() {
    assert!(run_batch(&[], Isa::widest(), &mut Never).unwrap().is_empty());
    struct Now;
    impl Stop for Now {
        fn poll(&mut self, _: usize) -> bool {
            true
        }
        fn check_now(&mut self) -> bool {
            true
        }
    }
    let plan = spec("lqr").resolve().unwrap();
    let stopped: Result<Vec<BatchResult>, _> = run_batch(&[&plan, &plan], Isa::widest(), &mut Now);
    assert!(stopped.is_err());
}
