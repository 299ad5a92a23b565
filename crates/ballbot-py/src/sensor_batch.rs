//! Ballbots stepped together with their sensors, in Rust on every core:
//! `ballbot.SensorBatch`, what the Gymnasium environments observe with
//! `observation="sensors"`. Each robot's IMU and encoders read its plant
//! through the core's sensing loop ([`Sensing`]) on the RK4 steps, with its
//! own noise seed; a robot's state gets exactly the bits `step_batch`
//! gives it.

use core::f64::consts::TAU;

use ballbot_batch::schedule::{in_blocks, threads_for};
use ballbot_batch::Stop;
use ballbot_core::display::Num;
use ballbot_core::models::ballbot::STATES;
use ballbot_core::sim::rk4_period_observed;
use ballbot_core::sim::sensing::{EncoderSetup, ImuSetup, Reading, Sensing};
use ballbot_core::sim::sensors::{EncoderReading, ImuReading};
use ballbot_core::Ballbot;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::ballbot::PyBallbot;
use crate::convert::{check_shape, in_use, positive, real_array, try_vec};
use crate::errors::Outcome;
use crate::model::output_array;
use crate::signals::{interrupted, Signals};
use crate::stages::{PyEncoders, PyImu};

/// Numbers of an observation before the wheel speeds: the gyro's three and
/// the accelerometer's three.
pub const IMU_NUMBERS: usize = 6;

/// Blocks of robots a step is cut into per thread (see `ballbot-batch`).
const BLOCKS_PER_THREAD: usize = 16;

/// One robot's sensors and what they last delivered.
struct Robot<const W: usize> {
    /// `None` until the robot is first started.
    sensing: Option<Sensing<f64, W>>,
    /// Plant steps since its start.
    steps: usize,
    imu: Option<ImuReading<f64>>,
    /// The encoders' last two readings: the one before, and the last.
    counts: [Option<EncoderReading<f64, W>>; 2],
}

impl<const W: usize> Robot<W> {
    fn new() -> Self {
        Self { sensing: None, steps: 0, imu: None, counts: [None; 2] }
    }
}

/// Keeps the last IMU reading and the last two encoder readings.
fn keep_last<'a, const W: usize>(
    imu: &'a mut Option<ImuReading<f64>>,
    counts: &'a mut [Option<EncoderReading<f64, W>>; 2],
) -> impl FnMut(Reading<f64, W>) + 'a {
    move |reading| match reading {
        Reading::Imu(r) => *imu = Some(r),
        Reading::Encoders(r) => *counts = [counts[1], Some(r)],
    }
}

/// The robots of a batch, for a model of any wheel count.
pub trait Rows: Send + Sync {
    /// Robots in the batch.
    fn size(&self) -> usize;
    /// Wheels of the model.
    fn wheels(&self) -> usize;
    /// Starts robot `row`'s sensors afresh at state `x` (`STATES` numbers)
    /// with noise seed `seed`: their readings at the start, as a run's.
    fn restart(&mut self, row: usize, x: &[f64], seed: u64);
    /// Whether every robot has been started.
    fn started(&self) -> bool;
    /// Integrates every robot's state (`size x STATES`, row-major) over a
    /// control period with its torques (`size x W`) held, its sensors
    /// reading it; `false` if `stop` asked to stop (each robot then has
    /// stepped a whole period or not at all).
    fn step(&mut self, states: &mut [f64], torques: &[f64], stop: &mut dyn Stop) -> bool;
    /// Writes each robot's observation (`size x (IMU_NUMBERS + W)`) into
    /// `out`.
    fn observations(&self, out: &mut [f64]);
    /// Seconds robot `row` has been stepped since its restart.
    fn elapsed(&self, row: usize) -> f64;
}

/// The robots of a batch on `W` wheels.
pub struct SensedRows<const W: usize> {
    model: Ballbot<f64, W>,
    imu: ImuSetup<f64>,
    encoders: EncoderSetup<f64>,
    /// The RK4 step (s) and the steps of a control period.
    h: f64,
    substeps: usize,
    robots: Vec<Robot<W>>,
}

impl<const W: usize> SensedRows<W> {
    /// `size` robots of `model` with `imu` and `encoders`, stepped by
    /// `substeps` RK4 steps of `h` (s) a control period.
    pub fn new(
        model: &Ballbot<f64, W>,
        imu: ImuSetup<f64>,
        encoders: EncoderSetup<f64>,
        (h, substeps): (f64, usize),
        size: usize,
    ) -> PyResult<Self> {
        let mut robots = try_vec(size, "the sensors of the batch")?;
        robots.extend((0..size).map(|_| Robot::new()));
        Ok(Self { model: model.clone(), imu, encoders, h, substeps, robots })
    }

    /// One robot's control period from `x` under `u`.
    fn step_one(&self, robot: &mut Robot<W>, x: &mut [f64], u: &[f64]) {
        let (Ok(state), Ok(u), Some(sensing)) =
            (<[f64; STATES]>::try_from(&*x), <[f64; W]>::try_from(u), robot.sensing.as_mut())
        else {
            return;
        };
        let (model, first) = (&self.model, robot.steps);
        let t = first as f64 * self.h;
        let mut deliver = keep_last(&mut robot.imu, &mut robot.counts);
        let observe =
            |i: usize, x: &[f64; STATES]| sensing.observe(model, model, &u, first + i, x, &mut deliver);
        if let Some(next) =
            rk4_period_observed(model, t, &state, &u, self.h, self.substeps, || false, observe)
        {
            x.copy_from_slice(&next);
        }
        robot.steps += self.substeps;
    }
}

impl<const W: usize> Rows for SensedRows<W> {
    fn size(&self) -> usize {
        self.robots.len()
    }

    fn wheels(&self) -> usize {
        W
    }

    fn restart(&mut self, row: usize, x: &[f64], seed: u64) {
        let (Some(robot), Ok(x)) = (self.robots.get_mut(row), <[f64; STATES]>::try_from(x)) else { return };
        *robot = Robot::new();
        let deliver = keep_last(&mut robot.imu, &mut robot.counts);
        let model = &self.model;
        // The latencies were checked with the sensors.
        robot.sensing =
            Sensing::start(Some(&self.imu), Some(&self.encoders), seed, self.h, model, model, &x, deliver)
                .ok();
    }

    fn started(&self) -> bool {
        self.robots.iter().all(|r| r.sensing.is_some())
    }

    fn step(&mut self, states: &mut [f64], torques: &[f64], stop: &mut dyn Stop) -> bool {
        let rows = self.robots.len();
        let threads = threads_for(rows.saturating_mul(self.substeps));
        let per_block = rows.div_ceil(threads * BLOCKS_PER_THREAD).max(1);
        let mut robots = core::mem::take(&mut self.robots);
        let blocks = robots
            .chunks_mut(per_block)
            .zip(states.chunks_mut(per_block * STATES))
            .zip(torques.chunks(per_block * W));
        let this = &*self;
        let kernel = |((robots, states), torques): ((&mut [Robot<W>], &mut [f64]), &[f64]),
                      stopped: &mut dyn FnMut(usize) -> bool| {
            if stopped(robots.len() * this.substeps) {
                return None;
            }
            let rows = robots.iter_mut().zip(states.chunks_mut(STATES)).zip(torques.chunks(W));
            for ((robot, x), u) in rows {
                this.step_one(robot, x, u);
            }
            Some(())
        };
        let done = in_blocks(blocks, threads, kernel, stop).is_ok();
        self.robots = robots;
        done
    }

    fn elapsed(&self, row: usize) -> f64 {
        self.robots.get(row).map_or(0.0, |r| r.steps as f64 * self.h)
    }

    fn observations(&self, out: &mut [f64]) {
        let per_count = TAU / self.encoders.counts_per_rev;
        for (robot, row) in self.robots.iter().zip(out.chunks_mut(IMU_NUMBERS + W)) {
            row.fill(0.0);
            if let Some(r) = robot.imu {
                row[..3].copy_from_slice(&r.gyro);
                row[3..IMU_NUMBERS].copy_from_slice(&r.accel);
            }
            if let [Some(before), Some(last)] = robot.counts {
                let dt = last.t - before.t;
                for ((w, c1), c0) in row[IMU_NUMBERS..].iter_mut().zip(last.counts).zip(before.counts) {
                    *w = (c1 - c0) as f64 * per_count / dt;
                }
            }
        }
    }
}

/// ``size`` robots of a ``Ballbot`` stepped together with their sensors:
/// each control period is ``steps`` RK4 steps of ``dt`` seconds with the
/// torques held, as ``Ballbot.step_batch`` takes them (every robot's state
/// gets exactly its bits), while each robot's ``imu`` (an ``Imu``) and
/// ``encoders`` (an ``Encoders``) read it on those steps with the noise of
/// the robot's own seed, as ``simulate`` reads them. Their rates default to
/// the control rate ``1 / (dt * steps)``.
///
/// ``restart(rows, states, seeds)`` starts the sensors of the robots
/// ``rows`` afresh at ``states`` (their readings at the start);
/// ``step(states, tau)`` integrates one control period in place;
/// ``observations()`` gives what each robot's firmware last read:
/// ``(size, 6 + INPUT_SIZE)``, the gyro (rad/s) and accelerometer (m/s^2)
/// of the last IMU reading delivered (zeros before the first), then each
/// wheel's speed (rad/s) from the last two encoder readings' counts (zeros
/// before the second). The work runs without the GIL on every core; Ctrl-C
/// stops it within milliseconds and raises ``KeyboardInterrupt``, each
/// robot having stepped the whole period or not at all.
#[pyclass(name = "SensorBatch", module = "ballbot")]
pub struct PySensorBatch {
    rows: Box<dyn Rows>,
}

#[pymethods]
impl PySensorBatch {
    #[new]
    #[pyo3(signature = (model, size, *, imu, encoders, dt, steps))]
    fn new(
        model: &Bound<'_, PyAny>,
        size: usize,
        imu: PyRef<'_, PyImu>,
        encoders: PyRef<'_, PyEncoders>,
        dt: f64,
        steps: usize,
    ) -> PyResult<Self> {
        let model = model.cast::<PyBallbot>().map_err(|_| {
            PyTypeError::new_err(
                "model must be a ballbot.Ballbot: the IMU is modelled on the physical ballbot",
            )
        })?;
        let dt = positive("dt", dt)?;
        if steps == 0 {
            return Err(PyValueError::new_err("steps must be at least 1, got 0"));
        }
        if size == 0 {
            return Err(PyValueError::new_err("size must be at least 1, got 0"));
        }
        let rows = model.get().robot().sensor_rows(&imu, &encoders, (dt, steps), size)?;
        Ok(Self { rows })
    }

    /// Robots in the batch.
    #[getter]
    fn size(&self) -> usize {
        self.rows.size()
    }

    /// Numbers of an observation: ``6 + INPUT_SIZE``.
    #[getter]
    fn observation_size(&self) -> usize {
        IMU_NUMBERS + self.rows.wheels()
    }

    /// Starts the sensors of the robots ``rows`` (indices ``(k,)``) afresh
    /// at ``states`` ``(k, STATE_SIZE)``, their noise seeded by ``seeds``
    /// ``(k,)`` (whole numbers from 0 to 2**64 - 1).
    fn restart(&mut self, rows: Vec<i64>, states: &Bound<'_, PyAny>, seeds: Vec<u64>) -> PyResult<()> {
        let size = self.rows.size();
        let xs = real_array(states, "states")?;
        check_shape("states", xs.shape(), &[Some(rows.len()), Some(STATES)])?;
        if seeds.len() != rows.len() {
            return Err(PyValueError::new_err(format!(
                "seeds has {} entries: expected one per row ({})",
                seeds.len(),
                rows.len()
            )));
        }
        let indices = rows
            .iter()
            .map(|&r| usize::try_from(r).ok().filter(|&r| r < size))
            .collect::<Option<Vec<usize>>>()
            .ok_or_else(|| PyValueError::new_err(format!("rows must be indices from 0 to {}", size - 1)))?;
        let view = xs.as_array();
        for (k, (&row, &seed)) in indices.iter().zip(&seeds).enumerate() {
            let x: Vec<f64> = (0..STATES).map(|i| view[[k, i]]).collect();
            self.rows.restart(row, &x, seed);
        }
        Ok(())
    }

    /// Integrates one control period of every robot in place: ``states``
    /// ``(size, STATE_SIZE)`` (a float64, C-contiguous, writeable array)
    /// with the torques ``tau`` ``(size, INPUT_SIZE)`` (N m) held, the
    /// sensors reading each RK4 step.
    fn step(&mut self, py: Python<'_>, states: &Bound<'_, PyAny>, tau: &Bound<'_, PyAny>) -> PyResult<()> {
        let (size, wheels) = (self.rows.size(), self.rows.wheels());
        if !self.rows.started() {
            return Err(PyValueError::new_err("restart every robot before the first step"));
        }
        let taus = real_array(tau, "tau")?;
        check_shape("tau", taus.shape(), &[Some(size), Some(wheels)])?;
        let torques: Vec<f64> = taus.as_array().iter().copied().collect();
        let target = output_array(states, &[Some(size), Some(STATES)], "states")?;
        let mut guard = target.try_readwrite().map_err(|_| in_use("states"))?;
        let states =
            guard.as_slice_mut().map_err(|_| PyValueError::new_err("states must be C-contiguous"))?;
        let rows = &mut self.rows;
        let (done, signals) = py.detach(|| {
            let mut signals = Signals::new();
            let done = rows.step(states, &torques, &mut signals);
            (done, signals)
        });
        if !done {
            return Err(signals.into_raised().unwrap_or_else(interrupted));
        }
        // As `step_batch`: a state that stopped being finite is an error,
        // not a result.
        let bad: Vec<usize> = states
            .chunks(STATES)
            .enumerate()
            .filter(|(_, x)| !x.iter().all(|v| v.is_finite()))
            .map(|(row, _)| row)
            .collect();
        if let Some(&first) = bad.first() {
            let t = self.rows.elapsed(first);
            let message = format!(
                "{} of {size} states became non-finite in a control period (first: row {first}, at {} s)",
                bad.len(),
                Num(t)
            );
            return Err(Outcome::non_finite(t, message).into_err(py));
        }
        Ok(())
    }

    /// What each robot's firmware last read ``(size, 6 + INPUT_SIZE)``:
    /// gyro (rad/s), accelerometer (m/s^2), wheel speeds from the encoder
    /// counts (rad/s).
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (size, width) = (self.rows.size(), IMU_NUMBERS + self.rows.wheels());
        let mut out = try_vec(size * width, "the observations")?;
        out.resize(size * width, 0.0);
        self.rows.observations(&mut out);
        PyArray1::from_vec(py, out).reshape([size, width])
    }
}

/// The batch of `size` robots of `model` with `imu` and `encoders` on RK4
/// steps of `h` (s), `substeps` a control period; the IMU at the body's
/// centre of mass unless placed.
pub fn sensed_rows<const W: usize>(
    model: &Ballbot<f64, W>,
    imu: &PyImu,
    encoders: &PyEncoders,
    (h, substeps): (f64, usize),
    size: usize,
) -> PyResult<SensedRows<W>> {
    let control_rate = 1.0 / (h * substeps as f64);
    let centre = [0.0, 0.0, model.params().body_com_height];
    let imu = imu.setup(centre, control_rate, h)?;
    let encoders = encoders.setup(control_rate, h)?;
    SensedRows::new(model, imu, encoders, (h, substeps), size)
}

/// [`sensed_rows`] for a model whose wheel count is known at run time.
pub fn sensor_rows<const W: usize>(
    model: &Ballbot<f64, W>,
    imu: &PyImu,
    encoders: &PyEncoders,
    steps: (f64, usize),
    size: usize,
) -> PyResult<Box<dyn Rows>> {
    Ok(Box::new(sensed_rows(model, imu, encoders, steps, size)?))
}
