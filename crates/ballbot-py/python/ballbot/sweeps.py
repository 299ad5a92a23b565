"""Sweeps on this machine or on Ray (``docs/sweeps.md``).

``sweep(sweep, output=None, *, chunk=512, engine="local", address=None)``
runs every case of a sweep file (its path, or a shipped sweep's name):

- ``engine="local"`` (the default): on the closed-loop batch engine on
  every core of this machine, without the GIL; nothing to start.
- ``engine="ray"``: as Ray tasks of ``chunk`` cases each, each task on the
  batch engine of its worker. ``ray.init()`` starts a local Ray when none
  is running and no cluster is named; ``address`` (or ``RAY_ADDRESS``)
  joins one. A task whose worker dies is retried, so a lost worker costs a
  retry, not a case. Needs Ray (``pip install 'ballbot[ray]'``).

Each case's row depends only on its own values and seed, so both engines
give the same rows, and the same results file, bit for bit, in any order
of completion. With ``output`` (``.parquet`` or ``.csv``) the results are
written as ``ballbot sweep`` writes them, each chunk journalled as it
comes in: a sweep interrupted (Ctrl-C, a lost driver) and started again
with the same arguments runs only the cases it lacks. Returns a dict:
``columns`` (numpy arrays by column name; text as lists), ``cases``,
``resumed``, ``invalid``, ``outcomes`` and ``output``.

``python -m ballbot.sweeps SWEEP -o RESULTS [--engine ray] [--address A]``
does the same from a shell (``ballbot sweep --engine ray`` runs it).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any

from ballbot._ballbot import Sweep, SweepJob, _sweep_local

__all__ = ["sweep"]

#: Cases per task and journal entry by default.
DEFAULT_CHUNK = 512

#: Retries of a task whose worker died (a killed process, a lost node).
TASK_RETRIES = 5


def _run_cases(plan: Sweep, start: int, end: int) -> bytes:
    """A Ray task: the rows of cases ``start`` to ``end - 1``."""
    return plan.run_cases(start, end)


def _progress(done: int, cases: int, started: float) -> None:
    """The progress line on a terminal, as the local engine draws it."""
    if not sys.stderr.isatty():
        return
    elapsed = time.monotonic() - started
    left = elapsed * (cases - done) / done if done else float("nan")
    sys.stderr.write(f"\r{done}/{cases} cases, {elapsed:.0f} s, eta {left:.0f} s   ")
    sys.stderr.flush()


@contextlib.contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None) -> Iterator[Any]:
    """Ray, started for the length of the block unless it is running: a
    local Ray (of ``num_cpus``), or the cluster at ``address`` (else
    ``RAY_ADDRESS``). A Ray started here is shut down at the end, and the
    signal handlers ``ray.init`` installs (its SIGTERM handler ends the
    process) are put back as they were."""
    try:
        import ray
    except ImportError as e:
        raise ImportError(
            "engine='ray' needs Ray, which is not installed: pip install 'ballbot[ray]' (or pip install ray)"
        ) from e
    if ray.is_initialized():
        yield ray
        return
    on_main = threading.current_thread() is threading.main_thread()
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)} if on_main else {}
    ray.init(address=address or os.environ.get("RAY_ADDRESS"), num_cpus=num_cpus, log_to_driver=False)
    try:
        yield ray
    finally:
        ray.shutdown()
        for s, handler in handlers.items():
            if handler is not None:
                signal.signal(s, handler)


def _on_ray(plan: Sweep, output: Any, chunk: int, address: str | None) -> dict[str, Any]:
    with ray_session(address) as ray:
        job = SweepJob(plan, output)
        task = ray.remote(max_retries=TASK_RETRIES)(_run_cases)
        shared = ray.put(plan)
        pending = {task.remote(shared, start, end): (start, end) for start, end in job.missing(chunk)}
        started = time.monotonic()
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1)
                for ref in ready:
                    del pending[ref]
                    job.add(ray.get(ref))
                _progress(job.done, plan.cases, started)
        except BaseException:
            for ref in pending:
                ray.cancel(ref, force=True)
            raise
        return job.finish()


def sweep(
    sweep: Any,
    output: Any = None,
    *,
    chunk: int = DEFAULT_CHUNK,
    engine: str = "local",
    address: str | None = None,
) -> dict[str, Any]:
    """Runs every case of ``sweep`` (see the module's documentation)."""
    if engine == "local":
        if address is not None:
            raise ValueError("address= names a Ray cluster: it needs engine='ray'")
        return _sweep_local(sweep, output, chunk=chunk)
    if engine == "ray":
        if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
            raise ValueError(f"chunk = {chunk!r}: expected at least one case at a time")
        return _on_ray(Sweep.load(sweep), output, chunk, address)
    raise ValueError(f"engine = {engine!r}: expected 'local' or 'ray'")


def main(argv: list[str] | None = None) -> int:
    """``python -m ballbot.sweeps``: the exit codes of ``ballbot sweep``."""
    from ballbot import ScenarioError

    parser = argparse.ArgumentParser(prog="python -m ballbot.sweeps", description="Run a ballbot sweep.")
    parser.add_argument("sweep", help="a sweep file, or the name of a shipped sweep")
    parser.add_argument("-o", "--output", required=True, help="results file (.parquet or .csv)")
    parser.add_argument("--chunk", type=int, default=DEFAULT_CHUNK, help="cases per task")
    parser.add_argument("--engine", choices=["local", "ray"], default="local")
    parser.add_argument("--address", default=None, help="the Ray cluster to join (default: RAY_ADDRESS, else a local Ray)")
    args = parser.parse_args(argv)
    started = time.monotonic()
    try:
        done = sweep(args.sweep, args.output, chunk=args.chunk, engine=args.engine, address=args.address)
    except (ScenarioError, ValueError, ImportError) as e:
        print(f"\nerror: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"\nerror: {e}", file=sys.stderr)
        return 4
    except KeyboardInterrupt:
        print("\ninterrupted: the cases done are kept; the same command resumes from them", file=sys.stderr)
        return 130
    outcomes = ", ".join(f"{n} {name}" for name, n in done["outcomes"].items())
    resumed = f", {done['resumed']} of them from an earlier run" if done["resumed"] else ""
    elapsed = time.monotonic() - started
    print(f"{args.sweep}: {done['cases']} cases ({outcomes}){resumed} in {elapsed:.1f} s; wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
