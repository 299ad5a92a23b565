"""Sweep throughput: cases per second of a 10 s LQR closed loop (Kugle,
2 kHz RK4, 1 kHz control) through the local engine and through a local Ray
of every CPU, against the batch engine's raw closed-loop rate on the same
cases (``run_batch`` of their plans, built beforehand) and against running
them one by one through ``simulate``, all measured in this run.

Run alone: ``.venv/bin/python crates/ballbot-py/bench/sweeps.py [--cases N]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import ballbot

SWEEP = """
base = "robot-kugle-lqr"
seed = 1
record = ["outcome", "settling_time", "peak_tilt", "peak_torque"]

[set]
"simulation.duration" = {duration}

[[grid]]
path = "initial.q[2]"
values = {{ from = -0.25, to = 0.25, steps = {steps} }}

[[draw]]
path = "initial.q_dot[2]"
dist = {{ kind = "uniform", min = -0.5, max = 0.5 }}
count = {count}
"""


def sweep_file(folder: Path, cases: int, duration: float) -> Path:
    count = max(1, cases // 100)
    file = folder / "bench.toml"
    file.write_text(SWEEP.format(duration=duration, steps=max(1, cases // count), count=count))
    return file


def plans(file: Path, columns: dict) -> list[ballbot.Plan]:
    """The sweep's cases as plans, from its results' columns."""
    plan = ballbot.Sweep.load(file)
    base = ballbot.Scenario.load("robot-kugle-lqr")
    names = ballbot.Ballbot().STATE_NAMES
    duration = float(file.read_text().split('"simulation.duration" = ')[1].split()[0])
    out = []
    for k in range(plan.cases):
        overrides: dict[str, object] = {"simulation.duration": duration, "simulation.seed": int(columns["seed"][k])}
        # The base gives q; q_dot starts at rest but for the swept rate.
        overrides["initial.q[2]"] = float(columns["initial.q[2]"][k])
        q_dot = [0.0] * (len(names) // 2)
        q_dot[2] = float(columns["initial.q_dot[2]"][k])  # the sweep's path: initial.q_dot[2]
        overrides["initial.q_dot"] = q_dot
        out.append(base.with_overrides(overrides).plan())
    return out


def one_by_one(cases: int, duration: float) -> float:
    """Seconds of ``simulate`` of `cases` LQR closed loops, one at a time."""
    robot = ballbot.Ballbot.from_robot("kugle")
    limit = ballbot.robot("kugle")["torque_limit"]
    a, b = robot.linearize()
    gain, _ = ballbot.lqr(a, b, np.eye(robot.STATE_SIZE), np.eye(robot.INPUT_SIZE))
    control = ballbot.StateFeedback(gain)
    started = time.perf_counter()
    for k in range(cases):
        x0 = np.zeros(robot.STATE_SIZE)
        x0[robot.STATE_NAMES.index("psi_x")] = -0.25 + 0.5 * k / max(1, cases - 1)
        robot.simulate(x0, duration, control, dt=5e-4, control_rate=1000.0, torque_limit=limit)
    return time.perf_counter() - started


def report(*, cases: int, duration: float, ray_engine: bool, engines_only: bool = False) -> dict[str, float]:
    """Cases per second of each way, printed and returned; ``engines_only``
    times the local engine and Ray alone (Ray's overhead at sizes where the
    other two would take as long again)."""
    with tempfile.TemporaryDirectory() as folder:
        file = sweep_file(Path(folder), cases, duration)
        n = ballbot.Sweep.load(file).cases
        started = time.perf_counter()
        columns = ballbot.sweep(file, Path(folder) / "local.parquet")["columns"]
        local = n / (time.perf_counter() - started)
        rates = {"local": local}
        if not engines_only:
            made = plans(file, columns)
            started = time.perf_counter()
            ballbot.run_batch(made)
            rates["batch"] = n / (time.perf_counter() - started)
            alone = min(n, 50)
            rates["simulate"] = alone / one_by_one(alone, duration)
        if ray_engine:
            import ray

            ray.init(num_cpus=os.cpu_count(), include_dashboard=False, log_to_driver=False)
            try:
                started = time.perf_counter()
                ballbot.sweep(file, Path(folder) / "ray.parquet", engine="ray", chunk=max(64, n // 16))
                rates["ray"] = n / (time.perf_counter() - started)
            finally:
                ray.shutdown()
    print(f"sweep of {n} cases of a {duration:g} s LQR closed loop (Kugle), cases per second:")
    if "batch" in rates:
        raw = rates["batch"]
        print(f"  batch engine, plans built beforehand  {raw:10.1f}")
        print(f"  ballbot.sweep, local engine           {local:10.1f}  ({raw / local:.2f}x the batch engine's time)")
    else:
        print(f"  ballbot.sweep, local engine           {local:10.1f}")
    if "ray" in rates:
        print(f"  ballbot.sweep, local Ray              {rates['ray']:10.1f}  "
              f"(overhead {100 * (local / rates['ray'] - 1):.1f} % over the local engine)")
    if "simulate" in rates:
        simulate = rates["simulate"]
        print(f"  simulate, one case at a time          {simulate:10.1f}  (the local engine is {local / simulate:.1f}x)")
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=10_000)
    parser.add_argument("--duration", type=float, default=10.0)
    parser.add_argument("--no-ray", action="store_true")
    parser.add_argument("--engines-only", action="store_true",
                        help="time the local engine and Ray alone, not the batch engine or simulate")
    args = parser.parse_args()
    report(cases=args.cases, duration=args.duration, ray_engine=not args.no_ray, engines_only=args.engines_only)


if __name__ == "__main__":
    main()
