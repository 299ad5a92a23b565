"""Parallel efficiency of ``Ballbot.step_batch``, and its rate per SIMD width.

The same batch (default 4096 robots x 1000 RK4 steps in one call) runs in
a fresh Python process on every CPU this process may use, and in one pinned
to a single CPU (``os.sched_setaffinity`` before ``ballbot`` is imported,
so the batch sees one core), in turn (all, one, all, one, ...), the pinned
runs taking each usable CPU in turn: efficiency = rate_all / (the sum of
each CPU's own rate), from each one's best run. That compares the batch
path with itself, not with single-robot stepping times cores (which
overstates it: the batch path is faster per core); and the CPUs with their
own speeds (a virtual machine's CPUs need not run alike: the one that takes
the interrupts, one whose host core is shared). Best runs, because another
job on a shared machine can only slow a run down; the rounds' own ratios
are printed beside.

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
    """One width's batch on every usable CPU and pinned to one, round by round."""

    simd: dict[str, Any] | None
    cpus: list[int]
    work: int
    times: Paired
    pinned: list[int]

    @property
    def cores(self) -> int:
        return len(self.cpus)

    @property
    def rate_all(self) -> float:
        """Robot-steps per second on every core (best round)."""
        return self.work / self.times.best_a()

    def rates_one(self) -> dict[int, float]:
        """Robot-steps per second pinned to each CPU measured (its best round)."""
        best: dict[int, float] = {}
        for cpu, t in zip(self.pinned, self.times.b):
            best[cpu] = min(best.get(cpu, t.wall), t.wall)
        return {cpu: self.work / wall for cpu, wall in best.items()}

    @property
    def rate_one(self) -> float:
        """Robot-steps per second on one core: the mean of the CPUs measured."""
        rates = self.rates_one()
        return sum(rates.values()) / len(rates)

    @property
    def efficiency(self) -> float:
        """rate_all over the sum of every usable CPU's rate alone (a CPU
        never pinned counts as the mean of those that were)."""
        return self.rate_all / (self.cores * self.rate_one)

    def round_efficiencies(self) -> list[float]:
        """Each round's rate on every core over cores x that round's pinned rate."""
        return [r / self.cores for r in self.times.ratios()]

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
    """Every CPU against one CPU alone, in turn, ``rounds`` times; the
    pinned runs (the warm-up's first) go round the usable CPUs."""
    cpus = usable_cpus()
    seen: list[dict[str, Any]] = []
    pinned: list[int] = []

    def all_cpus() -> Timing:
        result = spawn(robots, steps, repeats, None, simd)
        seen.append(result)
        return Timing(result["wall"], result["cpu"])

    def one_cpu() -> Timing:
        cpu = cpus[len(pinned) % len(cpus)]
        pinned.append(cpu)
        result = spawn(robots, steps, repeats, cpu, simd)
        if result["cpus"] != 1:
            raise RuntimeError(f"the benchmark process pinned to CPU {cpu} saw {result['cpus']} CPUs, not 1")
        seen.append(result)
        return Timing(result["wall"], result["cpu"])

    times = paired(all_cpus, one_cpu, rounds, measure=lambda go: go())
    # The warm-up's pinned run is not among the timed rounds.
    return Efficiency(simd=seen[0]["simd"], cpus=cpus, work=robots * steps, times=times, pinned=pinned[1:])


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
        rounds_range = e.round_efficiencies()
        per_cpu = ", ".join(f"CPU {cpu} {rate / 1e6:.2f}" for cpu, rate in sorted(e.rates_one().items()))
        print(f"  {describe(e.simd)}: {e.cores} cores {e.rate_all / 1e6:6.2f} M robot-steps/s, "
              f"1 core {e.rate_one / 1e6:6.2f} M/s ({per_cpu}; "
              f"{e.ns_per_derivative:5.1f} processor-ns a robot-derivative); "
              f"efficiency {e.efficiency:6.1%} (rounds {min(rounds_range):.1%}-{max(rounds_range):.1%}); "
              f"processor time {e.times.best_a(cpu=True):.2f} s on {e.cores} cores, "
              f"{e.times.best_b(cpu=True):.2f} s on one: at most {e.efficiency_bound:.1%} on a quiet machine")
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    batch_arguments(parser)
    parser.add_argument("--repeats", type=count, default=2, help="timings inside each process (best kept)")
    parser.add_argument("--rounds", type=count, default=6, help="pairs of processes timed in turn")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--cpu", type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.robots, args.steps, args.repeats, args.cpu)))
    else:
        run(args.robots, args.steps, args.repeats, args.rounds)


if __name__ == "__main__":
    main()
