"""Paired timings: two workloads measured in turn, A B A B ..., so that a
ratio holds when a shared machine's speed drifts during the run."""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass

from bench import timed


@dataclass(frozen=True)
class Paired:
    """Wall times (s) of workloads ``a`` and ``b``, round by round."""

    a: list[float]
    b: list[float]

    @property
    def ratios(self) -> list[float]:
        """``b / a`` of each round: how many times faster ``a`` is."""
        return [tb / ta for ta, tb in zip(self.a, self.b)]

    def ratio(self) -> float:
        """Median of the per-round ratios."""
        return statistics.median(self.ratios)

    def spread(self) -> str:
        """The per-round ratios' median and range, for printing."""
        r = self.ratios
        return f"{statistics.median(r):.2f}x (rounds {min(r):.2f}-{max(r):.2f}x)"

    def best_a(self) -> float:
        return min(self.a)

    def best_b(self) -> float:
        return min(self.b)


def paired(
    a: Callable[[], object],
    b: Callable[[], object],
    rounds: int,
    measure: Callable[[Callable[[], object]], float] = timed,
) -> Paired:
    """Runs ``a`` and ``b`` once each to warm up, then ``rounds`` times in
    turn, each time as long as ``measure(run)`` says (the wall time of the
    call unless told otherwise)."""
    a()
    b()
    times_a: list[float] = []
    times_b: list[float] = []
    for _ in range(rounds):
        times_a.append(measure(a))
        times_b.append(measure(b))
    return Paired(times_a, times_b)
