//! A validated scenario and the resolved parts it is made of.

use std::path::{Path, PathBuf};

use ballbot_core::control::{BallbotPid, Pid, PositionLoop, WheelMixer};
use ballbot_core::models::ballbot::{q as coord, INPUTS, STATES};
use ballbot_core::models::cart::{self, CartParams, ContactModel};
use ballbot_core::sim::actuators::DcMotors;

use super::ReferenceSpec;
use ballbot_core::sim::{ClosedLoop, PlantIntegrator};
use ballbot_core::{BallbotParams, ThesisParams};
use serde::Deserialize;

use super::document::{Override, Spec};
use crate::error::ScenarioError;
use crate::plant::Plant;
use ballbot_robot::Robot;

/// The models a scenario can simulate.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// The physical omniwheel ballbot (`docs/model.md`),
    /// one of the robots of `robots/` or a robot file.
    Ballbot,
    /// The thesis's own model, its printed equations reproduced
    /// (`docs/thesis-notes.md`).
    Thesis,
    /// The two-wheeled cart (`docs/cart-model.md`).
    Cart,
}

/// A model with its validated parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelSpec {
    /// The physical ballbot: the scenario's robot (default
    /// [`ballbot_robot::DEFAULT`]) with the file's parameter overrides applied to
    /// its [`Robot::scalars`].
    Ballbot(Robot),
    /// The thesis's model.
    Thesis(ThesisParams<f64>),
    /// The cart and how its wheels meet the floor.
    Cart(CartParams<f64>, ContactModel),
}

impl ModelSpec {
    /// The model's kind.
    pub fn kind(&self) -> ModelKind {
        match self {
            Self::Ballbot(_) => ModelKind::Ballbot,
            Self::Thesis(_) => ModelKind::Thesis,
            Self::Cart(..) => ModelKind::Cart,
        }
    }

    /// Parameter names and values, in the model's order.
    pub fn parameters(&self) -> Vec<(&'static str, f64)> {
        match self {
            Self::Ballbot(r) => BallbotParams::<f64>::NAMES.iter().copied().zip(r.scalars).collect(),
            Self::Thesis(p) => ThesisParams::<f64>::NAMES.iter().copied().zip(p.to_array()).collect(),
            Self::Cart(p, _) => CartParams::<f64>::NAMES.iter().copied().zip(p.to_array()).collect(),
        }
    }

    /// The number of inputs: the robot's wheel count, or the cart's wheels.
    pub fn inputs(&self) -> usize {
        match self {
            Self::Ballbot(r) => r.wheels(),
            Self::Thesis(_) => INPUTS,
            Self::Cart(..) => cart::INPUTS,
        }
    }
}

/// The controllers a scenario can use.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Zero torque.
    None,
    /// Piecewise-constant open-loop torques.
    TorqueSchedule,
    /// PID per body angle, mixed to the wheels, optionally with a position loop.
    Pid,
    /// Linear-quadratic regulator (or an explicit state-feedback gain).
    Lqr,
    /// Linear model-predictive control within the torque and lean limits.
    Mpc,
}

/// The controller of a scenario, designed and ready to run.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerSpec {
    /// Zero torque.
    None,
    /// `(t, tau)` steps, sorted by time: `tau` from `t` (s) on (N m, one
    /// per wheel).
    TorqueSchedule(Vec<(f64, Vec<f64>)>),
    /// The PID loops.
    Pid(Box<PidSpec>),
    /// `u = -K (x - x_ref)`.
    Lqr {
        /// The gain `K` on all 10 states: one row per wheel.
        gain: Vec<[f64; STATES]>,
        /// The reference state: the target's position and heading, upright
        /// or, designed at the robot's trim, at the trim's tilts.
        target: [f64; STATES],
    },
    /// The MPC.
    Mpc(Box<MpcSpec>),
}

/// A scenario's MPC ([`ballbot_core::control::Mpc`]), resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcSpec {
    /// Steps of the horizon.
    pub horizon: usize,
    /// The MPC's step and planning period (s), a whole number of control
    /// periods.
    pub period: f64,
    /// The state weights (the diagonal of Q).
    pub q: [f64; STATES],
    /// The torque weights (the diagonal of R), one per wheel.
    pub r: Vec<f64>,
    /// The lean limit on both tilts (rad).
    pub max_lean: f64,
    /// A solve's active-set iterations at most.
    pub max_iterations: usize,
    /// The LQR of the same weights: the feedback about the plan between
    /// solves (when the MPC plans slower than the control rate), one row
    /// per wheel.
    pub inner: Vec<[f64; STATES]>,
    /// The target state held without a `[reference]`: position and heading.
    pub target: [f64; STATES],
}

impl MpcSpec {
    /// The core's settings for `W` wheels within `torque_limit` (N m); an
    /// error if the weights are not one per wheel.
    pub fn settings<const W: usize>(
        &self,
        torque_limit: f64,
    ) -> Result<ballbot_core::control::MpcSettings<f64, W>, String> {
        let r = <[f64; W]>::try_from(self.r.as_slice())
            .map_err(|_| format!("the MPC weighs {} wheels: expected {W}", self.r.len()))?;
        Ok(ballbot_core::control::MpcSettings {
            horizon: self.horizon,
            period: self.period,
            q: self.q,
            r,
            torque_limit,
            max_lean: self.max_lean,
            max_iterations: self.max_iterations,
        })
    }
}

impl ControllerSpec {
    /// The ball position the controller holds without a reference (m):
    /// an LQR's or MPC's target, a PID position loop's; `None` for a
    /// controller that holds no position.
    pub fn position_target(&self) -> Option<[f64; 2]> {
        match self {
            Self::Lqr { target, .. } => Some([target[coord::X], target[coord::Y]]),
            Self::Mpc(m) => Some([m.target[coord::X], m.target[coord::Y]]),
            Self::Pid(p) => p.position.map(|l| l.target),
            Self::None | Self::TorqueSchedule(_) => None,
        }
    }

    /// The body angles the controller holds (rad: `psi_x`, `psi_y`,
    /// `psi_z`): upright at its heading, or an LQR's operating point; zero
    /// for open-loop control.
    pub fn angle_targets(&self) -> [f64; 3] {
        match self {
            Self::Pid(p) => [0.0, 0.0, p.heading_target],
            Self::Lqr { target, .. } => coord::ANGLES.map(|i| target[i]),
            Self::Mpc(m) => coord::ANGLES.map(|i| m.target[i]),
            Self::None | Self::TorqueSchedule(_) => [0.0; 3],
        }
    }
}

/// A [`BallbotPid`] for any wheel count: its loops, and its mixer as one
/// row per wheel.
#[derive(Clone, Debug, PartialEq)]
pub struct PidSpec {
    /// On `psi_x`.
    pub tilt_x: Pid<f64>,
    /// On `psi_y`.
    pub tilt_y: Pid<f64>,
    /// On `psi_z`.
    pub heading: Pid<f64>,
    /// Heading set-point (rad).
    pub heading_target: f64,
    /// Optional position loop giving the tilt set-points.
    pub position: Option<PositionLoop<f64>>,
    /// The wheel mixer: the torques of each wheel (N m) per unit axis
    /// torque about `(psi_x, psi_y, psi_z)`, one row per wheel.
    pub mixer: Vec<[f64; 3]>,
}

impl PidSpec {
    /// The loops and mixer of `pid`.
    pub fn of<const W: usize>(pid: &BallbotPid<f64, W>) -> Self {
        Self {
            tilt_x: pid.tilt_x,
            tilt_y: pid.tilt_y,
            heading: pid.heading,
            heading_target: pid.heading_target,
            position: pid.position,
            mixer: pid.mixer.matrix.to_vec(),
        }
    }

    /// The controller for `W` wheels; `None` if the mixer has not `W` rows.
    pub fn build<const W: usize>(&self) -> Option<BallbotPid<f64, W>> {
        let matrix = <[[f64; 3]; W]>::try_from(self.mixer.as_slice()).ok()?;
        Some(BallbotPid {
            tilt_x: self.tilt_x,
            tilt_y: self.tilt_y,
            heading: self.heading,
            heading_target: self.heading_target,
            position: self.position,
            mixer: WheelMixer { matrix },
        })
    }
}

/// A disturbance acting on the body's centre of mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Disturbance {
    /// An instantaneous impulse (N s, world frame) at time `t` (s).
    Impulse {
        /// Time (s).
        t: f64,
        /// Impulse (N s).
        impulse: [f64; 3],
    },
    /// A constant force (N, world frame) from `t` for `duration` (s).
    Push {
        /// Start (s).
        t: f64,
        /// Length (s).
        duration: f64,
        /// Force (N).
        force: [f64; 3],
    },
}

/// What a scenario's controller reads.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum EstimatorSpec {
    /// The true state (the default).
    #[default]
    True,
    /// The ballbot's complementary estimator on the IMU and the encoders.
    Complementary {
        /// The tilt filter's time constant (s).
        time_constant: f64,
    },
    /// The ballbot's Kalman filter on the IMU and the encoders.
    Kalman {
        /// The wheel torque the filter's model does not know, per wheel
        /// and IMU period (N m rms).
        torque_noise: f64,
        /// Whether the gain is held at its steady state.
        steady: bool,
    },
}

/// A scenario's sensors; none by default.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorSpec {
    /// The IMU on the body (`[sensors.imu]`).
    pub imu: Option<ImuSetup>,
    /// An encoder on each wheel (`[sensors.encoders]`).
    pub encoders: Option<EncoderSetup>,
}

impl SensorSpec {
    /// True without sensors.
    pub fn is_empty(&self) -> bool {
        self.imu.is_none() && self.encoders.is_none()
    }
}

/// The IMU of a scenario, on the plant's step grid.
pub type ImuSetup = ballbot_core::sim::sensing::ImuSetup<f64>;

/// The wheel encoders of a scenario, on the plant's step grid.
pub type EncoderSetup = ballbot_core::sim::sensing::EncoderSetup<f64>;

/// Where and how often to log.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// The log file named in the scenario, if any.
    pub path: Option<PathBuf>,
    /// Period of the state messages (s); the control messages are at every sample.
    pub state_period: f64,
    /// Period of the transforms and 3D scene (s).
    pub scene_period: f64,
}

/// A validated scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Short name (the file stem).
    pub name: String,
    /// One-line description.
    pub description: String,
    /// The scenario file's text, recorded in the log.
    pub text: String,
    /// The overrides set on the file's values, in order, recorded in the
    /// log beside the text.
    pub overrides: Vec<Override>,
    /// The model and its parameters, with the file's overrides applied.
    pub model: ModelSpec,
    /// The model built from them, once, when the scenario was resolved:
    /// the plant simulated.
    pub plant: Plant,
    /// The model the controller, estimator and reference are designed on,
    /// where it differs from the plant (`[model.actual]` gives the plant's
    /// differences): `model` and `plant` are then the robot as it actually
    /// is, this the robot as believed.
    pub design: Option<Design>,
    /// Initial state `(q, q_dot)`: 10 numbers for the ballbot, 6 for the cart.
    pub x0: Vec<f64>,
    /// Simulated time (s).
    pub duration: f64,
    /// Controller sample period (s).
    pub control_period: f64,
    /// Plant integration between samples.
    pub integrator: PlantIntegrator<f64>,
    /// Fall threshold (rad).
    pub max_tilt: f64,
    /// Per-wheel torque limit (N m; infinite for none): the file's
    /// `torque_limit`, else the robot's `[limits].torque` for the ballbot,
    /// else none.
    pub torque_limit: f64,
    /// The controller.
    pub controller: ControllerSpec,
    /// What the controller follows (`[reference]`), placed at the start.
    pub reference: Option<ReferenceSpec>,
    /// Disturbances, in file order.
    pub disturbances: Vec<Disturbance>,
    /// The motors on the wheels (`[actuators] kind = "dc_motor"`), or
    /// `None` for ideal actuators: the wheels get the torques asked.
    pub motors: Option<DcMotors<f64>>,
    /// Control periods between a command and its application
    /// (`[controller] delay`).
    pub delay: usize,
    /// The seed of the sensors' noise (`[simulation] seed`).
    pub seed: u64,
    /// The sensors (`[sensors]`).
    pub sensors: SensorSpec,
    /// What the controller reads (`[estimator]`).
    pub estimator: EstimatorSpec,
    /// Logging.
    pub output: OutputSpec,
    /// What resolving chose that the file did not say (an LQR designed at
    /// the trim of a robot with no upright equilibrium), for front ends to
    /// tell the user.
    pub notes: Vec<String>,
}

/// The robot as the controller, estimator and reference believe it, where
/// the simulated one differs.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// Its numbers.
    pub model: ModelSpec,
    /// Built.
    pub plant: Plant,
}

/// The plant's step (s): an RK4 step of `integrator` over a control
/// period of `control_period` (s), or the period itself under Dopri5, whose
/// steps are its own. Sensors read on this grid.
pub fn plant_step(control_period: f64, integrator: &PlantIntegrator<f64>) -> f64 {
    match *integrator {
        PlantIntegrator::Rk4 { substeps } => control_period / substeps as f64,
        PlantIntegrator::Dopri5(_) => control_period,
    }
}

impl Scenario {
    /// The model the controller and estimator of a run of `plant` are
    /// built from: [`Self::design`] where there is one, else `plant`.
    pub fn designed_on<'a, P: 'static>(&'a self, plant: &'a P) -> &'a P {
        self.design.as_ref().and_then(|d| d.plant.as_any().downcast_ref::<P>()).unwrap_or(plant)
    }

    /// The plant's step (s) ([`plant_step`]).
    pub fn plant_step(&self) -> f64 {
        plant_step(self.control_period, &self.integrator)
    }

    /// The closed-loop settings of the run, for a model with `M` inputs.
    pub fn closed_loop<const M: usize>(&self) -> ClosedLoop<f64, M> {
        ClosedLoop {
            control_period: self.control_period,
            integrator: self.integrator,
            input_limit: [self.torque_limit; M],
            max_tilt: self.max_tilt,
            duration: self.duration,
        }
    }

    /// Reads and validates the scenario file at `path`.
    /// Anything but a regular file (a folder, a FIFO, a device) is refused
    /// before it is read.
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        Spec::from_path(path)?.resolve()
    }

    /// Validates scenario text; `file` names it in messages, `name` is its
    /// short name. A robot file it names by path is taken relative to the
    /// current folder (a file read by [`Self::from_path`]: to its folder).
    pub fn parse(file: &str, name: &str, text: &str) -> Result<Self, ScenarioError> {
        Spec::parse(file, name, text)?.resolve()
    }
}
