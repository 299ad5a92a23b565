"""The Python API's behaviour: parameters, simulation results, controllers,
and physics checked by invariants."""

from __future__ import annotations

import copy
import inspect
import math
import pickle
import re

import numpy as np
import pytest

import ballbot
from conftest import assert_bits_equal


def tilted(psi_x: float = 0.0, psi_y: float = 0.0) -> np.ndarray:
    x = np.zeros(10)
    x[2], x[3] = psi_x, psi_y
    return x


def test_defaults_are_the_documented_ones() -> None:
    """Every default in the class docstring is the value the model uses."""
    params = ballbot.Ballbot().params
    doc = ballbot.Ballbot.__doc__ or ""
    documented = {}
    for line in doc.splitlines():
        m = re.match(r"\s*- (``\w+``(?:, ``\w+``)*) .*?= ([0-9.e/-]+)", line)
        if m:
            value = eval(m.group(2), {})  # numbers like 2/3 or 2.2875e-05
            for name in re.findall(r"``(\w+)``", m.group(1)):
                documented[name] = value
    assert documented.keys() == params.keys()
    for name, value in documented.items():
        assert params[name] == pytest.approx(value, rel=1e-5), name
    assert params["contact_zenith"] == pytest.approx(math.radians(38.8721), rel=1e-15)


@pytest.mark.parametrize("cls", [ballbot.Ballbot, ballbot.ThesisBallbot, ballbot.Cart])
def test_signature_shows_the_defaults(cls: type) -> None:
    """``help()`` and ``inspect.signature`` show each keyword's real default
    (the model's value to the bit), keyword-only, in the parameter order."""
    params = cls().params
    signature = inspect.signature(cls)
    shown = {n: p.default for n, p in signature.parameters.items() if n in params}
    assert list(shown) == list(params)
    for name, value in shown.items():
        assert type(value) is float and value.hex() == params[name].hex(), name
    assert all(p.kind is inspect.Parameter.KEYWORD_ONLY for p in signature.parameters.values())
    assert "Ellipsis" not in str(signature) and "..." not in str(signature)


def test_params_round_trip_and_copies() -> None:
    robot = ballbot.Ballbot(body_mass=12.0, gravity=9.7)
    assert robot.params["body_mass"] == 12.0 and robot.params["gravity"] == 9.7
    assert ballbot.Ballbot(**robot.params).params == robot.params
    for clone in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot)):
        assert clone.params == robot.params
        assert_bits_equal(clone.derivative(tilted(0.1), np.ones(4)), robot.derivative(tilted(0.1), np.ones(4)))
    assert repr(robot) == "Ballbot(body_mass=12.0, gravity=9.7)"
    assert robot.STATE_SIZE == 10 and robot.INPUT_SIZE == 4


def test_upright_is_an_equilibrium_with_the_spec_instability() -> None:
    robot = ballbot.Ballbot()
    assert np.all(robot.derivative(np.zeros(10), np.zeros(4)) == 0.0)
    a, b = robot.linearize()
    eig = np.linalg.eigvals(a)
    # docs/model.md: the linearised tilt dynamics have the unstable pair +-6.84 rad/s.
    assert np.max(eig.real) == pytest.approx(6.84, abs=0.005)
    assert b.shape == (10, 4) and np.all(b[:5] == 0.0)


def test_jacobians_match_finite_differences() -> None:
    robot = ballbot.Ballbot()
    x = np.array([0.3, -0.2, 0.1, -0.15, 0.4, 0.2, -0.1, 0.3, -0.2, 0.5])
    tau = np.array([0.1, -0.2, 0.05, 0.3])
    a, b = robot.linearize(x, tau)
    h = 1e-6
    for j in range(10):
        e = np.zeros(10)
        e[j] = h
        column = (robot.derivative(x + e, tau) - robot.derivative(x - e, tau)) / (2 * h)
        assert np.allclose(a[:, j], column, rtol=1e-6, atol=1e-7), j
    for j in range(4):
        e = np.zeros(4)
        e[j] = h
        column = (robot.derivative(x, tau + e) - robot.derivative(x, tau - e)) / (2 * h)
        assert np.allclose(b[:, j], column, rtol=1e-6, atol=1e-7), j


def test_energy_is_conserved_without_torque() -> None:
    robot = ballbot.Ballbot()
    x0 = tilted(0.02, -0.03)
    x0[9] = 0.5  # spinning too
    e0 = sum(robot.energy(x0))
    x = x0
    for _ in range(50):
        x = robot.step(x, np.zeros(4), 0.01, "rk45", rtol=1e-10, atol=1e-12)
    kinetic, potential = robot.energy(x)
    assert kinetic > 0.1  # it has been falling
    assert abs(kinetic + potential - e0) < 1e-7 * abs(e0)


def test_wheel_speeds_follow_the_rolling_constraint() -> None:
    """Pure spin: every wheel turns the same way, rate proportional to psi_z_dot."""
    robot = ballbot.Ballbot()
    x = np.zeros(10)
    x[9] = 1.0
    w = robot.wheel_speeds(x)
    p = robot.params
    expected = p["ball_radius"] / p["wheel_radius"] * math.sin(p["contact_zenith"])
    assert np.allclose(np.abs(w), expected, rtol=1e-12)
    assert np.all(np.sign(w) == np.sign(w[0]))
    assert np.allclose(robot.wheel_speeds(2 * x), 2 * w, rtol=1e-14)


def test_rk4_converges_to_rk45() -> None:
    robot = ballbot.Ballbot()
    x0, tau = tilted(0.05, 0.02), np.array([0.2, 0.0, -0.2, 0.1])
    reference = robot.step(x0, tau, 0.2, "rk45", rtol=1e-12, atol=1e-14)
    errors = []
    for n in (10, 20, 40):
        x = x0
        for _ in range(n):
            x = robot.step(x, tau, 0.2 / n)
        errors.append(np.max(np.abs(x - reference)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.8), orders


def test_simulate_result_layout() -> None:
    robot = ballbot.Ballbot()
    a, b = robot.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(4))
    times, states, torques, outcome = robot.simulate(tilted(0.05), 2.0, ballbot.StateFeedback(k), control_rate=100.0)
    assert outcome.completed and outcome.kind == "completed" and outcome.t == 2.0 and outcome.tilt is None
    assert times.shape == (201,) and states.shape == (201, 10) and torques.shape == (200, 4)
    assert_bits_equal(times, np.arange(201) * 0.01, "sample times are k / rate")
    assert_bits_equal(states[0], tilted(0.05), "first state")
    assert np.max(np.abs(states[-1, 2:4])) < 5e-3  # balancing: the tilt fell tenfold
    assert repr(outcome) == "Outcome(kind=\"completed\", cause=None, t=2.0, tilt=None)"
    assert str(outcome) == outcome.message == "completed"


def test_uncontrolled_robot_falls() -> None:
    robot = ballbot.Ballbot()
    times, states, torques, outcome = robot.simulate(tilted(0.0, 0.05), 5.0, max_tilt=0.5)
    assert outcome.kind == "fell" and not outcome.completed
    assert outcome.tilt is not None and outcome.tilt > 0.5
    assert outcome.t == times[-1] and robot.tilt(states[-1]) == outcome.tilt
    assert np.all(torques == 0.0)
    assert "fell at t =" in outcome.message


def test_torque_limit_clips_each_wheel() -> None:
    robot = ballbot.Ballbot()
    a, b = robot.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(10), 0.01 * np.eye(4))
    limits = [0.5, 1.0, 0.5, 1.0]
    _, _, torques, _ = robot.simulate(tilted(0.1, 0.1), 0.5, ballbot.StateFeedback(k), torque_limit=limits)
    assert np.all(np.abs(torques) <= limits)
    assert np.all(np.max(np.abs(torques), axis=0) == limits)


def test_state_feedback_tracks_its_reference() -> None:
    robot = ballbot.Ballbot()
    a, b = robot.linearize()
    k, _ = ballbot.lqr(a, b, np.diag([5.0, 5.0, 10, 10, 1, 1, 1, 1, 1, 1]), np.eye(4))
    target = np.zeros(10)
    target[:2] = [0.5, -0.3]
    controller = ballbot.StateFeedback(k, x_ref=target)
    _, states, _, outcome = robot.simulate(np.zeros(10), 10.0, controller, control_rate=100.0)
    assert outcome.completed
    assert np.allclose(states[-1, :2], [0.5, -0.3], atol=1e-3)
    assert_bits_equal(controller.update(0.0, 0.01, target), np.zeros(4), "no command at the reference")
    assert_bits_equal(controller.gain, k, "gain")


def test_state_feedback_takes_a_wrapped_heading_the_short_way_round() -> None:
    robot = ballbot.Ballbot()
    a, b = robot.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(4))
    heading = robot.STATE_NAMES.index("psi_z")
    x = np.zeros(10)
    x[heading] = 2 * np.pi - 0.1
    near = np.zeros(10)
    near[heading] = -0.1
    wrapped = ballbot.StateFeedback(k, wrapped=heading)
    assert wrapped.wrapped == heading and ballbot.StateFeedback(k).wrapped is None
    assert np.allclose(wrapped.update(0.0, 0.01, x), wrapped.update(0.0, 0.01, near), rtol=0, atol=1e-12)
    assert not np.allclose(ballbot.StateFeedback(k).update(0.0, 0.01, x), wrapped.update(0.0, 0.01, x))
    _, states, _, outcome = robot.simulate(x, 8.0, wrapped, control_rate=200.0)
    assert outcome.completed
    assert abs(states[-1, heading] - 2 * np.pi) < 1e-2, "it turns 0.1 rad, not a whole turn back"


def test_pid_controllers() -> None:
    robot = ballbot.Ballbot()
    # A slow position loop (0.2 rad/s): the core's design settles there.
    pid = ballbot.BallbotPid.position_hold(robot, 20.0, 5.0, 0.2, 0.2)
    assert pid.position is not None and pid.position_target == (0.0, 0.0)
    pid.position_target = (0.3, 0.2)
    _, states, _, outcome = robot.simulate(tilted(0.05, 0.05), 40.0, pid, control_rate=200.0)
    assert outcome.completed
    assert np.allclose(states[-1, :2], [0.3, 0.2], atol=1e-2)
    # Explicit gains: pole placement's, given by hand for both tilt loops.
    designed = ballbot.BallbotPid.pole_placement(robot, 20.0, 5.0)
    assert designed.position is None
    assert designed.tilt_x.kp == pytest.approx(designed.tilt_y.kp, rel=1e-12)  # symmetric robot
    by_hand = ballbot.BallbotPid(robot, designed.tilt_x, designed.heading)
    assert by_hand.tilt_x == by_hand.tilt_y == designed.tilt_x and by_hand.heading == designed.heading
    x0 = tilted(0.03, -0.04)
    _, states, _, outcome = robot.simulate(x0, 3.0, by_hand)
    assert outcome.completed and np.max(np.abs(states[-1, 2:4])) < 1e-4
    by_hand_gains = ballbot.PidGains(60.0, 300.0, 3.0, derivative_filter=0.002, output_limit=5.0)
    assert by_hand_gains.derivative_filter == 0.002 and by_hand_gains.output_limit == 5.0
    assert robot.simulate(x0, 3.0, ballbot.BallbotPid(robot, by_hand_gains, designed.heading))[3].completed
    assert designed.mixer.shape == (4, 3)
    assert designed.heading_target == 0.0
    designed.heading_target = 0.5
    _, states, _, _ = robot.simulate(np.zeros(10), 5.0, designed)
    assert states[-1, 4] == pytest.approx(0.5, abs=1e-3)


def test_simulate_does_not_change_the_controller_object() -> None:
    robot = ballbot.Ballbot()
    pid = ballbot.BallbotPid.pole_placement(robot, 20.0, 5.0)
    first = robot.simulate(tilted(0.05), 1.0, pid)
    second = robot.simulate(tilted(0.05), 1.0, pid)
    assert_bits_equal(first[1], second[1], "repeatable")
    # Stepping the object by hand does change its integrators.
    fresh = pid.update(0.0, 1e-3, tilted(0.05))
    for _ in range(100):
        pid.update(0.0, 1e-3, tilted(0.05))
    assert not np.array_equal(pid.update(0.0, 1e-3, tilted(0.05)), fresh)
    pid.reset()
    assert_bits_equal(pid.update(0.0, 1e-3, tilted(0.05)), fresh, "after reset")


def test_python_controller_sees_time_and_a_copy_of_the_state() -> None:
    robot = ballbot.Ballbot()
    seen = []

    def controller(t: float, x: np.ndarray) -> np.ndarray:
        seen.append((t, x.copy()))
        x[:] = 1e9  # must not leak into the simulation
        return np.zeros(4)

    times, states, _, _ = robot.simulate(tilted(0.01), 0.05, controller, control_rate=100.0)
    assert [t for t, _ in seen] == list(times[:-1])
    for (_, x), state in zip(seen, states):
        assert_bits_equal(x, state, "controller input")


def test_step_rk4_dt_substeps_match_manual_stepping() -> None:
    robot = ballbot.Ballbot()
    a, b = robot.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(4))
    controller = ballbot.StateFeedback(k)
    times, states, torques, _ = robot.simulate(tilted(0.05), 0.1, controller, control_rate=50.0, dt=5e-3)
    x = tilted(0.05)
    for i in range(5):
        u = controller.update(times[i], 0.02, x)
        assert_bits_equal(u, torques[i], "command")
        for _ in range(4):
            x = robot.step(x, u, 0.02 / 4)
        assert_bits_equal(x, states[i + 1], "state")
