"""Gymnasium environments: keep the ballbot upright and near where it started
(``ballbot/Balance-v0``), or upright at a commanded velocity
(``ballbot/Velocity-v0``, :class:`VelocityEnv`, described at the end).

Importing this module registers both with Gymnasium;
``import ballbot`` alone does not (Gymnasium is an optional dependency), so
``gymnasium.make("ballbot/Balance-v0")`` without it fails with Gymnasium's
``UnregisteredEnv`` error (namespace ``ballbot`` not found). Either import
this module first::

    import gymnasium as gym
    import ballbot.envs  # registers ballbot/Balance-v0

    env = gym.make("ballbot/Balance-v0")

or name it in the id, in Gymnasium's ``"module:env_id"`` form, which imports
the module before looking the id up:
``gym.make("ballbot.envs:ballbot/Balance-v0")``.

``gymnasium.make("ballbot/Balance-v0")`` gives a :class:`BalanceEnv`,
``gymnasium.make_vec("ballbot/Balance-v0", num_envs=n,
vectorization_mode="vector_entry_point")`` (after the same import, or with
the same ``"ballbot.envs:ballbot/Balance-v0"`` id) a
:class:`BalanceVectorEnv` that steps all ``n`` robots in one call to
:meth:`ballbot.EpisodeBatch.step`: the actions' clipping, the RK4 substeps
on the batch engine (or the sensors' stepping), the observations, rewards,
terminations, truncations and auto-resets are computed in Rust, with no
Python loop over robots. Both environments run on it, so a robot's episode
in the vector environment is bit for bit the single environment's from the
same state and actions.

The task (both environments):

- **Observation** (``observation="true"``, the default): the state ``(x,
  y, psi_x, psi_y, psi_z, x_dot, y_dot, psi_x_dot, psi_y_dot, psi_z_dot)``
  (m, rad, m/s, rad/s), with the heading ``psi_z`` wrapped to ``[-pi, pi]``.
  Bounds: ``|x|, |y| <= arena`` (m), ``|psi_x|, |psi_y| <= pi/2``, ``|psi_z|
  <= pi``, ball speeds ``<= 5`` m/s, tilt rates ``<= 10`` rad/s, heading
  rate ``<= 50`` rad/s.
- **Observation** (``observation="sensors"``): what the robot's firmware
  reads, ``6 + wheels`` numbers: the gyro (3, rad/s, body axes) and the
  accelerometer (3, m/s^2, ``+g`` up at rest) of the last IMU reading
  delivered, then each wheel's speed (rad/s) from the last two encoder
  readings' count difference over their interval (zeros before the
  second). The sensors are ``imu`` (a :class:`ballbot.Imu`; default at the
  body's centre of mass with the Xsens MTi-200's noise densities,
  1.961e-4 rad/s/sqrt(Hz) and 8.337e-4 m/s^2/sqrt(Hz)) and ``encoders`` (a
  :class:`ballbot.Encoders`; default the robot file's, see
  :meth:`ballbot.Encoders.from_robot`, or 16384 counts a turn with
  ``model``), read at the control rate unless their ``rate`` says
  otherwise, on the RK4 substeps. Their noise is seeded by the environment's
  generator at every (re)start, so ``reset(seed=...)`` reproduces it
  (``options={"noise_seed": s}`` sets it: an integer, or one per robot for
  the vector environment). Bounds: the gyro's ``+-2000`` deg/s
  (34.9 rad/s), the accelerometer's ``+-16 g``, the wheel speeds the state
  bounds give at the upright; readings beyond are clipped, as a sensor
  saturates. The state stays the environment's own: the reward, the
  termination and ``info`` come from it.
- **Action**: the wheel torques (one per wheel of the robot: 4 for the
  default ``robot="thesis"``, 3 for ``"kugle"``) as fractions of
  ``max_torque`` (default: the robot file's peak wheel torque), in
  ``[-1, 1]`` (clipped); the torque on wheel ``i`` is
  ``action[i] * max_torque`` N m, held for one control period.
- **Reward** per step: ``1 - (tilt / max_tilt)^2 - 0.5 (d / arena)^2 -
  0.1 mean(action^2)``, with ``tilt`` the body's angle from the vertical
  and ``d`` the ball's distance from the start: staying upright, near the
  start, with little torque.
- **Termination**: a fall (``tilt > max_tilt``), or the state leaving the
  observation bounds (the terminal observation is then clipped to them).
- **Truncation**: after ``max_episode_seconds`` of simulated time.
- **Reset**: upright at the origin, at rest, with ``psi_x`` and ``psi_y``
  drawn uniformly from ``[-initial_tilt, initial_tilt]`` by the seeded
  generator; ``options={"state": x0}`` starts from a given state instead
  (shape ``(10,)``, or ``(num_envs, 10)`` for the vector environment). The
  vector environment's automatic restarts draw their tilts and noise seeds
  in Rust from a generator seeded by the environment's at ``reset``, by the
  robot's index and its count of restarts: ``reset(seed=...)`` reproduces
  them too.

Each control period of ``1 / control_rate`` s is integrated by ``substeps``
RK4 steps.

Rendering: ``render_mode="rgb_array"`` (or None, the default, for none)
makes ``render()`` return side and top views of the robot (ball, body,
wheels at their azimuths; see :mod:`ballbot.render`) as an ``(H, W, 3)``
uint8 array, drawn with matplotlib (``pip install 'ballbot[render]'``); the
vector environment returns a tuple of them, one per robot.
``gymnasium.wrappers.RecordVideo`` records them at ``render_fps =
control_rate``.

``ballbot/Velocity-v0`` (:class:`VelocityEnv`) is the motion task: the same
robot, actions, substeps and falls, with a velocity command for the ball
drawn uniformly from the disc of radius ``max_speed`` (m/s) at the reset
and every ``command_seconds`` after it, by the seeded generator.

- **Observation**: the state without the position, ``(psi_x, psi_y, psi_z,
  x_dot, y_dot, psi_x_dot, psi_y_dot, psi_z_dot)`` (the heading wrapped),
  then the command ``(vx, vy)``: 10 numbers. Bounds as above, the
  command's ``max_speed``.
- **Reward** per step: ``1 - (tilt / max_tilt)^2 - |v - v_cmd|^2 /
  max_speed^2 - 0.1 mean(action^2)``, ``v`` the ball's velocity: upright, at
  the commanded velocity, with little torque.
- **Termination**: a fall, or a rate beyond its bound; the ball may go
  anywhere. ``info`` has the tilt, the time and the command.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt

try:
    import gymnasium as gym
except ImportError as _missing:  # an optional dependency of the package
    raise ImportError("ballbot.envs needs Gymnasium: pip install 'ballbot[gym]'") from _missing
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ballbot import render as _render
from ballbot._ballbot import Ballbot, Encoders, EpisodeBatch, Imu, robot as _robot

__all__ = ["ENV_ID", "OBSERVATIONS", "RENDER_MODES", "VELOCITY_ENV_ID", "BalanceEnv", "BalanceVectorEnv", "VelocityEnv"]

#: The registered environment id.
ENV_ID = "ballbot/Balance-v0"

#: The velocity-command environment's id.
VELOCITY_ENV_ID = "ballbot/Velocity-v0"

_FloatArray = npt.NDArray[np.float64]
_BoolArray = npt.NDArray[np.bool_]
_Frame = npt.NDArray[np.uint8]

#: The render modes of both environments.
RENDER_MODES = ["rgb_array"]

#: What the environments observe: the true state, or the sensors' readings.
OBSERVATIONS = ["true", "sensors"]

def _default_imu() -> Imu:
    """An IMU at the body's centre of mass with the Xsens MTi-200's white
    noise densities."""
    return Imu(gyro_noise_density=1.961e-4, accel_noise_density=8.337e-4)


def _real_array(value: Any, name: str, shape: tuple[int, ...]) -> _FloatArray:
    """``value`` as a new float64 array of ``shape``: TypeError for anything
    but booleans, integers and floats, ValueError for another shape."""
    a = np.asarray(value)
    if a.dtype.kind not in "biuf":
        raise TypeError(f"{name} must be a real array, got dtype {a.dtype}")
    if a.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {a.shape}")
    return np.array(a, dtype=np.float64, order="C")


class _Task:
    """The task on ``size`` robots at once: its checked settings, spaces and
    the :class:`ballbot.EpisodeBatch` that steps them (actions, plant,
    sensors, observations, rewards, ends and, with ``autoreset``, restarts
    in Rust)."""

    def __init__(
        self,
        size: int,
        model: Ballbot | None,
        robot: str | None,
        control_rate: float,
        substeps: int,
        max_torque: float | None,
        max_tilt: float,
        arena: float,
        initial_tilt: float,
        max_episode_seconds: float,
        render_mode: str | None,
        observation: str,
        imu: Imu | None,
        encoders: Encoders | None,
        autoreset: bool = False,
        max_speed: float | None = None,
    ) -> None:
        if model is not None and robot is not None:
            raise ValueError("give model or robot, not both")
        if observation not in OBSERVATIONS:
            raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
        if observation == "true" and (imu is not None or encoders is not None):
            raise ValueError('imu and encoders are read with observation="sensors" only')
        if model is None:
            name = "thesis" if robot is None else robot
            model = Ballbot.from_robot(name)
            if max_torque is None:
                max_torque = float(_robot(name)["torque_limit"])
            if encoders is None and observation == "sensors":
                encoders = Encoders.from_robot(name)
        elif max_torque is None:
            raise ValueError("max_torque is needed with model (without one it is the robot file's torque limit)")
        checks = {
            "control_rate": control_rate,
            "max_torque": max_torque,
            "max_tilt": max_tilt,
            "arena": arena,
            "max_episode_seconds": max_episode_seconds,
        }
        for name, value in checks.items():
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        if not (0 <= initial_tilt < max_tilt):
            raise ValueError(f"initial_tilt must lie in [0, max_tilt = {max_tilt}), got {initial_tilt}")
        if not max_tilt < math.pi / 2:
            raise ValueError(f"max_tilt must be below pi/2, got {max_tilt}")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ValueError(f"substeps must be an integer of at least 1, got {substeps!r}")
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ValueError(f"render_mode must be None or one of {RENDER_MODES}, got {render_mode!r}")
        if render_mode is not None:
            _render._matplotlib()  # ImportError now, saying how to install it, not at the first frame
        self.model = model
        self.size = size
        self.states = model.STATE_SIZE
        self.inputs = model.INPUT_SIZE
        self.h = 1.0 / control_rate / substeps
        self.period = 1.0 / control_rate
        self.max_torque = max_torque
        self.initial_tilt = initial_tilt
        self.arena = arena
        # At most the batch's counter (an episode of 2**64 steps never ends).
        self.max_steps = max(1, min(round(max_episode_seconds * control_rate), 2**64 - 1))
        self.sensed = observation == "sensors"
        sensors: dict[str, Any] = {}
        if self.sensed:
            sensors = {"imu": _default_imu() if imu is None else imu, "encoders": Encoders() if encoders is None else encoders}
        self.batch = EpisodeBatch(
            model,
            size,
            dt=self.h,
            steps=substeps,
            max_torque=max_torque,
            max_tilt=max_tilt,
            arena=arena,
            initial_tilt=initial_tilt,
            max_steps=self.max_steps,
            goal="balance" if max_speed is None else "velocity",
            max_speed=max_speed,
            autoreset=autoreset,
            **sensors,
        )
        high = self.batch.observation_high
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.inputs,), dtype=np.float64)
        self.observation_space = spaces.Box(-high, high, dtype=np.float64)

    def noise_seeds(self, rng: np.random.Generator, n: int, options: dict[str, Any] | None) -> list[int]:
        """The sensors' noise seeds of ``n`` robots starting: from
        ``options["noise_seed"]`` if given, else drawn from ``rng``."""
        if options is not None and "noise_seed" in options:
            given = np.asarray(options["noise_seed"])
            if given.dtype.kind not in "iu":
                raise TypeError(f"options['noise_seed'] must be integers, got dtype {given.dtype}")
            if given.shape != (() if n == 1 else (n,)):
                raise ValueError(f"options['noise_seed'] must have shape {() if n == 1 else (n,)}, got {given.shape}")
            if np.any(given < 0):
                raise ValueError("options['noise_seed'] must be whole numbers from 0 to 2**64 - 1")
            return [int(v) for v in given.reshape(n)]
        return [int(v) for v in rng.integers(0, 2**64, size=n, dtype=np.uint64)]

    def reset(self, rng: np.random.Generator, options: dict[str, Any] | None) -> _FloatArray:
        """Starts every robot: at ``options["state"]`` or random tilts, the
        sensors' noise and the later restarts seeded from ``rng``; the
        first observations."""
        n = self.size
        if options is not None and "state" in options:
            states = _real_array(options["state"], "options['state']", (self.states,) if n == 1 else (n, self.states))
            states = states.reshape(n, self.states)
        else:
            states = np.zeros((n, self.states))
            tilts = [self.model.STATE_NAMES.index(name) for name in ("psi_x", "psi_y")]
            states[:, tilts] = rng.uniform(-self.initial_tilt, self.initial_tilt, size=(n, 2))
        seeds = self.noise_seeds(rng, n, options) if self.sensed else None
        restarts = int(rng.integers(0, 2**64, dtype=np.uint64))
        return self.batch.reset(states, seed=restarts, noise_seeds=seeds)

    def step(self, action: Any) -> tuple[_FloatArray, _FloatArray, _BoolArray, _BoolArray]:
        """One control period of every robot: observations, rewards,
        terminations, truncations."""
        n, m = self.size, self.inputs
        a = _real_array(action, "action", (m,) if n == 1 else (n, m))
        obs, reward, terminated, truncated = self.batch.step(a.reshape(n, m))
        return obs, reward, terminated, truncated

    def frames(self) -> list[_Frame]:
        """The pictures of the robots."""
        return [_render.draw(self.model, row, arena=self.arena) for row in self.batch.states]


class BalanceEnv(gym.Env[_FloatArray, _FloatArray]):
    """``ballbot/Balance-v0``: balance one ballbot (see the module docstring).

    Args:
        model: the robot, a :class:`ballbot.Ballbot` (then ``max_torque`` is
            needed); or
        robot: the name of a robot of :func:`ballbot.robots` or the path of
            a robot file (default ``"thesis"``), simulated as
            ``Ballbot.from_robot(robot)``.
        control_rate: actions per second (Hz).
        substeps: RK4 steps per action.
        max_torque: wheel torque at ``action = 1`` (N m); default the robot
            file's torque limit.
        max_tilt: tilt that counts as a fall (rad).
        arena: half-width of the square the ball must stay in (m).
        initial_tilt: largest initial ``|psi_x|``, ``|psi_y|`` (rad).
        max_episode_seconds: simulated time before truncation (s).
        render_mode: None (no rendering) or ``"rgb_array"``.
        observation: ``"true"`` (the state) or ``"sensors"`` (the IMU's and
            the encoders' readings; see the module docstring).
        imu: the IMU of ``observation="sensors"`` (a :class:`ballbot.Imu`).
        encoders: its encoders (a :class:`ballbot.Encoders`).
    """

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 100.0}

    def __init__(
        self,
        model: Ballbot | None = None,
        *,
        robot: str | None = None,
        control_rate: float = 100.0,
        substeps: int = 10,
        max_torque: float | None = None,
        max_tilt: float = 0.35,
        arena: float = 2.0,
        initial_tilt: float = 0.05,
        max_episode_seconds: float = 10.0,
        render_mode: str | None = None,
        observation: str = "true",
        imu: Imu | None = None,
        encoders: Encoders | None = None,
    ) -> None:
        self._task = _Task(
            1,
            model,
            robot,
            control_rate,
            substeps,
            max_torque,
            max_tilt,
            arena,
            initial_tilt,
            max_episode_seconds,
            render_mode,
            observation,
            imu,
            encoders,
        )
        self.observation_space = self._task.observation_space
        self.action_space = self._task.action_space
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": control_rate}
        self._started = False

    @property
    def model(self) -> Ballbot:
        """The simulated robot."""
        return self._task.model

    @property
    def max_torque(self) -> float:
        """The wheel torque at ``action = 1`` (N m)."""
        return self._task.max_torque

    @property
    def state(self) -> _FloatArray:
        """The robot's true state ``(STATE_SIZE,)`` now, a copy."""
        return self._task.batch.states[0]

    def _info(self) -> dict[str, Any]:
        batch = self._task.batch
        return {"tilt": float(batch.tilts[0]), "time": int(batch.steps[0]) * self._task.period}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self._task.reset(self.np_random, options)
        self._started = True
        return obs[0], self._info()

    def step(self, action: _FloatArray) -> tuple[_FloatArray, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated = self._task.step(action)
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info()

    def render(self) -> _Frame | None:
        """The robot's side and top views ``(H, W, 3)`` uint8 in
        ``render_mode="rgb_array"``; None without a render mode."""
        if self.render_mode is None:
            return None
        if not self._started:
            raise RuntimeError("call reset() before render()")
        return self._task.frames()[0]


class BalanceVectorEnv(VectorEnv[_FloatArray, _FloatArray, npt.NDArray[Any]]):
    """``num_envs`` balancing ballbots stepped together by batch stepping.

    Takes the arguments of :class:`BalanceEnv` (with ``observation="sensors"``
    every robot's sensors are stepped in Rust with the states). Sub-environments reset
    automatically on the step after they end (``AutoresetMode.NEXT_STEP``):
    that step ignores their action and returns their new first observation
    with zero reward. Every step is one call into Rust
    (:class:`ballbot.EpisodeBatch`). Each robot's trajectory is bit-for-bit the one
    :class:`BalanceEnv` gives from the same state and actions.
    """

    metadata: dict[str, Any] = {
        "render_modes": RENDER_MODES,
        "render_fps": 100.0,
        "autoreset_mode": AutoresetMode.NEXT_STEP,
    }

    def __init__(
        self,
        num_envs: int = 1,
        model: Ballbot | None = None,
        *,
        robot: str | None = None,
        control_rate: float = 100.0,
        substeps: int = 10,
        max_torque: float | None = None,
        max_tilt: float = 0.35,
        arena: float = 2.0,
        initial_tilt: float = 0.05,
        max_episode_seconds: float = 10.0,
        render_mode: str | None = None,
        observation: str = "true",
        imu: Imu | None = None,
        encoders: Encoders | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs must be an integer of at least 1, got {num_envs!r}")
        self._task = _Task(
            num_envs,
            model,
            robot,
            control_rate,
            substeps,
            max_torque,
            max_tilt,
            arena,
            initial_tilt,
            max_episode_seconds,
            render_mode,
            observation,
            imu,
            encoders,
            autoreset=True,
        )
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": control_rate}
        self.single_observation_space = self._task.observation_space
        self.single_action_space = self._task.action_space
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._started = False

    @property
    def model(self) -> Ballbot:
        """The simulated robot."""
        return self._task.model

    @property
    def max_torque(self) -> float:
        """The wheel torque at ``action = 1`` (N m)."""
        return self._task.max_torque

    @property
    def states(self) -> _FloatArray:
        """Every robot's true state ``(num_envs, STATE_SIZE)`` now, a copy."""
        return self._task.batch.states

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_FloatArray, dict[str, Any]]:
        super().reset(seed=seed)
        obs = self._task.reset(self.np_random, options)
        self._started = True
        return obs, {}

    def step(
        self, actions: _FloatArray
    ) -> tuple[_FloatArray, npt.NDArray[Any], npt.NDArray[Any], npt.NDArray[Any], dict[str, Any]]:
        """Steps every robot; rewards, terminations and truncations are arrays ``(num_envs,)``."""
        if not self._started:
            raise RuntimeError("call reset() before step()")
        obs, reward, terminated, truncated = self._task.step(actions)
        return obs, reward, terminated, truncated, {}

    def render(self) -> tuple[_Frame, ...] | None:
        """Each robot's side and top views ``(H, W, 3)`` uint8, in order, in
        ``render_mode="rgb_array"``; None without a render mode."""
        if self.render_mode is None:
            return None
        if not self._started:
            raise RuntimeError("call reset() before render()")
        return tuple(self._task.frames())


class _VelocityTask(_Task):
    """The velocity task on ``size`` robots: the balance task's robot and
    actions, with a command per robot the observation and reward add."""

    def __init__(self, size: int, max_speed: float, command_seconds: float, **task: Any) -> None:
        for name, value in (("max_speed", max_speed), ("command_seconds", command_seconds)):
            if not (value > 0 and math.isfinite(value)):
                raise ValueError(f"{name} must be positive and finite, got {value}")
        super().__init__(size, **task, max_speed=max_speed)
        self.max_speed = max_speed
        self.command_steps = max(1, round(command_seconds * task["control_rate"]))

    def draw_commands(self, rng: np.random.Generator) -> None:
        """A command per robot, uniform on the disc of radius ``max_speed``."""
        radius = self.max_speed * np.sqrt(rng.uniform(0.0, 1.0, size=self.size))
        angle = rng.uniform(-np.pi, np.pi, size=self.size)
        self.batch.set_commands(np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1))


class VelocityEnv(BalanceEnv):
    """``ballbot/Velocity-v0``: balance one ballbot at a random commanded
    velocity (see the module docstring).

    Takes :class:`BalanceEnv`'s arguments but ``arena`` (the ball may go
    anywhere; the render shows ``arena`` m about the origin) and
    ``observation`` (the true state), and:

    Args:
        max_speed: the largest commanded speed (m/s).
        command_seconds: how long each command holds (s).
    """

    def __init__(
        self,
        model: Ballbot | None = None,
        *,
        robot: str | None = None,
        control_rate: float = 100.0,
        substeps: int = 10,
        max_torque: float | None = None,
        max_tilt: float = 0.35,
        arena: float = 10.0,
        initial_tilt: float = 0.05,
        max_episode_seconds: float = 20.0,
        render_mode: str | None = None,
        max_speed: float = 0.5,
        command_seconds: float = 4.0,
    ) -> None:
        self._task = _VelocityTask(
            1,
            max_speed,
            command_seconds,
            model=model,
            robot=robot,
            control_rate=control_rate,
            substeps=substeps,
            max_torque=max_torque,
            max_tilt=max_tilt,
            arena=arena,
            initial_tilt=initial_tilt,
            max_episode_seconds=max_episode_seconds,
            render_mode=render_mode,
            observation="true",
            imu=None,
            encoders=None,
        )
        self.observation_space = self._task.observation_space
        self.action_space = self._task.action_space
        self.render_mode = render_mode
        self.metadata = {**type(self).metadata, "render_fps": control_rate}
        self._started = False

    @property
    def command(self) -> _FloatArray:
        """The velocity commanded now (m/s)."""
        return np.asarray(self._task.batch.commands[0])

    @property
    def _velocity_task(self) -> _VelocityTask:
        assert isinstance(self._task, _VelocityTask)
        return self._task

    def _info(self) -> dict[str, Any]:
        return {**super()._info(), "command": self.command}

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[_FloatArray, dict[str, Any]]:
        gym.Env.reset(self, seed=seed)
        task = self._velocity_task
        task.reset(self.np_random, options)
        task.draw_commands(self.np_random)
        self._started = True
        return task.batch.observations()[0], self._info()

    def step(self, action: _FloatArray) -> tuple[_FloatArray, float, bool, bool, dict[str, Any]]:
        if not self._started:
            raise RuntimeError("call reset() before step()")
        task = self._velocity_task
        # The reward of the command the step was taken under; then the next.
        obs, reward, terminated, truncated = task.step(action)
        if int(task.batch.steps[0]) % task.command_steps == 0:
            task.draw_commands(self.np_random)
            obs = task.batch.observations()
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._info()


if VELOCITY_ENV_ID not in gym.registry:
    gym.register(id=VELOCITY_ENV_ID, entry_point="ballbot.envs:VelocityEnv")

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="ballbot.envs:BalanceEnv",
        vector_entry_point="ballbot.envs:BalanceVectorEnv",
    )
