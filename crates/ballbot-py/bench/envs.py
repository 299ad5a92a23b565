"""The vector environment's rate: env-steps per second of
``BalanceVectorEnv`` (4,096 robots, 10 RK4 substeps a step, the true state
and the sensors' observation) against the batch engine's raw rate for the
same substeps (``Ballbot.step_batch`` in place, ``SensorBatch.step``), all
measured in this run. The environment's step does the raw step's work plus
the actions' clipping, the observations, rewards, ends and restarts, in
Rust; the ratio is what those cost.

Run alone: ``.venv/bin/python crates/ballbot-py/bench/envs.py [--robots N]``.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

import ballbot
from ballbot.envs import BalanceVectorEnv

SUBSTEPS = 10
CONTROL_RATE = 100.0


def best_rate(step: Callable[[], object], robots: int, seconds: float) -> float:
    """Robot-steps per second of ``step`` (one control period of every
    robot), the best of rounds over about ``seconds``."""
    step()  # warm up: first-touch pages, thread start
    best = 0.0
    end = time.perf_counter() + seconds
    while True:
        start = time.perf_counter()
        step()
        took = time.perf_counter() - start
        best = max(best, robots / took)
        if time.perf_counter() > end:
            return best


def measure(robots: int, observation: str, seconds: float) -> tuple[float, float]:
    """(environment, raw) robot-steps per second for ``observation``."""
    env = BalanceVectorEnv(robots, observation=observation, substeps=SUBSTEPS, control_rate=CONTROL_RATE)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, (robots, env.model.INPUT_SIZE))
    model = env.model
    h = 1.0 / CONTROL_RATE / SUBSTEPS
    # The raw steps start each round from the environment's starts again
    # (a copy of 4,096 states costs nothing beside stepping them), so that
    # no robot falls over the rounds and stops being finite.
    start = env.states
    states = start.copy()
    tau = actions * env.max_torque
    if observation == "true":
        def raw() -> object:
            states[:] = start
            return model.step_batch(states, tau, h, steps=SUBSTEPS, out=states)
    else:
        sensors = ballbot.SensorBatch(
            model, robots, imu=ballbot.Imu(gyro_noise_density=1.961e-4, accel_noise_density=8.337e-4),
            encoders=ballbot.Encoders(), dt=h, steps=SUBSTEPS,
        )
        sensors.restart(list(range(robots)), states, list(range(robots)))

        def raw() -> object:
            states[:] = start
            sensors.step(states, tau)
            return sensors.observations()
    return best_rate(lambda: env.step(actions), robots, seconds), best_rate(raw, robots, seconds)


def report(robots: int = 4096, seconds: float = 3.0) -> dict[str, tuple[float, float]]:
    print(f"vector environment: {robots} robots, {SUBSTEPS} RK4 substeps a step (best of rounds, wall time)")
    rates = {}
    for observation in ("true", "sensors"):
        env_rate, raw_rate = measure(robots, observation, seconds)
        rates[observation] = (env_rate, raw_rate)
        print(f"  observation={observation:8s} env {env_rate / 1e3:8.1f} k env-steps/s, raw "
              f"{raw_rate / 1e3:8.1f} k robot-steps/s, ratio {env_rate / raw_rate:.2f}x")
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=4096)
    parser.add_argument("--seconds", type=float, default=3.0)
    args = parser.parse_args()
    report(args.robots, args.seconds)


if __name__ == "__main__":
    main()
