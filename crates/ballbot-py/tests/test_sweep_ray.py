"""The sweeps' Ray engine on a local Ray of two CPUs: the same results file
as the local engine, bit for bit, also when a worker process is killed in
the middle of the sweep (a retry, not a lost case); a missing Ray is a clear
error naming it."""

import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import ballbot
from ballbot.sweeps import ray_session

SWEEP = """
base = "robot-kugle-lqr"
seed = 9
record = ["outcome", "fall_time", "settling_time", "peak_tilt", "peak_torque", "final_position_error"]

[set]
"simulation.duration" = {duration}

[[grid]]
path = "initial.q[2]"
values = {{ from = -0.3, to = 0.3, steps = 4 }}

[[draw]]
path = "model.actual.body_mass"
dist = {{ kind = "normal", mean = 0.0, sd = 0.05, relative = true, min = -0.15, max = 0.15 }}
count = {count}
"""


@pytest.fixture(scope="module")
def local_ray() -> Iterator[None]:
    with ray_session(num_cpus=2):
        yield


def sweep_file(tmp_path: Path, duration: float, count: int) -> Path:
    file = tmp_path / "small.toml"
    file.write_text(SWEEP.format(duration=duration, count=count))
    return file


def test_a_sweep_pickles_and_runs_its_cases_where_its_files_are_not(tmp_path: Path) -> None:
    plan = ballbot.Sweep.load(sweep_file(tmp_path, 0.5, 2))
    again = pickle.loads(pickle.dumps(plan))
    assert (again.cases, again.paths, again.record) == (plan.cases, plan.paths, plan.record)
    assert again.run_cases(2, 5) == plan.run_cases(2, 5)
    with pytest.raises(ValueError, match="expected 0 <= start <= end <= 8"):
        plan.run_cases(3, 9)


def test_ray_and_local_give_the_same_file(tmp_path: Path, local_ray: None) -> None:
    file = sweep_file(tmp_path, 1.0, 5)
    local, remote = tmp_path / "local.parquet", tmp_path / "ray.parquet"
    ballbot.sweep(file, local)
    done = ballbot.sweep(file, remote, engine="ray", chunk=3)
    assert done["cases"] == 20 and not Path(f"{remote}.partial").exists()
    assert remote.read_bytes() == local.read_bytes()
    # In memory too.
    columns = ballbot.sweep(file, engine="ray", chunk=7)["columns"]
    assert list(columns["case"]) == list(range(20))


def ray_task_processes() -> list[int]:
    """The processes running a sweep task now."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            title = Path(f"/proc/{entry}/cmdline").read_bytes()
        except OSError:
            continue
        if b"ray::_run_cases" in title:
            found.append(int(entry))
    return found


@pytest.mark.skipif(sys.platform != "linux", reason="finds Ray's workers through /proc")
def test_a_killed_worker_costs_a_retry_not_a_case(tmp_path: Path, local_ray: None) -> None:
    file = sweep_file(tmp_path, 3.0, 6)
    local, remote = tmp_path / "local.parquet", tmp_path / "ray.parquet"
    ballbot.sweep(file, local)
    killed: list[int] = []

    def kill_one() -> None:
        deadline = time.monotonic() + 120
        while not killed and time.monotonic() < deadline:
            for pid in ray_task_processes():
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                return
            time.sleep(0.02)

    killer = threading.Thread(target=kill_one)
    killer.start()
    ballbot.sweep(file, remote, engine="ray", chunk=2)
    killer.join()
    assert killed, "no worker was running a task to kill"
    assert remote.read_bytes() == local.read_bytes()


def test_without_ray_the_error_names_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    file = sweep_file(tmp_path, 0.5, 1)
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ImportError, match=r"engine='ray' needs Ray.*pip install 'ballbot\[ray\]'"):
        ballbot.sweep(file, engine="ray")
    with pytest.raises(ValueError, match="engine = 'dask'"):
        ballbot.sweep(file, engine="dask")
    with pytest.raises(ValueError, match="needs engine='ray'"):
        ballbot.sweep(file, address="ray://nowhere:10001")


def test_the_command_line_runs_the_ray_engine(tmp_path: Path) -> None:
    """``ballbot sweep --engine ray`` through this interpreter: the local
    engine's file (``BALLBOT_BIN`` is the binary ``scripts/test`` built)."""
    import subprocess

    binary = Path(os.environ.get("BALLBOT_BIN", Path(__file__).parents[3] / "target" / "debug" / "ballbot"))
    assert binary.is_file(), f"no ballbot binary at {binary}: build it (cargo build -p ballbot-cli) or set BALLBOT_BIN"
    file = sweep_file(tmp_path, 0.5, 2)
    local, remote = tmp_path / "local.csv", tmp_path / "ray.csv"
    ballbot.sweep(file, local)
    env = dict(os.environ, BALLBOT_PYTHON=sys.executable)
    run = subprocess.run([binary, "sweep", file, "-o", remote, "--engine", "ray", "--chunk", "3"],
                         env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert "8 cases" in run.stdout
    assert remote.read_bytes() == local.read_bytes()
