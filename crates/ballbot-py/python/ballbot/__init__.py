"""Fast simulation of ball-balancing robots driven by three to six omniwheels.

The models, integrators and controllers are the Rust core's (``ballbot-core``),
called on numpy arrays:

>>> import numpy as np, ballbot
>>> robot = ballbot.Ballbot(body_mass=12.0)           # keyword parameters, SI units
>>> A, B = robot.linearize()                          # at the upright
>>> K, _ = ballbot.lqr(A, B, np.eye(10), np.eye(robot.INPUT_SIZE))
>>> x0 = np.zeros(10); x0[3] = 0.05                   # tilted by 0.05 rad
>>> times, states, torques, outcome = robot.simulate(x0, 5.0, ballbot.StateFeedback(K))

``ballbot.robots()`` lists the robots shipped as robot files (the thesis's
four-wheel robot, published three-wheel ones); ``Ballbot.from_robot("kugle")``
builds one, whose ``INPUT_SIZE`` and array shapes follow its wheel count.
``ThesisBallbot`` is the thesis's own model and ``Cart`` the two-wheeled
cart; ``run_scenario(path, log=...)`` runs a scenario file exactly as the
``ballbot run`` command does, and ``Scenario.load("lqr").with_overrides(
{"model.params.body_mass": 12.0}).run()`` runs it with numbers changed by
path (``.plan()`` resolves it without running); ``run_batch(plans)`` runs
many plans at once on the closed-loop batch engine, each summary as its
plan alone gives it; ``sweep("roa-lqr-kugle", "roa.parquet")`` runs a sweep
file's cases (a region of attraction, a Monte Carlo study) the same way,
as ``ballbot sweep`` does, or on Ray with ``engine="ray"``
(``ballbot.sweeps``, ``docs/sweeps.md``). ``simulate(..., imu=ballbot.Imu(...),
encoders=ballbot.Encoders(...), estimator=ballbot.Kalman())`` reads the
robot through its sensors and has the controller read the estimate, as a
scenario's ``[sensors]`` and ``[estimator]`` do (``docs/python.md``).
``import ballbot.envs``
registers the Gymnasium environment ``ballbot/Balance-v0`` (``import
ballbot`` does not): import it before ``gymnasium.make("ballbot/Balance-v0")``,
or use the id ``"ballbot.envs:ballbot/Balance-v0"``, which makes Gymnasium
import it. ``step_batch`` and ``run_batch`` run in the widest vector instructions the CPU
has (``simd()`` says which, so its result depends on the machine; the
environment variable ``BALLBOT_SIMD``, read at import, forces a narrower
one).

Errors: bad arguments raise ``ValueError`` (wrong shape or value, naming
the argument; also an array another thread's call is writing) or
``TypeError`` (wrong type or dtype); a failed integration raises
``IntegrationError``; a malformed scenario file ``ScenarioError`` (a
``ValueError`` with the file's ``path``, ``line``, ``column``); a record too large for the process ``MemoryError``.
Ctrl-C during a long call raises ``KeyboardInterrupt`` within milliseconds.
"""

from importlib.metadata import PackageNotFoundError, version

from ballbot._ballbot import (
    Ballbot,
    BallbotPid,
    Cart,
    Complementary,
    DcMotor,
    Encoders,
    EpisodeBatch,
    Imu,
    IntegrationError,
    Kalman,
    Mpc,
    Outcome,
    PidGains,
    Plan,
    Reference,
    Scenario,
    ScenarioError,
    SensorBatch,
    StateFeedback,
    ThesisBallbot,
    dlqr,
    lqr,
    read_log,
    robot,
    robots,
    Sweep,
    SweepJob,
    run_batch,
    run_scenario,
    simd,
)
from ballbot.sweeps import sweep

try:
    __version__ = version("ballbot")
except PackageNotFoundError:  # imported from a source tree, not installed
    __version__ = "unknown"

__all__ = [
    "Ballbot",
    "BallbotPid",
    "Cart",
    "Complementary",
    "DcMotor",
    "Encoders",
    "EpisodeBatch",
    "Imu",
    "IntegrationError",
    "Kalman",
    "Mpc",
    "Outcome",
    "PidGains",
    "Plan",
    "Reference",
    "Scenario",
    "ScenarioError",
    "SensorBatch",
    "StateFeedback",
    "ThesisBallbot",
    "dlqr",
    "lqr",
    "read_log",
    "robot",
    "robots",
    "run_batch",
    "run_scenario",
    "simd",
    "sweep",
    "Sweep",
    "SweepJob",
]
