//! The complementary estimator: exact on noise-free readings of a static
//! tilt, its tilt error at rest within the bound its time constant and the
//! sensors' noise densities give, the ball's velocity from the encoders.

use ballbot_core::models::ballbot::{q, rate, BallbotState, STATES};
use ballbot_core::sim::estimators::{Complementary, Estimator};
use ballbot_core::sim::noise::Noise;
use ballbot_core::sim::sensors::{EncoderReading, Imu, ImuKinematics, ImuSpec};
use ballbot_core::{Ballbot, BallbotParams};

fn model() -> Ballbot<f64> {
    Ballbot::new(BallbotParams::default()).unwrap()
}

const POSITION: [f64; 3] = [0.01, -0.02, 0.35];

/// The noise-free reading at `x`, with no acceleration, of an IMU at the
/// ball's centre (where the body's rates add no centripetal term).
fn still(model: &Ballbot<f64>, x: &[f64; STATES], t: f64) -> ballbot_core::sim::sensors::ImuReading<f64> {
    let mut imu = Imu::new(ImuSpec::ideal([0.0; 3]), 1e-3, 0).unwrap();
    let gyro = model.body_angular_velocity(x);
    let accel = ImuKinematics::specific_force(model, x, &[0.0; STATES], &[0.0; 3]);
    imu.read(&mut Noise::new(0), 0, t, gyro, accel).unwrap()
}

#[test]
fn a_static_tilt_is_estimated_exactly_at_any_heading() {
    let model = model();
    for (tx, ty, heading) in [(0.1, 0.0, 0.0), (-0.05, 0.08, 0.7), (0.2, -0.3, -2.5)] {
        let mut x = BallbotState::tilted(tx, ty).to_array();
        x[q::PSI_Z] = heading;
        let mut est = Complementary::new(model.clone(), 1.0, 4096.0, &x);
        est.imu(&still(&model, &x, 0.0));
        let e = est.state();
        assert!((e[q::PSI_X] - tx).abs() < 1e-12 && (e[q::PSI_Y] - ty).abs() < 1e-12, "{e:?}");
        // Held still, it stays.
        for k in 1..100 {
            est.imu(&still(&model, &x, k as f64 * 1e-3));
        }
        let e = est.state();
        assert!((e[q::PSI_X] - tx).abs() < 1e-12 && (e[q::PSI_Y] - ty).abs() < 1e-12, "{e:?}");
        assert!(e[rate(0)..].iter().all(|v| v.abs() < 1e-12));
    }
}

#[test]
fn body_rates_come_from_the_gyro_through_the_models_kinematics() {
    let model = model();
    let mut x = BallbotState::tilted(0.1, -0.05).to_array();
    x[rate(q::PSI_X)] = 0.3;
    x[rate(q::PSI_Y)] = -0.2;
    x[rate(q::PSI_Z)] = 0.5;
    let mut est = Complementary::new(model.clone(), 1.0, 4096.0, &x);
    est.imu(&still(&model, &x, 0.0));
    for p in q::ANGLES {
        assert!((est.state()[rate(p)] - x[rate(p)]).abs() < 1e-12);
    }
}

#[test]
fn at_rest_the_tilt_error_is_within_the_filters_designed_bound() {
    // A first-order complementary filter of time constant tau, sampled
    // every dt, leaves a tilt error of variance
    //   (d_a / g)^2 / (2 tau)  (the accelerometer's white noise, low-passed)
    // + d_g^2 tau / 2          (the gyro's, integrated and high-passed).
    let model = model();
    let g = BallbotParams::<f64>::default().gravity;
    let (dt, tau, d_g, d_a) = (1e-3, 0.5, 2e-3, 2e-2);
    let spec = ImuSpec { gyro_noise_density: d_g, accel_noise_density: d_a, ..ImuSpec::ideal(POSITION) };
    let x = BallbotState::upright().to_array();
    let bound = ((d_a / g).powi(2) / (2.0 * tau) + d_g * d_g * tau / 2.0).sqrt();
    let (mut squares, mut count) = (0.0, 0usize);
    for seed in 0..4 {
        let mut imu = Imu::new(spec, dt, 0).unwrap();
        let mut noise = Noise::new(seed);
        let mut est = Complementary::new(model.clone(), tau, 4096.0, &x);
        let (gyro, accel) = (
            model.body_angular_velocity(&x),
            ImuKinematics::specific_force(&model, &x, &[0.0; STATES], &POSITION),
        );
        for k in 0..20_000u64 {
            est.imu(&imu.read(&mut noise, k, k as f64 * dt, gyro, accel).unwrap());
            // After ten time constants the start is forgotten.
            if k as f64 * dt > 10.0 * tau {
                let e = est.state();
                squares += e[q::PSI_X].powi(2) + e[q::PSI_Y].powi(2);
                count += 2;
            }
        }
    }
    let rms = (squares / count as f64).sqrt();
    eprintln!("tilt error at rest: rms {rms:.3e} rad, designed {bound:.3e} rad");
    assert!(rms < 1.25 * bound && rms > 0.75 * bound, "rms {rms:e}, designed {bound:e}");
}

#[test]
fn the_balls_velocity_comes_from_the_encoders() {
    // Rolling at a steady speed, upright: the encoders' counts give the
    // ball's velocity to their quantisation, and the position follows.
    let model = model();
    let cpr = 1e6;
    let mut x = BallbotState::upright().to_array();
    x[rate(q::X)] = 0.3;
    x[rate(q::Y)] = -0.1;
    let speeds = model.wheel_speeds(&x);
    let mut est = Complementary::new(model.clone(), 1.0, cpr, &BallbotState::upright().to_array());
    est.imu(&still(&model, &x, 0.0));
    let dt = 1e-2;
    for k in 0..=100 {
        let t = k as f64 * dt;
        let counts = speeds.map(|w| (w * t * cpr / std::f64::consts::TAU).floor() as i64);
        est.encoders(&EncoderReading { t, counts });
    }
    let e = est.state();
    let count_speed = std::f64::consts::TAU / cpr / dt;
    assert!(
        (e[rate(q::X)] - 0.3).abs() < 10.0 * count_speed && (e[rate(q::Y)] + 0.1).abs() < 10.0 * count_speed,
        "{e:?}"
    );
    assert!((e[q::X] - 0.3).abs() < 1e-3 && (e[q::Y] + 0.1).abs() < 1e-3, "{e:?}");
}
