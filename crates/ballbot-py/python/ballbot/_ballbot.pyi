"""Type stubs of the extension module ``ballbot._ballbot`` (written in Rust).

Errors: bad arguments raise ``ValueError`` (wrong shape or value, naming
the argument; also an array another thread's call is writing) or
``TypeError`` (wrong type or dtype); a failed integration raises
``IntegrationError``; a record too large for the process ``MemoryError``.
Ctrl-C during a long call raises ``KeyboardInterrupt`` within milliseconds.
"""

import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any, ClassVar, Literal, TypedDict, final, overload

import numpy as np
import numpy.typing as npt

_FloatArray = npt.NDArray[np.float64]
_BoolArray = npt.NDArray[np.bool_]
#: A controller callable: ``controller(t, x) -> tau``, ``t`` in s.
_ControllerFn = Callable[[float, _FloatArray], npt.ArrayLike]
_Method = Literal["rk4", "rk45"]
_Path = str | os.PathLike[str]

class _RobotDescription(TypedDict):
    """A robot file: see ``robots()``."""

    name: str
    wheels: int
    azimuths_deg: list[float]
    zenith_deg: float
    torque_limit: float
    description: str
    source: str
    unstable_eigenvalue: float

_Isa = Literal["sse2", "avx2", "avx512f", "neon", "portable"]

class _Simd(TypedDict):
    """The vector instruction set of batch stepping: see ``simd()``."""

    lanes: int
    isa: _Isa
    detected: list[_Isa]

class _Readings(TypedDict):
    """The sensors' readings of a ``simulate`` run, named as ``read_log`` names them."""

    imu_times: _FloatArray
    gyro: _FloatArray
    accel: _FloatArray
    encoder_times: _FloatArray
    counts: npt.NDArray[np.int64]
    estimates: _FloatArray

_Estimator = Complementary | Kalman
_Run = tuple[_FloatArray, _FloatArray, _FloatArray, Outcome]
_SensedRun = tuple[_FloatArray, _FloatArray, _FloatArray, Outcome, _Readings]

__all__ = [
    "Ballbot",
    "BallbotPid",
    "Cart",
    "Complementary",
    "DcMotor",
    "Encoders",
    "Imu",
    "IntegrationError",
    "Kalman",
    "Mpc",
    "ScenarioError",
    "Outcome",
    "PidGains",
    "Plan",
    "Reference",
    "Scenario",
    "SensorBatch",
    "EpisodeBatch",
    "StateFeedback",
    "ThesisBallbot",
    "dlqr",
    "lqr",
    "robot",
    "robots",
    "read_log",
    "run_batch",
    "run_scenario",
    "simd",
    "Sweep",
    "SweepJob",
    "_sweep_local",
]

class IntegrationError(RuntimeError):
    """An integration failed; ``outcome`` says how and when."""

    outcome: Outcome

class ScenarioError(ValueError):
    """A scenario file that cannot be run; ``str()`` is ``path:line:column: message``."""

    path: str
    line: int | None
    column: int | None
    message: str

@final
class DcMotor:
    """A geared DC motor behind its driver on every wheel (a robot file's ``[motor]``)."""

    def __new__(
        cls,
        *,
        torque_constant: float,
        resistance: float,
        gear_ratio: float,
        gear_efficiency: float = 1.0,
        current_limit: float = ...,
        voltage_limit: float = ...,
        viscous_friction: float = 0.0,
        coulomb_friction: float = 0.0,
        friction_speed: float = 0.1,
        inductance: float = 0.0,
        current_bandwidth: float = ...,
        drive: Literal["current", "voltage"] = "current",
    ) -> DcMotor: ...
    @staticmethod
    def from_robot(name_or_path: _Path, drive: Literal["current", "voltage"] = "current") -> DcMotor: ...
    def to_dict(self) -> dict[str, float | str]: ...
    @property
    def drive(self) -> Literal["current", "voltage"]: ...
    @property
    def stall_torque(self) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Imu:
    """An IMU rigidly on the body (a scenario's ``[sensors.imu]``, SI units)."""

    def __new__(
        cls,
        *,
        rate: float | None = None,
        position: npt.ArrayLike | None = None,
        gyro_noise_density: float = 0.0,
        accel_noise_density: float = 0.0,
        gyro_bias: npt.ArrayLike | None = None,
        gyro_bias_walk: float = 0.0,
        accel_bias: npt.ArrayLike | None = None,
        latency: int = 0,
    ) -> Imu: ...
    @property
    def rate(self) -> float | None: ...
    @property
    def position(self) -> _FloatArray | None: ...
    @property
    def gyro_noise_density(self) -> float: ...
    @property
    def accel_noise_density(self) -> float: ...
    @property
    def gyro_bias(self) -> _FloatArray: ...
    @property
    def gyro_bias_walk(self) -> float: ...
    @property
    def accel_bias(self) -> _FloatArray: ...
    @property
    def latency(self) -> int: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Encoders:
    """An encoder on every wheel (a scenario's ``[sensors.encoders]``)."""

    def __new__(cls, *, rate: float | None = None, counts_per_rev: float = ..., latency: int = 0) -> Encoders: ...
    @staticmethod
    def from_robot(name_or_path: _Path, *, rate: float | None = None, latency: int = 0) -> Encoders: ...
    @property
    def rate(self) -> float | None: ...
    @property
    def counts_per_rev(self) -> float: ...
    @property
    def latency(self) -> int: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Complementary:
    """The complementary estimator (a scenario's ``[estimator] kind = "complementary"``)."""

    def __new__(cls, time_constant: float = ...) -> Complementary: ...
    @property
    def time_constant(self) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class Kalman:
    """The Kalman filter on the linearised model (a scenario's ``[estimator] kind = "kalman"``)."""

    def __new__(cls, torque_noise: float = ..., gain: Literal["steady", "varying"] = "steady") -> Kalman: ...
    @property
    def torque_noise(self) -> float: ...
    @property
    def gain(self) -> Literal["steady", "varying"]: ...
    def __eq__(self, value: object, /) -> bool: ...

@final
class SensorBatch:
    """Ballbots stepped together with their IMU and encoders (``observation="sensors"``)."""

    def __new__(
        cls, model: Ballbot, size: int, *, imu: Imu, encoders: Encoders, dt: float, steps: int
    ) -> SensorBatch: ...
    @property
    def size(self) -> int: ...
    @property
    def observation_size(self) -> int: ...
    def restart(self, rows: Sequence[int], states: npt.ArrayLike, seeds: Sequence[int]) -> None: ...
    def step(self, states: _FloatArray, tau: npt.ArrayLike) -> None: ...
    def observations(self) -> _FloatArray: ...

@final
class EpisodeBatch:
    """The Gymnasium environments' robots stepped together in Rust: actions,
    plant, sensors, observations, rewards, ends and restarts."""

    def __new__(
        cls,
        model: Ballbot,
        size: int,
        *,
        dt: float,
        steps: int,
        max_torque: float,
        max_tilt: float,
        arena: float,
        initial_tilt: float,
        max_steps: int,
        goal: Literal["balance", "velocity"] = "balance",
        max_speed: float | None = None,
        imu: Imu | None = None,
        encoders: Encoders | None = None,
        autoreset: bool = True,
    ) -> EpisodeBatch: ...
    @property
    def size(self) -> int: ...
    @property
    def observation_high(self) -> _FloatArray: ...
    def reset(self, states: npt.ArrayLike, *, seed: int, noise_seeds: Sequence[int] | None = None) -> _FloatArray: ...
    def observations(self) -> _FloatArray: ...
    def step(self, actions: npt.ArrayLike) -> tuple[_FloatArray, _FloatArray, _BoolArray, _BoolArray]: ...
    @property
    def states(self) -> _FloatArray: ...
    @property
    def tilts(self) -> _FloatArray: ...
    @property
    def steps(self) -> npt.NDArray[np.uint64]: ...
    @property
    def commands(self) -> _FloatArray: ...
    def set_commands(self, commands: npt.ArrayLike) -> None: ...

@final
class Outcome:
    """How a simulation or an integration ended."""

    @property
    def kind(self) -> Literal["completed", "fell", "diverged", "interrupted"]: ...
    @property
    def cause(self) -> Literal["non_finite", "integration"] | None: ...
    @property
    def t(self) -> float: ...
    @property
    def tilt(self) -> float | None: ...
    @property
    def message(self) -> str: ...
    @property
    def completed(self) -> bool: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

class _Model:
    """The methods every model class has, written once: a base of the stub
    only (at run time each class has them itself)."""

    @property
    def STATE_SIZE(self) -> int: ...
    @property
    def STATE_NAMES(self) -> tuple[str, ...]: ...
    @property
    def INPUT_SIZE(self) -> int: ...
    @property
    def params(self) -> dict[str, float]: ...
    def derivative(self, x: npt.ArrayLike, tau: npt.ArrayLike) -> _FloatArray: ...
    def step(
        self,
        x: npt.ArrayLike,
        tau: npt.ArrayLike,
        dt: float,
        method: _Method = "rk4",
        *,
        rtol: float = 1e-6,
        atol: float = 1e-9,
    ) -> _FloatArray: ...
    def step_batch(
        self,
        x: npt.ArrayLike,
        tau: npt.ArrayLike,
        dt: float,
        *,
        steps: int = 1,
        out: _FloatArray | None = None,
    ) -> _FloatArray: ...
    def linearize(
        self, x: npt.ArrayLike | None = None, tau: npt.ArrayLike | None = None, *, at: Literal["trim"] | None = None
    ) -> tuple[_FloatArray, _FloatArray]: ...
    def tilt(self, x: npt.ArrayLike) -> float | _FloatArray: ...
    @overload
    def simulate(
        self,
        x0: npt.ArrayLike,
        t_final: float,
        controller: StateFeedback | BallbotPid | Mpc | _ControllerFn | None = None,
        *,
        dt: float | None = None,
        control_rate: float = 1000.0,
        torque_limit: float | npt.ArrayLike | None = None,
        method: _Method = "rk4",
        max_tilt: float | None = None,
        rtol: float = 1e-6,
        atol: float = 1e-9,
        motor: DcMotor | None = None,
        delay: int = 0,
        imu: None = None,
        encoders: None = None,
        estimator: None = None,
        seed: int = 0,
    ) -> _Run: ...
    @overload
    def simulate(
        self,
        x0: npt.ArrayLike,
        t_final: float,
        controller: StateFeedback | BallbotPid | Mpc | _ControllerFn | None = None,
        *,
        dt: float | None = None,
        control_rate: float = 1000.0,
        torque_limit: float | npt.ArrayLike | None = None,
        method: _Method = "rk4",
        max_tilt: float | None = None,
        rtol: float = 1e-6,
        atol: float = 1e-9,
        motor: DcMotor | None = None,
        delay: int = 0,
        imu: Imu,
        encoders: Encoders | None = None,
        estimator: _Estimator | None = None,
        seed: int = 0,
    ) -> _SensedRun: ...
    @overload
    def simulate(
        self,
        x0: npt.ArrayLike,
        t_final: float,
        controller: StateFeedback | BallbotPid | Mpc | _ControllerFn | None = None,
        *,
        dt: float | None = None,
        control_rate: float = 1000.0,
        torque_limit: float | npt.ArrayLike | None = None,
        method: _Method = "rk4",
        max_tilt: float | None = None,
        rtol: float = 1e-6,
        atol: float = 1e-9,
        motor: DcMotor | None = None,
        delay: int = 0,
        imu: Imu | None = None,
        encoders: Encoders,
        estimator: _Estimator | None = None,
        seed: int = 0,
    ) -> _SensedRun: ...
    def wheel_speeds(self, x: npt.ArrayLike) -> _FloatArray: ...

@final
class Ballbot(_Model):
    """The omniwheel ballbot with 3 to 6 wheels (see the module documentation for units)."""

    # BEGIN generated Ballbot constructor (codegen: ballbot_codegen/params.py)
    def __new__(
        cls,
        *,
        wheel_azimuths_deg: npt.ArrayLike | None = None,
        ball_radius: float = 0.25,
        ball_mass: float = 1.5,
        ball_inertia_factor: float = 0.6666666666666666,
        body_mass: float = 10.0,
        body_com_height: float = 0.75,
        body_inertia_x: float = 0.26458333333333334,
        body_inertia_y: float = 0.26458333333333334,
        body_inertia_z: float = 0.11249999999999999,
        wheel_radius: float = 0.035,
        wheel_mass: float = 0.06,
        wheel_spin_inertia: float = 0.00021025200000000002,
        wheel_transverse_inertia: float = 2.2875e-05,
        contact_zenith: float = 0.6784461321644878,
        gravity: float = 9.81,
    ) -> Ballbot: ...
    # END generated Ballbot constructor
    @staticmethod
    def from_robot(name_or_path: _Path, **overrides: Any) -> Ballbot: ...
    @property
    def wheel_azimuths(self) -> _FloatArray: ...
    @property
    def is_balanced(self) -> bool: ...
    def trim(self, heading: float = 0.0) -> _FloatArray: ...
    def energy(self, x: npt.ArrayLike) -> tuple[float, float]: ...
    def __reduce__(self) -> tuple[Callable[[dict[str, float], list[float]], Ballbot], tuple[dict[str, float], list[float]]]: ...

@final
class ThesisBallbot(_Model):
    """The thesis's own ballbot model (for reproducing its numbers)."""

    # BEGIN generated ThesisBallbot constructor (codegen: ballbot_codegen/params.py)
    def __new__(
        cls,
        *,
        ball_radius: float = 0.25,
        body_offset: float = 0.35,
        motor_offset: float = 0.15,
        motor_tilt: float = 2.2492,
        motor_length: float = 0.08,
        wheel_radius: float = 0.035,
        ball_mass: float = 1.5,
        body_mass: float = 10.0,
        body_length: float = 0.5,
        body_radius: float = 0.15,
        body_com_height: float = 0.75,
        wheel_mass: float = 0.06,
        wheel_width: float = 0.03,
        gear_ratio: float = 2.7,
        rotor_inertia: float = 2.38,
        gravity: float = 9.806,
    ) -> ThesisBallbot: ...
    # END generated ThesisBallbot constructor
    def energy(self, x: npt.ArrayLike) -> tuple[float, float]: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, float]]: ...

@final
class Cart(_Model):
    """The two-wheeled cart, free or without slip."""

    # BEGIN generated Cart constructor (codegen: ballbot_codegen/params.py)
    def __new__(
        cls,
        *,
        contact: Literal["no_slip", "free"] = "no_slip",
        mass: float = 2.0,
        inertia: float = 0.02,
        com_x: float = 0.03,
        com_y: float = 0.0,
        half_track: float = 0.1,
        wheel_radius: float = 0.035,
        wheel_friction: float = 0.0,
        yaw_friction: float = 0.0,
    ) -> Cart: ...
    # END generated Cart constructor
    @property
    def contact(self) -> Literal["no_slip", "free"]: ...
    @staticmethod
    def rolling(
        alpha: float = 0.0, x: float = 0.0, y: float = 0.0, forward_speed: float = 0.0, turn_rate: float = 0.0
    ) -> _FloatArray: ...
    def energy(self, x: npt.ArrayLike) -> float: ...
    def affine(self, x: npt.ArrayLike) -> tuple[_FloatArray, _FloatArray]: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, float | str]]: ...

_ScenarioValue = bool | int | float | str | Sequence[Any] | npt.NDArray[Any] | Mapping[str, Any]

@final
class Scenario:
    """A scenario read but not yet resolved, with its overrides."""

    @staticmethod
    def load(source: _Path | bytes | Mapping[str, Any]) -> Scenario: ...
    def with_overrides(self, overrides: Mapping[str, _ScenarioValue]) -> Scenario: ...
    def plan(self) -> Plan: ...
    def run(self, *, log: _Path | bytes | None = None, trace: bool = False) -> dict[str, Any]: ...
    @property
    def name(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def overrides(self) -> list[tuple[str, str]]: ...

@final
class Plan:
    """A resolved scenario, ready to run."""

    def run(self, *, log: _Path | bytes | None = None, trace: bool = False) -> dict[str, Any]: ...
    @property
    def name(self) -> str: ...
    @property
    def model(self) -> Literal["ballbot", "thesis", "cart"]: ...
    @property
    def parameters(self) -> dict[str, float]: ...
    @property
    def x0(self) -> _FloatArray: ...
    @property
    def duration(self) -> float: ...
    @property
    def control_period(self) -> float: ...
    @property
    def torque_limit(self) -> float: ...
    @property
    def gain(self) -> _FloatArray | None: ...

def run_scenario(path: _Path | bytes, *, log: _Path | bytes | None = None) -> dict[str, Any]: ...
def read_log(path: _Path | bytes) -> dict[str, Any]: ...
def run_batch(plans: Iterable[Plan | Scenario]) -> list[dict[str, Any]]: ...
def _sweep_local(
    sweep: _Path | bytes, output: _Path | bytes | None = None, *, chunk: int = 512
) -> dict[str, Any]: ...
@final
class Sweep:
    """A sweep file read and checked: what the Ray engine hands its workers."""

    @staticmethod
    def load(name_or_path: _Path | bytes) -> Sweep: ...
    @staticmethod
    def _from_parts(
        file: str,
        text: str,
        base_file: str,
        base_name: str,
        base_text: str,
        base_origin: _Path | None,
        base_overrides: list[tuple[str, str]],
    ) -> Sweep: ...
    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]: ...
    @property
    def cases(self) -> int: ...
    @property
    def paths(self) -> list[str]: ...
    @property
    def record(self) -> list[str]: ...
    @property
    def file(self) -> str: ...
    def run_cases(self, start: int, end: int) -> bytes: ...

@final
class SweepJob:
    """A sweep under way on another engine: its rows journalled, its results written at the end."""

    def __new__(cls, sweep: Sweep, output: _Path | bytes | None = None) -> SweepJob: ...
    def missing(self, chunk: int) -> list[tuple[int, int]]: ...
    def add(self, rows: bytes) -> None: ...
    @property
    def done(self) -> int: ...
    def finish(self) -> dict[str, Any]: ...
def robots() -> list[_RobotDescription]: ...
def robot(name_or_path: _Path) -> _RobotDescription: ...
def simd() -> _Simd: ...
def lqr(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    Q: npt.ArrayLike,
    R: npt.ArrayLike,
    N: npt.ArrayLike | None = None,
) -> tuple[_FloatArray, _FloatArray]: ...
def dlqr(
    A: npt.ArrayLike,
    B: npt.ArrayLike,
    Q: npt.ArrayLike,
    R: npt.ArrayLike,
    N: npt.ArrayLike | None = None,
) -> tuple[_FloatArray, _FloatArray]: ...
class _Target(TypedDict):
    """A reference at one time: see ``Reference.at``."""

    position: _FloatArray
    velocity: _FloatArray
    acceleration: _FloatArray
    heading: float
    heading_rate: float

class _MpcStats(TypedDict):
    """An MPC's solves so far: see ``Mpc.stats``."""

    solves: int
    infeasible: int
    relaxed: int
    limited: int
    worst_iterations: int

@final
class Reference:
    """The ball's position, velocity and the heading over time, from rest at the origin."""

    @staticmethod
    def line(speed: float, max_accel: float, *, direction: float = 0.0, heading: float = 0.0) -> Reference: ...
    @staticmethod
    def circle(
        radius: float, speed: float, max_accel: float, *, direction: float = 0.0, heading: float = 0.0
    ) -> Reference: ...
    @staticmethod
    def figure8(
        size: float, speed: float, max_accel: float, *, direction: float = 0.0, heading: float = 0.0
    ) -> Reference: ...
    @staticmethod
    def waypoints(
        points: npt.ArrayLike, max_speed: float, max_accel: float, *, heading: float = 0.0
    ) -> Reference: ...
    @staticmethod
    def velocity(
        commands: npt.ArrayLike | Callable[[float], npt.ArrayLike],
        max_speed: float,
        max_accel: float,
        *,
        max_heading_accel: float = 4.0,
        heading: float = 0.0,
        period: float | None = None,
        duration: float | None = None,
    ) -> Reference: ...
    def at(self, t: float) -> _Target: ...

@final
class Mpc:
    """Linear model-predictive control of a physical ballbot within torque and lean limits."""

    def __new__(
        cls,
        model: Ballbot,
        *,
        horizon: int,
        period: float,
        q: npt.ArrayLike,
        r: npt.ArrayLike,
        torque_limit: float,
        max_lean: float = 0.35,
        max_iterations: int = 1000,
        reference: Reference | None = None,
        origin: tuple[float, float] | None = None,
        heading: float = 0.0,
        inner: npt.ArrayLike | None = None,
    ) -> Mpc: ...
    def solve(self, t: float, x: npt.ArrayLike) -> Literal["optimal", "infeasible", "iteration_limit"]: ...
    @property
    def plan(self) -> _FloatArray: ...
    @property
    def stats(self) -> _MpcStats: ...

@final
class StateFeedback:
    """State feedback ``u = u_ref - K (x - x_ref)``."""

    def __new__(
        cls,
        gain: npt.ArrayLike,
        x_ref: npt.ArrayLike | None = None,
        u_ref: npt.ArrayLike | None = None,
        *,
        wrapped: int | None = None,
    ) -> StateFeedback: ...
    @property
    def gain(self) -> _FloatArray: ...
    @property
    def x_ref(self) -> _FloatArray: ...
    @property
    def u_ref(self) -> _FloatArray: ...
    @property
    def wrapped(self) -> int | None: ...
    def update(self, t: float, dt: float, x: npt.ArrayLike) -> _FloatArray: ...
    def reset(self) -> None: ...

@final
class PidGains:
    """Gains and limits of one PID axis."""

    def __new__(
        cls,
        kp: float,
        ki: float = 0.0,
        kd: float = 0.0,
        *,
        derivative_filter: float = 0.0,
        output_limit: float = ...,
    ) -> PidGains: ...
    @property
    def kp(self) -> float: ...
    @property
    def ki(self) -> float: ...
    @property
    def kd(self) -> float: ...
    @property
    def derivative_filter(self) -> float: ...
    @property
    def output_limit(self) -> float: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]

@final
class BallbotPid:
    """The ballbot's PID balance controller with its wheel mixer."""

    def __new__(cls, model: Ballbot | ThesisBallbot, tilt: PidGains, heading: PidGains) -> BallbotPid: ...
    @staticmethod
    def pole_placement(
        model: Ballbot | ThesisBallbot, tilt_bandwidth: float, heading_bandwidth: float
    ) -> BallbotPid: ...
    @staticmethod
    def position_hold(
        model: Ballbot | ThesisBallbot,
        tilt_bandwidth: float,
        heading_bandwidth: float,
        position_bandwidth: float,
        max_lean: float,
    ) -> BallbotPid: ...
    @property
    def tilt_x(self) -> PidGains: ...
    @property
    def tilt_y(self) -> PidGains: ...
    @property
    def heading(self) -> PidGains: ...
    @property
    def position(self) -> tuple[PidGains, PidGains] | None: ...
    @property
    def heading_target(self) -> float: ...
    @heading_target.setter
    def heading_target(self, value: float) -> None: ...
    @property
    def position_target(self) -> tuple[float, float] | None: ...
    @position_target.setter
    def position_target(self, value: tuple[float, float]) -> None: ...
    @property
    def mixer(self) -> _FloatArray: ...
    def update(self, t: float, dt: float, x: npt.ArrayLike) -> _FloatArray: ...
    def reset(self) -> None: ...
