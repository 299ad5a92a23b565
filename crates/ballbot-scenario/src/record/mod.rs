//! What a run produces, and what consumes it.
//!
//! The run (`crate::run()`, which depends on this module and not the other
//! way round) steps the simulation and applies the
//! disturbances; it hands each thing that happens, in order, as a
//! [`Record`] to every [`Recorder`]: the MCAP log and its channels
//! ([`channels`]), the summary ([`summary`]), the progress report
//! ([`Progress`]), and the recorders a caller passes in ([`trace`]: any
//! [`trace::Observer`], such as the in-memory [`trace::Trace`]). A new output is one more recorder, a new log channel one
//! more [`channels::Channel`], a new model's 3-D view one more
//! [`crate::scene::Scene`]; the run itself does not change.

pub mod channels;
pub mod summary;
pub mod trace;

use ballbot_core::sim::actuators::MotorState;
use ballbot_core::sim::sensors::{EncoderReading, ImuReading};
use ballbot_core::sim::Sample;

use crate::controller::Logged;
use crate::error::RunError;
use ballbot_core::sim::Outcome;

/// How a run ended: the core's [`Outcome`], named by [`Outcome::name`]
/// in the summary (`completed`, `fell`, `diverged`, `interrupted`).
pub type RunOutcome = Outcome<f64>;

/// Every `period` seconds on the control grid of `dt`: the sample stride.
pub(crate) fn stride(period: f64, dt: f64) -> usize {
    ((period / dt).round() as usize).max(1)
}

/// A control sample and the period after it.
pub struct Step<'a, const N: usize, const M: usize> {
    /// The sample's index, from 0.
    pub k: usize,
    /// The state at the sample, the command and what was applied.
    pub sample: &'a Sample<f64, N, M>,
    /// The controller, as it is after this sample.
    pub controller: &'a dyn Logged<N, M>,
    /// The state at the end of the period (before a disturbance then).
    pub next: &'a [f64; N],
    /// The time at the end of the period, the next sample's (s).
    pub t_next: f64,
    /// The control period (s).
    pub dt: f64,
    /// The motors' operating point at the sample, for wheels with motors.
    pub motors: Option<&'a [MotorState<f64>; M]>,
    /// The IMU readings delivered over the period (at the start, too, for
    /// the first sample), in time order.
    pub imu: &'a [ImuReading<f64>],
    /// The encoder readings delivered likewise.
    pub encoders: &'a [EncoderReading<f64, M>],
    /// The estimate the controller read at the sample, if not the true state.
    pub estimate: Option<&'a [f64; N]>,
}

/// How a run ended.
pub struct End<'a, const N: usize> {
    /// How it ended.
    pub outcome: RunOutcome,
    /// A sentence on how it ended.
    pub detail: &'a str,
    /// Simulated time reached (s).
    pub t: f64,
    /// The final state: for a run that diverged at a sample no recorder
    /// admitted, that sample's state.
    pub x: &'a [f64; N],
    /// True if the final state is to be recorded: it is finite and every
    /// recorder admitted it.
    pub recorded: bool,
}

/// One thing that happened in a run, handed to the recorders in the order
/// it happened.
pub enum Record<'a, const N: usize, const M: usize> {
    /// The run starts from `x0` at t = 0.
    Start {
        /// The initial state.
        x0: &'a [f64; N],
    },
    /// An impulse (N s, world frame) at the body's centre of mass.
    Impulse {
        /// Time (s).
        t: f64,
        /// The impulse (N s).
        impulse: [f64; 3],
    },
    /// A push on the body's centre of mass begins.
    PushStart {
        /// Time (s).
        t: f64,
        /// The force (N, world frame).
        force: [f64; 3],
        /// How long it lasts (s).
        duration: f64,
    },
    /// A push ends.
    PushEnd {
        /// Time (s).
        t: f64,
    },
    /// A control sample.
    Sample(Step<'a, N, M>),
    /// The end of the run, the last record.
    End(End<'a, N>),
}

/// A consumer of a run's records, for a model with `N` states and `M`
/// inputs.
pub trait Recorder<const N: usize, const M: usize> {
    /// Whether the state `x` at `t` (s), with the controller when it is a
    /// sample's, can be recorded: whether the numbers recorded of it stay
    /// finite. A sample that a recorder refuses ends the run there as
    /// diverged, and no recorder records it. Every recorder is asked.
    fn admits(&mut self, _t: f64, _x: &[f64; N], _controller: Option<&dyn Logged<N, M>>) -> bool {
        true
    }

    /// Records `record`.
    fn record(&mut self, record: &Record<'_, N, M>) -> Result<(), RunError>;
}

/// Reports the simulated time (s) to a callback every `every` samples.
pub struct Progress<'a> {
    /// Samples between two reports.
    pub every: usize,
    /// Called with the time reached (s).
    pub report: &'a mut dyn FnMut(f64),
}

impl<const N: usize, const M: usize> Recorder<N, M> for Progress<'_> {
    fn record(&mut self, record: &Record<'_, N, M>) -> Result<(), RunError> {
        if let Record::Sample(step) = record {
            if (step.k + 1) % self.every == 0 {
                (self.report)(step.t_next);
            }
        }
        Ok(())
    }
}
