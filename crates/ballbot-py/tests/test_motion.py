"""Motion from Python: ``Reference`` keeps its limits along the whole
trajectory, ``Mpc`` plans within its torque limit, its plans are OSQP's
solutions of the problem written out in numpy, it balances or follows a
reference in ``simulate``, and bad arguments raise errors naming them."""

import sys
from pathlib import Path

import numpy as np
import pytest

import ballbot

KUGLE_LIMIT = ballbot.robot("kugle")["torque_limit"]
WEIGHTS = [10.0, 10.0, 1.0, 1.0, 10.0, 1.0, 1.0, 1.0, 1.0, 1.0]


def kugle() -> ballbot.Ballbot:
    return ballbot.Ballbot.from_robot("kugle")


def mpc(reference: ballbot.Reference | None = None, **kw: object) -> ballbot.Mpc:
    args: dict[str, object] = dict(horizon=20, period=0.02, q=WEIGHTS, r=[1.0, 1.0, 1.0],
                                   torque_limit=KUGLE_LIMIT, max_lean=0.3, reference=reference)
    args.update(kw)
    return ballbot.Mpc(kugle(), **args)  # type: ignore[arg-type]


def test_references_keep_their_limits_along_the_whole_trajectory() -> None:
    rng = np.random.default_rng(4)
    for _ in range(20):
        points = np.cumsum(rng.uniform(-2.0, 2.0, size=(5, 2)), axis=0)
        route = ballbot.Reference.waypoints(points, 0.8, 1.5)
        for t in np.linspace(0.0, 60.0, 3001):
            g = route.at(float(t))
            assert np.hypot(*g["velocity"]) <= 0.8 * (1 + 1e-9)
            assert np.hypot(*g["acceleration"]) <= 1.5 * (1 + 1e-9)
        # It ends at rest on the last waypoint.
        assert np.allclose(route.at(1e4)["position"], points[-1], atol=1e-9)
    eight = ballbot.Reference.figure8(1.5, 0.5, 1.0)
    speeds = [np.hypot(*eight.at(float(t))["velocity"]) for t in np.linspace(0, 40, 2001)]
    assert max(speeds) <= 0.5 * (1 + 1e-12) and speeds[-1] == pytest.approx(0.5)
    stick = ballbot.Reference.velocity([[0.0, 0.3, 0.0, 0.0], [2.0, 0.0, 0.3, 0.5]], 1.0, 1.0)
    assert stick.at(10.0)["velocity"] == pytest.approx([0.0, 0.3])
    assert stick.at(10.0)["heading_rate"] == pytest.approx(0.5)
    assert "figure8" in repr(eight)


def test_a_velocity_callback_gives_the_commands_of_its_changes() -> None:
    calls: list[float] = []

    def stick(t: float) -> tuple[float, float, float]:
        calls.append(t)
        return (0.3, 0.0, 0.0) if t < 2.0 else (0.0, 0.2, 0.5)

    live = ballbot.Reference.velocity(stick, 1.0, 1.0, period=0.5, duration=6.0)
    assert calls == [0.5 * k for k in range(13)]
    rows = ballbot.Reference.velocity([[0.0, 0.3, 0.0, 0.0], [2.0, 0.0, 0.2, 0.5]], 1.0, 1.0)
    for t in np.linspace(0.0, 10.0, 101):
        a, b = live.at(float(t)), rows.at(float(t))
        assert np.array_equal(a["position"], b["position"]) and a["heading"] == b["heading"]
    assert "2 callback" in repr(live)


def test_a_velocity_callback_that_fails_or_answers_badly_raises() -> None:
    def broken(t: float) -> tuple[float, float, float]:
        raise RuntimeError(f"stick unplugged at {t}")

    with pytest.raises(RuntimeError, match="stick unplugged at 0.0"):
        ballbot.Reference.velocity(broken, 1.0, 1.0, period=0.1, duration=1.0)
    with pytest.raises(ValueError, match="answer at t = 0.2"):
        ballbot.Reference.velocity(lambda t: [0.1, 0.0] if t > 0.15 else [0.0, 0.0, 0.0], 1.0, 1.0,
                                   period=0.1, duration=1.0)
    with pytest.raises(ValueError, match="speed within max_speed"):
        ballbot.Reference.velocity(lambda t: (2.0, 0.0, 0.0), 1.0, 1.0, period=0.1, duration=1.0)
    with pytest.raises(ValueError, match="more than 256 times"):
        ballbot.Reference.velocity(lambda t: (t / 100, 0.0, 0.0), 1.0, 1.0, period=0.01, duration=10.0)
    with pytest.raises(ValueError, match="calls of the callback"):
        ballbot.Reference.velocity(lambda t: (0, 0, 0), 1.0, 1.0, period=1e-9, duration=10.0)
    for period, duration in [(0.0, 1.0), (float("nan"), 1.0), (0.1, -1.0), (0.1, float("inf"))]:
        with pytest.raises(ValueError, match="period|duration"):
            ballbot.Reference.velocity(lambda t: (0, 0, 0), 1.0, 1.0, period=period, duration=duration)
    with pytest.raises(TypeError, match="needs period= and duration="):
        ballbot.Reference.velocity(lambda t: (0, 0, 0), 1.0, 1.0, period=0.1)
    with pytest.raises(TypeError, match="carry their times"):
        ballbot.Reference.velocity([[0.0, 0.0, 0.0, 0.0]], 1.0, 1.0, period=0.1, duration=1.0)


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: ballbot.Reference.line(float("nan"), 1.0), "speed = NaN"),
        (lambda: ballbot.Reference.line(1e300, 1.0), "speed = 1e300"),
        (lambda: ballbot.Reference.line(0.0, 1.0), "speed = 0"),
        (lambda: ballbot.Reference.circle(-1.0, 0.5, 1.0), "radius = -1"),
        (lambda: ballbot.Reference.figure8(0.3, 3.0, 1.0), "tightest turn"),
        (lambda: ballbot.Reference.waypoints([[1.0, 0.0]], 0.5, 1.0), "1 given, expected 2"),
        (lambda: ballbot.Reference.waypoints([[1.0, 0.0], [1.0, 0.0]], 0.5, 1.0), "waypoint 1 is where waypoint 0 is"),
        (lambda: ballbot.Reference.waypoints(np.zeros((300, 2)), 0.5, 1.0), "300 rows given, at most 256"),
        (lambda: ballbot.Reference.waypoints(np.zeros((3, 3)), 0.5, 1.0), r"shape \(n, 2\)"),
        (lambda: ballbot.Reference.velocity([[1.0, 0.1, 0.0, 0.0], [0.5, 0.0, 0.0, 0.0]], 1.0, 1.0), "comes before"),
    ],
)
def test_bad_references_raise_naming_the_number(make, match) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match=match):
        make()


def state_index(name: str) -> int:
    return ballbot.Ballbot().STATE_NAMES.index(name)


def test_an_mpc_plans_within_its_limit() -> None:
    c = mpc()
    x0 = np.zeros(10)
    x0[state_index("psi_x")] = 0.2
    assert c.solve(0.0, x0) == "optimal"
    assert c.plan.shape == (20, 3)
    assert np.max(np.abs(c.plan)) <= KUGLE_LIMIT
    assert np.max(np.abs(c.plan)) > 0.99 * KUGLE_LIMIT, "0.2 rad drives it to its limit"
    assert c.stats["solves"] == 1
    # No plan keeps a lean limit the start is past: the torque-limited one.
    tight = mpc(max_lean=0.1)
    assert tight.solve(0.0, x0) == "infeasible" and tight.stats["relaxed"] == 1
    assert np.all(np.isfinite(tight.plan))


def test_simulate_runs_a_copy_of_the_mpc_which_balances_and_follows() -> None:
    robot = kugle()
    x0 = np.zeros(10)
    x0[robot.STATE_NAMES.index("psi_x")] = 0.1
    c = mpc()
    t, x, tau, outcome = robot.simulate(x0, 3.0, c, dt=1e-3, control_rate=50.0, torque_limit=KUGLE_LIMIT)
    assert outcome.kind == "completed"
    assert np.max(np.abs(tau)) <= KUGLE_LIMIT
    assert abs(x[-1][state_index("psi_x")]) < 1e-2
    assert c.stats["solves"] == 0, "simulate runs a copy"
    # Following a line at 0.3 m/s along +x from rest.
    line = ballbot.Reference.line(0.3, 0.5)
    t, x, tau, outcome = robot.simulate(np.zeros(10), 5.0, mpc(line), dt=1e-3, control_rate=50.0,
                                        torque_limit=KUGLE_LIMIT)
    assert outcome.kind == "completed"
    ahead = line.at(float(t[-1]))["position"][0]
    reached = x[-1][state_index("x")]
    assert abs(reached - ahead) < 0.05, (reached, ahead)


def test_bad_mpc_arguments_raise_naming_them() -> None:
    with pytest.raises(ValueError, match="horizon must be 1 to 100"):
        mpc(horizon=1_000_000)
    with pytest.raises(ValueError, match="r must have 3 entries"):
        mpc(r=[1.0, 1.0])
    with pytest.raises(ValueError, match="the period must be positive"):
        mpc(period=float("nan"))
    with pytest.raises(ValueError, match="the torque limit must be positive"):
        mpc(torque_limit=float("inf"))
    with pytest.raises(ValueError, match="q"):
        mpc(q=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"inner must be a finite gain of shape \(3, 10\)"):
        mpc(inner=np.zeros((4, 10)))
    with pytest.raises(TypeError, match="model must be a physical ballbot"):
        ballbot.Mpc(ballbot.ThesisBallbot(), horizon=10, period=0.02, q=WEIGHTS, r=[1.0] * 4, torque_limit=1.0)
    # An MPC of three wheels on a robot of four.
    with pytest.raises(ValueError, match="the Mpc drives a model with 10 states and 3 inputs"):
        ballbot.Ballbot().simulate(np.zeros(10), 0.1, mpc(), dt=1e-3, control_rate=50.0)
    with pytest.raises(ValueError, match="t must be finite"):
        mpc().solve(float("nan"), np.zeros(10))


def test_mpc_plans_equal_osqps_solution_of_the_problem_written_out() -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "bench"))
    from mpc_osqp import Problem, mpc as planner

    robot = ballbot.Ballbot()
    rng = np.random.default_rng(11)
    worst = 0.0
    for horizon in (10, 20, 30):
        problem = Problem(robot, horizon, 0.02, 1.0, 0.3)
        c = planner(robot, horizon, 0.02, 1.0, 0.3)
        for _ in range(5):
            x0 = np.zeros(10)
            for name, spread in [("psi_x", 0.2), ("psi_y", 0.2), ("psi_x_dot", 0.5), ("psi_y_dot", 0.5)]:
                x0[state_index(name)] = rng.uniform(-spread, spread)
            assert c.solve(0.0, x0) == "optimal"
            result = problem.osqp(x0, eps_abs=1e-11, eps_rel=1e-11, max_iter=200_000, polishing=True).solve(raise_error=True)
            assert result.info.status == "solved", result.info.status
            gap = float(np.max(np.abs(c.plan.ravel() - result.x)))
            worst = max(worst, gap)
            assert gap < 1e-6, (horizon, gap)
    assert worst > 0.0, "two solvers agree to rounding, not to the bit"
