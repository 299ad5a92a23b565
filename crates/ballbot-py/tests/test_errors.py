"""Bad input raises a Python exception that says what was expected; nothing
panics across the boundary."""

from __future__ import annotations

import re

import numpy as np
import pytest

import ballbot

robot = ballbot.Ballbot()
X = np.zeros(10)
TAU = np.zeros(4)


TILTED = np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def read_only(shape: tuple[int, ...]) -> np.ndarray:
    a = np.zeros(shape)
    a.flags.writeable = False
    return a


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: robot.derivative(np.zeros(9), TAU), "x must have shape (10,), got (9,)"),
        (lambda: robot.derivative(X, np.zeros((4, 1))), "tau must have shape (4,), got (4, 1)"),
        (lambda: robot.step(np.zeros((2, 10)), TAU, 0.01), "x must have shape (10,), got (2, 10)"),
        (lambda: robot.energy(np.zeros(11)), "x must have shape (10,), got (11,)"),
        (lambda: robot.wheel_speeds([1.0, 2.0]), "x must have shape (10,), got (2,)"),
        (lambda: robot.linearize(X, np.zeros(3)), "tau must have shape (4,), got (3,)"),
        (lambda: robot.tilt(np.zeros((3, 9))), "x must have shape (n, 10), got (3, 9)"),
        (lambda: robot.step_batch(np.zeros(10), np.zeros(4), 0.01), "x must have shape (n, 10), got (10,)"),
        (lambda: robot.step_batch(np.zeros((3, 10)), np.zeros((2, 4)), 0.01), "tau must have shape (3, 4), got (2, 4)"),
        (
            lambda: robot.step_batch(np.zeros((3, 10)), np.zeros((3, 4)), 0.01, out=np.zeros((2, 10))),
            "out must have shape (3, 10), got (2, 10)",
        ),
        (
            lambda: robot.step_batch(np.zeros((3, 10)), np.zeros((3, 4)), 0.01, out=np.zeros((10, 3)).T),
            "out must be C-contiguous",
        ),
        (lambda: robot.simulate(np.zeros(3), 1.0), "x0 must have shape (10,), got (3,)"),
        (
            lambda: robot.simulate(X, 0.1, lambda t, x: np.zeros(3)),
            "the controller's return value must have shape (4,), got (3,)",
        ),
        (lambda: robot.simulate(X, 1.0, torque_limit=[1.0, 2.0]), "torque_limit must have shape (4,), got (2,)"),
        (lambda: ballbot.lqr(np.eye(10), np.zeros((9, 4)), np.eye(10), np.eye(4)), "B must have shape (10, n), got (9, 4)"),
        (lambda: ballbot.lqr(np.zeros((10, 9)), np.zeros((10, 4)), np.eye(10), np.eye(4)), "A must have shape (10, 10), got (10, 9)"),
        (lambda: ballbot.lqr(np.eye(10), np.zeros((10, 4)), np.eye(9), np.eye(4)), "Q must have shape (10, 10), got (9, 9)"),
        (lambda: ballbot.dlqr(np.eye(2), np.ones((2, 1)), np.eye(2), np.eye(2)), "R must have shape (1, 1), got (2, 2)"),
        (lambda: ballbot.StateFeedback(np.zeros(4)), "gain must have shape (inputs, states), got (4,)"),
        (lambda: ballbot.StateFeedback(np.zeros((4, 10)), x_ref=np.zeros(4)), "x_ref must have shape (10,), got (4,)"),
        (lambda: ballbot.StateFeedback(np.zeros((4, 10))).update(0.0, 0.01, np.zeros(4)), "x must have shape (10,), got (4,)"),
        (
            lambda: robot.simulate(X, 1.0, ballbot.StateFeedback(np.zeros((2, 6)))),
            "the StateFeedback gain has shape (2, 6); this model needs (4, 10)",
        ),
    ],
)
def test_wrong_shapes_raise_value_error(call, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: robot.derivative(X.astype(complex), TAU), "x must be a real (float64) array, got dtype complex128"),
        (lambda: robot.derivative(X, np.array(["a"] * 4)), "tau must be a real (float64) array, got dtype <U1"),
        (lambda: robot.derivative(X, [None] * 4), "tau must be a real (float64) array, got dtype object"),
        (lambda: robot.step(X, TAU, "fast"), "while processing 'dt'"),
        (
            lambda: robot.step_batch(np.zeros((2, 10)), np.zeros((2, 4)), 0.01, out=np.zeros((2, 10), np.float32)),
            "out must be a float64 array of shape (2, 10)",
        ),
        (lambda: robot.simulate(X, 1.0, controller=3), "controller must be None, a StateFeedback, a BallbotPid"),
        (lambda: ballbot.BallbotPid(robot, 1.0, ballbot.PidGains(1.0)), "is not an instance of 'PidGains'"),
    ],
)
def test_wrong_types_raise_type_error(call, message: str) -> None:
    with pytest.raises(TypeError, match=re.escape(message)):
        call()


def test_integer_and_list_inputs_are_accepted() -> None:
    assert np.array_equal(robot.derivative([0] * 10, [0, 0, 0, 0]), robot.derivative(X, TAU))
    assert np.array_equal(robot.derivative(np.zeros(10, np.int32), TAU), robot.derivative(X, TAU))


@pytest.mark.parametrize(
    "name, value, reason",
    [
        ("ball_radius", 0.0, "must be positive"),
        ("body_mass", -1.0, "must be positive"),
        ("wheel_spin_inertia", float("nan"), "must be finite"),
        ("ball_inertia_factor", 0.9, "must be at most 2/3"),
        ("body_inertia_z", 1.0, "exceeds the sum of the other two body inertias"),
        ("contact_zenith", 1.6, "must lie in (0, pi/2) rad"),
        ("gravity", -9.81, "must not be negative"),
    ],
)
def test_invalid_parameters_name_the_parameter(name: str, value: float, reason: str) -> None:
    with pytest.raises(ValueError, match=re.escape(f"invalid parameter `{name}`") + ".*" + re.escape(reason)):
        ballbot.Ballbot(**{name: value})


def test_unknown_parameter_is_a_type_error() -> None:
    with pytest.raises(TypeError, match="m_r"):
        ballbot.Ballbot(m_r=12.0)  # type: ignore[call-arg]


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: robot.step(X, TAU, 0.0), "dt must be positive and finite, got 0"),
        (lambda: robot.step(X, TAU, 0.01, "euler"), "method must be 'rk4' or 'rk45', got \"euler\""),
        (lambda: robot.step(X, TAU, 0.01, "rk45", rtol=-1.0), "rtol must be positive and finite, got -1"),
        (lambda: robot.step_batch(np.zeros((1, 10)), np.zeros((1, 4)), 0.01, steps=0), "steps must be at least 1, got 0"),
        (lambda: robot.simulate(X, -1.0), "t_final must be finite and not negative, got -1"),
        (lambda: robot.simulate(X, 1.0, control_rate=0.0), "control_rate must be positive and finite, got 0"),
        (lambda: robot.simulate(X, 1.0, dt=3e-4), "dt = 0.0003 s must divide the control period 0.001 s into whole steps (the period is 1/control_rate)"),
        (lambda: robot.simulate(X, 1.0, dt=1e-4, method="rk45"), "dt is the RK4 step; method='rk45' chooses its own"),
        (lambda: robot.simulate(X, 1e6, control_rate=1e3), "t_final * control_rate = 1e9 samples of 120 bytes; at most 4.294967296e9 bytes"),
        (lambda: robot.simulate(X, 1.0, dt=1e-12), "dt = 1e-12 s makes 1e9 RK4 steps per control period of 0.001 s: at most 1000000"),
        (lambda: robot.simulate(X, 1.0, torque_limit=0.0), "torque_limit must be positive (inf for none), got 0"),
        (lambda: robot.simulate(X, 1.0, max_tilt=-0.1), "max_tilt must be positive (inf to never stop), got -0.1"),
        (lambda: robot.simulate(X, 1.0, method="rk45", atol=0.0), "atol must be positive and finite, got 0"),
        (
            lambda: robot.step(X, TAU, 0.01, "rk45", rtol=1e-300, atol=1e-300),
            "rtol = 1e-300 is below what float64 can meet: at least 100 machine epsilons (2.22e-14)",
        ),
        (
            lambda: robot.simulate(X, 1.0, method="rk45", rtol=1e-15),
            "rtol = 1e-15 is below what float64 can meet",
        ),
        (lambda: robot.step(X, TAU, 0.01, "rk45", atol=1e-300), "atol = 1e-300 is below 1e-30"),
        (
            lambda: robot.simulate(X, 5.0, control_rate=0.1),
            "t_final = 5 s is not a whole number of control periods 1/control_rate = 10 s",
        ),
        (
            lambda: robot.simulate(X, 1.0, control_rate=1e-300),
            "t_final = 1 s is not a whole number of control periods 1/control_rate = 9.999999999999999e299 s",
        ),
        (
            lambda: robot.simulate(X, 1.5, control_rate=1.0),
            "t_final = 1.5 s is not a whole number of control periods 1/control_rate = 1 s (nearest: 1 s or 2 s)",
        ),
        (
            lambda: robot.step_batch(np.zeros((2, 10)), np.zeros((2, 4)), 0.01, out=read_only((2, 10))),
            "out must be writeable, got a read-only array",
        ),
        (
            lambda: robot.step_batch(read_only((2, 10)), np.zeros((2, 4)), 0.01, out=read_only((2, 10))),
            "out must be writeable, got a read-only array",
        ),
        (lambda: ballbot.lqr(np.eye(2), np.ones((2, 1)), np.eye(2), -np.eye(1)), "R must be positive definite"),
        (
            lambda: ballbot.lqr(np.eye(2), np.ones((2, 1)), np.array([[1.0, 2.0], [2.0, 1.0]]), np.eye(1)),
            "Q must be positive semidefinite",
        ),
        (lambda: ballbot.StateFeedback(np.ones((4, 10)), wrapped=10), "wrapped = 10: the gain has 10 states"),
        (
            lambda: ballbot.lqr(np.eye(2), np.ones((2, 1)), np.array([[1.0, 2.0], [0.0, 1.0]]), np.eye(1)),
            "Q must be symmetric",
        ),
        (
            lambda: ballbot.lqr(np.eye(2), np.array([[1.0], [0.0]]), np.eye(2), np.eye(1)),
            "no stabilising solution",
        ),
        (lambda: ballbot.lqr(np.eye(13), np.ones((13, 1)), np.eye(13), np.eye(1)), "13 states and 1 inputs are not supported"),
        (lambda: ballbot.lqr(np.full((2, 2), np.nan), np.ones((2, 1)), np.eye(2), np.eye(1)), "A has a non-finite entry"),
        (lambda: ballbot.StateFeedback(np.full((1, 2), np.inf)), "gain, x_ref and u_ref must be finite"),
        (lambda: ballbot.PidGains(float("nan")), "kp must be finite, got NaN"),
        (lambda: ballbot.PidGains(1.0, derivative_filter=-1.0), "derivative_filter must be finite and not negative"),
        (lambda: ballbot.PidGains(1.0, output_limit=0.0), "output_limit must be positive (inf for none), got 0"),
        (lambda: ballbot.BallbotPid.pole_placement(robot, 0.0, 5.0), "tilt_bandwidth must be positive and finite, got 0"),
        (lambda: ballbot.BallbotPid.position_hold(robot, 20.0, 5.0, 2.0, -1.0), "max_lean must be positive and finite"),
        (lambda: ballbot.BallbotPid.pole_placement(robot, 20.0, 5.0).update(0.0, 0.0, X), "dt must be positive and finite"),
    ],
)
def test_invalid_settings_raise_value_error(call, message: str) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        call()


def test_position_target_needs_a_position_loop() -> None:
    pid = ballbot.BallbotPid.pole_placement(robot, 20.0, 5.0)
    with pytest.raises(ValueError, match="position_target needs a position loop"):
        pid.position_target = (1.0, 0.0)


def test_failed_rk4_step_carries_its_outcome() -> None:
    with pytest.raises(ballbot.IntegrationError, match="non-finite") as info:
        robot.step(np.full(10, np.inf), TAU, 0.01)
    assert (info.value.outcome.kind, info.value.outcome.cause) == ("diverged", "non_finite")
    assert not info.value.outcome.completed


def test_failed_adaptive_step_carries_its_outcome() -> None:
    x = X.copy()
    x[7] = 1e200  # finite, but the derivative overflows
    with pytest.raises(ballbot.IntegrationError) as info:
        robot.step(x, TAU, 0.01, "rk45")
    assert info.value.outcome.kind == "diverged" and info.value.outcome.cause in ("non_finite", "integration")
    assert str(info.value) == info.value.outcome.message


def test_non_finite_command_stops_the_run_with_an_exception() -> None:
    def controller(t: float, x: np.ndarray) -> list[float]:
        return [np.nan if t >= 0.05 else 0.0] * 4

    with pytest.raises(ballbot.IntegrationError, match=r"diverged at t = 0\.050 s: the state or the command became non-finite") as info:
        robot.simulate(X, 1.0, controller, control_rate=100.0)
    assert (info.value.outcome.kind, info.value.outcome.cause) == ("diverged", "non_finite")
    assert info.value.outcome.t == 0.05


def test_controller_exceptions_propagate() -> None:
    calls = []

    class Boom(Exception):
        pass

    def controller(t: float, x: np.ndarray) -> np.ndarray:
        calls.append(t)
        if len(calls) == 3:
            raise Boom("third sample")
        return np.zeros(4)

    with pytest.raises(Boom, match="third sample"):
        robot.simulate(X, 1.0, controller, control_rate=100.0)
    assert calls == [0.0, 0.01, 0.02]  # the run stopped at the failing sample


@pytest.mark.parametrize(
    "call",
    [
        lambda: robot.step(TILTED, TAU, 1e300),
        lambda: robot.step(X, TAU, -1e300),
        lambda: robot.step(X, TAU, 1e-3, "rk45", rtol=1e-300),
        lambda: robot.step_batch(np.full((1, 10), 1e300), np.zeros((1, 4)), 1e300),
        lambda: robot.simulate(X, 1e300),
        lambda: robot.simulate(X, 1.0, control_rate=1e300),
        lambda: robot.simulate(X, 1.0, control_rate=1e-300),
        lambda: robot.simulate(X, 1.0, dt=1e-300),
        lambda: robot.simulate(X, 1.0, dt=1e300),
        lambda: robot.simulate(X, 1.0, torque_limit=-1e300),
        lambda: robot.simulate(X, 1.0, max_tilt=-1e300),
        lambda: ballbot.PidGains(1.0, derivative_filter=-1e300),
        lambda: ballbot.PidGains(1.0, output_limit=-1e300),
        lambda: ballbot.BallbotPid.pole_placement(robot, -1e300, 5.0),
    ],
)
def test_messages_print_huge_and_tiny_numbers_in_exponent_form(call) -> None:
    with pytest.raises((ValueError, ballbot.IntegrationError)) as info:
        call()
    message = str(info.value)
    assert not re.search(r"\d{20}", message), message
    assert re.search(r"e[+-]?\d+", message), message
