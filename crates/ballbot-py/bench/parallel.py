"""Parallel efficiency of ``Ballbot.step_batch``, and its rate per SIMD width.

The same batch (default 4096 robots x 1000 RK4 steps in one call) runs in
a fresh Python process on every CPU this process may use, and in one pinned
to a single CPU (``os.sched_setaffinity`` before ``ballbot`` is imported,
so the batch sees one core), in turn (all, one, all, one, ...):
efficiency = rate_all / (cores x rate_one). That compares the batch path
with itself, not with single-robot stepping times cores (which overstates
it: the batch path is faster per core).

When the package reports its SIMD paths (``ballbot.simd()``), the
measurement is repeated for each width this CPU supports, chosen with the
environment variable ``BALLBOT_SIMD``.

Run: ``.venv/bin/python crates/ballbot-py/bench/parallel.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from dataclasses import dataclass
from typing import Any

from timing import Paired, Timing, measured, paired
from workload import batch_arguments, batch_start, count, usable_cpus

# RK4 evaluates the derivative four times a step.
DERIVATIVES_PER_STEP = 4
# The ISA names ``ballbot.simd()["detected"]`` may hold, and the value of
# BALLBOT_SIMD that asks for each.
SIMD_CHOICES = {"sse2": "sse2", "avx2": "avx2", "avx512f": "avx512", "avx512": "avx512"}


def worker(robots: int, steps: int, repeats: int, cpu: int | None) -> dict[str, Any]:
    """Times the batch in this process; pinned to ``cpu`` first if given."""
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    import ballbot
    from bench import DT

    robot = ballbot.Ballbot()
    start, tau = batch_start(robot, robots)
    x = start.copy()

    def one_call() -> None:
        x[:] = start
        robot.step_batch(x, tau, DT, steps=steps, out=x)

    one_call()  # warm
    best = min((measured(one_call) for _ in range(repeats)), key=lambda t: t.wall)
    simd = ballbot.simd() if hasattr(ballbot, "simd") else None
    return {"wall": best.wall, "cpu": best.cpu, "cpus": len(usable_cpus()), "simd": simd}


def spawn(robots: int, steps: int, repeats: int, cpu: int | None, simd: str | None) -> dict[str, Any]:
    """Runs :func:`worker` in a fresh interpreter and returns what it measured."""
    env = dict(os.environ)
    if simd is None:
        env.pop("BALLBOT_SIMD", None)
    else:
        env["BALLBOT_SIMD"] = simd
    command = [sys.executable, __file__, "--worker", "--robots", str(robots), "--steps", str(steps),
               "--repeats", str(repeats)]
    if cpu is not None:
        command += ["--cpu", str(cpu)]
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"the benchmark process ({' '.join(command)}) failed:\n{done.stderr.strip()}")
    return json.loads(done.stdout.splitlines()[-1])


@dataclass(frozen=True)
class Efficiency:
    """One width's batch on every usable CPU and pinned to one."""

    simd: dict[str, Any] | None
    cores: int
    work: int
    times: Paired

    @property
    def rate_all(self) -> float:
        """Robot-steps per second on every core (best round)."""
        return self.work / self.times.best_a()

    @property
    def rate_one(self) -> float:
        """Robot-steps per second on one core (best round)."""
        return self.work / self.times.best_b()

    @property
    def efficiency(self) -> float:
        """rate_all / (cores x rate_one), from the median round."""
        return self.times.ratio() / self.cores

    @property
    def efficiency_bound(self) -> float:
        """The most a quiet machine would give: one core's processor time
        over every core's (the wall time on every core is at least their
        processor time shared between the cores)."""
        return self.times.best_b(cpu=True) / self.times.best_a(cpu=True)

    @property
    def ns_per_derivative(self) -> float:
        """Nanoseconds of processor time a robot-derivative on one core
        (processor time: what it costs however busy the machine is)."""
        return self.times.best_b(cpu=True) * 1e9 / (self.work * DERIVATIVES_PER_STEP)


def measure(robots: int, steps: int, repeats: int, rounds: int, simd: str | None) -> Efficiency:
    """Every CPU against CPU 0 alone, in turn, ``rounds`` times."""
    cpus = usable_cpus()
    seen: list[dict[str, Any]] = []

    def run(cpu: int | None):
        def go() -> Timing:
            result = spawn(robots, steps, repeats, cpu, simd)
            seen.append(result)
            return Timing(result["wall"], result["cpu"])

        return go

    times = paired(run(None), run(cpus[0]), rounds, measure=lambda go: go())
    pinned = {result["cpus"] for result in seen[1::2]}
    if pinned != {1}:
        raise RuntimeError(f"the pinned benchmark process saw {pinned} CPUs, not 1")
    return Efficiency(simd=seen[0]["simd"], cores=len(cpus), work=robots * steps, times=times)


def widths() -> list[str | None]:
    """The BALLBOT_SIMD values to measure: each width this CPU supports when
    the package can choose one, else only its default path (``None``)."""
    import ballbot

    if not hasattr(ballbot, "simd"):
        return [None]
    detected = ballbot.simd().get("detected", [])
    chosen = [SIMD_CHOICES[name.lower()] for name in detected if name.lower() in SIMD_CHOICES]
    return list(dict.fromkeys(chosen)) or [None]


def describe(simd: dict[str, Any] | None) -> str:
    if simd is None:
        return "the package's one SIMD path"
    return f"{simd.get('isa', '?')}, {simd.get('lanes', '?')} lanes"


def run(robots: int, steps: int, repeats: int, rounds: int) -> list[Efficiency]:
    """Measures and prints every width; returns the measurements."""
    results: list[Efficiency] = []
    print(f"parallel efficiency of step_batch: {robots} robots x {steps} RK4 steps, one call, "
          f"every CPU against one pinned CPU, {rounds} rounds in turn")
    if not hasattr(os, "sched_setaffinity"):
        print("  not measured: this system cannot pin a process to one CPU (os.sched_setaffinity)")
        return results
    for simd in widths():
        e = measure(robots, steps, repeats, rounds, simd)
        results.append(e)
        ratios = e.times.ratios()
        print(f"  {describe(e.simd)}: {e.cores} cores {e.rate_all / 1e6:6.2f} M robot-steps/s, "
              f"1 core {e.rate_one / 1e6:6.2f} M/s ({e.ns_per_derivative:5.1f} processor-ns a robot-derivative); "
              f"efficiency {e.efficiency:6.1%} (rounds {min(ratios) / e.cores:.1%}-{max(ratios) / e.cores:.1%}); "
              f"processor time {e.times.best_a(cpu=True):.2f} s on {e.cores} cores, "
              f"{e.times.best_b(cpu=True):.2f} s on one: at most {e.efficiency_bound:.1%} on a quiet machine")
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    batch_arguments(parser)
    parser.add_argument("--repeats", type=count, default=2, help="timings inside each process (best kept)")
    parser.add_argument("--rounds", type=count, default=3, help="pairs of processes timed in turn")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--cpu", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.robots, args.steps, args.repeats, args.cpu)))
    else:
        run(args.robots, args.steps, args.repeats, args.rounds)


if __name__ == "__main__":
    main()
