//! The sensor stage's parts on their own: the IMU's noise has the
//! deviation its density gives at its rate, its biases and latency act as
//! stated, its draws depend on the seed only; the encoders count the
//! integrated wheel angle.

use ballbot_core::sim::noise::Noise;
use ballbot_core::sim::sensors::{EncoderReading, Encoders, Imu, ImuSpec, MAX_LATENCY};

const GYRO: [f64; 3] = [0.1, -0.2, 0.3];
const ACCEL: [f64; 3] = [0.5, 0.0, 9.81];

fn noisy() -> ImuSpec<f64> {
    ImuSpec {
        position: [0.0, 0.0, 0.3],
        gyro_noise_density: 1.7e-4,
        accel_noise_density: 2.0e-3,
        gyro_bias: [0.01, 0.0, -0.02],
        gyro_bias_walk: 0.0,
        accel_bias: [0.0, 0.05, 0.0],
    }
}

#[test]
fn white_noise_has_the_deviation_of_its_density_at_the_rate() {
    let period = 1e-3;
    let mut imu = Imu::new(noisy(), period, 0).unwrap();
    let mut noise = Noise::new(3);
    let n = 20_000;
    let readings: Vec<_> =
        (0..n).map(|k| imu.read(&mut noise, k, k as f64 * period, GYRO, ACCEL).unwrap()).collect();
    let stats = |f: &dyn Fn(usize) -> f64| {
        let mean = (0..n as usize).map(f).sum::<f64>() / n as f64;
        let var = (0..n as usize).map(|k| (f(k) - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        (mean, var.sqrt())
    };
    let spec = noisy();
    for axis in 0..3 {
        let (mean, sd) = stats(&|k| readings[k].gyro[axis]);
        let want_sd = spec.gyro_noise_density / period.sqrt();
        // Five standard errors of the mean and of the deviation.
        assert!((mean - GYRO[axis] - spec.gyro_bias[axis]).abs() < 5.0 * want_sd / (n as f64).sqrt());
        assert!(
            (sd / want_sd - 1.0).abs() < 5.0 / (2.0 * n as f64).sqrt(),
            "gyro {axis}: sd {sd}, want {want_sd}"
        );
        let (mean, sd) = stats(&|k| readings[k].accel[axis]);
        let want_sd = spec.accel_noise_density / period.sqrt();
        assert!((mean - ACCEL[axis] - spec.accel_bias[axis]).abs() < 5.0 * want_sd / (n as f64).sqrt());
        assert!((sd / want_sd - 1.0).abs() < 5.0 / (2.0 * n as f64).sqrt(), "accel {axis}: sd {sd}");
    }
}

#[test]
fn the_gyro_bias_walks_with_its_density() {
    // The bias after n samples of dt has deviation walk * sqrt(n dt); over
    // many seeds the spread of the final bias shows it.
    let (period, steps, walk) = (1e-2, 400u64, 1e-3);
    let spec = ImuSpec { gyro_bias_walk: walk, ..ImuSpec::ideal([0.0; 3]) };
    let seeds = 2000;
    let finals: Vec<f64> = (0..seeds)
        .map(|seed| {
            let mut imu = Imu::new(spec, period, 0).unwrap();
            let mut noise = Noise::new(seed);
            let mut last = 0.0;
            for k in 0..=steps {
                last = imu.read(&mut noise, k, k as f64 * period, [0.0; 3], [0.0; 3]).unwrap().gyro[0];
            }
            last
        })
        .collect();
    let sd = (finals.iter().map(|b| b * b).sum::<f64>() / seeds as f64).sqrt();
    let want = walk * (steps as f64 * period).sqrt();
    assert!((sd / want - 1.0).abs() < 5.0 / (2.0 * seeds as f64).sqrt(), "walked {sd}, want {want}");
}

#[test]
fn readings_depend_on_the_seed_and_arrive_their_latency_late() {
    let period = 1e-3;
    let run = |seed: u64, latency: usize| {
        let mut imu = Imu::new(noisy(), period, latency).unwrap();
        let mut noise = Noise::new(seed);
        (0..50).map(|k| imu.read(&mut noise, k, k as f64 * period, GYRO, ACCEL)).collect::<Vec<_>>()
    };
    let now = run(7, 0);
    assert_eq!(run(7, 0), now, "same seed, same bits");
    assert_ne!(run(8, 0), now, "another seed, other noise");
    let late = run(7, 3);
    assert!(late[..3].iter().all(Option::is_none));
    assert_eq!(&late[3..], &now[..now.len() - 3]);
    assert!(Imu::new(noisy(), period, MAX_LATENCY + 1).is_err());
    // An ideal IMU reads the truth.
    let mut ideal = Imu::new(ImuSpec::ideal([0.0; 3]), period, 0).unwrap();
    let r = ideal.read(&mut Noise::new(1), 0, 0.0, GYRO, ACCEL).unwrap();
    assert_eq!((r.gyro, r.accel), (GYRO, ACCEL));
}

#[test]
fn bad_imu_numbers_name_their_field() {
    let far = ImuSpec { position: [1e300, 0.0, 0.0], ..noisy() };
    assert_eq!(far.validate().unwrap_err().field, "position");
    let nan = ImuSpec { gyro_noise_density: f64::NAN, ..noisy() };
    assert_eq!(nan.validate().unwrap_err().field, "gyro_noise_density");
    let negative = ImuSpec { gyro_bias_walk: -1.0, ..noisy() };
    assert_eq!(negative.validate().unwrap_err().field, "gyro_bias_walk");
    let inf = ImuSpec { accel_bias: [0.0, f64::INFINITY, 0.0], ..noisy() };
    assert_eq!(inf.validate().unwrap_err().field, "accel_bias");
    assert!(noisy().validate().is_ok());
}

#[test]
fn encoders_count_the_integrated_wheel_angle_to_one_count() {
    // Wheel speeds w(t) = a cos(b t): the angle is (a / b) sin(b t) exactly.
    let (a, b, h, cpr) = ([3.0, -1.5], [2.0, 7.0], 5e-4, 70997.33);
    let speeds = |t: f64| [a[0] * (b[0] * t).cos(), a[1] * (b[1] * t).cos()];
    let mut enc = Encoders::<f64, 2>::new(cpr, speeds(0.0), 0).unwrap();
    assert_eq!(enc.read(0.0), Some(EncoderReading { t: 0.0, counts: [0, 0] }));
    let mut worst = 0.0f64;
    for k in 1..=20_000 {
        let t = k as f64 * h;
        enc.advance(speeds(t), h);
        let reading = enc.read(t).unwrap();
        for w in 0..2 {
            let exact = (a[w] / b[w]) * (b[w] * t).sin() * cpr / std::f64::consts::TAU;
            // The count of the exact angle, within the one count that the
            // trapezoid rule's error may move it across a boundary.
            worst = worst.max((reading.counts[w] as f64 - exact.floor()).abs());
        }
    }
    assert!(worst <= 1.0, "{worst} counts off");
}
