"""Ctrl-C during long native work raises KeyboardInterrupt promptly.

Each call below would run for a minute or more; SIGINT arrives shortly
after it starts, from another thread. The bound on how long the interrupt
takes to surface is a hang detector (the work is checked every few
milliseconds), not a speed test.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader

import ballbot

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"
#: Seconds after the start of a call at which SIGINT is sent.
DELAY = 0.3
#: Longest wait for the KeyboardInterrupt after the signal (s).
HANG = 10.0


@pytest.fixture(autouse=True)
def python_sigint_handler() -> Iterator[None]:
    """Python's own SIGINT handler, which raises KeyboardInterrupt, for each
    test: a test process that starts with SIGINT ignored (a background job
    of a shell without job control, ``nohup``) has none, and Python keeps
    the inherited SIG_IGN."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


@contextmanager
def sigint_after(delay: float) -> Iterator[None]:
    """Sends SIGINT to this process ``delay`` seconds from now, from another thread."""
    timer = threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT))
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        timer.join()


def interrupt(call: Callable[[], Any]) -> float:
    """Runs ``call`` with SIGINT sent ``DELAY`` s in; returns the seconds from
    the signal to the KeyboardInterrupt."""
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt), sigint_after(DELAY):
        call()
    late = time.monotonic() - started - DELAY
    assert late < HANG, f"KeyboardInterrupt came {late:.1f} s after SIGINT"
    return late


def lqr_feedback(robot: ballbot.Ballbot) -> ballbot.StateFeedback:
    K, _ = ballbot.lqr(*robot.linearize(), np.eye(10), np.eye(4))
    return ballbot.StateFeedback(K)


X0 = np.array([0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("rows", [3, 4096])  # one thread; all threads
def test_step_batch(rows: int) -> None:
    robot = ballbot.Ballbot()
    x = np.tile(X0, (rows, 1))
    tau = np.zeros((rows, 4))
    before = x.copy()
    # About 2e8 robot-steps (a minute or more) for either size.
    interrupt(lambda: robot.step_batch(x, tau, 1e-4, steps=200_000_000 // rows, out=x))
    # Documented: every row of out holds a state after a whole number of
    # steps (between none and all), still finite.
    assert np.all(np.isfinite(x))
    # A single step from the upright tilted state changes it, so an untouched
    # row would equal `before`; the work already done advanced some rows.
    assert not np.array_equal(x, before)
    # The robot works normally afterwards.
    assert robot.step_batch(before[:2], tau[:2], 1e-3).shape == (2, 10)


def test_step_batch_of_the_cart() -> None:
    cart = ballbot.Cart()
    x = np.tile(ballbot.Cart.rolling(forward_speed=0.1), (8, 1))
    interrupt(lambda: cart.step_batch(x, np.zeros((8, 2)), 1e-4, steps=25_000_000))


@pytest.mark.parametrize("cases", [1, 64])  # one block; every thread
def test_run_batch(cases: int) -> None:
    day = ballbot.Scenario.load("lqr").with_overrides({"simulation.duration": 86400.0}).plan()
    interrupt(lambda: ballbot.run_batch([day] * cases))
    # The engine works normally afterwards.
    short = ballbot.Scenario.load("lqr").with_overrides({"simulation.duration": 0.01})
    assert ballbot.run_batch([short])[0]["outcome"] == "completed"


@pytest.mark.parametrize("method", ["rk4", "rk45"])
def test_simulate_with_a_native_controller(method: str) -> None:
    robot = ballbot.Ballbot()
    feedback = lqr_feedback(robot)
    # 5e7 RK4 steps of 10 us, or the adaptive integrator to tight tolerances.
    if method == "rk4":
        options: dict[str, Any] = {"control_rate": 100.0, "dt": 1e-5}
    else:
        options = {"method": "rk45", "rtol": 1e-12, "atol": 1e-14}
    interrupt(lambda: robot.simulate(X0, 500.0, feedback, **options))
    # The controller object passed in is unchanged and reusable.
    assert robot.simulate(X0, 0.01, feedback)[3].completed


def test_simulate_open_loop_and_with_pid() -> None:
    robot = ballbot.Ballbot()
    pid = ballbot.BallbotPid.pole_placement(robot, 20.0, 5.0)
    for controller in (None, pid):
        interrupt(lambda: robot.simulate(X0, 500.0, controller, control_rate=100.0, dt=1e-5, max_tilt=np.inf))


def test_simulate_with_a_python_controller() -> None:
    robot = ballbot.Ballbot()
    zero = np.zeros(4)
    interrupt(lambda: robot.simulate(X0, 1e4, lambda t, x: zero, max_tilt=np.inf))


def long_scenario(tmp_path: Path) -> Path:
    """lqr.toml run for half an hour of simulated time, logging little."""
    text = (SCENARIOS / "lqr.toml").read_text()
    text = text.replace("duration = 10.0", "duration = 2000.0")
    text = text.replace("state_rate = 100.0", "state_rate = 1.0").replace("scene_rate = 30.0", "scene_rate = 1.0")
    path = tmp_path / "long.toml"
    path.write_text(text)
    return path


def events(log: Path) -> list[dict[str, Any]]:
    with log.open("rb") as f:
        reader = make_reader(f)
        return [json.loads(m.data) for _, channel, m in reader.iter_messages() if channel.topic == "/ballbot/events"]


def test_run_scenario_completes_its_log_then_raises(tmp_path: Path) -> None:
    scenario = long_scenario(tmp_path)
    interrupt(lambda: ballbot.run_scenario(scenario))
    log = tmp_path / "long.mcap"
    interrupt(lambda: ballbot.run_scenario(scenario, log=log))
    last = events(log)[-1]
    assert last["kind"] == "end" and last["detail"].startswith("interrupted at t = "), last
    assert {p.name for p in tmp_path.iterdir()} == {"long.toml", "long.mcap"}  # no partial file left


def test_sigterm_completes_the_log_then_ends_the_process(tmp_path: Path) -> None:
    """SIGTERM (a service manager stopping the job, `kill`) ends a Python
    process at once by default; during run_scenario it stops the run as the
    CLI's SIGTERM does, with the log completed and no partial file, and then
    ends the process by SIGTERM."""
    scenario, log = long_scenario(tmp_path), tmp_path / "long.mcap"
    script = (
        "import sys, ballbot\n"
        "print('started', flush=True)\n"
        f"ballbot.run_scenario({str(scenario)!r}, log={str(log)!r})\n"
        "print('not reached', flush=True)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert child.stdout is not None and child.stdout.readline() == "started\n"
    time.sleep(DELAY)
    child.send_signal(signal.SIGTERM)
    out, _ = child.communicate(timeout=HANG)
    assert child.returncode == -signal.SIGTERM, (child.returncode, out)
    assert "not reached" not in out
    last = events(log)[-1]
    assert last["kind"] == "end" and last["detail"].startswith("interrupted at t = "), last
    assert {p.name for p in tmp_path.iterdir()} == {"long.toml", "long.mcap"}  # no partial file left
    # In this process SIGTERM keeps its default action around a run.
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    ballbot.run_scenario("cart-arc")
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
