"""``ballbot.sweep``: a sweep file's cases on the batch engine, each row what
``run_scenario`` of its case gives, written as ``ballbot sweep`` writes it,
and bad files and outputs refused naming the problem."""

from pathlib import Path

import numpy as np
import pytest

import ballbot

SWEEP = """
base = "robot-kugle-lqr"
seed = 5
record = ["outcome", "settling_time", "peak_tilt_deg", "peak_torque", "final_position_error"]

[set]
"simulation.duration" = 1.0

[[grid]]
path = "initial.q[2]"
values = [-0.2, 0.4]

[[draw]]
path = "model.actual.body_com_height"
dist = { kind = "uniform", min = -0.2, max = 0.2, relative = true }
count = 2
"""


def test_every_row_is_its_cases_run_alone(tmp_path: Path) -> None:
    file = tmp_path / "small.toml"
    file.write_text(SWEEP)
    done = ballbot.sweep(file)
    assert done["cases"] == 4 and done["output"] is None and done["invalid"] == 0
    columns = done["columns"]
    assert columns["case"].dtype == np.int64 and list(columns["case"]) == [0, 1, 2, 3]
    assert columns["seed"].dtype == np.uint64
    assert sum(done["outcomes"].values()) == 4
    base = ballbot.Scenario.load("robot-kugle-lqr")
    for k in range(4):
        overrides = {
            "simulation.duration": 1.0,
            "initial.q[2]": float(columns["initial.q[2]"][k]),
            "model.actual.body_com_height": float(columns["model.actual.body_com_height"][k]),
            "simulation.seed": int(columns["seed"][k]),
        }
        alone = base.with_overrides(overrides).run()
        assert columns["outcome"][k] == alone["outcome"]
        for name in ["peak_tilt_deg", "peak_torque", "final_position_error"]:
            assert columns[name][k] == alone[name], name
        want = alone["settling_time"]
        assert (np.isnan(columns["settling_time"][k]) and want is None) or columns["settling_time"][k] == want
    assert columns["error"] == [None] * 4


def test_results_are_written_as_the_command_writes_them(tmp_path: Path) -> None:
    file = tmp_path / "small.toml"
    file.write_text(SWEEP)
    out = tmp_path / "results" / "small.csv"
    done = ballbot.sweep(file, out, chunk=1)
    assert done["output"] == out and not Path(f"{out}.partial").exists()
    lines = out.read_text().splitlines()
    assert lines[0].startswith("case,seed,initial.q[2],model.actual.body_com_height,outcome,")
    assert len(lines) == 5
    again = tmp_path / "again.csv"
    ballbot.sweep(file, again, chunk=512)
    assert again.read_bytes() == out.read_bytes()


def test_bad_sweeps_and_outputs_are_refused(tmp_path: Path) -> None:
    file = tmp_path / "bad.toml"
    file.write_text('base = "robot-kugle-lqr"\n[[grid]]\npath = "initial.q[2]"\nvalues = []\n')
    with pytest.raises(ballbot.ScenarioError, match="bad.toml:4:10: values is empty") as caught:
        ballbot.sweep(file)
    assert (caught.value.line, caught.value.column) == (4, 10)
    with pytest.raises(ballbot.ScenarioError, match="no shipped sweep of that name: did you mean `roa-lqr-kugle`"):
        ballbot.sweep("roa-lqr-kuggle")
    file.write_text(SWEEP)
    for out, says in [(tmp_path, "refusing to write results"), (file, "refusing to write results"),
                      (tmp_path / "r.json", "unknown results format")]:
        with pytest.raises(ValueError, match=says):
            ballbot.sweep(file, out)
    with pytest.raises(ValueError, match="chunk = 0"):
        ballbot.sweep(file, chunk=0)
    assert file.read_text() == SWEEP
