"""The ballbot crate against MuJoCo on a comparable model (mujoco/ballbot.xml).

1. Agreement: at upright the two models' accelerations agree (the check
   that the MuJoCo model is the same robot), and how far their trajectories
   part from a small tilt.
2. One robot: ``mujoco.mj_step`` (RK4, 1 ms) against one ballbot RK4 step,
   both as one Python call doing 1000 steps (``mj_step(..., nstep=1000)``,
   ``step_batch`` on one row with ``steps=1000``) and as one Python call a
   step (``mj_step``, ``Ballbot.step``).
3. Batches: ``mujoco.rollout`` of 4096 robots x 1000 steps on every core
   against ``Ballbot.step_batch(..., steps=1000)``.

Each pair is timed in turn (A B A B ...) in this one run; the ratios are
the medians of the rounds' ratios. MuJoCo is an optional benchmark
dependency: ``pip install -r crates/ballbot-py/bench/requirements-bench.txt``.

Run: ``.venv/bin/python crates/ballbot-py/bench/mujoco_compare.py``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

import ballbot
from bench import DT
from timing import paired
from workload import TILTS, batch_arguments, batch_start, count, usable_cpus

MODEL = Path(__file__).resolve().with_name("mujoco") / "ballbot.xml"
# Relative difference of the accelerations at upright that the model file's
# 17-digit numbers and its 1e-12 kg m^2 wheel spin inertia allow.
UPRIGHT_AGREEMENT = 1e-9
# Tilt (rad) at which gravity is compared, and the relative difference
# allowed there: the models part by about 1e-8 at that tilt, and a 0.1 %
# error in a mass, a length or gravity shows as 1e-3.
TINY_TILT = 1e-7
TILTED_AGREEMENT = 1e-6
# How far the batches' final states may part, relative to how far they
# moved: 7e-3 after 1 s from tilts of at most START_TILT; a rollout that
# did not step, or stepped other robots, is off by about 1.
BATCH_AGREEMENT = 0.1


def import_mujoco() -> ModuleType:
    """MuJoCo's Python module, or ImportError saying how to install it."""
    try:
        import mujoco
        import mujoco.rollout  # noqa: F401  (the batch API is a submodule)
    except ImportError as error:
        raise ImportError(
            "MuJoCo is not installed: pip install -r crates/ballbot-py/bench/requirements-bench.txt"
        ) from error
    return mujoco


def set_state(data: Any, x: np.ndarray, tau: np.ndarray) -> None:
    """Puts the ballbot state ``x`` (q then q_dot) and torques into ``data``."""
    nq = len(data.qpos)
    data.qpos[:] = x[:nq]
    data.qvel[:] = x[nq:]
    data.ctrl[:] = tau
    data.time = 0.0


def agreement(mujoco: ModuleType, model: Any, robot: ballbot.Ballbot) -> dict[str, float]:
    """Checks that both models are the same robot at upright, and measures
    how far they part in 0.5 s of falling from a 0.01 rad tilt."""
    sizes = (2 * model.nq, 2 * model.nv, model.nu)
    if sizes != (robot.STATE_SIZE, robot.STATE_SIZE, robot.INPUT_SIZE):
        raise SystemExit(
            f"{MODEL} is not the ballbot: states {2 * model.nq} (positions and velocities), inputs {model.nu}; "
            f"the ballbot has {robot.STATE_SIZE} and {robot.INPUT_SIZE}"
        )
    data = mujoco.MjData(model)

    def differ(x: np.ndarray, tau: np.ndarray) -> float:
        """Largest difference of the accelerations, relative to the largest."""
        set_state(data, x, tau)
        mujoco.mj_forward(model, data)
        ours = robot.derivative(x, tau)[model.nq :]
        return float(np.max(np.abs(data.qacc - ours)) / np.max(np.abs(ours)))

    # At rest at upright (heading 0) both have the same mass matrix and
    # input matrix; a tilt of TINY_TILT rad brings in gravity, where the
    # models part by about a relative 0.1 x the tilt (their mass and input
    # matrices differ to first order in it).
    rng = np.random.default_rng(0)
    upright = np.zeros(robot.STATE_SIZE)
    torques = max(differ(upright, rng.uniform(-1, 1, model.nu)) for _ in range(8))
    tilted = np.zeros(robot.STATE_SIZE)
    tilted[TILTS] = [TINY_TILT, -0.6 * TINY_TILT]
    gravity = differ(tilted, np.zeros(model.nu))
    for name, worst, allowed in (("under torques at upright", torques, UPRIGHT_AGREEMENT),
                                 (f"from gravity at a {TINY_TILT:g} rad tilt", gravity, TILTED_AGREEMENT)):
        if not worst <= allowed:
            raise SystemExit(
                f"{MODEL} is not the ballbot: accelerations {name} differ by {worst:.1e} "
                f"(relative; allowed {allowed:g})"
            )
    x0 = np.zeros(robot.STATE_SIZE)
    x0[TILTS] = [0.01, -0.005]
    tau0 = np.zeros(model.nu)
    steps = round(0.5 / DT)
    ours = robot.step_batch(x0[None], tau0[None], DT, steps=steps)[0]
    set_state(data, x0, tau0)
    mujoco.mj_step(model, data, nstep=steps)
    theirs = np.concatenate((data.qpos, data.qvel))
    parted = float(np.max(np.abs(theirs - ours)) / np.max(np.abs(ours)))
    print("agreement of the MuJoCo model (mujoco/ballbot.xml) with ballbot.Ballbot()")
    print(f"  accelerations at rest, under random torques at upright: differ by {torques:.1e} (relative)")
    print(f"  accelerations at rest, from gravity at a {TINY_TILT:g} rad tilt: differ by {gravity:.1e} (relative)")
    print(f"  states after 0.5 s of falling from a 0.01 rad tilt to {np.hypot(*ours[TILTS]):.2f} rad: "
          f"differ by {parted:.1e} (relative)")
    return {"torques": torques, "gravity": gravity, "parted": parted}


def single(mujoco: ModuleType, model: Any, robot: ballbot.Ballbot, calls: int, rounds: int) -> dict[str, float]:
    """One robot: MuJoCo's RK4 step against the ballbot's, both restarted
    ``calls`` times from the same small tilt for 1 s: 1000 steps a call,
    and one call a step."""
    data = mujoco.MjData(model)
    # Heading 0: the MuJoCo model's transmission is its upright
    # linearisation at heading 0 (mujoco/ballbot.xml).
    row, tau_row = batch_start(robot, 1, headings=False)
    x0, tau = row[0].copy(), tau_row[0]
    steps = round(1.0 / DT)

    def ours_one_call() -> None:
        for _ in range(calls):
            row[0] = x0
            robot.step_batch(row, tau_row, DT, steps=steps, out=row)

    def theirs_one_call() -> None:
        for _ in range(calls):
            set_state(data, x0, tau)
            mujoco.mj_step(model, data, nstep=steps)

    def ours_per_call() -> None:
        x = x0
        for _ in range(steps):
            x = robot.step(x, tau, DT)

    def theirs_per_call() -> None:
        set_state(data, x0, tau)
        for _ in range(steps):
            mujoco.mj_step(model, data)

    inside = paired(ours_one_call, theirs_one_call, rounds)
    per_step = paired(ours_per_call, theirs_per_call, rounds)
    ns = 1e9 / (calls * steps)
    ns_call = 1e9 / steps
    print(f"one robot, RK4 at {DT * 1e3:g} ms for 1 s ({steps} steps), this thread only; "
          "ns a step in processor time, ratios in processor and wall time")
    for name, times, scale in (("one call of 1000 steps", inside, ns), ("one call a step", per_step, ns_call)):
        print(f"  {name:22s}  ballbot {times.best_a(cpu=True) * scale:6.0f} ns, "
              f"MuJoCo mj_step {times.best_b(cpu=True) * scale:6.0f} ns  -> {times.spread(cpu=True)} processor, "
              f"{times.spread()} wall")
    return {
        "ours_ns": inside.best_a(cpu=True) * ns,
        "mujoco_ns": inside.best_b(cpu=True) * ns,
        "ratio": inside.ratio(cpu=True),
        "ratio_per_call": per_step.ratio(cpu=True),
    }


def batch(
    mujoco: ModuleType, model: Any, robot: ballbot.Ballbot, robots: int, steps: int, rounds: int
) -> dict[str, float]:
    """``mujoco.rollout`` against ``step_batch`` on every core: the same
    robots from the same states for the same steps."""
    cores = len(usable_cpus())
    # Heading 0, as in `single`; there the batch's sine skips its reduction
    # for all three angles (the rates of parallel.py face every way).
    start, tau = batch_start(robot, robots, headings=False)
    x = start.copy()

    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    initial = np.empty((robots, mujoco.mj_stateSize(model, spec)))
    for i, row in enumerate(start):
        set_state(data, row, tau[i])
        mujoco.mj_getState(model, data, initial[i], spec)
    control = tau[:, None, :]
    states = np.empty((robots, steps, initial.shape[1]))
    datas = [mujoco.MjData(model) for _ in range(cores)]
    pool = mujoco.rollout.Rollout(nthread=cores)

    def ours() -> None:
        x[:] = start
        robot.step_batch(x, tau, DT, steps=steps, out=x)

    def theirs() -> None:
        pool.rollout(model, datas, initial, control, nstep=steps, state=states)

    try:
        times = paired(ours, theirs, rounds)
    finally:
        pool.close()
    # The last state of each rollout: time, then qpos and qvel.
    final = states[:, -1, 1 : 1 + 2 * model.nq]
    parted = float(np.max(np.abs(final - x)) / np.max(np.abs(x - start)))
    if not parted <= BATCH_AGREEMENT:
        raise SystemExit(f"MuJoCo's rollout did not step the same robots: its final states differ from "
                         f"step_batch's by {parted:.1e} of their change (allowed {BATCH_AGREEMENT:g})")
    work = robots * steps
    ours_rate = work / times.best_a()
    theirs_rate = work / times.best_b()
    print(f"batch: {robots} robots x {steps} RK4 steps on {cores} cores, from the same states")
    print(f"  ballbot step_batch(steps={steps}): {ours_rate / 1e6:6.2f} M robot-steps/s "
          f"({times.best_a(cpu=True) / work * 1e9:.0f} core-ns a robot-step)")
    print(f"  MuJoCo rollout ({cores} threads):   {theirs_rate / 1e6:6.2f} M robot-steps/s "
          f"({times.best_b(cpu=True) / work * 1e9:.0f} core-ns a robot-step)")
    print(f"  ratio {times.spread()} wall, {times.spread(cpu=True)} processor")
    print(f"  final states differ by {parted:.1e} of their change (the models part away from upright)")
    return {"ours_rate": ours_rate, "mujoco_rate": theirs_rate, "ratio": times.ratio()}


def run(robots: int, steps: int, single_calls: int, rounds: int) -> dict[str, dict[str, float]]:
    """Every comparison with MuJoCo; ImportError when MuJoCo is missing."""
    mujoco = import_mujoco()
    model = mujoco.MjModel.from_xml_path(str(MODEL))
    robot = ballbot.Ballbot()
    print(f"MuJoCo {mujoco.__version__}")
    return {
        "agreement": agreement(mujoco, model, robot),
        "single": single(mujoco, model, robot, single_calls, rounds),
        "batch": batch(mujoco, model, robot, robots, steps, rounds),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    batch_arguments(parser)
    parser.add_argument("--single-calls", type=count, default=20, help="1 s runs of one robot timed a round")
    parser.add_argument("--rounds", type=count, default=5, help="A B pairs timed")
    args = parser.parse_args()
    try:
        run(args.robots, args.steps, args.single_calls, args.rounds)
    except ImportError as error:
        sys.exit(str(error))


if __name__ == "__main__":
    main()
