"""Paired timings: two workloads measured in turn, A B A B ..., so that a
ratio holds when a shared machine's speed drifts during the run.

Each run is timed twice: wall time, and processor time (all threads of the
process, ``time.process_time``). On a machine shared with other jobs the
processor time of a single-threaded workload is what it costs, however
often it was descheduled; the wall time of a multi-threaded one is what a
user waits.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

R = TypeVar("R")


@dataclass(frozen=True)
class Timing:
    """One run: wall and processor seconds."""

    wall: float
    cpu: float


def measured(run: Callable[[], object]) -> Timing:
    """Times ``run()`` in this process."""
    wall, cpu = time.perf_counter(), time.process_time()
    run()
    return Timing(time.perf_counter() - wall, time.process_time() - cpu)


@dataclass(frozen=True)
class Paired:
    """Timings of workloads ``a`` and ``b``, round by round."""

    a: list[Timing]
    b: list[Timing]

    def ratios(self, cpu: bool = False) -> list[float]:
        """``b / a`` of each round (how many times faster ``a`` is), in
        processor time if ``cpu`` else in wall time."""
        pick = (lambda t: t.cpu) if cpu else (lambda t: t.wall)
        return [pick(tb) / pick(ta) for ta, tb in zip(self.a, self.b)]

    def ratio(self, cpu: bool = False) -> float:
        """Median of the per-round ratios."""
        return statistics.median(self.ratios(cpu))

    def spread(self, cpu: bool = False) -> str:
        """The per-round ratios' median and range, for printing."""
        r = self.ratios(cpu)
        return f"{statistics.median(r):.2f}x (rounds {min(r):.2f}-{max(r):.2f}x)"

    def best_a(self, cpu: bool = False) -> float:
        """Shortest time of ``a`` (s)."""
        return min(t.cpu if cpu else t.wall for t in self.a)

    def best_b(self, cpu: bool = False) -> float:
        """Shortest time of ``b`` (s)."""
        return min(t.cpu if cpu else t.wall for t in self.b)


def paired(
    a: Callable[[], R],
    b: Callable[[], R],
    rounds: int,
    measure: Callable[[Callable[[], R]], Timing] = measured,
) -> Paired:
    """Runs ``a`` and ``b`` once each to warm up, then ``rounds`` times in
    turn, each timed by ``measure(run)`` (in this process unless told
    otherwise)."""
    a()
    b()
    times_a: list[Timing] = []
    times_b: list[Timing] = []
    for _ in range(rounds):
        times_a.append(measure(a))
        times_b.append(measure(b))
    return Paired(times_a, times_b)
