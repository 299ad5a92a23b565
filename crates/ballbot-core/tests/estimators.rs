//! The complementary estimator: exact on noise-free readings of a static
//! tilt, its tilt error at rest within the bound its time constant and the
//! sensors' noise densities give, the ball's velocity from the encoders.

use ballbot_core::models::ballbot::{q, rate, split_state, BallbotState, DOF, INPUTS, STATES};
use ballbot_core::sim::estimators::{Complementary, Estimator};
use ballbot_core::sim::noise::Noise;
use ballbot_core::sim::sensors::{EncoderReading, Encoders, Imu, ImuKinematics, ImuReading, ImuSpec};
use ballbot_core::{Ballbot, BallbotParams, Dynamics};

fn model() -> Ballbot<f64> {
    Ballbot::new(BallbotParams::default()).unwrap()
}

const POSITION: [f64; 3] = [0.01, -0.02, 0.35];

/// The noise-free reading at `x` under zero torques of an IMU at `position`:
/// the model's own acceleration there (a tilted robot without torque falls).
fn reading(model: &Ballbot<f64>, x: &[f64; STATES], t: f64, position: [f64; 3]) -> ImuReading<f64> {
    let mut imu = Imu::new(ImuSpec::ideal(position), 1e-3, 0).unwrap();
    let gyro = model.body_angular_velocity(x);
    let x_dot = model.derivative(0.0, x, &[0.0; INPUTS]);
    let accel = ImuKinematics::specific_force(model, x, &x_dot, &position);
    imu.read(&mut Noise::new(0), 0, t, gyro, accel).unwrap()
}

#[test]
fn one_reading_gives_the_tilt_of_a_falling_robot_at_any_heading() {
    // The plain accelerometer would see less than the tilt: the falling
    // body's own acceleration. The estimator takes it out with the model.
    let model = model();
    for (tx, ty, heading) in [(0.1, 0.0, 0.0), (-0.05, 0.08, 0.7), (0.2, -0.3, -2.5)] {
        let mut x = BallbotState::tilted(tx, ty).to_array();
        x[q::PSI_Z] = heading;
        let mut est = Complementary::new(model.clone(), POSITION, 1.0, 4096.0, &x);
        est.imu(&reading(&model, &x, 0.0, POSITION));
        let e = est.state();
        assert!((e[q::PSI_X] - tx).abs() < 1e-9 && (e[q::PSI_Y] - ty).abs() < 1e-9, "{e:?}");
        assert_eq!(e[q::PSI_Z], heading, "the heading is the start's");
    }
}

#[test]
fn noise_free_readings_of_a_motion_are_tracked() {
    // The free motion from a tilt, at 1 kHz, read by an ideal IMU and
    // encoders: the estimate follows the true state.
    let model = model();
    let (dt, cpr) = (1e-3, 1e7);
    let mut x = BallbotState::tilted(0.05, -0.03).to_array();
    let mut est = Complementary::new(model.clone(), POSITION, 0.5, cpr, &x);
    let mut enc = Encoders::<f64, INPUTS>::new(cpr, model.wheel_speeds(&x), 0).unwrap();
    let (mut tilt_error, mut rate_error) = (0.0f64, 0.0f64);
    for k in 0..300 {
        let t = k as f64 * dt;
        est.imu(&reading(&model, &x, t, POSITION));
        est.encoders(&enc.read(t).unwrap());
        let e = est.state();
        tilt_error = tilt_error.max((e[q::PSI_X] - x[q::PSI_X]).abs()).max((e[q::PSI_Y] - x[q::PSI_Y]).abs());
        for p in q::ANGLES {
            rate_error = rate_error.max((e[rate(p)] - x[rate(p)]).abs());
        }
        x = ballbot_core::integrate::rk4_step(&model, t, &x, &[0.0; INPUTS], dt);
        enc.advance(model.wheel_speeds(&x), dt);
    }
    eprintln!("tracking a fall: tilt error {tilt_error:.2e} rad, rate error {rate_error:.2e} rad/s");
    // Measured 1.2e-4 rad and 9.7e-5 rad/s: the trapezoid rule's error on
    // the gyro over a fall that speeds up by 30 rad/s^2, which the
    // accelerometer pulls back over the filter's time constant.
    assert!(tilt_error < 2e-4 && rate_error < 2e-4, "{tilt_error:e} rad, {rate_error:e} rad/s");
}

#[test]
fn at_rest_the_tilt_error_is_within_the_filters_designed_bound() {
    // A first-order complementary filter of time constant tau, sampled
    // every dt, leaves a tilt error of variance
    //   ((d_a / g)^2 / tau^2 + d_g^2) tau / (2 (1 + c))
    // from the accelerometer's white noise (low-passed) and the gyro's
    // (integrated, high-passed). c is the model aid's: at an estimate
    // tilted by e the model predicts the body falling, and takes c g e of
    // specific force out of the reading (c from the model here, at a small
    // tilt). Without it (c = 0) this is the plain filter's variance.
    let model = model();
    let g = BallbotParams::<f64>::default().gravity;
    let (dt, tau, d_g, d_a) = (1e-3, 0.5, 2e-3, 2e-2);
    let spec = ImuSpec { gyro_noise_density: d_g, accel_noise_density: d_a, ..ImuSpec::ideal(POSITION) };
    let x = BallbotState::upright().to_array();
    let tilt = 1e-6;
    let tilted = BallbotState::tilted(tilt, 0.0).to_array();
    let (q_, q_dot) = split_state(&tilted);
    let q_ddot = model.accelerations(q_, q_dot, &[0.0; INPUTS]);
    let motion = model.specific_force(&tilted, &q_ddot, &POSITION)[1]
        - model.specific_force(&tilted, &[0.0; DOF], &POSITION)[1];
    // The reading gains g psi_x along body y; the motion taken out, c g psi_x.
    let c = motion / (g * tilt);
    let bound = (((d_a / g).powi(2) / (tau * tau) + d_g * d_g) * tau / (2.0 * (1.0 + c))).sqrt();
    let (mut squares, mut count) = (0.0, 0usize);
    for seed in 0..4 {
        let mut imu = Imu::new(spec, dt, 0).unwrap();
        let mut noise = Noise::new(seed);
        let mut est = Complementary::new(model.clone(), POSITION, tau, 4096.0, &x);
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
    eprintln!("tilt error at rest: rms {rms:.3e} rad, designed {bound:.3e} rad (model aid c = {c:.3})");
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
    let mut est = Complementary::new(model.clone(), [0.0; 3], 1.0, cpr, &BallbotState::upright().to_array());
    est.imu(&reading(&model, &x, 0.0, [0.0; 3]));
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
