"""The whole benchmark report of the Python package, in one run.

1. The machine and the versions measured.
2. Batch stepping (bench.py): one call and one call a step, one robot alone.
3. Parallel efficiency of step_batch and its rate per SIMD width (parallel.py).
4. MuJoCo on a comparable model (mujoco_compare.py), when it is installed.
5. simulate against scipy's solve_ivp on the same closed loop (bench.py).
6. The MPC's solves against OSQP's on the same problems (mpc_osqp.py).
7. Sweep throughput: the local engine and Ray against the batch engine and
   simulate one case at a time (sweeps.py; Ray only in a full run).
8. The vector environment's env-steps per second against the batch
   engine's raw rate for the same substeps (envs.py).
9. A summary of the ratios and rates against the performance aims.

What each measures and the latest numbers: docs/performance.md.

Run: ``.venv/bin/python crates/ballbot-py/bench/report.py`` (about ten
minutes on two cores; MuJoCo's rollout takes most of it).
``--smoke`` runs every section on tiny sizes with one round, without the
SymPy model (scipy integrates the package's own derivative) and without
MuJoCo unless it is installed: it checks that the scripts still run, and
its numbers mean nothing.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import io
import os
import platform
import sys
from dataclasses import dataclass

import ballbot
import bench
import envs
import mpc_osqp
import mujoco_compare
import parallel
import sweeps
from workload import ROBOTS, STEPS, usable_cpus


@dataclass(frozen=True)
class Sizes:
    """How much work each section does."""

    robots: int
    steps: int
    repeats: int
    rounds: int
    parallel_rounds: int
    single_calls: int
    t_final: float


# Parallel efficiency: three pinned runs on each of two CPUs.
FULL = Sizes(robots=ROBOTS, steps=STEPS, repeats=3, rounds=3, parallel_rounds=6, single_calls=20, t_final=10.0)
# Enough robots for two groups of the widest lanes (8).
SMOKE = Sizes(robots=16, steps=10, repeats=1, rounds=1, parallel_rounds=1, single_calls=1, t_final=0.05)


def cpu_name() -> str:
    """The processor's model name (Linux), else what ``platform`` says."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as info:
            for line in info:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def version(package: str) -> str:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return "not installed"


def machine() -> None:
    cpus = usable_cpus()
    print(f"machine: {cpu_name()}, {len(cpus)} usable CPUs of {os.cpu_count()}, {platform.platform()}")
    print(f"python {platform.python_version()}; ballbot {version('ballbot')}, numpy {version('numpy')}, "
          f"scipy {version('scipy')}, MuJoCo {version('mujoco-core')}")
    if hasattr(ballbot, "simd"):
        print(f"ballbot.simd(): {ballbot.simd()}")
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    if load is not None:
        print(f"load average at the start: {load[0]:.2f} (ratios are paired; rates need a quiet machine)")


def derivative_rhs():
    """scipy's right-hand side from the package's own derivative (smoke runs:
    the SymPy derivation alone takes longer than a smoke run may)."""
    robot = ballbot.Ballbot()
    return lambda t, x, tau: robot.derivative(x, tau)


def summary(
    widths: list[parallel.Efficiency],
    peers: dict | None,
    closed_loop: dict,
    mpc: dict,
    sweep_rates: dict,
    env_rates: dict,
    *,
    smoke: bool,
) -> None:
    rows = [("simulate vs solve_ivp, same problem and evaluations (processor time)",
             f"{closed_loop['ratio']:.0f}x", ">= 1000x"),
            ("  the same, simulate's first call after each scipy run",
             f"{closed_loop['ratio_first_call']:.0f}x", "")]
    if peers is None:
        rows.append(("one RK4 step vs MuJoCo mj_step", "not measured: MuJoCo is not installed", ">= 10x"))
    else:
        rows.append(("one RK4 step vs MuJoCo mj_step (processor time)", f"{peers['single']['ratio']:.1f}x", ">= 10x"))
        rows.append((f"step_batch vs MuJoCo rollout, {len(usable_cpus())} cores (wall)",
                     f"{peers['batch']['ratio']:.1f}x", ""))
    for horizon, (ratio, ours) in mpc.items():
        rows.append((f"MPC solve, horizon {horizon}, vs OSQP warm-started (median)", f"{ratio:.1f}x ({ours:.1f} us)",
                     "> 1x"))
    rows.append(("sweep, local engine's time vs the batch engine's",
                 f"{sweep_rates['batch'] / sweep_rates['local']:.2f}x ({sweep_rates['local']:.0f} cases/s)", "<= 1.2x"))
    if "ray" in sweep_rates:
        rows.append(("sweep on a local Ray, overhead over the local engine",
                     f"{100 * (sweep_rates['local'] / sweep_rates['ray'] - 1):.1f} %", "< 10 % at 100,000 cases"))
    rows.append(("sweep, local engine vs simulate one case at a time",
                 f"{sweep_rates['local'] / sweep_rates['simulate']:.1f}x", ""))
    for observation, (env_rate, raw_rate) in env_rates.items():
        rows.append((f"vector env (observation={observation}) vs the raw batch step",
                     f"{env_rate / raw_rate:.2f}x ({env_rate / 1e3:.0f} k env-steps/s)", ">= 0.8x at 4,096 robots"))
    if not widths:
        rows.append(("step_batch's rate and parallel efficiency", "not measured: no CPU pinning here", ""))
    for e in widths:
        width = parallel.describe(e.simd)
        rows.append((f"step_batch on {e.cores} cores, {width}", f"{e.rate_all / 1e6:.2f} M robot-steps/s",
                     ">= 15 M/s on two cores"))
        rows.append((f"a robot-derivative on one core, {width}", f"{e.ns_per_derivative:.1f} ns", "<= 25 ns"))
        rows.append((f"parallel efficiency, {width}",
                     f"{e.efficiency:.1%} (at most {e.efficiency_bound:.1%} from processor time)", ">= 90 %"))
    label = max(len(row[0]) for row in rows)
    # A smoke run's numbers mean nothing: no aims beside them.
    print("summary" if smoke else "summary (the performance aims in brackets)")
    for name, figure, aim in rows:
        print(f"  {name:{label}s}  {figure}" + (f"  ({aim})" if aim and not smoke else ""))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="tiny sizes, one round: checks that the scripts run")
    args = parser.parse_args()
    if isinstance(sys.stdout, io.TextIOWrapper):
        sys.stdout.reconfigure(line_buffering=True)  # each section as it ends
    sizes = SMOKE if args.smoke else FULL

    if args.smoke:
        print("smoke run: tiny sizes, one round; the numbers mean nothing")
    machine()
    print()
    bench.bench_batch(sizes.robots, sizes.steps, sizes.repeats)
    print()
    widths = parallel.run(sizes.robots, sizes.steps, sizes.repeats, sizes.parallel_rounds)
    print()
    try:
        peers = mujoco_compare.run(sizes.robots, sizes.steps, sizes.single_calls, sizes.rounds)
    except ImportError as error:
        print(f"MuJoCo comparison not run: {error}")
        peers = None
    print()
    if args.smoke:
        closed_loop = bench.bench_closed_loop(sizes.repeats, sizes.t_final, derivative_rhs(), "ballbot.derivative")
    else:
        closed_loop = bench.bench_closed_loop(sizes.repeats, sizes.t_final)
    print()
    mpc = mpc_osqp.report(seconds=0.1 if args.smoke else 3.0)
    print()
    if args.smoke:
        sweep_rates = sweeps.report(cases=8, duration=0.2, ray_engine=False)
    else:
        sweep_rates = sweeps.report(cases=10_000, duration=10.0, ray_engine=True)
    print()
    env_rates = envs.report(robots=16, seconds=0.05) if args.smoke else envs.report(robots=4096, seconds=3.0)
    print()
    summary(widths, peers, closed_loop, mpc, sweep_rates, env_rates, smoke=args.smoke)


if __name__ == "__main__":
    main()
