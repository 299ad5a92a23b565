//! What the runner needs of each model: its state message, its 3-D scene,
//! when it counts as settled, and the disturbances it can take.

use ballbot_core::angle;
use ballbot_core::control::RiccatiError;
use ballbot_core::models::ballbot::{q, rate, Pushed, DOF, INPUTS, STATES, STATE_NAMES};
use ballbot_core::models::cart::{self, Cart, CartState};
use ballbot_core::sim::actuators::{Driven, MotorStage};
use ballbot_core::sim::estimators::{BallbotKalman, Complementary, Estimator, KalmanDesign, KalmanSetup};
use ballbot_core::sim::sensing::Sensed;
use ballbot_core::sim::{BodyTilt, Outcome, Simulation};
use ballbot_core::system::WheelSpeeds;
use ballbot_core::{Ballbot, Dynamics, ThesisBallbot};
use serde_json::{json, Value};

use crate::controller::{ballbot_controller, mpc_controller, open_loop, tracking_controller, Logged};
use crate::error::RunError;
use crate::log::finite_json;
use crate::scene::{BallbotGeometry, BallbotScene, CartScene, Scene};
use crate::spec::{ControllerSpec, EncoderSetup, EstimatorSpec, ImuSetup, Scenario, SensorSpec};

/// Angle error (rad) below which a balancing robot counts as settled: both
/// tilts and the heading's distance from the controller's heading target.
pub const SETTLED: f64 = 1e-3;

/// A model the scenario runner can simulate and log, with `N` states and
/// `M` inputs.
pub trait LoggedModel<const N: usize, const M: usize>:
    Dynamics<f64, N, M> + BodyTilt<f64, N> + Sensed<f64, N, M> + 'static
{
    /// The state channel's topic, schema name and JSON Schema.
    fn state_channel(&self) -> (&'static str, &'static str, String);
    /// The state message at time `t` (s).
    fn state_message(&self, t: f64, x: &[f64; N]) -> Value;
    /// Whether every number of [`Self::state_message`] is finite, without
    /// building it where the model can say so.
    fn state_finite(&self, t: f64, x: &[f64; N]) -> bool {
        finite_json(&self.state_message(t, x))
    }
    /// The display state for the 3-D scene, at rest.
    fn scene(&self) -> Box<dyn Scene<N> + '_>;
    /// True for a balancing robot: a model with body angles, whose tilt
    /// and settling a summary reports.
    fn has_body_angles(&self) -> bool;
    /// Whether the robot is settled at `x`, holding the body angles
    /// `angles` (rad: `psi_x`, `psi_y`, `psi_z`);
    /// false for a model without body angles.
    fn settled(&self, x: &[f64; N], angles: &[f64; 3]) -> bool;
    /// The position on the floor `(x, y)` (m).
    fn position(&self, x: &[f64; N]) -> [f64; 2];
    /// Applies an impulse (N s) at the body's centre of mass; `false` if
    /// the model takes none. Only the physical ballbot does: validation
    /// rejects disturbances on the other models, so they keep this default.
    fn apply_impulse(&self, _x: &mut [f64; N], _impulse: &[f64; 3]) -> bool {
        false
    }

    /// Integrates the coming period under `period`, looking at `stop`
    /// inside it ([`Simulation::integrate_held`]) and handing `observe` the
    /// state after each plant step ([`Simulation::integrate_observed`]).
    /// The default, for models that take no disturbances (see
    /// [`Self::apply_impulse`]), ignores the push.
    fn integrate_period(
        &self,
        sim: &mut Simulation<f64, N, M>,
        period: &PeriodInput<'_, M>,
        stop: &mut dyn FnMut() -> bool,
        observe: Option<StepObserver<'_, N>>,
    ) -> Result<bool, Outcome<f64>>
    where
        Self: Sized,
    {
        integrate_through(sim, self, period, stop, observe)
    }

    /// The state derivative at time `t` (s) and state `x` under `period`
    /// (what an accelerometer feels); the default ignores the push, as
    /// [`Self::integrate_period`].
    fn period_derivative(&self, t: f64, x: &[f64; N], period: &PeriodInput<'_, M>) -> [f64; N]
    where
        Self: Sized,
    {
        derivative_through(self, t, x, period)
    }

    /// The scenario's controller on this model: its `[controller]`,
    /// following its `[reference]` if it has one.
    fn controller(&self, scenario: &Scenario) -> Result<Box<dyn Logged<N, M>>, RunError>;

    /// The estimator `spec` asks for on this model with `sensors` read on
    /// plant steps of `h` (s), starting at `x0`; `None` for the true state
    /// (and for a model or sensors without it, which validation refuses);
    /// an error for a filter that cannot be designed.
    fn estimator(
        &self,
        _spec: &EstimatorSpec,
        _sensors: &SensorSpec,
        _h: f64,
        _x0: &[f64; N],
    ) -> Result<Option<Box<dyn Estimator<f64, N, M> + Send>>, RunError> {
        Ok(None)
    }
}

/// What is handed each plant step's index and state as a period is
/// integrated ([`Simulation::integrate_observed`]).
pub type StepObserver<'a, const N: usize> = &'a mut dyn FnMut(usize, &[f64; N]);

/// What acts on the plant over a control period.
#[derive(Clone, Copy)]
pub struct PeriodInput<'a, const M: usize> {
    /// Held over the period: the wheel torques, or the motors' drive.
    pub u: &'a [f64; M],
    /// A push on the body's centre of mass (N, world frame).
    pub force: [f64; 3],
    /// The wheels' motors, if not ideal.
    pub motors: Option<&'a MotorStage<f64, M>>,
}

/// `model` over a period as its sensors feel it: its derivative under the
/// period's push and motors ([`LoggedModel::period_derivative`]) with the
/// input given, what an accelerometer reads.
pub struct PeriodPlant<'a, P, const M: usize> {
    /// The model.
    pub model: &'a P,
    /// The period's push and motors (its input is the one given).
    pub period: PeriodInput<'a, M>,
}

impl<P: LoggedModel<N, M>, const N: usize, const M: usize> Dynamics<f64, N, M> for PeriodPlant<'_, P, M> {
    fn derivative(&self, t: f64, x: &[f64; N], u: &[f64; M]) -> [f64; N] {
        self.model.period_derivative(t, x, &PeriodInput { u, ..self.period })
    }
}

/// [`LoggedModel::integrate_period`] of `plant`, through the motors if any.
fn integrate_through<P, const N: usize, const M: usize>(
    sim: &mut Simulation<f64, N, M>,
    plant: &P,
    period: &PeriodInput<'_, M>,
    stop: &mut dyn FnMut() -> bool,
    observe: Option<StepObserver<'_, N>>,
) -> Result<bool, Outcome<f64>>
where
    P: Dynamics<f64, N, M> + WheelSpeeds<f64, N, M>,
{
    let u = period.u;
    match (period.motors, observe) {
        (None, None) => sim.integrate_held(plant, u, stop),
        (None, Some(observe)) => sim.integrate_observed(plant, u, stop, observe),
        (Some(actuators), None) => sim.integrate_held(&Driven { plant, actuators }, u, stop),
        (Some(actuators), Some(observe)) => {
            sim.integrate_observed(&Driven { plant, actuators }, u, stop, observe)
        }
    }
}

/// [`LoggedModel::period_derivative`] of `plant`, through the motors if any.
fn derivative_through<P, const N: usize, const M: usize>(
    plant: &P,
    t: f64,
    x: &[f64; N],
    period: &PeriodInput<'_, M>,
) -> [f64; N]
where
    P: Dynamics<f64, N, M> + WheelSpeeds<f64, N, M>,
{
    match period.motors {
        None => plant.derivative(t, x, period.u),
        Some(actuators) => Driven { plant, actuators }.derivative(t, x, period.u),
    }
}

/// The JSON object `{name: value}` of the first `names.len()` entries of `v`.
pub fn named(names: &[&str], v: &[f64]) -> Value {
    names.iter().zip(v).map(|(n, x)| ((*n).to_owned(), json!(x))).collect::<serde_json::Map<_, _>>().into()
}

/// The ballbot's coordinates `q`, as the state message names them: the
/// first names of the state's.
pub(crate) const BALLBOT_Q: &[&str] = STATE_NAMES.split_at(DOF).0;

/// Settled when the body angles are within [`SETTLED`] of `angles` (the
/// tilts the controller holds: zero, or a trim's; and its heading, a whole
/// turn either way the same).
pub fn balanced(x: &[f64; STATES], angles: &[f64; 3]) -> bool {
    q::ANGLES.iter().zip(angles).all(|(&i, target)| angle::wrap(x[i] - target).abs() < SETTLED)
}

/// The `ballbot.State` channel of a robot with `wheels` wheels: its schema
/// holds `wheel_speeds` to that length.
fn ballbot_state_channel(wheels: usize) -> (&'static str, &'static str, String) {
    let mut schema: Value = serde_json::from_str(include_str!("../schemas/ballbot.State.json"))
        .expect("the ballbot.State schema is JSON");
    let speeds = &mut schema["properties"]["wheel_speeds"];
    speeds["minItems"] = json!(wheels);
    speeds["maxItems"] = json!(wheels);
    speeds["description"] =
        json!(format!("Wheel spin rates relative to the body, wheels 1 to {wheels} (rad/s)"));
    ("/ballbot/state", "ballbot.State", schema.to_string())
}

/// The numbers of a `ballbot.State` message, shared by the physical and
/// the thesis model: the message, and the check that it is finite.
struct BallbotState<'a, const W: usize> {
    t: f64,
    x: &'a [f64; STATES],
    wheel_speeds: [f64; W],
    /// Kinetic and potential energy (J).
    energy: (f64, f64),
}

/// The ballbot models' state messages.
trait BallbotStateOf<const W: usize> {
    /// The numbers of the state message at `t` (s), `x`.
    fn state_numbers<'a>(&self, t: f64, x: &'a [f64; STATES]) -> BallbotState<'a, W>;
}

impl<const W: usize> BallbotStateOf<W> for Ballbot<f64, W> {
    fn state_numbers<'a>(&self, t: f64, x: &'a [f64; STATES]) -> BallbotState<'a, W> {
        BallbotState { t, x, wheel_speeds: self.wheel_speeds(x), energy: self.energy(x) }
    }
}

impl BallbotStateOf<INPUTS> for ThesisBallbot<f64> {
    fn state_numbers<'a>(&self, t: f64, x: &'a [f64; STATES]) -> BallbotState<'a, INPUTS> {
        BallbotState { t, x, wheel_speeds: self.wheel_speeds(x), energy: self.energy(x) }
    }
}

impl<const W: usize> BallbotState<'_, W> {
    /// The message, with the body's `tilt` (rad).
    fn message(&self, tilt: f64) -> Value {
        let (kinetic, potential) = self.energy;
        json!({
            "t": self.t,
            "q": named(BALLBOT_Q, &self.x[..DOF]),
            "q_dot": named(BALLBOT_Q, &self.x[rate(0)..]),
            "tilt_deg": tilt.to_degrees(),
            "wheel_speeds": &self.wheel_speeds[..],
            "energy": { "kinetic": kinetic, "potential": potential, "total": kinetic + potential },
        })
    }

    /// Every number of [`Self::message`] finite. The tilt needs no look: a
    /// finite state's is an angle in [0, pi] (`BodyTilt::tilt`).
    fn finite(&self) -> bool {
        let (kinetic, potential) = self.energy;
        let numbers = [self.t, kinetic, potential, kinetic + potential];
        numbers.iter().chain(self.x).chain(&self.wheel_speeds).all(|v| v.is_finite())
    }
}

impl<const W: usize> LoggedModel<STATES, W> for Ballbot<f64, W> {
    fn state_channel(&self) -> (&'static str, &'static str, String) {
        ballbot_state_channel(W)
    }

    fn controller(&self, scenario: &Scenario) -> Result<Box<dyn Logged<STATES, W>>, RunError> {
        match (&scenario.controller, &scenario.reference) {
            (ControllerSpec::Mpc(spec), _) => mpc_controller(self, spec, scenario),
            (_, Some(reference)) => tracking_controller(self, &scenario.controller, reference),
            (spec, None) => ballbot_controller(spec),
        }
    }

    fn state_message(&self, t: f64, x: &[f64; STATES]) -> Value {
        self.state_numbers(t, x).message(self.tilt(x))
    }

    fn state_finite(&self, t: f64, x: &[f64; STATES]) -> bool {
        self.state_numbers(t, x).finite()
    }

    fn scene(&self) -> Box<dyn Scene<STATES> + '_> {
        Box::new(BallbotScene::new(self, BallbotGeometry::of(self.params())))
    }

    fn has_body_angles(&self) -> bool {
        true
    }

    fn settled(&self, x: &[f64; STATES], angles: &[f64; 3]) -> bool {
        balanced(x, angles)
    }

    fn position(&self, x: &[f64; STATES]) -> [f64; 2] {
        [x[q::X], x[q::Y]]
    }

    fn apply_impulse(&self, x: &mut [f64; STATES], impulse: &[f64; 3]) -> bool {
        let jump = self.velocity_jump_at_com(x, impulse);
        for (v, j) in x[rate(0)..].iter_mut().zip(jump) {
            *v += j;
        }
        true
    }

    fn integrate_period(
        &self,
        sim: &mut Simulation<f64, STATES, W>,
        period: &PeriodInput<'_, W>,
        stop: &mut dyn FnMut() -> bool,
        observe: Option<StepObserver<'_, STATES>>,
    ) -> Result<bool, Outcome<f64>> {
        if period.force == [0.0; 3] {
            integrate_through(sim, self, period, stop, observe)
        } else {
            integrate_through(sim, &Pushed { model: self, force: period.force }, period, stop, observe)
        }
    }

    fn period_derivative(&self, t: f64, x: &[f64; STATES], period: &PeriodInput<'_, W>) -> [f64; STATES] {
        if period.force == [0.0; 3] {
            derivative_through(self, t, x, period)
        } else {
            derivative_through(&Pushed { model: self, force: period.force }, t, x, period)
        }
    }

    fn estimator(
        &self,
        spec: &EstimatorSpec,
        sensors: &SensorSpec,
        h: f64,
        x0: &[f64; STATES],
    ) -> Result<Option<Box<dyn Estimator<f64, STATES, W> + Send>>, RunError> {
        let (Some(imu), Some(encoders)) = (sensors.imu.as_ref(), sensors.encoders.as_ref()) else {
            return Ok(None);
        };
        Ok(match *spec {
            EstimatorSpec::True => None,
            EstimatorSpec::Complementary { time_constant } => Some(Box::new(Complementary::new(
                self.clone(),
                imu.spec.position,
                time_constant,
                encoders.counts_per_rev,
                x0,
            ))),
            EstimatorSpec::Kalman { torque_noise, steady } => {
                let design = kalman_design(self, (imu, encoders), (torque_noise, steady), h, x0)
                    .map_err(RunError::Invalid)?;
                Some(Box::new(BallbotKalman::new(self.clone(), &design)))
            }
        })
    }
}

/// The Kalman filter of `model` for its `sensors` read on plant steps of
/// `h` (s), with `(torque_noise, steady)` as the scenario gives them,
/// started at `x0`; why it cannot be designed otherwise (the checker
/// designs it too, so that this is an error at the scenario's line).
pub(crate) fn kalman_design<const W: usize>(
    model: &Ballbot<f64, W>,
    (imu, encoders): (&ImuSetup, &EncoderSetup),
    (torque_noise, steady): (f64, bool),
    h: f64,
    x0: &[f64; STATES],
) -> Result<KalmanDesign<f64, W>, String> {
    let setup = KalmanSetup {
        imu_position: imu.spec.position,
        gyro_noise_density: imu.spec.gyro_noise_density,
        accel_noise_density: imu.spec.accel_noise_density,
        period: imu.every as f64 * h,
        counts_per_rev: encoders.counts_per_rev,
        torque_noise,
        steady,
    };
    KalmanDesign::new(model, &setup, x0).map_err(|e| {
        let why = match e {
            // The regulator's words for the filter's dual: the readings,
            // weighed by their noise, do not pin down the states the torque
            // noise moves.
            RiccatiError::NoStabilizingSolution => "its Riccati equation has no stabilising solution: the readings, \
                weighed by their noise, do not pin down every state the torque noise moves (sensors too noisy or \
                too coarse beside `torque_noise`)"
                .to_owned(),
            other => other.to_string(),
        };
        format!("estimator kind `kalman`: the steady gain cannot be designed: {why}")
    })
}

impl LoggedModel<STATES, INPUTS> for ThesisBallbot<f64> {
    fn state_channel(&self) -> (&'static str, &'static str, String) {
        ballbot_state_channel(INPUTS)
    }

    fn controller(&self, scenario: &Scenario) -> Result<Box<dyn Logged<STATES, INPUTS>>, RunError> {
        if scenario.reference.is_some() {
            return Err(RunError::Invalid("a reference is followed on the physical ballbot".into()));
        }
        ballbot_controller(&scenario.controller)
    }

    /// Energy as the thesis's model defines it (its `H_i` and its gravity term).
    fn state_message(&self, t: f64, x: &[f64; STATES]) -> Value {
        self.state_numbers(t, x).message(self.tilt(x))
    }

    fn state_finite(&self, t: f64, x: &[f64; STATES]) -> bool {
        self.state_numbers(t, x).finite()
    }

    fn scene(&self) -> Box<dyn Scene<STATES> + '_> {
        Box::new(BallbotScene::new(self, BallbotGeometry::of_thesis(self.params())))
    }

    fn has_body_angles(&self) -> bool {
        true
    }

    fn settled(&self, x: &[f64; STATES], angles: &[f64; 3]) -> bool {
        balanced(x, angles)
    }

    fn position(&self, x: &[f64; STATES]) -> [f64; 2] {
        [x[q::X], x[q::Y]]
    }
}

/// The cart's coordinates `q`, as the state message names them.
pub(crate) const CART_Q: &[&str] = cart::STATE_NAMES.split_at(cart::DOF).0;

impl LoggedModel<{ cart::STATES }, { cart::INPUTS }> for Cart<f64> {
    fn state_channel(&self) -> (&'static str, &'static str, String) {
        ("/cart/state", "cart.State", include_str!("../schemas/cart.State.json").to_owned())
    }

    fn controller(
        &self,
        scenario: &Scenario,
    ) -> Result<Box<dyn Logged<{ cart::STATES }, { cart::INPUTS }>>, RunError> {
        if scenario.reference.is_some() {
            return Err(RunError::Invalid("a reference is followed on the physical ballbot".into()));
        }
        open_loop(&scenario.controller)
    }

    fn state_message(&self, t: f64, x: &[f64; cart::STATES]) -> Value {
        let s = CartState::from_array(x);
        json!({
            "t": t,
            "q": named(CART_Q, &s.q),
            "q_dot": named(CART_Q, &s.q_dot),
            "forward_speed": s.forward_speed(),
            "lateral_speed": s.lateral_speed(),
            "wheel_speeds": self.wheel_speeds(x),
            "kinetic_energy": self.kinetic_energy(x),
        })
    }

    fn scene(&self) -> Box<dyn Scene<{ cart::STATES }> + '_> {
        Box::new(CartScene::new(self))
    }

    fn has_body_angles(&self) -> bool {
        false
    }

    fn settled(&self, _x: &[f64; cart::STATES], _angles: &[f64; 3]) -> bool {
        false
    }

    fn position(&self, x: &[f64; cart::STATES]) -> [f64; 2] {
        [x[1], x[2]]
    }
}
