"""The Python API gives the Rust core's numbers, bit for bit.

The expected values come from ``examples/reference.rs``, which calls
``ballbot-core`` directly; the Python side goes through the extension's
keyword parameters, array conversions, run settings and recording. Every
comparison is exact: both sides run the same IEEE arithmetic, so any
difference is a bug in the glue (a swapped parameter, a different period,
a lost sample).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import ballbot
from conftest import assert_bits_equal, rust_reference

#: Every parameter away from its default, so a mis-wired keyword shows.
PARAMS = {
    "ball_radius": 0.24,
    "ball_mass": 1.7,
    "ball_inertia_factor": 0.6,
    "body_mass": 11.0,
    "body_com_height": 0.7,
    "body_inertia_x": 0.3,
    "body_inertia_y": 0.28,
    "body_inertia_z": 0.12,
    "wheel_radius": 0.04,
    "wheel_mass": 0.07,
    "wheel_spin_inertia": 2.5e-4,
    "wheel_transverse_inertia": 3e-5,
    "contact_zenith": 0.7,
    "gravity": 9.8,
}
#: Wheel sets (deg): the default (the thesis's four wheels, given as None)
#: and an irregular three-wheel one, whose arrays are one torque shorter.
WHEEL_SETS: dict[str, list[float] | None] = {"default": None, "three irregular": [0.0, 100.0, 230.0]}
DT = 2e-3
Q = np.diag([1.0, 1.0, 10.0, 10.0, 1.0, 0.5, 0.5, 1.0, 1.0, 0.1])
X0 = [0.1, -0.2, 0.08, -0.06, 0.3, 0.0, 0.1, 0.0, -0.2, 0.0]

#: Closed-loop runs: keyword arguments of ``simulate`` plus the controller.
RUNS: list[dict[str, Any]] = [
    # LQR at 200 Hz, five RK4 steps per period, saturating.
    {"controller": "lqr", "control_rate": 200.0, "dt": 1e-3, "t_final": 2.0, "torque_limit": 0.3, "max_tilt": 0.8},
    # PID by pole placement at 100 Hz, ten steps per period.
    {
        "controller": "pole_placement",
        "bandwidths": [20.0, 5.0],
        "control_rate": 100.0,
        "dt": 1e-3,
        "t_final": 1.5,
        "torque_limit": 3.0,
        "max_tilt": 1.0,
    },
    # Position-holding PID, one RK4 step per period (dt left out).
    {
        "controller": "position_hold",
        "bandwidths": [15.0, 4.0, 1.5, 0.15],
        "control_rate": 250.0,
        "t_final": 3.0,
        "torque_limit": 5.0,
        "max_tilt": 1.0,
    },
    # LQR with the adaptive integrator.
    {
        "controller": "lqr",
        "control_rate": 50.0,
        "method": "rk45",
        "rtol": 1e-8,
        "atol": 1e-10,
        "t_final": 1.0,
        "torque_limit": 10.0,
        "max_tilt": 1.0,
    },
    # Too weak to recover: falls.
    {"controller": "lqr", "control_rate": 100.0, "dt": 1e-3, "t_final": 3.0, "torque_limit": 0.02, "max_tilt": 0.3},
]


def _rust_run_spec(run: dict[str, Any]) -> dict[str, Any]:
    spec = {key: run[key] for key in ("controller", "control_rate", "t_final", "torque_limit", "max_tilt")}
    spec["x0"] = X0
    spec["bandwidths"] = run.get("bandwidths", [])
    if run.get("method") == "rk45":
        spec.update(rtol=run["rtol"], atol=run["atol"])
    else:
        spec["substeps"] = round(1.0 / run["control_rate"] / run["dt"]) if "dt" in run else 1
    return spec


def weights(wheels: int) -> np.ndarray:
    """The LQR input weight ``R`` for ``wheels`` torques."""
    return np.diag([1.0, 2.0] * wheels)[:wheels, :wheels]


@pytest.fixture(scope="module", params=list(WHEEL_SETS))
def wheel_set(request: pytest.FixtureRequest) -> list[float] | None:
    degrees: list[float] | None = WHEEL_SETS[request.param]
    return degrees


@pytest.fixture(scope="module")
def robot(wheel_set: list[float] | None) -> ballbot.Ballbot:
    if wheel_set is None:
        return ballbot.Ballbot(**PARAMS)
    return ballbot.Ballbot(**PARAMS, wheel_azimuths_deg=wheel_set)


@pytest.fixture(scope="module")
def cases(robot: ballbot.Ballbot, wheel_set: list[float] | None) -> dict[str, Any]:
    rng = np.random.default_rng(7)
    scale = np.array([1.0, 1.0, 0.3, 0.3, 3.0, 0.5, 0.5, 1.0, 1.0, 2.0])
    states = rng.uniform(-1.0, 1.0, size=(12, 10)) * scale
    torques = rng.uniform(-0.5, 0.5, size=(12, robot.INPUT_SIZE))
    request: dict[str, Any] = {
        "params": PARAMS,
        "dt": DT,
        "states": states.tolist(),
        "torques": torques.tolist(),
        "Q": Q.tolist(),
        "R": weights(robot.INPUT_SIZE).tolist(),
        "runs": [_rust_run_spec(run) for run in RUNS],
    }
    # Left out for the default: the reference then uses the thesis's set,
    # which checks the keyword's default too.
    if wheel_set is not None:
        request["wheel_azimuths_deg"] = wheel_set
    return {"states": states, "torques": torques, "rust": rust_reference(request)}


def test_every_parameter_differs_from_its_default() -> None:
    defaults = ballbot.Ballbot().params
    assert defaults.keys() == PARAMS.keys()
    assert all(defaults[k] != v for k, v in PARAMS.items())
    assert ballbot.Ballbot(**PARAMS).params == PARAMS


def test_pointwise_quantities(robot: ballbot.Ballbot, cases: dict[str, Any]) -> None:
    rust = cases["rust"]
    for i, (x, tau) in enumerate(zip(cases["states"], cases["torques"])):
        assert_bits_equal(robot.derivative(x, tau), rust["derivative"][i], f"derivative {i}")
        assert_bits_equal(robot.step(x, tau, DT), rust["rk4"][i], f"rk4 {i}")
        assert_bits_equal(robot.step(x, tau, DT, "rk45"), rust["rk45"][i], f"rk45 {i}")
        a, b = robot.linearize(x, tau)
        assert_bits_equal(a, rust["A"][i], f"A {i}")
        assert_bits_equal(b, rust["B"][i], f"B {i}")
        assert_bits_equal(robot.energy(x), rust["energy"][i], f"energy {i}")
        assert_bits_equal(robot.wheel_speeds(x), rust["wheel_speeds"][i], f"wheel speeds {i}")
        assert_bits_equal(robot.tilt(x), rust["tilt"][i], f"tilt {i}")
    assert_bits_equal(robot.tilt(cases["states"]), rust["tilt"], "batch tilt")


def at_origin(robot: ballbot.Ballbot) -> tuple[np.ndarray, np.ndarray]:
    """The Jacobians at the origin, where the reference takes them: an
    arithmetic check (for the irregular wheel set the origin is no
    equilibrium, so it is given explicitly)."""
    return robot.linearize(np.zeros(robot.STATE_SIZE), np.zeros(robot.INPUT_SIZE))


def test_lqr_gain(robot: ballbot.Ballbot, cases: dict[str, Any]) -> None:
    a, b = at_origin(robot)
    k, s = ballbot.lqr(a, b, Q, weights(robot.INPUT_SIZE))
    assert_bits_equal(k, cases["rust"]["K"], "K")
    assert_bits_equal(s, cases["rust"]["S"], "S")


def _controller(robot: ballbot.Ballbot, run: dict[str, Any]) -> ballbot.StateFeedback | ballbot.BallbotPid:
    if run["controller"] == "lqr":
        a, b = at_origin(robot)
        return ballbot.StateFeedback(ballbot.lqr(a, b, Q, weights(robot.INPUT_SIZE))[0])
    if run["controller"] == "pole_placement":
        return ballbot.BallbotPid.pole_placement(robot, *run["bandwidths"])
    return ballbot.BallbotPid.position_hold(robot, *run["bandwidths"])


@pytest.mark.parametrize("index", range(len(RUNS)))
def test_closed_loop_runs(robot: ballbot.Ballbot, cases: dict[str, Any], index: int) -> None:
    run = RUNS[index]
    expected = cases["rust"]["runs"][index]
    options = {k: v for k, v in run.items() if k not in ("controller", "bandwidths", "t_final")}
    times, states, torques, outcome = robot.simulate(X0, run["t_final"], _controller(robot, run), **options)
    assert_bits_equal(times, expected["times"], "times")
    assert_bits_equal(states, expected["states"], "states")
    assert_bits_equal(torques, expected["torques"], "torques")
    assert outcome.kind == expected["outcome"]["kind"]
    assert_bits_equal(outcome.t, expected["outcome"]["t"], "outcome time")
    if outcome.tilt is None:
        assert expected["outcome"]["tilt"] is None
    else:
        assert_bits_equal(outcome.tilt, expected["outcome"]["tilt"], "outcome tilt")


def test_runs_cover_completion_and_a_fall(cases: dict[str, Any], wheel_set: list[float] | None) -> None:
    kinds = [run["outcome"]["kind"] for run in cases["rust"]["runs"]]
    assert "completed" in kinds and kinds[-1] == "fell"
    if wheel_set is None:
        # The runs were chosen on the default robot: every one but the weak last completes.
        assert kinds == ["completed"] * 4 + ["fell"]
    # The saturating LQR run really saturates.
    assert np.max(np.abs(cases["rust"]["runs"][0]["torques"])) == RUNS[0]["torque_limit"]


def test_python_controller_equals_native_state_feedback(robot: ballbot.Ballbot) -> None:
    """A Python callable doing the core's arithmetic in the core's order gives
    the same trajectory as the native controller: the callback path loses
    and adds nothing."""
    a, b = at_origin(robot)
    wheels = robot.INPUT_SIZE
    gain = ballbot.lqr(a, b, Q, weights(wheels))[0].tolist()

    def feedback(t: float, x: np.ndarray) -> list[float]:
        u = [0.0] * wheels
        for i in range(wheels):
            for j in range(10):
                u[i] -= gain[i][j] * (float(x[j]) - 0.0)
        return u

    settings: dict[str, Any] = {"control_rate": 200.0, "dt": 1e-3, "torque_limit": 0.3}
    native = robot.simulate(X0, 1.0, ballbot.StateFeedback(np.array(gain)), **settings)
    python = robot.simulate(X0, 1.0, feedback, **settings)
    for n, p, what in zip(native[:3], python[:3], ("times", "states", "torques")):
        assert_bits_equal(p, n, what)
    assert python[3] == native[3]
