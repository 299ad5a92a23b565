"""Benchmarks of the Python package.

1. Batch stepping: 4096 robots x 1000 RK4 steps of 1 ms, as one call
   (``steps=1000``) and as 1000 calls with new torques each step (how an RL
   loop uses it); and one robot stepped alone for the single-core rate.
   Then the one-call batch in every vector instruction set the CPU has
   (``BALLBOT_SIMD``), with its rate and ns per robot-derivative per core.
2. The same 10 s closed-loop trajectory (LQR at 100 Hz, zero-order hold,
   adaptive RK45 at rtol 1e-6, atol 1e-9) through ``Ballbot.simulate`` and
   through ``scipy.integrate.solve_ivp`` on a NumPy right-hand side
   lambdified from the same SymPy model (``codegen``'s ``derive()``),
   restarted at every control sample as the core's simulator does.

Run: ``.venv/bin/python crates/ballbot-py/bench/bench.py`` (after installing
the package; needs codegen's SymPy model, found next to this repository's
crates).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import scipy.integrate

import ballbot
from timing import Paired, Timing, measured, paired
from workload import batch_start

ROOT = Path(__file__).resolve().parents[3]
DT = 1e-3


def best_of(repeats: int, run) -> float:
    """Shortest wall time (s) of ``repeats`` runs of ``run()``."""
    return min(timed(run) for _ in range(repeats))


def timed(run) -> float:
    start = time.perf_counter()
    run()
    return time.perf_counter() - start


def cpu_time(run) -> float:
    """Processor time (s) of all threads of this process during ``run()``:
    on a machine shared with other jobs, what the work costs in core-seconds."""
    start = time.process_time()
    run()
    return time.process_time() - start


def bench_batch(robots: int, steps: int, repeats: int) -> None:
    robot = ballbot.Ballbot()
    start, tau = batch_start(robot, robots)
    x = start.copy()

    def one_call() -> None:
        x[:] = start
        robot.step_batch(x, tau, DT, steps=steps, out=x)

    def per_step() -> None:
        x[:] = start
        for _ in range(steps):
            robot.step_batch(x, tau, DT, out=x)

    one = best_of(repeats, one_call)
    calls = best_of(repeats, per_step)
    core_seconds = min(cpu_time(one_call) for _ in range(repeats))
    single = robot.step_batch(start[:1], tau[:1], DT)  # warm
    alone_steps = 200_000
    alone = best_of(repeats, lambda: robot.step_batch(single, tau[:1], 1e-9, steps=alone_steps))
    work = robots * steps
    simd = ballbot.simd()
    print(f"batch: {robots} robots x {steps} RK4 steps on {os.cpu_count()} cores, "
          f"{simd['isa']} ({simd['lanes']} lanes)")
    print(f"  one call (steps={steps}):   {one:7.3f} s  {work / one / 1e6:6.2f} M robot-steps/s")
    print(f"  {steps} calls (steps=1):   {calls:7.3f} s  {work / calls / 1e6:6.2f} M robot-steps/s")
    print(f"  one robot, one core:       {alone_steps / alone / 1e6:6.2f} M robot-steps/s "
          f"({alone / alone_steps * 1e9:.0f} ns per RK4 step)")
    print(f"  processor time of the one-call batch: {core_seconds:.3f} core-s, "
          f"{work / core_seconds / 1e6:.2f} M robot-steps per core-second "
          f"(x{os.cpu_count()} cores = {os.cpu_count() * work / core_seconds / 1e6:.2f} M/s when they are free)")


def batch_rate(robots: int, steps: int, repeats: int) -> dict[str, float | int | str]:
    """One-call batch stepping (``robots`` x ``steps`` RK4 steps) in this
    process's instruction set: the rate in wall time and per core-second."""
    robot = ballbot.Ballbot()
    start, tau = batch_start(robot, robots)
    x = start.copy()

    def one_call() -> None:
        x[:] = start
        robot.step_batch(x, tau, DT, steps=steps, out=x)

    wall = best_of(repeats, one_call)
    core_seconds = min(cpu_time(one_call) for _ in range(repeats))
    work = robots * steps
    return {
        **ballbot.simd(),
        "steps_per_s": work / wall,
        "steps_per_core_s": work / core_seconds,
        # Four derivatives per RK4 step.
        "ns_per_derivative_per_core": core_seconds / (4 * work) * 1e9,
    }


def bench_batch_widths(robots: int, steps: int, repeats: int) -> None:
    """:func:`batch_rate` in every instruction set this CPU has, each forced
    by ``BALLBOT_SIMD`` in a fresh interpreter (the variable is read at import)."""
    print(f"batch per vector width: {robots} robots x {steps} RK4 steps, one call, {os.cpu_count()} cores")
    print("  isa      lanes  M robot-steps/s  M robot-steps/core-s  ns/robot-derivative/core")
    for isa in ballbot.simd()["detected"]:
        command = [sys.executable, __file__, "--rate-json", f"--robots={robots}", f"--steps={steps}",
                   f"--repeats={repeats}"]
        done = subprocess.run(command, env={**os.environ, "BALLBOT_SIMD": isa}, capture_output=True, text=True)
        if done.returncode != 0:
            print(f"  {isa}: failed: {done.stderr.strip()}")
            continue
        r = json.loads(done.stdout)
        print(f"  {r['isa']:<8} {r['lanes']:>5}  {r['steps_per_s'] / 1e6:15.2f}  {r['steps_per_core_s'] / 1e6:20.2f}"
              f"  {r['ns_per_derivative_per_core']:24.1f}")


def sympy_rhs():
    """A NumPy right-hand side ``f(x, tau)`` from codegen's SymPy model."""
    try:
        from ballbot_codegen.models import ballbot as model
    except ImportError:
        sys.path.insert(0, str(ROOT / "codegen"))
        from ballbot_codegen.models import ballbot as model
    import sympy as sp

    started = time.perf_counter()
    eq = model.derive()
    values = dict(zip(model.PARAMS, ballbot.Ballbot().params.values()))
    mass = eq.mass_matrix.subs(values)
    forcing = eq.forcing.subs(values)
    args = (*model.Q, *model.U, *model.TAU)
    mass_f = sp.lambdify(args, mass, modules="numpy", cse=True)
    forcing_f = sp.lambdify(args, forcing, modules="numpy", cse=True)
    print(f"  (SymPy derivation and lambdify: {time.perf_counter() - started:.1f} s)")

    def rhs(t: float, x: np.ndarray, tau: np.ndarray) -> np.ndarray:
        a = (*x, *tau)
        q_ddot = np.linalg.solve(np.asarray(mass_f(*a), dtype=float), np.asarray(forcing_f(*a), dtype=float).ravel())
        return np.concatenate((x[5:], q_ddot))

    return rhs


def bench_closed_loop(
    repeats: int, t_final: float = 10.0, rhs=None, rhs_name: str = "SymPy", calls: int = 20
) -> dict[str, float]:
    """Times ``simulate`` and ``solve_ivp`` on the closed loop of ``t_final``
    seconds; ``rhs(t, x, tau)`` is scipy's right-hand side (the lambdified
    SymPy model unless given), ``rhs_name`` says what it is. Returns the
    ratio, scipy's evaluation count and how far the trajectories differ.

    One ``simulate`` takes about a millisecond. Timed alone right after
    scipy's second-long run, it finds the caches and branch history that
    run left behind: each round times that first call apart ("after
    scipy"), then ``calls`` calls in a row, whose mean is the main figure."""
    robot = ballbot.Ballbot()
    a, b = robot.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(robot.STATE_SIZE), np.eye(robot.INPUT_SIZE))
    controller = ballbot.StateFeedback(k)
    x0 = np.zeros(robot.STATE_SIZE)
    x0[:5] = [0.3, -0.2, 0.1, -0.08, 0.2]
    rate, rtol, atol = 100.0, 1e-6, 1e-9

    def ours():
        return robot.simulate(x0, t_final, controller, control_rate=rate, method="rk45", rtol=rtol, atol=atol)

    first_calls: list[Timing] = []

    def ours_in_a_row() -> None:
        first_calls.append(measured(ours))
        for _ in range(calls):
            ours()

    rhs = sympy_rhs() if rhs is None else rhs
    samples = round(t_final * rate)
    evaluations = 0

    def scipy_run() -> np.ndarray:
        nonlocal evaluations
        evaluations = 0
        states = [x0.copy()]
        for i in range(samples):
            tau = -k @ states[-1]
            sol = scipy.integrate.solve_ivp(
                rhs, (i / rate, (i + 1) / rate), states[-1], method="RK45", rtol=rtol, atol=atol, args=(tau,)
            )
            evaluations += sol.nfev
            states.append(sol.y[:, -1])
        return np.array(states)

    scipy_states = scipy_run()
    rounds = paired(ours_in_a_row, scipy_run, repeats)
    # first_calls[0] is paired()'s warm-up; each round's row leaves out its first call.
    first = Paired(first_calls[1:], rounds.b)
    times = Paired([Timing((t.wall - f.wall) / calls, (t.cpu - f.cpu) / calls) for t, f in zip(rounds.a, first.a)],
                   rounds.b)
    _, states, _, outcome = ours()
    difference = np.max(np.abs(states - scipy_states)) / np.max(np.abs(states))
    print(f"closed loop: {t_final:g} s, LQR at {rate:g} Hz, RK45 rtol={rtol:g} atol={atol:g} ({outcome.kind}); "
          f"{repeats} rounds in turn, shortest times")
    print(f"  ballbot.simulate:      {times.best_a() * 1e3:9.2f} ms wall, {times.best_a(cpu=True) * 1e3:9.2f} ms processor "
          f"(mean of {calls} calls in a row)")
    print(f"  scipy solve_ivp/{rhs_name}: {times.best_b() * 1e3:9.2f} ms wall, "
          f"{times.best_b(cpu=True) * 1e3:9.2f} ms processor ({evaluations} right-hand-side calls)")
    print(f"  the first call after scipy's run alone: {first.best_a(cpu=True) * 1e3:9.2f} ms processor, "
          f"ratio {first.spread(cpu=True)}")
    print(f"  ratio: {times.spread(cpu=True)} processor, {times.spread()} wall; "
          f"trajectories differ by {difference:.1e} (relative to the largest state)")
    return {"ratio": times.ratio(cpu=True), "ratio_first_call": first.ratio(cpu=True), "evaluations": evaluations,
            "difference": difference}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rate-json", action="store_true",
                        help="print batch_rate() in this process's instruction set as JSON, and nothing else")
    parser.add_argument("--batch-only", action="store_true", help="only the batch benchmarks")
    args = parser.parse_args()
    if args.rate_json:
        print(json.dumps(batch_rate(args.robots, args.steps, args.repeats)))
        return
    bench_batch(args.robots, args.steps, args.repeats)
    bench_batch_widths(args.robots, args.steps, args.repeats)
    if args.batch_only:
        return
    bench_closed_loop(args.repeats)


if __name__ == "__main__":
    main()
