"""LQR gains against scipy's Riccati solvers and python-control, to 1e-8.

The core solves the Riccati equations by a doubling algorithm; scipy uses
the Schur method (and python-control calls scipy or SLICOT), so agreement
to 1e-8 relative is a check between independent algorithms.
"""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.linalg

import ballbot

RTOL = 1e-8


def assert_close(actual: np.ndarray, expected: np.ndarray, what: str) -> None:
    error = np.max(np.abs(actual - expected)) / np.max(np.abs(expected))
    assert error < RTOL, f"{what}: relative error {error:.2e}"


def care_gain(a, b, q, r, n=None):
    s = scipy.linalg.solve_continuous_are(a, b, q, r, s=n)
    cross = np.zeros_like(b) if n is None else n
    return np.linalg.solve(r, b.T @ s + cross.T), s


def dare_gain(a, b, q, r, n=None):
    s = scipy.linalg.solve_discrete_are(a, b, q, r, s=n)
    cross = np.zeros_like(b) if n is None else n
    return np.linalg.solve(r + b.T @ s @ b, b.T @ s @ a + cross.T), s


def ballbot_problems():
    a, b = ballbot.Ballbot().linearize()
    yield "identity weights", a, b, np.eye(10), np.eye(4), None
    yield (
        "tilt-heavy weights",
        a,
        b,
        np.diag([1.0, 1.0, 100.0, 100.0, 10.0, 0.1, 0.1, 5.0, 5.0, 1.0]),
        np.diag([0.5, 0.5, 2.0, 2.0]),
        None,
    )
    heavy, _ = ballbot.Ballbot(body_mass=14.0, body_com_height=0.9).linearize()
    yield "heavier robot", heavy, b, np.eye(10), 0.1 * np.eye(4), None


def random_problem(seed: int, n: int, m: int):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, n))
    b = rng.normal(size=(n, m))
    c = rng.normal(size=(n, n))
    q = c @ c.T + n * np.eye(n)
    d = rng.normal(size=(m, m))
    r = d @ d.T + m * np.eye(m)
    cross = 0.1 * rng.normal(size=(n, m))
    return a, b, q, r, cross


@pytest.mark.parametrize("name, a, b, q, r, n", list(ballbot_problems()), ids=lambda v: v if isinstance(v, str) else "")
def test_ballbot_lqr_matches_scipy_and_control(name, a, b, q, r, n) -> None:
    k, s = ballbot.lqr(a, b, q, r)
    k_scipy, s_scipy = care_gain(a, b, q, r)
    assert_close(k, k_scipy, f"{name}: K vs scipy")
    assert_close(s, s_scipy, f"{name}: S vs scipy")
    k_control, s_control, _ = control.lqr(a, b, q, r)
    assert_close(k, k_control, f"{name}: K vs python-control")
    assert_close(s, s_control, f"{name}: S vs python-control")
    # The closed loop is stable.
    assert np.max(np.linalg.eigvals(a - b @ k).real) < 0


@pytest.mark.parametrize("seed, n, m", [(1, 3, 1), (2, 4, 2), (3, 6, 3), (4, 12, 4)])
def test_random_systems_with_cross_weight(seed: int, n: int, m: int) -> None:
    a, b, q, r, cross = random_problem(seed, n, m)
    k, s = ballbot.lqr(a, b, q, r, cross)
    k_scipy, s_scipy = care_gain(a, b, q, r, cross)
    assert_close(k, k_scipy, "K vs scipy")
    assert_close(s, s_scipy, "S vs scipy")
    k_control, _, _ = control.lqr(a, b, q, r, cross)
    assert_close(k, k_control, "K vs python-control")


def test_discrete_lqr_matches_scipy_and_control() -> None:
    a, b = ballbot.Ballbot().linearize()
    dt = 0.01
    # Zero-order-hold discretisation by the block exponential.
    block = np.zeros((14, 14))
    block[:10, :10] = a * dt
    block[:10, 10:] = b * dt
    e = scipy.linalg.expm(block)
    ad, bd = e[:10, :10], e[:10, 10:]
    q, r = np.diag([1.0, 1.0, 50.0, 50.0, 5.0, 0.1, 0.1, 1.0, 1.0, 0.5]), np.eye(4)
    k, s = ballbot.dlqr(ad, bd, q, r)
    k_scipy, s_scipy = dare_gain(ad, bd, q, r)
    assert_close(k, k_scipy, "K vs scipy")
    assert_close(s, s_scipy, "S vs scipy")
    k_control, s_control, _ = control.dlqr(ad, bd, q, r)
    assert_close(k, k_control, "K vs python-control")
    assert_close(s, s_control, "S vs python-control")
    assert np.max(np.abs(np.linalg.eigvals(ad - bd @ k))) < 1


def test_discrete_random_system_with_cross_weight() -> None:
    a, b, q, r, cross = random_problem(5, 5, 2)
    a = 0.5 * a / np.max(np.abs(np.linalg.eigvals(a))) + 0.6 * np.eye(5)  # partly unstable
    k, s = ballbot.dlqr(a, b, q, r, cross)
    k_scipy, s_scipy = dare_gain(a, b, q, r, cross)
    assert_close(k, k_scipy, "K vs scipy")
    assert_close(s, s_scipy, "S vs scipy")
