"""Batch stepping: bit-identical to stepping each robot alone, in place or
not, from any memory layout, without holding the GIL."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import ballbot
from conftest import assert_bits_equal

DT = 1e-3


def random_batch(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    scale = np.array([1.0, 1.0, 0.3, 0.3, 3.0, 0.5, 0.5, 1.0, 1.0, 2.0])
    return rng.uniform(-1, 1, (n, 10)) * scale, rng.uniform(-1, 1, (n, 4))


@pytest.mark.parametrize("n", [1, 7, 1000])
@pytest.mark.parametrize("steps", [1, 3])
def test_batch_equals_single(rng: np.random.Generator, n: int, steps: int) -> None:
    robot = ballbot.Ballbot(body_mass=9.0)
    x, tau = random_batch(rng, n)
    alone = x.copy()
    for i in range(n):
        for _ in range(steps):
            alone[i] = robot.step(alone[i], tau[i], DT)
    original = x.copy()
    new = robot.step_batch(x, tau, DT, steps=steps)
    assert_bits_equal(x, original, "input left unchanged")
    assert_bits_equal(new, alone, "new array")
    into = np.empty_like(x)
    assert robot.step_batch(x, tau, DT, steps=steps, out=into) is into
    assert_bits_equal(into, alone, "out=")
    assert robot.step_batch(x, tau, DT, steps=steps, out=x) is x
    assert_bits_equal(x, alone, "in place")


def test_any_input_layout(rng: np.random.Generator) -> None:
    robot = ballbot.Ballbot()
    x, tau = random_batch(rng, 50)
    expected = robot.step_batch(x, tau, DT)
    fortran = np.asfortranarray(x)
    strided = np.zeros((50, 20))
    strided[:, ::2] = x
    tau_view = np.repeat(tau, 2, axis=0)[::2]
    for variant in (fortran, strided[:, ::2]):
        assert_bits_equal(robot.step_batch(variant, tau_view, DT), expected, "layout")
    assert_bits_equal(robot.step_batch(x.tolist(), tau.tolist(), DT), expected, "lists")
    assert_bits_equal(robot.step_batch(x.astype(np.float32).astype(np.float64), tau, DT),
                      robot.step_batch(x.astype(np.float32), tau, DT), "float32 input cast")


def test_empty_batch() -> None:
    out = ballbot.Ballbot().step_batch(np.zeros((0, 10)), np.zeros((0, 4)), DT)
    assert out.shape == (0, 10)


def test_batch_releases_the_gil() -> None:
    """Python code keeps running in another thread while a batch steps."""
    robot = ballbot.Ballbot()
    x = np.zeros((4096, 10))
    x[:, 3] = 0.01
    tau = np.zeros((4096, 4))
    started = time.perf_counter()
    robot.step_batch(x, tau, DT, steps=20)
    per_call = time.perf_counter() - started
    steps = max(20, int(20 * 0.3 / per_call))  # a call of at least ~0.3 s
    done = threading.Event()

    def work() -> None:
        robot.step_batch(x, tau, DT, steps=steps, out=x)
        done.set()

    worker = threading.Thread(target=work)
    counter = 0
    worker.start()
    time.sleep(0.01)  # let the worker enter the batch
    while not done.is_set():
        counter += 1
    worker.join()
    # With the GIL held for the whole call this loop would barely run: a few
    # iterations per 5 ms switch interval at most.
    assert counter > 10_000, counter


def test_non_finite_rows_are_reported_after_writing_all(rng: np.random.Generator) -> None:
    robot = ballbot.Ballbot()
    x, tau = random_batch(rng, 5000)  # split between threads
    x[[5, 4000], 7] = np.nan
    finite_rows = np.setdiff1d(np.arange(5000), [5, 4000])
    expected = np.array([robot.step(x[i], tau[i], DT) for i in finite_rows])
    with pytest.raises(ballbot.IntegrationError, match=r"2 of 5000 states became non-finite .*first: row 5\)") as info:
        robot.step_batch(x, tau, DT, out=x)
    assert (info.value.outcome.kind, info.value.outcome.cause) == ("diverged", "non_finite")
    assert info.value.outcome.t == DT
    assert_bits_equal(x[finite_rows], expected, "finite rows written")


def test_batch_split_between_threads_equals_single(rng: np.random.Generator) -> None:
    robot = ballbot.Ballbot()
    x, tau = random_batch(rng, 3001)
    expected = np.array([robot.step(robot.step(x[i], tau[i], DT), tau[i], DT) for i in range(3001)])
    assert_bits_equal(robot.step_batch(x, tau, DT, steps=2), expected, "threads")
