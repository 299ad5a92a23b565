//! The Gymnasium environments' robots, stepped in Rust: `ballbot.EpisodeBatch`.
//!
//! One call advances every robot a control period: its action clipped to
//! `[-1, 1]` and scaled to wheel torques, the plant stepped by the batch
//! engine's RK4 (or with its sensors reading it, [`SensedRows`]), then its
//! observation, tilt, reward, termination and truncation; a robot whose
//! episode ended on the step before starts again instead (auto-reset) from
//! a fresh random tilt and noise seed of this batch's own generator. Every
//! number is computed per robot, so a robot's episode does not depend on
//! the batch it is in, its place there or the thread that stepped it.

use core::f64::consts::{FRAC_PI_2, PI, TAU};

use ballbot_batch::{rk4_in_place, Isa, Stepped, Stop};
use ballbot_core::display::Num;
use ballbot_core::models::ballbot::{q, rate, STATES};
use ballbot_core::sim::noise::Noise;
use ballbot_core::system::BodyTilt;
use ballbot_core::Ballbot;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyTuple;

use crate::ballbot::PyBallbot;
use crate::convert::{check_shape, positive, real_array, try_vec};
use crate::errors::Outcome;
use crate::sensor_batch::{sensed_rows, Rows, SensedRows};
use crate::signals::{interrupted, Signals};
use crate::stages::{PyEncoders, PyImu};

/// Bounds of the observed state's rates: ball speed (m/s), tilt rates
/// (rad/s), heading rate (rad/s).
const SPEED: f64 = 5.0;
const TILT_RATE: f64 = 10.0;
const HEADING_RATE: f64 = 50.0;

/// The gyro's range in the sensor observation: 2000 deg/s (rad/s).
pub const GYRO_RANGE: f64 = 2000.0 * PI / 180.0;
/// The accelerometer's range in the sensor observation: 16 g (m/s^2).
pub const ACCEL_RANGE: f64 = 16.0 * 9.80665;

/// Weight of the mean squared action in the reward.
const ACTION_COST: f64 = 0.1;
/// Weight of the squared distance from the start (over the arena's squared
/// half-width) in the balance reward.
const DISTANCE_COST: f64 = 0.5;

/// What the robots are asked to do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Goal {
    /// Stay upright near the start (`ballbot/Balance-v0`).
    Balance,
    /// Stay upright at a commanded ball velocity of at most `max_speed`
    /// (m/s) (`ballbot/Velocity-v0`): the observation drops the position
    /// and adds the command.
    Velocity {
        /// The largest commanded speed (m/s).
        max_speed: f64,
    },
}

/// The task's numbers.
#[derive(Clone, Copy, Debug)]
pub struct Task {
    /// The wheel torque at action 1 (N m).
    pub max_torque: f64,
    /// The tilt that is a fall (rad).
    pub max_tilt: f64,
    /// The half-width of the square the ball must stay in (m).
    pub arena: f64,
    /// The largest `|psi_x|`, `|psi_y|` of a fresh start (rad).
    pub initial_tilt: f64,
    /// Control periods before truncation.
    pub max_steps: u64,
    /// What is rewarded.
    pub goal: Goal,
    /// Whether a robot whose episode ended restarts on its next step.
    pub autoreset: bool,
}

/// The bounds of the observed state (before the velocity task drops the
/// position): the arena, the tilts' `pi/2`, the heading's `pi` (wrapped),
/// then the rates'.
fn state_bounds(arena: f64) -> [f64; STATES] {
    let mut high = [0.0; STATES];
    high[q::X] = arena;
    high[q::Y] = arena;
    high[q::PSI_X] = FRAC_PI_2;
    high[q::PSI_Y] = FRAC_PI_2;
    high[q::PSI_Z] = PI;
    high[rate(q::X)] = SPEED;
    high[rate(q::Y)] = SPEED;
    high[rate(q::PSI_X)] = TILT_RATE;
    high[rate(q::PSI_Y)] = TILT_RATE;
    high[rate(q::PSI_Z)] = HEADING_RATE;
    high
}

/// The heading wrapped to `[-pi, pi)` (rad).
fn wrapped(heading: f64) -> f64 {
    (heading + PI).rem_euclid(TAU) - PI
}

/// The mean of the squared actions.
fn mean_square(actions: &[f64]) -> f64 {
    actions.iter().map(|a| a * a).sum::<f64>() / actions.len() as f64
}

/// A uniform draw in `[-1, 1)` from a 64-bit word.
fn symmetric_unit(word: u64) -> f64 {
    (word >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
}

/// What one call of [`Episodes::step`] gives, row by row.
pub struct Outcomes {
    /// Observations (`size x observation_size`).
    pub observations: Vec<f64>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Whether each robot fell or left the bounds.
    pub terminated: Vec<bool>,
    /// Whether each robot ran out of time.
    pub truncated: Vec<bool>,
}

/// Why a step gave no outcomes.
pub enum StepError {
    /// A signal handler raised (Ctrl-C): each robot has stepped the whole
    /// period or not at all.
    Stopped,
    /// These rows' states stopped being finite.
    NonFinite(Vec<usize>),
}

/// The robots of a batch on `W` wheels.
pub struct Episodes<const W: usize> {
    model: Ballbot<f64, W>,
    task: Task,
    /// The RK4 step (s) and the steps of a control period.
    h: f64,
    substeps: usize,
    isa: Isa,
    /// The sensors, with `observation="sensors"`.
    sensors: Option<SensedRows<W>>,
    state_high: [f64; STATES],
    observation_high: Vec<f64>,
    states: Vec<f64>,
    torques: Vec<f64>,
    /// Control periods of each robot's episode so far.
    steps: Vec<u64>,
    /// Whether each robot's episode ended on the last step.
    done: Vec<bool>,
    /// Fresh starts each robot has had since the reset: where its next
    /// draws are in the generator.
    starts: Vec<u64>,
    /// The fresh states and noise seeds of the robots restarting in this
    /// step.
    fresh: Vec<([f64; STATES], u64)>,
    tilts: Vec<f64>,
    /// Each robot's commanded velocity (m/s), the velocity task's.
    commands: Vec<[f64; 2]>,
    noise: Noise,
    started: bool,
}

impl<const W: usize> Episodes<W> {
    /// `size` robots of `model` doing `task` on `substeps` RK4 steps of `h`
    /// (s) a control period, read by `sensors` if given.
    pub fn new(
        model: &Ballbot<f64, W>,
        task: Task,
        (h, substeps): (f64, usize),
        isa: Isa,
        sensors: Option<SensedRows<W>>,
        size: usize,
    ) -> PyResult<Self> {
        let state_high = state_bounds(task.arena);
        let observation_high = match (task.goal, &sensors) {
            (Goal::Balance, None) => state_high.to_vec(),
            (Goal::Balance, Some(_)) => {
                let wheels = Self::wheel_range(model, &state_high);
                let mut high = vec![GYRO_RANGE; 3];
                high.extend([ACCEL_RANGE; 3]);
                high.extend([wheels; W]);
                high
            }
            (Goal::Velocity { max_speed }, None) => {
                let mut high = state_high[q::PSI_X..].to_vec();
                high.extend([max_speed; 2]);
                high
            }
            (Goal::Velocity { .. }, Some(_)) => {
                return Err(PyValueError::new_err("the velocity task observes the true state, not sensors"))
            }
        };
        let filled = |what: &str, len: usize, value| -> PyResult<Vec<f64>> {
            let mut v = try_vec(len, what)?;
            v.resize(len, value);
            Ok(v)
        };
        let mut steps = try_vec(size, "the episodes' steps")?;
        steps.resize(size, 0);
        let mut done = try_vec(size, "the episodes' ends")?;
        done.resize(size, false);
        let mut starts = try_vec(size, "the episodes' starts")?;
        starts.resize(size, 0);
        let mut commands = try_vec(size, "the commands")?;
        commands.resize(size, [0.0; 2]);
        Ok(Self {
            model: model.clone(),
            task,
            h,
            substeps,
            isa,
            sensors,
            state_high,
            observation_high,
            states: filled("the states", size * STATES, 0.0)?,
            torques: filled("the torques", size * W, 0.0)?,
            steps,
            done,
            starts,
            fresh: try_vec(size, "the fresh starts")?,
            tilts: filled("the tilts", size, 0.0)?,
            commands,
            noise: Noise::new(0),
            started: false,
        })
    }

    /// The fastest wheel speed (rad/s) the state bounds give at the
    /// upright: each rate at its bound, their effects on a wheel adding up.
    fn wheel_range(model: &Ballbot<f64, W>, high: &[f64; STATES]) -> f64 {
        let mut most = [0.0f64; W];
        for i in rate(0)..STATES {
            let mut unit = [0.0; STATES];
            unit[i] = high[i];
            for (m, s) in most.iter_mut().zip(model.wheel_speeds(&unit)) {
                *m += s.abs();
            }
        }
        most.into_iter().fold(0.0, f64::max)
    }

    fn size(&self) -> usize {
        self.steps.len()
    }

    fn observation_size(&self) -> usize {
        self.observation_high.len()
    }

    /// Starts every robot afresh at `states` (`size x STATES`), its
    /// sensors' noise from `noise_seeds`, later fresh starts drawn from the
    /// generator of `seed`.
    pub fn reset(&mut self, states: &[f64], noise_seeds: &[u64], seed: u64) {
        self.states.copy_from_slice(states);
        self.steps.fill(0);
        self.done.fill(false);
        self.starts.fill(0);
        self.noise = Noise::new(seed);
        if let Some(sensors) = self.sensors.as_mut() {
            for (row, (x, &s)) in states.chunks(STATES).zip(noise_seeds).enumerate() {
                sensors.restart(row, x, s);
            }
        }
        self.measure_tilts();
        self.started = true;
    }

    fn measure_tilts(&mut self) {
        for (tilt, x) in self.tilts.iter_mut().zip(self.states.chunks(STATES)) {
            if let Ok(x) = <&[f64; STATES]>::try_from(x) {
                *tilt = self.model.tilt(x);
            }
        }
    }

    /// Robot `row`'s next fresh start and its noise seed: upright at the
    /// origin, at rest, its tilts uniform in `[-initial_tilt, initial_tilt)`.
    fn draw_start(&mut self, row: usize) -> ([f64; STATES], u64) {
        let (stream, k) = (row as u64, self.starts[row]);
        self.starts[row] += 1;
        let mut x = [0.0; STATES];
        for (j, i) in [q::PSI_X, q::PSI_Y].into_iter().enumerate() {
            x[i] = self.task.initial_tilt * symmetric_unit(self.noise.word(stream, 3 * k + j as u64));
        }
        (x, self.noise.word(stream, 3 * k + 2))
    }

    /// One control period of every robot under `actions` (`size x W`,
    /// finite, clipped to `[-1, 1]`).
    pub fn step(&mut self, actions: &[f64], stop: &mut dyn Stop) -> Result<Outcomes, StepError> {
        let size = self.size();
        for (u, a) in self.torques.iter_mut().zip(actions) {
            *u = a.clamp(-1.0, 1.0) * self.task.max_torque;
        }
        // Ended robots restart instead of stepping: they step from their
        // fresh state alongside the others, which is then put back.
        self.fresh.clear();
        for row in 0..size {
            if self.task.autoreset && self.done[row] {
                let (x, seed) = self.draw_start(row);
                self.states[row * STATES..][..STATES].copy_from_slice(&x);
                self.fresh.push((x, seed));
            }
        }
        let stepped = match self.sensors.as_mut() {
            Some(sensors) => {
                if sensors.step(&mut self.states, &self.torques, stop) {
                    Stepped::All { non_finite: Vec::new() }
                } else {
                    Stepped::Stopped
                }
            }
            None => rk4_in_place::<_, STATES, W>(
                &self.model,
                &mut self.states,
                &self.torques,
                self.h,
                self.substeps,
                self.isa,
                stop,
            ),
        };
        let fresh_rows = (0..size).filter(|&r| self.task.autoreset && self.done[r]);
        for (row, (x, seed)) in fresh_rows.zip(self.fresh.iter()) {
            self.states[row * STATES..][..STATES].copy_from_slice(x);
            if let Some(sensors) = self.sensors.as_mut() {
                sensors.restart(row, x, *seed);
            }
        }
        match stepped {
            Stepped::Stopped => return Err(StepError::Stopped),
            Stepped::All { .. } => {}
        }
        let bad: Vec<usize> = (0..size)
            .filter(|&r| !self.states[r * STATES..][..STATES].iter().all(|v| v.is_finite()))
            .collect();
        if !bad.is_empty() {
            return Err(StepError::NonFinite(bad));
        }
        self.measure_tilts();
        let mut out = self.observe();
        for row in 0..size {
            let restarted = self.task.autoreset && self.done[row];
            if restarted {
                self.steps[row] = 0;
            } else {
                self.steps[row] += 1;
            }
            let x = &self.states[row * STATES..][..STATES];
            let a = &actions[row * W..][..W];
            let clipped: [f64; W] = core::array::from_fn(|i| a[i].clamp(-1.0, 1.0));
            out.rewards[row] = if restarted { 0.0 } else { self.reward(row, x, &clipped) };
            let truncated = !out.terminated[row] && self.steps[row] >= self.task.max_steps;
            out.truncated[row] = truncated && !restarted;
            if restarted {
                out.terminated[row] = false;
            }
            self.done[row] = out.terminated[row] || out.truncated[row];
        }
        Ok(out)
    }

    /// Robot `row`'s reward at state `x` after the clipped `actions`.
    fn reward(&self, row: usize, x: &[f64], actions: &[f64; W]) -> f64 {
        let upright = 1.0 - (self.tilts[row] / self.task.max_tilt).powi(2);
        let away = match self.task.goal {
            Goal::Balance => {
                let d2 = x[q::X] * x[q::X] + x[q::Y] * x[q::Y];
                DISTANCE_COST * d2 / (self.task.arena * self.task.arena)
            }
            Goal::Velocity { max_speed } => {
                let [vx, vy] = self.commands[row];
                let (ex, ey) = (x[rate(q::X)] - vx, x[rate(q::Y)] - vy);
                (ex * ex + ey * ey) / (max_speed * max_speed)
            }
        };
        upright - away - ACTION_COST * mean_square(actions)
    }

    /// Every robot's observation (clipped to the bounds) and whether it
    /// fell or left the bounds; no rewards or truncations yet.
    fn observe(&self) -> Outcomes {
        let (size, width) = (self.size(), self.observation_size());
        let mut observations = vec![0.0; size * width];
        let mut terminated = vec![false; size];
        if let Some(sensors) = &self.sensors {
            sensors.observations(&mut observations);
        }
        for (row, (obs, x)) in observations.chunks_mut(width).zip(self.states.chunks(STATES)).enumerate() {
            let mut outside = false;
            let mut bounded = |value: f64, high: f64| {
                outside |= value.abs() > high;
                value.clamp(-high, high)
            };
            let first = match self.task.goal {
                Goal::Velocity { .. } => q::PSI_X,
                Goal::Balance => 0,
            };
            // The velocity task's ball may go anywhere: its position is
            // neither observed nor bounded.
            for (i, &high) in self.state_high.iter().enumerate().skip(first) {
                let value = if i == q::PSI_Z { wrapped(x[i]) } else { x[i] };
                let kept = bounded(value, high);
                if self.sensors.is_none() {
                    obs[i - first] = kept;
                }
            }
            if let Goal::Velocity { .. } = self.task.goal {
                let tail = STATES - first;
                let bounds = &self.observation_high[tail..];
                for ((o, c), &high) in obs[tail..].iter_mut().zip(self.commands[row]).zip(bounds) {
                    *o = bounded(c, high);
                }
            }
            if self.sensors.is_some() {
                for (o, &high) in obs.iter_mut().zip(&self.observation_high) {
                    *o = o.clamp(-high, high);
                }
            }
            terminated[row] = outside || self.tilts[row] > self.task.max_tilt;
        }
        Outcomes { observations, rewards: vec![0.0; size], terminated, truncated: vec![false; size] }
    }
}

/// [`Episodes`] for a model whose wheel count is known at run time.
pub trait AnyEpisodes: Send + Sync {
    /// Robots in the batch.
    fn size(&self) -> usize;
    /// Wheels (actions) of each robot.
    fn wheels(&self) -> usize;
    /// The observation's bounds.
    fn observation_high(&self) -> &[f64];
    /// Whether the robots observe their sensors.
    fn sensed(&self) -> bool;
    /// [`Episodes::reset`].
    fn reset(&mut self, states: &[f64], noise_seeds: &[u64], seed: u64);
    /// Whether the batch has been reset.
    fn started(&self) -> bool;
    /// [`Episodes::step`].
    fn step(&mut self, actions: &[f64], stop: &mut dyn Stop) -> Result<Outcomes, StepError>;
    /// Every robot's observation now, without stepping.
    fn observations(&self) -> Vec<f64>;
    /// The states (`size x STATES`).
    fn states(&self) -> &[f64];
    /// The tilts (rad).
    fn tilts(&self) -> &[f64];
    /// Control periods of each robot's episode so far.
    fn steps(&self) -> &[u64];
    /// Sets each robot's commanded velocity (m/s) (`size x 2`).
    fn set_commands(&mut self, commands: &[f64]);
    /// The commanded velocities (`size x 2`, m/s).
    fn commands(&self) -> Vec<f64>;
}

impl<const W: usize> AnyEpisodes for Episodes<W> {
    fn size(&self) -> usize {
        Episodes::size(self)
    }
    fn wheels(&self) -> usize {
        W
    }
    fn observation_high(&self) -> &[f64] {
        &self.observation_high
    }
    fn sensed(&self) -> bool {
        self.sensors.is_some()
    }
    fn reset(&mut self, states: &[f64], noise_seeds: &[u64], seed: u64) {
        Episodes::reset(self, states, noise_seeds, seed);
    }
    fn started(&self) -> bool {
        self.started
    }
    fn step(&mut self, actions: &[f64], stop: &mut dyn Stop) -> Result<Outcomes, StepError> {
        Episodes::step(self, actions, stop)
    }
    fn observations(&self) -> Vec<f64> {
        self.observe().observations
    }
    fn states(&self) -> &[f64] {
        &self.states
    }
    fn tilts(&self) -> &[f64] {
        &self.tilts
    }
    fn steps(&self) -> &[u64] {
        &self.steps
    }
    fn set_commands(&mut self, commands: &[f64]) {
        for (c, v) in self.commands.iter_mut().zip(commands.chunks(2)) {
            *c = [v[0], v[1]];
        }
    }
    fn commands(&self) -> Vec<f64> {
        self.commands.iter().flatten().copied().collect()
    }
}

/// The batch of `size` robots of `model` doing `task` on RK4 steps of `h`
/// (s), `substeps` a control period, read by `sensors` (an IMU at the
/// body's centre of mass unless placed, and encoders) if given.
pub fn episodes<const W: usize>(
    model: &Ballbot<f64, W>,
    task: Task,
    (h, substeps): (f64, usize),
    sensors: Option<(&PyImu, &PyEncoders)>,
    size: usize,
) -> PyResult<Box<dyn AnyEpisodes>> {
    let isa = crate::simd::chosen_py()?;
    let sensed = match sensors {
        None => None,
        Some((imu, encoders)) => Some(sensed_rows(model, imu, encoders, (h, substeps), size)?),
    };
    Ok(Box::new(Episodes::new(model, task, (h, substeps), isa, sensed, size)?))
}

/// ``size`` ballbots doing the task of the Gymnasium environments
/// (:mod:`ballbot.envs`), stepped together in Rust: each :meth:`step` clips
/// every robot's action to ``[-1, 1]``, holds ``action * max_torque`` (N m)
/// on its wheels for ``steps`` RK4 steps of ``dt`` s through the batch
/// engine (or with its ``imu`` and ``encoders`` reading it, as
/// :class:`SensorBatch` does), and gives every robot's observation, reward,
/// termination and truncation. With ``autoreset``, a robot whose episode
/// ended on the step before starts again instead (Gymnasium's
/// ``AutoresetMode.NEXT_STEP``: zero reward, its first observation) from
/// tilts drawn uniformly from ``[-initial_tilt, initial_tilt)`` and a
/// noise seed, both from the generator of :meth:`reset`'s ``seed``, by
/// the robot's index and its count of restarts alone.
///
/// ``goal`` is ``"balance"`` (reward ``1 - (tilt / max_tilt)^2 - 0.5 (d /
/// arena)^2 - 0.1 mean(action^2)``) or ``"velocity"`` (``1 - (tilt /
/// max_tilt)^2 - |v - v_cmd|^2 / max_speed^2 - 0.1 mean(action^2)``, the
/// commands set by :meth:`set_commands`); the observations and bounds are
/// those :mod:`ballbot.envs` documents. Steps run without the GIL; Ctrl-C
/// raises ``KeyboardInterrupt``.
#[pyclass(name = "EpisodeBatch", module = "ballbot")]
pub struct PyEpisodeBatch {
    episodes: Box<dyn AnyEpisodes>,
    /// The control period (s).
    period: f64,
}

/// The goal argument: `"balance"` or `"velocity"` (with `max_speed`).
fn goal_arg(goal: &str, max_speed: Option<f64>) -> PyResult<Goal> {
    match (goal, max_speed) {
        ("balance", None) => Ok(Goal::Balance),
        ("balance", Some(_)) => Err(PyValueError::new_err("max_speed is the velocity goal's")),
        ("velocity", Some(s)) => Ok(Goal::Velocity { max_speed: positive("max_speed", s)? }),
        ("velocity", None) => Err(PyValueError::new_err("the velocity goal needs max_speed")),
        (other, _) => {
            Err(PyValueError::new_err(format!("goal must be 'balance' or 'velocity', got {other:?}")))
        }
    }
}

#[pymethods]
impl PyEpisodeBatch {
    #[new]
    #[pyo3(signature = (
        model, size, *, dt, steps, max_torque, max_tilt, arena, initial_tilt, max_steps,
        goal = "balance", max_speed = None, imu = None, encoders = None, autoreset = true,
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &Bound<'_, PyAny>,
        size: usize,
        dt: f64,
        steps: usize,
        max_torque: f64,
        max_tilt: f64,
        arena: f64,
        initial_tilt: f64,
        max_steps: u64,
        goal: &str,
        max_speed: Option<f64>,
        imu: Option<PyRef<'_, PyImu>>,
        encoders: Option<PyRef<'_, PyEncoders>>,
        autoreset: bool,
    ) -> PyResult<Self> {
        let model =
            model.cast::<PyBallbot>().map_err(|_| PyTypeError::new_err("model must be a ballbot.Ballbot"))?;
        let dt = positive("dt", dt)?;
        if steps == 0 {
            return Err(PyValueError::new_err("steps must be at least 1, got 0"));
        }
        if size == 0 {
            return Err(PyValueError::new_err("size must be at least 1, got 0"));
        }
        if max_steps == 0 {
            return Err(PyValueError::new_err("max_steps must be at least 1, got 0"));
        }
        let max_tilt = positive("max_tilt", max_tilt)?;
        if !(0.0..max_tilt).contains(&initial_tilt) {
            return Err(PyValueError::new_err(format!(
                "initial_tilt must lie in [0, max_tilt = {}), got {}",
                Num(max_tilt),
                Num(initial_tilt)
            )));
        }
        let task = Task {
            max_torque: positive("max_torque", max_torque)?,
            max_tilt,
            arena: positive("arena", arena)?,
            initial_tilt,
            max_steps,
            goal: goal_arg(goal, max_speed)?,
            autoreset,
        };
        let sensors = match (&imu, &encoders) {
            (Some(imu), Some(encoders)) => Some((&**imu, &**encoders)),
            (None, None) => None,
            _ => return Err(PyValueError::new_err("give both imu and encoders, or neither")),
        };
        let episodes = model.get().robot().episodes(task, (dt, steps), sensors, size)?;
        Ok(Self { episodes, period: dt * steps as f64 })
    }

    /// Robots in the batch.
    #[getter]
    fn size(&self) -> usize {
        self.episodes.size()
    }

    /// The observation's bounds ``(observation_size,)``: each observed
    /// number lies in ``[-high, high]``.
    #[getter]
    fn observation_high<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.episodes.observation_high())
    }

    /// Starts every robot afresh at ``states`` ``(size, STATE_SIZE)``, its
    /// sensors' noise seeded by ``noise_seeds`` ``(size,)`` (needed with
    /// sensors), later fresh starts drawn from the generator of ``seed``
    /// (0 to 2**64 - 1). Returns the observations ``(size, observation_size)``.
    #[pyo3(signature = (states, *, seed, noise_seeds = None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        states: &Bound<'py, PyAny>,
        seed: u64,
        noise_seeds: Option<Vec<u64>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let size = self.episodes.size();
        let xs = real_array(states, "states")?;
        check_shape("states", xs.shape(), &[Some(size), Some(STATES)])?;
        let x: Vec<f64> = xs.as_array().iter().copied().collect();
        if !x.iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err("states must be finite"));
        }
        let seeds = noise_seeds.unwrap_or_default();
        if self.episodes.sensed() && seeds.len() != size {
            return Err(PyValueError::new_err(format!(
                "noise_seeds has {} entries: expected one per robot ({size})",
                seeds.len()
            )));
        }
        self.episodes.reset(&x, &seeds, seed);
        self.observations(py)
    }

    /// Every robot's observation now ``(size, observation_size)``.
    fn observations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let width = self.episodes.observation_high().len();
        PyArray1::from_vec(py, self.episodes.observations()).reshape([self.episodes.size(), width])
    }

    /// One control period of every robot under ``actions`` ``(size,
    /// INPUT_SIZE)`` (finite; clipped to ``[-1, 1]``): ``(observations,
    /// rewards, terminated, truncated)``.
    fn step<'py>(&mut self, py: Python<'py>, actions: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyTuple>> {
        let (size, wheels) = (self.episodes.size(), self.episodes.wheels());
        if !self.episodes.started() {
            return Err(PyValueError::new_err("reset the batch before the first step"));
        }
        let a = real_array(actions, "actions")?;
        check_shape("actions", a.shape(), &[Some(size), Some(wheels)])?;
        let actions: Vec<f64> = a.as_array().iter().copied().collect();
        if let Some(i) = actions.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "actions must be finite: robot {} has {}",
                i / wheels,
                Num(actions[i])
            )));
        }
        let episodes = &mut self.episodes;
        let (result, signals) = py.detach(|| {
            let mut signals = Signals::new();
            let result = episodes.step(&actions, &mut signals);
            (result, signals)
        });
        let out = match result {
            Ok(out) => out,
            Err(StepError::Stopped) => return Err(signals.into_raised().unwrap_or_else(interrupted)),
            Err(StepError::NonFinite(rows)) => {
                let first = rows[0];
                let t = (self.episodes.steps()[first] + 1) as f64 * self.period;
                let message = format!(
                    "{} of {size} states became non-finite in a control period (first: robot {first})",
                    rows.len()
                );
                return Err(Outcome::non_finite(t, message).into_err(py));
            }
        };
        let width = self.episodes.observation_high().len();
        let obs = PyArray1::from_vec(py, out.observations).reshape([size, width])?;
        let rewards = PyArray1::from_vec(py, out.rewards);
        let terminated = PyArray1::from_vec(py, out.terminated);
        let truncated = PyArray1::from_vec(py, out.truncated);
        PyTuple::new(py, [obs.into_any(), rewards.into_any(), terminated.into_any(), truncated.into_any()])
    }

    /// The states ``(size, STATE_SIZE)``, a copy.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_slice(py, self.episodes.states()).reshape([self.episodes.size(), STATES])
    }

    /// The tilts (rad) ``(size,)``.
    #[getter]
    fn tilts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.episodes.tilts())
    }

    /// Control periods of each robot's episode so far ``(size,)``.
    #[getter]
    fn steps<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u64>> {
        PyArray1::from_slice(py, self.episodes.steps())
    }

    /// Each robot's commanded ball velocity ``(size, 2)`` (m/s), the
    /// velocity goal's; set with :meth:`set_commands`.
    #[getter]
    fn commands<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        PyArray1::from_vec(py, self.episodes.commands()).reshape([self.episodes.size(), 2])
    }

    /// Sets each robot's commanded ball velocity ``(size, 2)`` (m/s, finite).
    fn set_commands(&mut self, commands: &Bound<'_, PyAny>) -> PyResult<()> {
        let c = real_array(commands, "commands")?;
        check_shape("commands", c.shape(), &[Some(self.episodes.size()), Some(2)])?;
        let values: Vec<f64> = c.as_array().iter().copied().collect();
        if !values.iter().all(|v| v.is_finite()) {
            return Err(PyValueError::new_err("commands must be finite"));
        }
        self.episodes.set_commands(&values);
        Ok(())
    }
}
