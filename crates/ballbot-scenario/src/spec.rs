//! The scenario file format (TOML) and its validation.
//!
//! A file is parsed into raw serde types that keep the byte span of every
//! value, then checked and resolved into a [`Scenario`]: unknown keys,
//! wrong types and impossible values are reported with the file, line and
//! column and what was expected. See `scenarios/README.md` for the format.

use std::cmp::Ordering;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use ballbot_core::control::Linearize;
use ballbot_core::control::{
    discretize_zoh, dlqr, expand_gain, linearize_at_equilibrium, lqr, select_inputs, select_states,
    BallbotPid, NotEquilibrium, Pid, PidGains, PositionLoop, RiccatiError, WheelMixer,
};
use ballbot_core::display::Num;
use ballbot_core::integrate::Dopri5Options;
use ballbot_core::linalg::Mat;
use ballbot_core::models::ballbot::{q as coord, rate, ParamError, DOF, INPUTS, STATES};
use ballbot_core::models::cart::{self, CartParams, CartState, ContactModel};
use ballbot_core::sim::BodyTilt;
use ballbot_core::sim::{ClosedLoop, PlantIntegrator, SettingsError, MAX_SUBSTEPS};
use ballbot_core::{with_wheel_count, Ballbot, BallbotParams, BallbotState, ThesisBallbot, ThesisParams};
use serde::Deserialize;
use toml::Spanned;

use crate::error::{short_numbers, Location, RunError, ScenarioError, Source};
use crate::robot::{self, Robot};

/// The thesis's tilt/heading states `(psi, psi_dot)` of the 10-state model.
pub const TILT_HEADING: [usize; 6] =
    [coord::PSI_X, coord::PSI_Y, coord::PSI_Z, rate(coord::PSI_X), rate(coord::PSI_Y), rate(coord::PSI_Z)];

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    description: String,
    model: RawModel,
    #[serde(default)]
    initial: Option<Spanned<RawInitial>>,
    simulation: RawSimulation,
    #[serde(default)]
    controller: Option<Spanned<RawController>>,
    #[serde(default, rename = "disturbance")]
    disturbances: Vec<Spanned<RawDisturbance>>,
    #[serde(default)]
    output: RawOutput,
}

/// The models a scenario can simulate.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// The physical omniwheel ballbot (`shared/spec/ballbot-model.md`),
    /// one of the robots of `robots/` or a robot file.
    Ballbot,
    /// The thesis's own model, its printed equations reproduced
    /// (`shared/spec/thesis-notes.md`).
    Thesis,
    /// The two-wheeled cart (`shared/spec/cart-model.md`).
    Cart,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum RawContact {
    Free,
    NoSlip,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModel {
    kind: Spanned<ModelKind>,
    robot: Option<Spanned<String>>,
    #[serde(default)]
    params: BTreeMap<Spanned<String>, Spanned<f64>>,
    contact: Option<Spanned<RawContact>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    q: Option<Spanned<Vec<f64>>>,
    q_dot: Option<Spanned<Vec<f64>>>,
}

/// A model with its validated parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelSpec {
    /// The physical ballbot: the scenario's robot (default
    /// [`robot::DEFAULT`]) with the file's parameter overrides applied to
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

/// Parameter structs that can be overridden key by key from a file.
trait ParamTable: Sized {
    const NAMES: &'static [&'static str];
    fn defaults() -> Vec<f64>;
    /// Builds and validates; an error names its field.
    fn build(values: &[f64]) -> Result<Self, ParamError>;
}

/// The thesis's and the cart's parameter structs share one shape: names,
/// defaults, an array round trip and `validate`.
macro_rules! param_table {
    ($($p:ident),*) => {$(
        impl ParamTable for $p<f64> {
            const NAMES: &'static [&'static str] = &$p::<f64>::NAMES;
            fn defaults() -> Vec<f64> {
                Self::default().to_array().to_vec()
            }
            fn build(values: &[f64]) -> Result<Self, ParamError> {
                let p = Self::from_array(&core::array::from_fn(|i| values[i]));
                p.validate().map(|()| p)
            }
        }
    )*};
}

param_table!(ThesisParams, CartParams);

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    duration: Spanned<f64>,
    integrator: Spanned<RawIntegrator>,
    max_tilt_deg: Option<Spanned<f64>>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum IntegratorKind {
    Rk4,
    Dopri5,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntegrator {
    kind: IntegratorKind,
    dt: Option<Spanned<f64>>,
    rtol: Option<Spanned<f64>>,
    atol: Option<Spanned<f64>>,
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
}

/// The states an LQR regulates.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum LqrStates {
    /// All 10 states: holds position and heading.
    Full,
    /// The thesis's 6 tilt/heading states: the ball drifts.
    TiltHeading,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawController {
    kind: Spanned<ControllerKind>,
    rate: Option<Spanned<f64>>,
    torque_limit: Option<Spanned<f64>>,
    schedule: Option<Spanned<Vec<Spanned<RawStep>>>>,
    tuning: Option<Spanned<RawTuning>>,
    tilt: Option<Spanned<RawGains>>,
    heading: Option<Spanned<RawGains>>,
    position: Option<Spanned<RawGains>>,
    target: Option<Spanned<RawTarget>>,
    states: Option<Spanned<LqrStates>>,
    q: Option<Spanned<Weights>>,
    r: Option<Spanned<Weights>>,
    gain: Option<Spanned<Vec<Vec<f64>>>>,
    discrete: Option<Spanned<bool>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStep {
    t: f64,
    tau: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTuning {
    tilt_bandwidth: Spanned<f64>,
    heading_bandwidth: Spanned<f64>,
    position_bandwidth: Option<Spanned<f64>>,
    max_lean_deg: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGains {
    kp: f64,
    #[serde(default)]
    ki: f64,
    #[serde(default)]
    kd: f64,
    #[serde(default)]
    filter: f64,
    limit: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawTarget {
    #[serde(default)]
    x: f64,
    #[serde(default)]
    y: f64,
    #[serde(default)]
    heading: f64,
}

/// A weight matrix: its diagonal, or all of it row by row.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum Weights {
    /// The diagonal entries.
    Diagonal(Vec<f64>),
    /// Every entry, row by row.
    Full(Vec<Vec<f64>>),
}

/// Why an LQR design failed.
#[derive(Clone, Debug, PartialEq)]
pub enum DesignError {
    /// `Q` is malformed (the message says how).
    Q(String),
    /// `R` is malformed (the message says how).
    R(String),
    /// The Riccati equation has no usable solution.
    Riccati(RiccatiError),
    /// The target is no equilibrium at zero torque (an irregular wheel set).
    NotEquilibrium(NotEquilibrium),
}

impl std::fmt::Display for DesignError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Q(m) | Self::R(m) => f.write_str(m),
            Self::Riccati(e) => write!(f, "LQR design failed: {e}"),
            Self::NotEquilibrium(e) => write!(f, "LQR design refused: {e}"),
        }
    }
}

impl std::error::Error for DesignError {}

fn weights<const N: usize>(w: &Weights, what: &str) -> Result<Mat<f64, N, N>, String> {
    let mut out = [[0.0; N]; N];
    match w {
        Weights::Diagonal(d) if d.len() == N => {
            for (i, v) in d.iter().enumerate() {
                out[i][i] = *v;
            }
        }
        Weights::Full(rows) if rows.len() == N && rows.iter().all(|r| r.len() == N) => {
            for (o, r) in out.iter_mut().zip(rows) {
                o.copy_from_slice(r);
            }
        }
        _ => {
            return Err(format!(
                "{what} has the wrong size: expected {N} diagonal entries or a {N} x {N} matrix"
            ))
        }
    }
    if let Some(v) = out.iter().flatten().find(|v| !v.is_finite()) {
        return Err(format!("{what} contains {}: expected finite numbers", Num(*v)));
    }
    Ok(out)
}

/// The LQR gain `K` (on all 10 states) of `model` with `W` wheels
/// linearised at `target`, for weights on `states` (`r`: `W` x `W`);
/// discrete-time for the sample period `discrete_period` (s) if given, else
/// continuous-time.
pub fn design_lqr<const W: usize>(
    model: &dyn Linearize<f64, STATES, W>,
    states: LqrStates,
    q: &Weights,
    r: &Weights,
    target: &[f64; STATES],
    discrete_period: Option<f64>,
) -> Result<Mat<f64, W, STATES>, DesignError> {
    let rm = weights::<W>(r, "r").map_err(DesignError::R)?;
    let lin = linearize_at_equilibrium(model, target, &[0.0; W]).map_err(DesignError::NotEquilibrium)?;
    let (a, b) = match discrete_period {
        Some(dt) => discretize_zoh(&lin.a, &lin.b, dt),
        None => (lin.a, lin.b),
    };
    const N6: usize = TILT_HEADING.len();
    let solve = |a: &Mat<f64, N6, N6>, b: &Mat<f64, N6, W>, q: &Mat<f64, N6, N6>| match discrete_period {
        Some(_) => dlqr(a, b, q, &rm, None),
        None => lqr(a, b, q, &rm, None),
    };
    match states {
        LqrStates::Full => {
            let qm = weights::<STATES>(q, "q").map_err(DesignError::Q)?;
            match discrete_period {
                Some(_) => dlqr(&a, &b, &qm, &rm, None),
                None => lqr(&a, &b, &qm, &rm, None),
            }
            .map(|s| s.k)
            .map_err(DesignError::Riccati)
        }
        LqrStates::TiltHeading => {
            let q6 = weights::<N6>(q, "q").map_err(DesignError::Q)?;
            let (a6, b6) = (select_states(&a, &TILT_HEADING), select_inputs(&b, &TILT_HEADING));
            let k6 = solve(&a6, &b6, &q6).map_err(DesignError::Riccati)?.k;
            Ok(expand_gain(&k6, &TILT_HEADING))
        }
    }
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
enum DisturbanceKind {
    Impulse,
    Push,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDisturbance {
    kind: DisturbanceKind,
    t: f64,
    impulse: Option<[f64; 3]>,
    force: Option<[f64; 3]>,
    duration: Option<f64>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    path: Option<Spanned<String>>,
    state_rate: Option<Spanned<f64>>,
    scene_rate: Option<Spanned<f64>>,
}

/// The controller of a scenario, designed and ready to run.
#[derive(Clone, Debug)]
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
        /// The reference state (position and heading).
        target: [f64; STATES],
    },
}

impl ControllerSpec {
    /// The heading the controller holds (rad); 0 for open-loop control.
    pub fn heading_target(&self) -> f64 {
        match self {
            Self::Pid(p) => p.heading_target,
            Self::Lqr { target, .. } => target[coord::PSI_Z],
            Self::None | Self::TorqueSchedule(_) => 0.0,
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

/// Where and how often to log.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputSpec {
    /// The log file named in the scenario, if any.
    pub path: Option<PathBuf>,
    /// Period of the state and control messages (s).
    pub state_period: f64,
    /// Period of the transforms and 3D scene (s).
    pub scene_period: f64,
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Short name (the file stem).
    pub name: String,
    /// One-line description.
    pub description: String,
    /// The scenario file's text, recorded in the log.
    pub text: String,
    /// The model and its parameters, with the file's overrides applied.
    pub model: ModelSpec,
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
    /// Disturbances, in file order.
    pub disturbances: Vec<Disturbance>,
    /// Logging.
    pub output: OutputSpec,
}

struct Checker<'a> {
    src: Source<'a>,
}

impl Checker<'_> {
    fn error(&self, span: Range<usize>, message: impl Into<String>) -> ScenarioError {
        ScenarioError::at(&self.src, Some(span), message)
    }

    /// A value that must be finite and satisfy `ok`, else `expected`.
    fn number(
        &self,
        v: &Spanned<f64>,
        what: &str,
        ok: impl Fn(f64) -> bool,
        expected: &str,
    ) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if x.is_finite() && ok(x) {
            Ok(x)
        } else {
            Err(self.error(v.span(), format!("{what} = {}: expected {expected}", Num(x))))
        }
    }

    fn positive(&self, v: &Spanned<f64>, what: &str) -> Result<f64, ScenarioError> {
        self.number(v, what, |x| x > 0.0, "a positive number")
    }

    fn finite_all(&self, values: &[f64], span: Range<usize>, what: &str) -> Result<(), ScenarioError> {
        match values.iter().find(|v| !v.is_finite()) {
            Some(v) => Err(self.error(span, format!("{what} contains {}: expected finite numbers", Num(*v)))),
            None => Ok(()),
        }
    }

    /// Rejects a key that the chosen kind does not use.
    fn unused<T>(&self, field: &Option<Spanned<T>>, name: &str, kind: &str) -> Result<(), ScenarioError> {
        match field {
            Some(v) => Err(self.error(v.span(), format!("`{name}` is not used by controller kind `{kind}`"))),
            None => Ok(()),
        }
    }
}

impl Scenario {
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
    pub fn from_path(path: &Path) -> Result<Self, ScenarioError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: name.clone(),
            location: None,
            message: format!("cannot read the scenario: {e}"),
        })?;
        let stem =
            path.file_stem().map_or_else(|| "scenario".to_owned(), |s| s.to_string_lossy().into_owned());
        Self::parse_from(&name, &stem, &text, Some(path))
    }

    /// Validates scenario text; `file` names it in messages, `name` is its
    /// short name. A robot file it names by path is taken relative to the
    /// current folder (a file read by [`Self::from_path`]: to its folder).
    pub fn parse(file: &str, name: &str, text: &str) -> Result<Self, ScenarioError> {
        Self::parse_from(file, name, text, None)
    }

    /// [`Self::parse`] of the text of the file at `origin`, if it has one: its
    /// `output.path` is then checked as a run checks its log path (not the
    /// scenario itself, not a folder, link, FIFO or device), so that `check`
    /// refuses what `run` would.
    fn parse_from(file: &str, name: &str, text: &str, origin: Option<&Path>) -> Result<Self, ScenarioError> {
        let src = Source { name: file, text };
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            // The TOML error's own text repeats the location with a snippet;
            // keep its message and report the location ours.
            ScenarioError::at(&src, e.span(), short_numbers(e.message().trim_end()))
        })?;
        let c = Checker { src };
        // A robot file is found relative to the scenario's folder.
        let base = origin.and_then(Path::parent).unwrap_or(Path::new(""));
        let model = model_spec(&c, &raw.model, base)?;
        let x0 = initial_state(&c, raw.initial.as_ref(), &model)?;
        let sim = &raw.simulation;
        let duration = c.number(&sim.duration, "duration", |x| x > 0.0, "a positive time in seconds")?;
        let max_tilt = match &sim.max_tilt_deg {
            Some(v) => {
                c.number(v, "max_tilt_deg", |x| x > 0.0 && x <= 180.0, "an angle in (0, 180] degrees")?
            }
            None => 60.0,
        }
        .to_radians();
        let raw_ctrl = raw.controller.as_ref();
        let rate = match raw_ctrl.and_then(|r| r.get_ref().rate.as_ref()) {
            Some(v) => c.positive(v, "controller rate (Hz)")?,
            None => 1000.0,
        };
        let control_period = 1.0 / rate;
        if control_period > duration {
            let span =
                raw_ctrl.and_then(|r| r.get_ref().rate.as_ref()).map_or(sim.duration.span(), |v| v.span());
            return Err(c.error(
                span,
                format!(
                    "control period {} s is longer than the duration {} s",
                    Num(control_period),
                    Num(duration)
                ),
            ));
        }
        let integrator = plant_integrator(&c, &sim.integrator, control_period)?;
        let torque_limit = match raw_ctrl.and_then(|r| r.get_ref().torque_limit.as_ref()) {
            Some(v) => c.positive(v, "torque_limit (N m)")?,
            // A robot's torque limit holds unless the file says otherwise.
            None => match &model {
                ModelSpec::Ballbot(robot) => robot.torque_limit,
                ModelSpec::Thesis(_) | ModelSpec::Cart(..) => f64::INFINITY,
            },
        };
        // The run's own settings, checked by the core as the run will be.
        let settings = ClosedLoop::<f64, 1> {
            control_period,
            integrator,
            input_limit: [torque_limit],
            max_tilt,
            duration,
        };
        if let Err(e) = settings.validate() {
            let ctrl = raw_ctrl.map(|r| r.get_ref());
            let at = |v: Option<&Spanned<f64>>| v.map_or(sim.duration.span(), |v| v.span());
            let (span, message) = match e {
                SettingsError::ControlPeriod(_) => (at(ctrl.and_then(|r| r.rate.as_ref())), e.to_string()),
                SettingsError::InputLimit(_) => {
                    (at(ctrl.and_then(|r| r.torque_limit.as_ref())), e.to_string())
                }
                SettingsError::MaxTilt(rad) => {
                    let deg = sim.max_tilt_deg.as_ref().map_or(60.0, |v| *v.get_ref());
                    let message = format!(
                        "max_tilt_deg = {} is {} rad as the run compares it: expected a positive angle",
                        Num(deg),
                        Num(rad)
                    );
                    (at(sim.max_tilt_deg.as_ref()), message)
                }
                SettingsError::Substeps(_) | SettingsError::Dopri5Steps(_) | SettingsError::Integrator(_) => {
                    (sim.integrator.span(), e.to_string())
                }
                SettingsError::Duration(_)
                | SettingsError::TooManySamples { .. }
                | SettingsError::PartialPeriod { .. } => (sim.duration.span(), e.to_string()),
            };
            return Err(c.error(span, message));
        }
        let torques = TorqueBound { limit: torque_limit, traction: traction_torque(&model) };
        let controller = match raw_ctrl {
            Some(rc) => controller(&c, rc, &model, control_period, duration, torques)?,
            None => ControllerSpec::None,
        };
        if let (ModelSpec::Cart(..) | ModelSpec::Thesis(_), Some(d)) = (&model, raw.disturbances.first()) {
            let which = if model.kind() == ModelKind::Cart {
                "the cart"
            } else {
                "the thesis model (its equations have no external force)"
            };
            return Err(c.error(
                d.span(),
                format!("disturbances act on the physical ballbot's body; {which} takes none"),
            ));
        }
        let tipping = |impulse: &[f64; 3]| match &model {
            ModelSpec::Ballbot(robot) => tips_over(robot, impulse, control_period, max_tilt),
            ModelSpec::Thesis(_) | ModelSpec::Cart(..) => false,
        };
        let disturbances = raw
            .disturbances
            .iter()
            .map(|d| disturbance(&c, d, duration, control_period, &tipping))
            .collect::<Result<Vec<_>, _>>()?;
        let period = |v: &Option<Spanned<f64>>, what: &str, default_hz: f64| -> Result<f64, ScenarioError> {
            let hz = match v {
                Some(v) => c.positive(v, what)?,
                None => default_hz,
            };
            Ok((1.0 / hz).max(control_period))
        };
        let output = OutputSpec {
            path: match &raw.output.path {
                Some(p) => {
                    if let Some(why) = crate::output::path_text_problem(p.get_ref()) {
                        return Err(c.error(p.span(), why));
                    }
                    let log = PathBuf::from(p.get_ref());
                    if let Some(Err(RunError::Output { message, .. })) =
                        origin.map(|o| crate::output::check_output(&log, &[o]))
                    {
                        return Err(c.error(p.span(), format!("output.path cannot take the log: {message}")));
                    }
                    Some(log)
                }
                None => None,
            },
            state_period: period(&raw.output.state_rate, "state_rate (Hz)", 100.0)?,
            scene_period: period(&raw.output.scene_rate, "scene_rate (Hz)", 30.0)?,
        };
        Ok(Self {
            name: name.to_owned(),
            description: raw.description,
            text: text.to_owned(),
            model,
            x0,
            duration,
            control_period,
            integrator,
            max_tilt,
            torque_limit,
            controller,
            disturbances,
            output,
        })
    }
}

/// `values` (in the order of `names`) with the file's `[model.params]`
/// overrides applied.
fn with_overrides(
    c: &Checker<'_>,
    m: &RawModel,
    names: &[&str],
    mut values: Vec<f64>,
) -> Result<Vec<f64>, ScenarioError> {
    for (key, value) in &m.params {
        let Some(i) = names.iter().position(|n| n == key.get_ref()) else {
            return Err(c.error(
                key.span(),
                format!("unknown parameter `{}`: expected one of {}", key.get_ref(), names.join(", ")),
            ));
        };
        values[i] = *value.get_ref();
    }
    Ok(values)
}

/// A parameter error at the override that caused it, if the file has one.
fn param_error(c: &Checker<'_>, m: &RawModel, e: &ParamError) -> ScenarioError {
    let span = m.params.iter().find(|(k, _)| k.get_ref() == e.field).map(|(_, v)| v.span());
    ScenarioError::at(&c.src, span, format!("model: {e}"))
}

fn overridden<P: ParamTable>(c: &Checker<'_>, m: &RawModel) -> Result<P, ScenarioError> {
    let values = with_overrides(c, m, P::NAMES, P::defaults())?;
    P::build(&values).map_err(|e| param_error(c, m, &e))
}

/// The scenario's robot (a shipped name or a path relative to `base`),
/// with the file's overrides.
fn robot_spec(c: &Checker<'_>, m: &RawModel, base: &Path) -> Result<Robot, ScenarioError> {
    let mut robot = match &m.robot {
        Some(name) => {
            robot::load(name.get_ref(), base).map_err(|e| c.error(name.span(), format!("robot: {e}")))?
        }
        None => {
            robot::load(robot::DEFAULT, base).map_err(|e| c.error(m.kind.span(), format!("robot: {e}")))?
        }
    };
    let values = with_overrides(c, m, &BallbotParams::<f64>::NAMES, robot.scalars.to_vec())?;
    robot.scalars.copy_from_slice(&values);
    robot.check().map_err(|e| {
        let mut error = param_error(c, m, &e);
        if error.location.is_none() {
            error.location = m.robot.as_ref().map(|r| Location::of(c.src.text, r.span().start));
        }
        error
    })?;
    Ok(robot)
}

fn model_spec(c: &Checker<'_>, m: &RawModel, base: &Path) -> Result<ModelSpec, ScenarioError> {
    if let (ModelKind::Thesis | ModelKind::Cart, Some(r)) = (m.kind.get_ref(), &m.robot) {
        return Err(c.error(
            r.span(),
            "`robot` chooses the robot of kind `ballbot`; the thesis model and the cart have their own parameters",
        ));
    }
    match (*m.kind.get_ref(), &m.contact) {
        (ModelKind::Ballbot, None) => Ok(ModelSpec::Ballbot(robot_spec(c, m, base)?)),
        (ModelKind::Thesis, None) => Ok(ModelSpec::Thesis(overridden(c, m)?)),
        (ModelKind::Ballbot | ModelKind::Thesis, Some(contact)) => {
            Err(c.error(contact.span(), "`contact` is a cart setting; the ballbot's contacts are fixed"))
        }
        (ModelKind::Cart, contact) => {
            let contact = match contact.as_ref().map(|k| *k.get_ref()) {
                Some(RawContact::Free) => ContactModel::Free,
                Some(RawContact::NoSlip) | None => ContactModel::NoSlip,
            };
            Ok(ModelSpec::Cart(overridden(c, m)?, contact))
        }
    }
}

/// Coordinate names of each model, for messages.
fn coordinates(model: &ModelSpec) -> &'static str {
    match model {
        ModelSpec::Ballbot(_) | ModelSpec::Thesis(_) => "x, y, psi_x, psi_y, psi_z",
        ModelSpec::Cart(..) => "alpha, x, y",
    }
}

fn initial_state(
    c: &Checker<'_>,
    init: Option<&Spanned<RawInitial>>,
    model: &ModelSpec,
) -> Result<Vec<f64>, ScenarioError> {
    let n = match model {
        ModelSpec::Ballbot(_) | ModelSpec::Thesis(_) => DOF,
        ModelSpec::Cart(..) => cart::STATES / 2,
    };
    let half = |v: Option<&Spanned<Vec<f64>>>, what: &str| -> Result<Vec<f64>, ScenarioError> {
        let Some(v) = v else { return Ok(vec![0.0; n]) };
        if v.get_ref().len() != n {
            return Err(c.error(
                v.span(),
                format!("{what} has {} entries: expected {n} ({})", v.get_ref().len(), coordinates(model)),
            ));
        }
        c.finite_all(v.get_ref(), v.span(), "initial state")?;
        Ok(v.get_ref().clone())
    };
    let (q, q_dot) = match init.map(|i| i.get_ref()) {
        Some(i) => (half(i.q.as_ref(), "q")?, half(i.q_dot.as_ref(), "q_dot")?),
        None => (vec![0.0; n], vec![0.0; n]),
    };
    if let (ModelSpec::Cart(_, ContactModel::NoSlip), Some(init)) = (model, init) {
        let s = CartState { q: [q[0], q[1], q[2]], q_dot: [q_dot[0], q_dot[1], q_dot[2]] };
        if s.lateral_speed().abs() > 1e-12 {
            return Err(c.error(
                init.span(),
                format!(
                    "a no-slip cart cannot start sliding sideways (lateral speed {} m/s): q_dot must be \
                     (turn rate, v cos alpha, v sin alpha)",
                    s.lateral_speed()
                ),
            ));
        }
    }
    Ok(q.into_iter().chain(q_dot).collect())
}

fn plant_integrator(
    c: &Checker<'_>,
    raw: &Spanned<RawIntegrator>,
    control_period: f64,
) -> Result<PlantIntegrator<f64>, ScenarioError> {
    let i = raw.get_ref();
    let reject = |f: &Option<Spanned<f64>>, name: &str, kind: &str| match f {
        Some(v) => Err(c.error(v.span(), format!("`{name}` is not used by integrator `{kind}`"))),
        None => Ok(()),
    };
    match i.kind {
        IntegratorKind::Rk4 => {
            reject(&i.rtol, "rtol", "rk4")?;
            reject(&i.atol, "atol", "rk4")?;
            let dt = match &i.dt {
                Some(v) => c.positive(v, "dt (s)")?,
                None => control_period,
            };
            let substeps = (control_period / dt).round();
            if substeps > MAX_SUBSTEPS as f64 {
                let span = i.dt.as_ref().map_or(raw.span(), |v| v.span());
                return Err(c.error(
                    span,
                    format!(
                        "dt = {} s makes {} RK4 steps per control period of {} s: at most {MAX_SUBSTEPS}",
                        Num(dt),
                        Num(substeps),
                        Num(control_period)
                    ),
                ));
            }
            if substeps < 1.0 || (substeps * dt - control_period).abs() > 1e-9 * control_period {
                let span = i.dt.as_ref().map_or(raw.span(), |v| v.span());
                return Err(c.error(
                    span,
                    format!(
                        "dt = {} s must divide the control period {} s into whole steps",
                        Num(dt),
                        Num(control_period)
                    ),
                ));
            }
            Ok(PlantIntegrator::Rk4 { substeps: substeps as usize })
        }
        IntegratorKind::Dopri5 => {
            reject(&i.dt, "dt", "dopri5")?;
            let tol = |v: &Option<Spanned<f64>>, name: &str, default: f64| match v {
                Some(v) => c.positive(v, name),
                None => Ok(default),
            };
            Ok(PlantIntegrator::Dopri5(Dopri5Options {
                rtol: tol(&i.rtol, "rtol", 1e-8)?,
                atol: tol(&i.atol, "atol", 1e-10)?,
                ..Dopri5Options::default()
            }))
        }
    }
}

fn gains(c: &Checker<'_>, g: &Spanned<RawGains>, what: &str) -> Result<PidGains<f64>, ScenarioError> {
    let r = g.get_ref();
    let limit = r.limit.unwrap_or(f64::INFINITY);
    c.finite_all(&[r.kp, r.ki, r.kd, r.filter], g.span(), what)?;
    if r.filter < 0.0 || limit.is_nan() || limit <= 0.0 {
        return Err(c.error(g.span(), format!("{what}: filter must be >= 0 s and limit > 0")));
    }
    Ok(PidGains { kp: r.kp, ki: r.ki, kd: r.kd, derivative_filter: r.filter, output_limit: limit })
}

fn target_state(t: Option<&Spanned<RawTarget>>) -> [f64; STATES] {
    let t = t.map(|t| t.get_ref());
    let mut x = [0.0; STATES];
    if let Some(t) = t {
        x[coord::X] = t.x;
        x[coord::Y] = t.y;
        x[coord::PSI_Z] = t.heading;
    }
    x
}

fn controller(
    c: &Checker<'_>,
    raw: &Spanned<RawController>,
    model: &ModelSpec,
    period: f64,
    duration: f64,
    torques: TorqueBound,
) -> Result<ControllerSpec, ScenarioError> {
    let r = raw.get_ref();
    let kind = *r.kind.get_ref();
    let inputs = model.inputs();
    let name = match kind {
        ControllerKind::None => "none",
        ControllerKind::TorqueSchedule => "torque_schedule",
        ControllerKind::Pid => "pid",
        ControllerKind::Lqr => "lqr",
    };
    if kind != ControllerKind::TorqueSchedule {
        c.unused(&r.schedule, "schedule", name)?;
    }
    if kind != ControllerKind::Pid {
        c.unused(&r.tuning, "tuning", name)?;
        c.unused(&r.tilt, "tilt", name)?;
        c.unused(&r.heading, "heading", name)?;
        c.unused(&r.position, "position", name)?;
    }
    if kind != ControllerKind::Lqr {
        c.unused(&r.states, "states", name)?;
        c.unused(&r.q, "q", name)?;
        c.unused(&r.r, "r", name)?;
        c.unused(&r.gain, "gain", name)?;
        c.unused(&r.discrete, "discrete", name)?;
    }
    if matches!(kind, ControllerKind::None | ControllerKind::TorqueSchedule) {
        c.unused(&r.target, "target", name)?;
    }
    match kind {
        ControllerKind::None => Ok(ControllerSpec::None),
        ControllerKind::TorqueSchedule => {
            let Some(schedule) = &r.schedule else {
                return Err(c.error(r.kind.span(), "torque_schedule needs a `schedule` of {t, tau} steps"));
            };
            let mut steps = Vec::new();
            let mut last = f64::NEG_INFINITY;
            for step in schedule.get_ref() {
                let s = step.get_ref();
                if s.tau.len() != inputs {
                    return Err(c.error(
                        step.span(),
                        format!("tau has {} entries: expected {inputs} wheel torques", s.tau.len()),
                    ));
                }
                c.finite_all(&s.tau, step.span(), "tau")?;
                torques.check(c, &s.tau, step.span())?;
                if !(s.t.is_finite() && s.t >= 0.0 && s.t <= duration && s.t > last) {
                    return Err(c.error(
                        step.span(),
                        format!(
                            "step time {} s: expected increasing times within [0, {}] s",
                            Num(s.t),
                            Num(duration)
                        ),
                    ));
                }
                last = s.t;
                steps.push((s.t, s.tau.clone()));
            }
            if steps.is_empty() {
                return Err(c.error(schedule.span(), "the schedule is empty"));
            }
            Ok(ControllerSpec::TorqueSchedule(steps))
        }
        ControllerKind::Pid | ControllerKind::Lqr => {
            let invalid = |e: ParamError| c.error(r.kind.span(), e.to_string());
            match model {
                ModelSpec::Ballbot(robot) => with_wheel_count!(robot.wheels(), W => {
                    let params = robot.params::<W>().map_err(|e| c.error(r.kind.span(), e.message))?;
                    balancing(c, raw, &Ballbot::new(params).map_err(invalid)?, period)
                }, else Err(c.error(r.kind.span(), format!("the robot has {} wheels", robot.wheels())))),
                ModelSpec::Thesis(p) => balancing(c, raw, &ThesisBallbot::new(*p).map_err(invalid)?, period),
                ModelSpec::Cart(..) => Err(c.error(
                    r.kind.span(),
                    format!("controller kind `{name}` balances a ballbot; the cart takes `none` or `torque_schedule`"),
                )),
            }
        }
    }
}

/// The `pid` or `lqr` controller of `raw` for `model`, with `W` wheels.
fn balancing<const W: usize>(
    c: &Checker<'_>,
    raw: &Spanned<RawController>,
    model: &dyn Linearize<f64, STATES, W>,
    period: f64,
) -> Result<ControllerSpec, ScenarioError> {
    if *raw.get_ref().kind.get_ref() == ControllerKind::Pid {
        pid(c, raw, model)
    } else {
        lqr_controller(c, raw, model, period)
    }
}

fn pid<const W: usize>(
    c: &Checker<'_>,
    raw: &Spanned<RawController>,
    model: &dyn Linearize<f64, STATES, W>,
) -> Result<ControllerSpec, ScenarioError> {
    let r = raw.get_ref();
    let mut pid = match (&r.tuning, &r.tilt, &r.heading) {
        (Some(t), None, None) => {
            let tu = t.get_ref();
            let tilt = c.positive(&tu.tilt_bandwidth, "tilt_bandwidth (rad/s)")?;
            let heading = c.positive(&tu.heading_bandwidth, "heading_bandwidth (rad/s)")?;
            let built = match &tu.position_bandwidth {
                Some(p) => {
                    let pos = c.positive(p, "position_bandwidth (rad/s)")?;
                    let lean = match &tu.max_lean_deg {
                        Some(v) => c.number(
                            v,
                            "max_lean_deg",
                            |x| x > 0.0 && x < 90.0,
                            "an angle in (0, 90) degrees",
                        )?,
                        None => 10.0,
                    };
                    BallbotPid::position_hold(model, tilt, heading, pos, lean.to_radians())
                }
                None => {
                    if let Some(v) = &tu.max_lean_deg {
                        return Err(c.error(v.span(), "max_lean_deg needs position_bandwidth"));
                    }
                    BallbotPid::pole_placement(model, tilt, heading)
                }
            };
            built.ok_or_else(|| c.error(t.span(), "the wheels cannot produce torque about all three axes"))?
        }
        (None, Some(tilt), Some(heading)) => {
            let mixer = WheelMixer::for_model(model).ok_or_else(|| {
                c.error(raw.span(), "the wheels cannot produce torque about all three axes")
            })?;
            let mut p = BallbotPid::new(gains(c, tilt, "tilt")?, gains(c, heading, "heading")?, mixer);
            if let Some(pos) = &r.position {
                let g = gains(c, pos, "position")?;
                // Positive gains mean "lean towards the target": psi_y leans
                // towards +x, psi_x towards -y (see PositionLoop).
                let y = PidGains { kp: -g.kp, ki: -g.ki, kd: -g.kd, ..g };
                p.position = Some(PositionLoop { x: Pid::new(g), y: Pid::new(y), target: [0.0; 2] });
            }
            p
        }
        _ => {
            return Err(c.error(
                r.kind.span(),
                "pid needs either `tuning` (bandwidths) or both `tilt` and `heading` gains, not both",
            ))
        }
    };
    if r.tuning.is_some() {
        c.unused(&r.position, "position (use tuning.position_bandwidth)", "pid with tuning")?;
    }
    let target = target_state(r.target.as_ref());
    pid.heading_target = target[coord::PSI_Z];
    match (&mut pid.position, &r.target) {
        (Some(pos), _) => pos.target = [target[coord::X], target[coord::Y]],
        (None, Some(t)) if target[coord::X] != 0.0 || target[coord::Y] != 0.0 => {
            return Err(c.error(t.span(), "a position target needs a position loop"));
        }
        _ => {}
    }
    Ok(ControllerSpec::Pid(Box::new(PidSpec::of(&pid))))
}

fn lqr_controller<const W: usize>(
    c: &Checker<'_>,
    raw: &Spanned<RawController>,
    model: &dyn Linearize<f64, STATES, W>,
    period: f64,
) -> Result<ControllerSpec, ScenarioError> {
    let r = raw.get_ref();
    let target = target_state(r.target.as_ref());
    let states = r.states.as_ref().map_or(LqrStates::Full, |s| *s.get_ref());
    if let Some(k) = &r.gain {
        for (what, f) in [("q", r.q.is_some()), ("r", r.r.is_some()), ("discrete", r.discrete.is_some())] {
            if f {
                return Err(c.error(k.span(), format!("an explicit `gain` excludes `{what}`")));
            }
        }
        let cols = if states == LqrStates::Full { STATES } else { TILT_HEADING.len() };
        let rows = k.get_ref();
        if rows.len() != W || rows.iter().any(|row| row.len() != cols) {
            return Err(c.error(
                k.span(),
                format!("gain has the wrong size: expected {W} rows (one per wheel) of {cols}"),
            ));
        }
        c.finite_all(&rows.iter().flatten().copied().collect::<Vec<_>>(), k.span(), "gain")?;
        let mut gain = vec![[0.0; STATES]; W];
        for (g, row) in gain.iter_mut().zip(rows) {
            for (j, v) in row.iter().enumerate() {
                g[if states == LqrStates::Full { j } else { TILT_HEADING[j] }] = *v;
            }
        }
        return Ok(ControllerSpec::Lqr { gain, target });
    }
    let (Some(q), Some(rw)) = (&r.q, &r.r) else {
        return Err(c.error(r.kind.span(), "lqr needs weights `q` and `r`, or an explicit `gain`"));
    };
    let discrete = r.discrete.as_ref().is_some_and(|d| *d.get_ref());
    let gain = design_lqr(model, states, q.get_ref(), rw.get_ref(), &target, discrete.then_some(period))
        .map_err(|e| match &e {
            DesignError::R(_) => c.error(rw.span(), e.to_string()),
            DesignError::Q(_) | DesignError::Riccati(_) => c.error(q.span(), e.to_string()),
            DesignError::NotEquilibrium(_) => c.error(r.kind.span(), e.to_string()),
        })?;
    Ok(ControllerSpec::Lqr { gain: gain.to_vec(), target })
}

/// Standard gravity (m/s^2), for the cart, whose parameters have none.
const STANDARD_GRAVITY: f64 = 9.80665;

/// Largest friction coefficient a wheel's contact is credited with: rubber
/// on dry surfaces reaches about 1, so 2 is generous.
pub const MAX_FRICTION_COEFFICIENT: f64 = 2.0;

/// The largest wheel torque (N m) the model's contacts can pass on by
/// friction: `MAX_FRICTION_COEFFICIENT * m g r_w`, the whole robot's weight
/// `m g` being the largest normal force its wheels press with and `r_w` the
/// wheel radius.
pub fn traction_torque(model: &ModelSpec) -> f64 {
    let (mass, gravity, wheel_radius) = match model {
        ModelSpec::Ballbot(robot) => {
            // The scalars only: the wheel set is the robot's.
            let p = BallbotParams::<f64>::from_array(&robot.scalars);
            (p.ball_mass + p.body_mass + robot.wheels() as f64 * p.wheel_mass, p.gravity, p.wheel_radius)
        }
        ModelSpec::Thesis(p) => {
            (p.ball_mass + p.body_mass + INPUTS as f64 * p.wheel_mass, p.gravity, p.wheel_radius)
        }
        ModelSpec::Cart(p, _) => (p.mass, STANDARD_GRAVITY, p.wheel_radius),
    };
    MAX_FRICTION_COEFFICIENT * mass * gravity * wheel_radius
}

/// The bounds on open-loop torques (N m): the scenario's torque limit (a
/// scheduled torque beyond it would be clipped) and the traction torque.
#[derive(Clone, Copy)]
struct TorqueBound {
    limit: f64,
    traction: f64,
}

impl TorqueBound {
    fn check(&self, c: &Checker<'_>, tau: &[f64], span: Range<usize>) -> Result<(), ScenarioError> {
        let Some(&bad) = tau.iter().find(|t| t.abs() > self.limit.min(self.traction)) else {
            return Ok(());
        };
        let why = if bad.abs() > self.limit {
            format!("beyond the controller's torque_limit {} N m (it would be clipped)", Num(self.limit))
        } else {
            format!(
                "beyond the {} N m a wheel can pass on by friction ({MAX_FRICTION_COEFFICIENT} x weight x wheel radius)",
                Num(self.traction)
            )
        };
        Err(c.error(span, format!("tau contains {} N m: {why}", Num(bad))))
    }
}

/// True if `impulse` (N s) on the upright `robot` at rest turns its body
/// fast enough to pass `max_tilt` (rad) within one control `period` (s):
/// past the fall threshold before the controller can answer. (A robot
/// whose numbers build no model tips over: validation has refused it before.)
fn tips_over(robot: &Robot, impulse: &[f64; 3], period: f64, max_tilt: f64) -> bool {
    with_wheel_count!(robot.wheels(), W => match robot.params::<W>().ok().and_then(|p| Ballbot::new(p).ok()) {
        Some(model) => tips_over_model(&model, impulse, period, max_tilt),
        None => true,
    }, else true)
}

fn tips_over_model<const W: usize>(
    model: &Ballbot<f64, W>,
    impulse: &[f64; 3],
    period: f64,
    max_tilt: f64,
) -> bool {
    let jump = model.velocity_jump_at_com(&BallbotState::upright().to_array(), impulse);
    // The tilt rate: the model's tilt after a small step along the jumped
    // rates (the largest moving 1e-6 rad or m), over that step.
    let largest = jump.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let tilt_rate = if largest == 0.0 {
        0.0
    } else {
        let step = 1e-6 / largest;
        let q = jump.map(|v| v * step);
        model.tilt(&BallbotState { q, ..BallbotState::upright() }.to_array()) / step
    };
    // NaN (an overflowing jump) tips over too.
    !matches!((tilt_rate * period).partial_cmp(&max_tilt), Some(Ordering::Less | Ordering::Equal))
}

fn disturbance(
    c: &Checker<'_>,
    d: &Spanned<RawDisturbance>,
    duration: f64,
    period: f64,
    tips_over: &dyn Fn(&[f64; 3]) -> bool,
) -> Result<Disturbance, ScenarioError> {
    let no_robot_survives = |what: &str, v: &[f64; 3]| {
        c.error(
            d.span(),
            format!(
                "{what} [{}, {}, {}] tips the upright robot past max_tilt_deg before the next control sample",
                Num(v[0]),
                Num(v[1]),
                Num(v[2])
            ),
        )
    };
    let r = d.get_ref();
    if !(r.t.is_finite() && (0.0..=duration).contains(&r.t)) {
        return Err(c.error(
            d.span(),
            format!("disturbance time {} s: expected a time within [0, {}] s", Num(r.t), Num(duration)),
        ));
    }
    match r.kind {
        DisturbanceKind::Impulse => {
            let (Some(impulse), None, None) = (r.impulse, r.force, r.duration) else {
                return Err(c.error(d.span(), "an impulse takes `t` and `impulse` = [x, y, z] (N s) only"));
            };
            c.finite_all(&impulse, d.span(), "impulse")?;
            if tips_over(&impulse) {
                return Err(no_robot_survives("impulse (N s)", &impulse));
            }
            Ok(Disturbance::Impulse { t: r.t, impulse })
        }
        DisturbanceKind::Push => {
            let (Some(force), Some(length), None) = (r.force, r.duration, r.impulse) else {
                return Err(
                    c.error(d.span(), "a push takes `t`, `duration` (s) and `force` = [x, y, z] (N) only")
                );
            };
            c.finite_all(&force, d.span(), "force")?;
            if !(length.is_finite() && length > 0.0) {
                return Err(
                    c.error(d.span(), format!("push duration {} s: expected a positive time", Num(length)))
                );
            }
            if tips_over(&force.map(|f| f * length.min(period))) {
                return Err(no_robot_survives(
                    "the impulse of one control period of the push force (N)",
                    &force,
                ));
            }
            Ok(Disturbance::Push { t: r.t, duration: length, force })
        }
    }
}
