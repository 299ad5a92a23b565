//! A run's sensors: the IMU and the wheel encoders of its scenario, read on
//! the plant's step grid as the run integrates, with the run's noise.

use ballbot_core::sim::estimators::Estimator;
use ballbot_core::sim::noise::Noise;
use ballbot_core::sim::sensors::{EncoderReading, Encoders, Imu, ImuReading};

use crate::error::RunError;
use crate::model::{LoggedModel, PeriodInput};
use crate::spec::Scenario;

/// The sensors of a run and what they read over the period in progress.
pub(crate) struct Sensing<const N: usize, const M: usize> {
    noise: Noise,
    /// The IMU and the plant steps between its readings.
    imu: Option<(Imu<f64>, usize)>,
    /// The encoders and the plant steps between their readings.
    encoders: Option<(Encoders<f64, M>, usize)>,
    /// The plant step (s).
    h: f64,
    /// The plant steps of the period at which the IMU reads, and the
    /// states there: read once the period's input is known.
    imu_due: Vec<(usize, [f64; N])>,
    /// The IMU readings delivered since the last record.
    pub(crate) imu_readings: Vec<ImuReading<f64>>,
    /// The encoder readings delivered since the last record.
    pub(crate) encoder_readings: Vec<EncoderReading<f64, M>>,
    /// How many of each an estimator has been given.
    fed: (usize, usize),
    /// Whether a reading stopped being finite (it was dropped, and the
    /// run ends as diverged at its next sample).
    pub(crate) non_finite: bool,
}

impl<const N: usize, const M: usize> Sensing<N, M> {
    /// The sensors of `scenario` on `model` from `x0`, with their readings
    /// at the start (under zero input); `None` for a scenario without any.
    pub(crate) fn start<P: LoggedModel<N, M>>(
        scenario: &Scenario,
        model: &P,
        x0: &[f64; N],
    ) -> Result<Option<Self>, RunError> {
        let spec = &scenario.sensors;
        if spec.is_empty() {
            return Ok(None);
        }
        let h = scenario.plant_step();
        let invalid = |e: &dyn std::fmt::Display| RunError::Invalid(e.to_string());
        let imu = match &spec.imu {
            Some(setup) => Some((
                Imu::new(setup.spec, setup.every as f64 * h, setup.latency).map_err(|e| invalid(&e))?,
                setup.every,
            )),
            None => None,
        };
        let encoders = match &spec.encoders {
            Some(setup) => {
                let encoders = Encoders::new(setup.counts_per_rev, model.wheel_speeds(x0), setup.latency)
                    .map_err(|e| invalid(&e))?;
                Some((encoders, setup.every))
            }
            None => None,
        };
        let mut sensing = Self {
            noise: Noise::new(scenario.seed),
            imu,
            encoders,
            h,
            imu_due: Vec::new(),
            imu_readings: Vec::new(),
            encoder_readings: Vec::new(),
            fed: (0, 0),
            non_finite: false,
        };
        if sensing.imu.is_some() {
            sensing.imu_due.push((0, *x0));
        }
        if let Some((encoders, _)) = &mut sensing.encoders {
            sensing.encoder_readings.extend(encoders.read(0.0));
        }
        let zero = [0.0; M];
        let motors = scenario.motors.as_ref();
        sensing.read_imu(model, &PeriodInput { u: &zero, force: [0.0; 3], motors });
        Ok(Some(sensing))
    }

    /// What happens at plant step `step` with the state `x` there: the
    /// encoders advance (and read when due); the IMU notes the state when
    /// its reading is due.
    pub(crate) fn observe<P: LoggedModel<N, M>>(&mut self, model: &P, step: usize, x: &[f64; N]) {
        if let Some((encoders, every)) = &mut self.encoders {
            encoders.advance(model.wheel_speeds(x), self.h);
            if step % *every == 0 {
                self.encoder_readings.extend(encoders.read(step as f64 * self.h));
            }
        }
        if let Some((_, every)) = &self.imu {
            if step % *every == 0 {
                self.imu_due.push((step, *x));
            }
        }
    }

    /// The IMU's readings at the steps noted, under `period` (what the
    /// accelerometer feels at each: the acceleration under the input held
    /// over the step that ends there).
    pub(crate) fn read_imu<P: LoggedModel<N, M>>(&mut self, model: &P, period: &PeriodInput<'_, M>) {
        let (Some((imu, every)), Some(kinematics)) = (&mut self.imu, model.imu()) else {
            self.imu_due.clear();
            return;
        };
        let position = imu.spec().position;
        for (step, x) in self.imu_due.drain(..) {
            let x_dot = model.period_derivative(&x, period);
            let gyro = kinematics.body_angular_velocity(&x);
            let accel = kinematics.specific_force(&x, &x_dot, &position);
            let k = (step / *every) as u64;
            let reading = imu.read(&mut self.noise, k, step as f64 * self.h, gyro, accel);
            match reading {
                Some(r) if !r.gyro.iter().chain(&r.accel).all(|v| v.is_finite()) => self.non_finite = true,
                _ => self.imu_readings.extend(reading),
            }
        }
    }

    /// Gives `estimator` the readings delivered since it was last given
    /// any, in time order (an IMU reading before an encoder reading of the
    /// same time).
    pub(crate) fn feed(&mut self, estimator: &mut dyn Estimator<f64, N, M>) {
        let (mut i, mut e) = self.fed;
        while i < self.imu_readings.len() || e < self.encoder_readings.len() {
            let imu_next = match (self.imu_readings.get(i), self.encoder_readings.get(e)) {
                (Some(a), Some(b)) => a.t <= b.t,
                (Some(_), None) => true,
                _ => false,
            };
            if imu_next {
                estimator.imu(&self.imu_readings[i]);
                i += 1;
            } else {
                estimator.encoders(&self.encoder_readings[e]);
                e += 1;
            }
        }
        self.fed = (i, e);
    }

    /// Forgets the readings handed to the recorders.
    pub(crate) fn recorded(&mut self) {
        self.imu_readings.clear();
        self.encoder_readings.clear();
        self.fed = (0, 0);
    }
}
