//! Closed-loop settings: what the validation rejects and how it says so,
//! the bounds on the work of a run, and stopping inside a long period.

use ballbot_core::control::{Controller, StateFeedback};
use ballbot_core::display::Num;
use ballbot_core::integrate::{Dopri5, Dopri5Options, IntegrationError};
use ballbot_core::models::ballbot::{BallbotState, INPUTS, STATES};
use ballbot_core::sim::{simulate, ClosedLoop, Outcome, PlantIntegrator, SettingsError, Simulation};
use ballbot_core::sim::{MAX_SAMPLES, MAX_SUBSTEPS};
use ballbot_core::{Ballbot, BallbotParams};

fn model() -> Ballbot<f64> {
    Ballbot::new(BallbotParams::default()).unwrap()
}

fn settings(duration: f64, control_period: f64) -> ClosedLoop<f64, INPUTS> {
    ClosedLoop { control_period, ..ClosedLoop::new(duration) }
}

fn rejected(s: ClosedLoop<f64, INPUTS>) -> SettingsError {
    let err = s.validate().expect_err("settings should be rejected");
    // The run reports the same error as the validation (compared as text:
    // a NaN setting is not equal to itself).
    let x0 = [0.0; STATES];
    let run = simulate(&model(), &mut StateFeedback::new([[0.0; STATES]; INPUTS]), s, x0, |_| {});
    assert_eq!(format!("{:?}", run.unwrap_err()), format!("{err:?}"));
    err
}

#[test]
fn a_duration_must_be_a_whole_number_of_control_periods() {
    let err = rejected(settings(1.5, 1.0));
    assert!(matches!(err, SettingsError::PartialPeriod { .. }), "{err:?}");
    let message = err.to_string();
    assert!(message.contains("1.5 s") && message.contains("1 s or 2 s"), "{message}");
    // Periods that are not exact binary fractions still divide their durations.
    for (duration, period) in [(0.3, 1e-3), (30.0, 1e-3), (12.0, 1.0 / 3.0), (2.0, 0.01), (0.0, 1e-3)] {
        assert_eq!(settings(duration, period).validate(), Ok(()), "{duration} s / {period} s");
    }
    // Python's `simulate(x0, 5, control_rate=0.1)` used to report a fall at 10 s.
    assert!(matches!(rejected(settings(5.0, 10.0)), SettingsError::PartialPeriod { .. }));
}

#[test]
fn the_samples_of_a_run_are_bounded() {
    for duration in [1.7e308, 1e6] {
        let err = rejected(settings(duration, 1e-3));
        assert!(matches!(err, SettingsError::TooManySamples { .. }), "{err:?}");
        assert!(err.to_string().contains(&format!("{}", MAX_SAMPLES)), "{err}");
        assert!(!err.to_string().contains("000000000000"), "a huge number printed in full: {err}");
    }
    assert_eq!(settings(MAX_SAMPLES as f64 * 1e-3, 1e-3).validate(), Ok(()));
    assert!(matches!(rejected(settings(f64::INFINITY, 1e-3)), SettingsError::Duration(_)));
}

#[test]
fn the_plant_steps_of_a_period_are_bounded() {
    let rk4 = |substeps| ClosedLoop { integrator: PlantIntegrator::Rk4 { substeps }, ..settings(1.0, 1e-3) };
    assert_eq!(rk4(MAX_SUBSTEPS).validate(), Ok(()));
    assert_eq!(rejected(rk4(MAX_SUBSTEPS + 1)), SettingsError::Substeps(MAX_SUBSTEPS + 1));
    assert_eq!(rejected(rk4(0)), SettingsError::Substeps(0));
    let dopri = |max_steps| ClosedLoop {
        integrator: PlantIntegrator::Dopri5(Dopri5Options { max_steps, ..Dopri5Options::default() }),
        ..settings(1.0, 1e-3)
    };
    assert_eq!(dopri(MAX_SUBSTEPS).validate(), Ok(()));
    assert_eq!(rejected(dopri(MAX_SUBSTEPS + 1)), SettingsError::Dopri5Steps(MAX_SUBSTEPS + 1));
}

#[test]
fn max_tilt_and_limits_are_checked_as_used() {
    // 5e-324 degrees is 0 rad once converted: the setting the run uses.
    let tilt = |max_tilt| ClosedLoop { max_tilt, ..settings(1.0, 1e-3) };
    assert_eq!(rejected(tilt(5e-324f64.to_radians())), SettingsError::MaxTilt(0.0));
    assert!(matches!(rejected(tilt(f64::NAN)), SettingsError::MaxTilt(_)));
    assert_eq!(tilt(f64::INFINITY).validate(), Ok(()));
    let limit = ClosedLoop { input_limit: [1.0, f64::NAN, 1.0, 1.0], ..settings(1.0, 1e-3) };
    assert!(matches!(rejected(limit), SettingsError::InputLimit(_)));
}

#[test]
fn tolerances_below_the_precision_are_rejected() {
    let x0 = BallbotState::tilted(0.05, 0.0).to_array();
    let tight = Dopri5Options { rtol: 1e-300, atol: 1e-300, ..Dopri5Options::default() };
    let err = Dopri5::<f64, STATES, INPUTS>::new(tight, 0.0, &x0).unwrap_err();
    let IntegrationError::InvalidOptions(why) = err else { panic!("{err:?}") };
    assert!(why.contains("rtol") && why.contains("epsilon"), "{why}");
    // The smallest rtol allowed, with a tiny atol, integrates or fails with a
    // step size that is a number.
    let floor = Dopri5Options { rtol: 100.0 * f64::EPSILON, atol: 1e-300, ..Dopri5Options::default() };
    match floor.integrate(&model(), 0.0, &x0, &[0.0; INPUTS], 1e-3) {
        Ok((x, _)) => assert!(x.iter().all(|v| v.is_finite())),
        Err(e) => assert!(!e.to_string().contains("NaN"), "{e}"),
    }
    // f32 has its own floor.
    let f32_opts = Dopri5Options::<f32> { rtol: 1e-6, ..Dopri5Options::default() };
    assert!(Dopri5::<f32, 2, 0>::new(f32_opts, 0.0, &[0.0; 2]).is_err());
}

/// A controller that holds nothing: zero torque.
struct Zero;

impl Controller<f64, STATES, INPUTS> for Zero {
    fn update(&mut self, _: f64, _: f64, _: &[f64; STATES]) -> [f64; INPUTS] {
        [0.0; INPUTS]
    }
}

#[test]
fn a_stop_request_is_seen_inside_a_long_period() {
    let x0 = BallbotState::tilted(0.01, 0.0).to_array();
    for integrator in [
        PlantIntegrator::Rk4 { substeps: MAX_SUBSTEPS },
        PlantIntegrator::Dopri5(Dopri5Options {
            max_step: 1e-6,
            max_steps: MAX_SUBSTEPS,
            ..Dopri5Options::default()
        }),
    ] {
        let s = ClosedLoop { integrator, ..settings(1.0, 1.0) };
        let mut sim = Simulation::new(s, x0).unwrap();
        let mut checks = 0;
        let step = sim.step_or_stop(&model(), &mut Zero, || {
            checks += 1;
            checks == 3
        });
        assert_eq!(step, Ok(None), "{integrator:?}");
        // Stopped at the sample: its time and state are those before the period.
        assert_eq!((sim.t(), *sim.state()), (0.0, x0));
    }
    // Without a stop the same step integrates the period.
    let s = ClosedLoop { integrator: PlantIntegrator::Rk4 { substeps: 10 }, ..settings(1.0, 0.1) };
    let (mut a, mut b) = (Simulation::new(s, x0).unwrap(), Simulation::new(s, x0).unwrap());
    let sample = a.step_or_stop(&model(), &mut Zero, || false).unwrap().unwrap();
    assert_eq!(Ok(sample), b.step(&model(), &mut Zero));
    assert_eq!(a.state(), b.state());
}

#[test]
fn large_and_small_numbers_print_in_exponent_form() {
    assert_eq!(Num(1e300).to_string(), "1e300");
    assert_eq!(Num(-5e-324).to_string(), "-5e-324");
    assert_eq!(Num(1.5).to_string(), "1.5");
    assert_eq!(Num(0.0).to_string(), "0");
    assert_eq!(Num(123456.0).to_string(), "123456");
    assert_eq!(Num(f64::INFINITY).to_string(), "inf");
    assert_eq!(format!("{:.3}", Num(12.34567)), "12.346");
    assert_eq!(format!("{:.3}", Num(-1e300)), "-1.000e300");
    // Outcomes print their times so too.
    let fell = Outcome::Fell { t: 2e300, tilt: 1.0 };
    assert_eq!(fell.to_string(), "fell at t = 2.000e300 s (tilt 57.3 deg)");
}

/// A closed loop is, bit for bit, the zero-order-hold loop written out:
/// at sample k (t = k period) the clipped command, then the plant over the
/// period by RK4 substeps or by a fresh Dopri5 stepper.
#[test]
fn a_run_is_the_sampled_loop_written_out_bit_for_bit() {
    use ballbot_core::integrate::rk4_step;
    let plant = model();
    let lin = ballbot_core::control::linearize(&plant, &[0.0; STATES], &[0.0; INPUTS]);
    let (q, r) = (ballbot_core::linalg::identity(), ballbot_core::linalg::identity());
    let gain = ballbot_core::control::lqr(&lin.a, &lin.b, &q, &r, None).unwrap().k;
    let limit = 0.5; // N m
    let x0 = BallbotState::tilted(0.08, -0.05).to_array();
    let dopri5 = Dopri5Options { rtol: 1e-6, atol: 1e-9, ..Dopri5Options::default() };
    for integrator in [PlantIntegrator::Rk4 { substeps: 3 }, PlantIntegrator::Dopri5(dopri5)] {
        let (period, duration) = (1e-2, 1.0);
        let s = ClosedLoop {
            control_period: period,
            integrator,
            input_limit: [limit; INPUTS],
            ..ClosedLoop::new(duration)
        };
        let mut ctrl = StateFeedback::new(gain);
        let mut seen = Vec::new();
        let (outcome, x_end) = simulate(&plant, &mut ctrl, s, x0, |sample| seen.push(*sample)).unwrap();
        assert!(outcome.is_completed(), "{integrator:?}: {outcome}");
        assert_eq!(seen.len(), 100);
        assert!(
            seen.iter().any(|s| s.saturated.contains(&true)),
            "{integrator:?}: the limit is never reached"
        );
        let mut x = x0;
        for (k, sample) in seen.iter().enumerate() {
            let t = k as f64 * period;
            let command = ctrl.command(&x);
            let applied = command.map(|u| u.max(-limit).min(limit));
            let bits = |v: &[f64]| v.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(sample.t.to_bits(), t.to_bits(), "sample {k}");
            assert_eq!(bits(&sample.x), bits(&x), "{integrator:?}: state at sample {k}");
            assert_eq!(bits(&sample.applied), bits(&applied), "{integrator:?}: input at sample {k}");
            assert_eq!(sample.saturated, command.map(|u| u.abs() > limit));
            x = match integrator {
                PlantIntegrator::Rk4 { substeps } => {
                    let h = period / substeps as f64;
                    (0..substeps).fold(x, |x, i| rk4_step(&plant, t + i as f64 * h, &x, &applied, h))
                }
                PlantIntegrator::Dopri5(o) => {
                    o.integrate(&plant, t, &x, &applied, (k + 1) as f64 * period).unwrap().0
                }
            };
        }
        assert_eq!(x_end.map(f64::to_bits), x.map(f64::to_bits), "{integrator:?}: final state");
    }
}

/// The fall check's shortcut (no tilt while `|psi_x| + |psi_y|` is clearly
/// below the limit) answers as the tilt itself does, in `f64` and `f32`,
/// where it is tightest: one angle near zero, limits just above the sum.
#[test]
fn the_fall_check_answers_as_the_tilt_does() {
    use ballbot_core::models::ballbot::{q, TILT_SLACK};
    use ballbot_core::sim::BodyTilt;
    use ballbot_core::Real;
    fn check<T: Real>(robot: &Ballbot<T>) -> usize {
        let mut worst: f64 = 0.0;
        let slack = TILT_SLACK;
        let mut state: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut uniform = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut shortcuts = 0;
        for i in 0..200_000 {
            let a = (uniform() * 8.0 - 4.0) * 10f64.powi(-(i % 9));
            let b = if i % 3 == 0 { 0.0 } else { (uniform() - 0.5) * 10f64.powi(-(i % 11)) };
            let mut x = [T::zero(); STATES];
            (x[q::PSI_X], x[q::PSI_Y]) = (T::lit(a), T::lit(b));
            let sum = a.abs() + b.abs();
            let tilt = robot.tilt(&x).to_f64();
            worst = worst.max((tilt - sum) / slack);
            let near_sum = sum + slack * (0.5 + 2.0 * uniform());
            let near_tilt = tilt * (1.0 + (uniform() - 0.5) * 1e-6);
            // Where a too small slack fails: the computed tilt above the sum.
            let between = sum + (tilt - sum).max(0.0) * uniform();
            for max in [near_sum, near_tilt, between, sum, tilt].map(T::lit) {
                let want = (robot.tilt(&x) > max).then(|| robot.tilt(&x));
                assert_eq!(robot.tilt_beyond(&x, max), want, "psi = ({a:e}, {b:e}), max {max:?}");
                shortcuts += usize::from(T::lit(sum) + T::lit(slack) < max);
            }
        }
        // The slack's margin: the computed tilt stays well below sum + slack
        // (16 sqrt(epsilon) would be 0.92 slack in f32).
        assert!(worst < 0.05, "the tilt exceeds the sum by {worst} slack");
        eprintln!("{}: the tilt exceeds the sum by at most {worst:.3} slack", core::any::type_name::<T>());
        shortcuts
    }
    // Both answers occur, so the comparison tests the shortcut.
    assert!(check(&model()) > 100_000);
    assert!(check(&Ballbot::new(BallbotParams::<f32>::default()).unwrap()) > 100_000);
}

#[test]
fn a_rate_and_a_step_make_a_period_of_whole_rk4_steps_or_say_why() {
    use ballbot_core::sim::{Rk4Step, StepError};
    let two = Rk4Step::from_rate(1000.0, Some(5e-4)).unwrap();
    assert_eq!((two.period, two.substeps), (1e-3, 2));
    assert_eq!(two.h(), 5e-4);
    assert_eq!(Rk4Step::from_rate(250.0, None).unwrap(), Rk4Step { period: 4e-3, substeps: 1 });
    // A third of a period, which no double is exactly: within the rounding.
    assert_eq!(Rk4Step::from_rate(1000.0, Some(1e-3 / 3.0)).unwrap().substeps, 3);
    for rate in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(Rk4Step::from_rate(rate, None), Err(StepError::Rate(_))), "{rate}");
    }
    for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
        assert!(matches!(Rk4Step::from_rate(1000.0, Some(dt)), Err(StepError::Dt(_))), "{dt}");
    }
    let e = Rk4Step::from_rate(1000.0, Some(3e-4)).unwrap_err();
    assert_eq!(e.to_string(), "dt = 0.0003 s must divide the control period 0.001 s into whole steps");
    // Longer than the period: no whole step fits.
    assert!(matches!(Rk4Step::from_rate(1000.0, Some(2e-3)), Err(StepError::NotWhole { .. })));
    let e = Rk4Step::from_rate(1000.0, Some(1e-12)).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!("dt = 1e-12 s makes 1e9 RK4 steps per control period of 0.001 s: at most {MAX_SUBSTEPS}")
    );
    let most = Rk4Step::from_rate(1.0, Some(1.0 / MAX_SUBSTEPS as f64)).unwrap();
    assert_eq!(most.substeps, MAX_SUBSTEPS);
}
