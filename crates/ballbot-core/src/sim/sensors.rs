//! The sensor stage: what the robot's firmware measures of the plant. An
//! IMU rigidly on the body (a three-axis gyro and accelerometer in body
//! axes) and an encoder on each wheel, each sampled on the plant's step
//! grid ([`super::Simulation::integrate_observed`]) every so many steps,
//! with white noise given as a noise density, a constant bias, a random-walk
//! bias (the gyro) and a latency in samples. Noise comes from [`Noise`]
//! with a stream per sensor, so every reading depends on the run's seed and
//! the sample's index only.

use core::f64::consts::TAU;

use super::delay::Delay;
use super::noise::Noise;
use crate::models::ballbot::{rate, DOF, STATES};
use crate::models::ParamError;
use crate::real::Real;
use crate::Ballbot;

/// What an IMU reads of a model: its body's angular velocity and the
/// specific force at a point of it, both in body axes.
pub trait ImuKinematics<T: Real, const N: usize> {
    /// The body's angular velocity in body axes at `x` (rad/s).
    fn body_angular_velocity(&self, x: &[T; N]) -> [T; 3];
    /// The specific force (m/s^2, body axes) at `position` (m, body axes
    /// from the ball's centre) at `x` moving with `x_dot`: the point's
    /// acceleration less gravity, so that it reads `+g` up at rest.
    fn specific_force(&self, x: &[T; N], x_dot: &[T; N], position: &[T; 3]) -> [T; 3];
}

impl<T: Real, const W: usize> ImuKinematics<T, STATES> for Ballbot<T, W> {
    fn body_angular_velocity(&self, x: &[T; STATES]) -> [T; 3] {
        Ballbot::body_angular_velocity(self, x)
    }

    fn specific_force(&self, x: &[T; STATES], x_dot: &[T; STATES], position: &[T; 3]) -> [T; 3] {
        let q_ddot: [T; DOF] = core::array::from_fn(|i| x_dot[rate(i)]);
        Ballbot::specific_force(self, x, &q_ddot, position)
    }
}

/// Farthest an IMU may sit from the ball's centre (m): a body point, not
/// a place across the room.
pub const MAX_IMU_DISTANCE: f64 = 10.0;

/// Most samples of latency a sensor may have.
pub const MAX_LATENCY: usize = 64;

/// An IMU's placement and error model (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSpec<T> {
    /// Where it sits (m, body axes, from the ball's centre).
    pub position: [T; 3],
    /// Gyro white noise (rad/s/sqrt(Hz)).
    pub gyro_noise_density: T,
    /// Accelerometer white noise (m/s^2/sqrt(Hz)).
    pub accel_noise_density: T,
    /// Gyro bias at the start (rad/s).
    pub gyro_bias: [T; 3],
    /// Gyro bias random walk (rad/s^2/sqrt(Hz)): the bias's own noise.
    pub gyro_bias_walk: T,
    /// Accelerometer bias (m/s^2).
    pub accel_bias: [T; 3],
}

impl<T: Real> ImuSpec<T> {
    /// A perfect IMU at `position` (m): no noise, no bias.
    pub fn ideal(position: [T; 3]) -> Self {
        let zero = T::zero();
        Self {
            position,
            gyro_noise_density: zero,
            accel_noise_density: zero,
            gyro_bias: [zero; 3],
            gyro_bias_walk: zero,
            accel_bias: [zero; 3],
        }
    }

    /// Checks the numbers: finite, the densities and the walk not
    /// negative, the position within [`MAX_IMU_DISTANCE`] of the ball's
    /// centre. The error names the field.
    pub fn validate(&self) -> Result<(), ParamError> {
        let finite3 = |field: &'static str, v: &[T; 3]| match v.iter().find(|c| !c.is_finite()) {
            Some(c) => Err(ParamError::new(field, *c, "must be finite")),
            None => Ok(()),
        };
        finite3("position", &self.position)?;
        // Scaled, so that a far point's distance does not overflow.
        let p = self.position.map(|c| c.to_f64());
        let scale = p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
        let distance = if scale > 0.0 {
            scale * libm::sqrt(p.iter().map(|c| (c / scale) * (c / scale)).sum::<f64>())
        } else {
            0.0
        };
        if distance.is_nan() || distance > MAX_IMU_DISTANCE {
            return Err(ParamError::new(
                "position",
                T::lit(distance),
                "must be within 10 m of the ball's centre",
            ));
        }
        for (field, v) in [
            ("gyro_noise_density", self.gyro_noise_density),
            ("accel_noise_density", self.accel_noise_density),
            ("gyro_bias_walk", self.gyro_bias_walk),
        ] {
            if !(v.is_finite() && v >= T::zero()) {
                return Err(ParamError::new(field, v, "must be finite and not negative"));
            }
        }
        finite3("gyro_bias", &self.gyro_bias)?;
        finite3("accel_bias", &self.accel_bias)
    }
}

/// One IMU reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuReading<T> {
    /// When it was measured (s).
    pub t: T,
    /// Angular velocity, body axes (rad/s).
    pub gyro: [T; 3],
    /// Specific force, body axes (m/s^2).
    pub accel: [T; 3],
}

/// The noise streams of the sensors (one per sensor kind).
const IMU_STREAM: u64 = 1;

/// An IMU sampled every `period` seconds, with its gyro bias's walk and
/// its latency buffer.
#[derive(Clone, Debug)]
pub struct Imu<T> {
    spec: ImuSpec<T>,
    period: T,
    bias: [T; 3],
    latency: Delay<Option<ImuReading<T>>, MAX_LATENCY>,
}

/// A latency beyond [`MAX_LATENCY`] samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LatencyError(pub usize);

impl core::fmt::Display for LatencyError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "a latency of {} samples: at most {MAX_LATENCY}", self.0)
    }
}

impl<T: Real> Imu<T> {
    /// An IMU of `spec` read every `period` seconds, each reading
    /// delivered `latency` samples after it was measured.
    pub fn new(spec: ImuSpec<T>, period: T, latency: usize) -> Result<Self, LatencyError> {
        let latency = Delay::new(latency, None).map_err(|_| LatencyError(latency))?;
        Ok(Self { spec, period, bias: spec.gyro_bias, latency })
    }

    /// The IMU's placement and error model.
    pub fn spec(&self) -> &ImuSpec<T> {
        &self.spec
    }

    /// Measures sample `k` at time `t` (s) of a body turning at
    /// `angular_velocity` (rad/s) with `specific_force` at the IMU (m/s^2),
    /// both true and in body axes; gives the reading delivered now: the
    /// one measured `latency` samples ago (`None` before the first).
    pub fn read(
        &mut self,
        noise: &mut Noise,
        k: u64,
        t: T,
        angular_velocity: [T; 3],
        specific_force: [T; 3],
    ) -> Option<ImuReading<T>> {
        let n: [f64; 9] = noise.normals(IMU_STREAM, k);
        // White noise of density d sampled every dt has deviation d / sqrt(dt).
        let per_sample = T::one() / self.period.sqrt();
        let (gyro_sd, accel_sd) =
            (self.spec.gyro_noise_density * per_sample, self.spec.accel_noise_density * per_sample);
        let gyro = core::array::from_fn(|i| angular_velocity[i] + self.bias[i] + gyro_sd * T::lit(n[i]));
        let accel = core::array::from_fn(|i| {
            specific_force[i] + self.spec.accel_bias[i] + accel_sd * T::lit(n[3 + i])
        });
        // The bias walks over the sample that follows.
        let walk = self.spec.gyro_bias_walk * self.period.sqrt();
        for (b, v) in self.bias.iter_mut().zip(&n[6..]) {
            *b += walk * T::lit(*v);
        }
        self.latency.pass(Some(ImuReading { t, gyro, accel }))
    }
}

/// One encoder reading: each wheel's count.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderReading<T, const M: usize> {
    /// When it was measured (s).
    pub t: T,
    /// Counts since the start, per wheel (negative backwards).
    pub counts: [i64; M],
}

/// An encoder on each of `M` wheels: the wheel's angle relative to the
/// body, integrated from its speed at every plant step, read as whole
/// counts from 0 at the start.
#[derive(Clone, Debug)]
pub struct Encoders<T, const M: usize> {
    counts_per_rev: T,
    angle: [T; M],
    speed: [T; M],
    latency: Delay<Option<EncoderReading<T, M>>, MAX_LATENCY>,
}

impl<T: Real, const M: usize> Encoders<T, M> {
    /// Encoders of `counts_per_rev` counts per wheel turn (positive and
    /// finite: the caller checks), the wheels turning at `speeds` (rad/s) at
    /// the start, each reading delivered `latency` samples late.
    pub fn new(counts_per_rev: T, speeds: [T; M], latency: usize) -> Result<Self, LatencyError> {
        let latency = Delay::new(latency, None).map_err(|_| LatencyError(latency))?;
        Ok(Self { counts_per_rev, angle: [T::zero(); M], speed: speeds, latency })
    }

    /// Advances the wheel angles over a plant step of `h` (s) to wheel
    /// speeds `speeds` (rad/s), by the trapezoid rule.
    pub fn advance(&mut self, speeds: [T; M], h: T) {
        let half = h * T::lit(0.5);
        for ((a, w0), w1) in self.angle.iter_mut().zip(&mut self.speed).zip(speeds) {
            *a += half * (*w0 + w1);
            *w0 = w1;
        }
    }

    /// The wheel angles since the start (rad).
    pub fn angles(&self) -> &[T; M] {
        &self.angle
    }

    /// Reads the counts at `t` (s); gives the reading delivered now (`None`
    /// before the first, with a latency).
    pub fn read(&mut self, t: T) -> Option<EncoderReading<T, M>> {
        let per_radian = self.counts_per_rev.to_f64() / TAU;
        let counts = self.angle.map(|a| libm::floor(a.to_f64() * per_radian) as i64);
        self.latency.pass(Some(EncoderReading { t, counts }))
    }
}
