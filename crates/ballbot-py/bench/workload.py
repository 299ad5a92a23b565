"""The robots the peer benchmarks step: the same start for every contender."""

from __future__ import annotations

import argparse
import os
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # not imported at run time: parallel.py pins its worker before ballbot loads
    import ballbot

# The batch the performance aims are stated for: robots x RK4 steps of 1 ms.
ROBOTS = 4096
STEPS = 1000
# The tilts psi_x, psi_y and the heading psi_z in the ballbot's state (docs/model.md).
TILTS = slice(2, 4)
HEADING = 4
# Largest start tilt (rad): the unstable, uncontrolled robots stay finite
# (and near upright) for 1 s.
START_TILT = 1e-4


def batch_start(robot: ballbot.Ballbot, robots: int, headings: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Start states (``robots`` x state size) at random small tilts and,
    with ``headings``, random headings in [-pi, pi), seed 0, and zero
    torques (``robots`` x input size). Robots face every way in use: the
    batch's sine skips its reduction only for angles within pi/4, so
    headings of 0 alone would time it at its cheapest."""
    rng = np.random.default_rng(0)
    start = np.zeros((robots, robot.STATE_SIZE))
    start[:, TILTS] = rng.uniform(-START_TILT, START_TILT, (robots, 2))
    if headings:
        start[:, HEADING] = rng.uniform(-np.pi, np.pi, robots)
    return start, np.zeros((robots, robot.INPUT_SIZE))


def batch_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds ``--robots`` and ``--steps``, the batch's sizes, to ``parser``."""
    parser.add_argument("--robots", type=count, default=ROBOTS, help=f"robots in the batch ({ROBOTS})")
    parser.add_argument("--steps", type=count, default=STEPS, help=f"RK4 steps of each ({STEPS})")


def count(text: str) -> int:
    """A command-line size (robots, steps, rounds): a whole number >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 1, got {text!r}")
    return value


def usable_cpus() -> list[int]:
    """The CPUs this process may run on (all of them where that is unknown)."""
    if hasattr(os, "sched_getaffinity"):
        return sorted(os.sched_getaffinity(0))
    return list(range(os.cpu_count() or 1))
