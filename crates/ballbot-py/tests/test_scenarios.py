"""Scenarios from Python as data: ``Scenario.load`` of a shipped name, a
path, TOML text or a dict; overrides by path that resolve to the plan of
the edited file; errors that name the path and the rule."""

import os
from pathlib import Path

import numpy as np
import pytest

import ballbot

SCENARIOS = Path(__file__).resolve().parents[3] / "scenarios"


def test_a_scenario_loads_from_a_name_a_path_text_or_a_dict() -> None:
    by_name = ballbot.Scenario.load("lqr")
    by_path = ballbot.Scenario.load(SCENARIOS / "lqr.toml")
    by_bytes = ballbot.Scenario.load(bytes(SCENARIOS / "lqr.toml"))
    by_text = ballbot.Scenario.load((SCENARIOS / "lqr.toml").read_text())
    assert by_name.name == by_path.name == by_bytes.name == "lqr" and by_text.name == "scenario"
    plans = [s.plan() for s in (by_name, by_path, by_bytes, by_text)]
    for p in plans[1:]:
        assert (p.gain == plans[0].gain).all() and (p.x0 == plans[0].x0).all()
    table = {
        "description": "from a dict",
        "model": {"kind": "ballbot", "robot": "kugle"},
        "initial": {"q": np.array([0.0, 0.0, 0.05, 0.0, 0.0])},
        "simulation": {"duration": 1.0, "integrator": {"kind": "rk4"}},
        "controller": {"kind": "lqr", "states": "full", "q": [1.0] * 10, "r": [1, 1, 1]},
        "disturbance": [{"kind": "impulse", "t": 0.5, "impulse": (0.5, 0.0, 0.0)}],
    }
    summary = ballbot.Scenario.load(table).run()
    assert summary["outcome"] == "completed" and summary["peak_tilt_deg"] is not None, summary


def test_overrides_resolve_to_the_plan_of_the_edited_file(tmp_path: Path) -> None:
    text = (SCENARIOS / "lqr-tilt-heading.toml").read_text()
    edited = tmp_path / "lqr-tilt-heading.toml"
    edited.write_text(text.replace("q = [0.0, 0.0, 0.25, -0.25, 0.25]", "q = [0.0, 0.0, 0.1, -0.25, 0.25]")
                      .replace("q = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]", "q = [1.0, 1.0, 1.0, 10.0, 1.0, 1.0]"))
    scenario = ballbot.Scenario.load("lqr-tilt-heading").with_overrides({"initial.q[2]": 0.1, "controller.q[3]": 10})
    assert scenario.overrides == [("initial.q[2]", "0.1"), ("controller.q[3]", "10")]
    plan, by_hand = scenario.plan(), ballbot.Scenario.load(edited).plan()
    assert (plan.gain == by_hand.gain).all() and (plan.x0 == by_hand.x0).all()
    assert plan.gain.shape == (4, 10) and plan.model == "ballbot"
    heavier = ballbot.Scenario.load("lqr-tilt-heading").with_overrides({"model.params.body_mass": 12.0}).plan()
    assert heavier.parameters["body_mass"] == 12.0 and (heavier.gain != plan.gain).any()
    # Runs as the edited file does, bit for bit.
    a = scenario.with_overrides({"simulation.duration": 1.0}).run()
    b = ballbot.Scenario.load(edited).with_overrides({"simulation.duration": 1.0}).run()
    assert a["t_end"] == 1.0 and (a["final_state"] == b["final_state"]).all()
    # The original is unchanged.
    assert ballbot.Scenario.load("lqr-tilt-heading").overrides == []


def test_an_override_error_names_the_path_and_the_rule() -> None:
    lqr = ballbot.Scenario.load("lqr")
    with pytest.raises(ballbot.ScenarioError, match=r"model\.params\.body_mass: .*= -1: must be positive") as e:
        lqr.with_overrides({"model.params.body_mass": -1.0}).plan()
    assert e.value.line is None and e.value.column is None
    with pytest.raises(ballbot.ScenarioError, match=r"nope\.x: unknown field `nope`"):
        lqr.with_overrides({"nope.x": 1}).plan()
    with pytest.raises(ballbot.ScenarioError, match=r"initial\.q\[9\]: index 9 is out of range"):
        lqr.with_overrides({"initial.q[9]": 1.0})
    with pytest.raises(ballbot.ScenarioError, match=r"is outside \(-pi/2, pi/2\).*radians, not degrees"):
        lqr.with_overrides({"initial.q[2]": 6.2}).plan()
    with pytest.raises(TypeError, match=r"simulation\.duration: a object is no scenario value"):
        lqr.with_overrides({"simulation.duration": object()})
    with pytest.raises(TypeError, match="path must be a str"):
        lqr.with_overrides({1: 2.0})  # type: ignore[dict-item]
    with pytest.raises(TypeError, match="expected a path"):
        ballbot.Scenario.load(3.5)  # type: ignore[arg-type]
    with pytest.raises(FileNotFoundError, match="did you mean `lqr-fast`"):
        ballbot.Scenario.load("lqr-fats")
    # TOML text: its syntax is checked when loaded, the rest when resolved.
    with pytest.raises(ballbot.ScenarioError, match="scenario text:1:"):
        ballbot.Scenario.load("description = [\n")
    with pytest.raises(ballbot.ScenarioError, match="scenario text:1:15: invalid type: integer"):
        ballbot.Scenario.load("description = 1\n").plan()


def test_a_log_reads_back_as_arrays_exactly(tmp_path: Path) -> None:
    log = tmp_path / "runs" / "kugle.mcap"
    scenario = ballbot.Scenario.load("robot-kugle-lqr").with_overrides(
        {"simulation.duration": 0.5, "output.state_rate": 1000.0})
    summary = scenario.run(log=log)
    data = ballbot.read_log(log)
    assert data["robot"] == "kugle" and data["model"] == "ballbot" and data["name"] == "robot-kugle-lqr"
    assert "simulation.duration = 0.5" in data["overrides"]
    assert data["states"].shape == (summary["samples"] + 1, 10) and data["states"].dtype == np.float64
    assert data["applied"].shape == (summary["samples"], 3) and data["commands"].shape == data["applied"].shape
    assert data["state_names"][:3] == ["x", "y", "psi_x"]
    # The final state is the run's own, to the bit.
    assert data["states"][-1].tobytes() == summary["final_state"].tobytes()
    assert data["times"][-1] == summary["t_end"] == 0.5
    assert data["parameters"] == scenario.plan().parameters
    with pytest.raises(FileNotFoundError):
        ballbot.read_log(tmp_path / "missing.mcap")
    (tmp_path / "text.mcap").write_text("no log")
    with pytest.raises(ValueError, match="not an MCAP log"):
        ballbot.read_log(tmp_path / "text.mcap")
    with pytest.raises(IsADirectoryError):
        ballbot.read_log(tmp_path)


def test_a_log_gives_back_the_stages_and_the_sensor_readings(tmp_path: Path) -> None:
    log = tmp_path / "motors.mcap"
    scenario = ballbot.Scenario.load("robot-kugle-motors").with_overrides({
        "simulation.duration": 0.2, "simulation.seed": 3, "output.state_rate": "every",
        "sensors.imu.rate": 500.0, "sensors.imu.gyro_noise_density": 1.7e-4,
        "sensors.encoders.rate": 1000.0, "actuators.current_limit": 12.0})
    summary = scenario.run(log=log)
    data = ballbot.read_log(log)
    assert data["delay"] == 1 and data["seed"] == 3
    assert data["motors"]["current_limit"] == 12.0 and data["motors"]["drive"] == "current"
    wheels, states = len(data["wheel_azimuths_deg"]), len(data["state_names"])
    assert data["motor_torques"].shape == (summary["samples"], wheels)
    assert np.all(np.abs(data["motor_currents"]) <= 12.0)
    # A reading at the start, then every 2 ms (IMU) and every 1 ms (encoders).
    assert data["gyro"].shape == (101, 3) and data["accel"].shape == (101, 3)
    assert data["imu_times"][:3].tolist() == pytest.approx([0.0, 0.002, 0.004], abs=1e-15)
    assert data["counts"].shape == (201, wheels) and data["counts"].dtype == np.int64
    assert np.all(data["counts"][0] == 0)
    # The controller read the complementary estimate, close to the truth.
    assert data["estimates"].shape == (summary["samples"], states)
    psi_x = data["state_names"].index("psi_x")
    assert np.max(np.abs(data["estimates"][:, psi_x] - data["states"][:-1, psi_x])) < 0.01
    # Without stages or sensors the same keys, empty.
    plain = tmp_path / "plain.mcap"
    ballbot.Scenario.load("robot-kugle-lqr").with_overrides({"simulation.duration": 0.1}).run(log=plain)
    empty = ballbot.read_log(plain)
    assert empty["motors"] is None and empty["delay"] == 0
    assert empty["gyro"].shape == (0, 3) and empty["counts"].shape == (0, len(empty["wheel_azimuths_deg"]))
    assert empty["estimates"].shape == (0, len(empty["state_names"]))


def test_paths_are_taken_as_os_fspath_takes_them(tmp_path: Path) -> None:
    """str, bytes and os.PathLike, for the scenario and the log, everywhere a
    path goes; anything else is a TypeError naming the argument."""
    for path, log in [
        (b"cart-arc", os.fsencode(tmp_path / "a.mcap")),
        (SCENARIOS / "cart-arc.toml", tmp_path / "b.mcap"),
        (os.fsencode(SCENARIOS / "cart-arc.toml"), str(tmp_path / "c.mcap")),
    ]:
        summary = ballbot.run_scenario(path, log=log)
        assert summary["outcome"] == "completed" and summary["log"] == Path(os.fsdecode(log))
    assert ballbot.Scenario.load("cart-arc").run(log=os.fsencode(tmp_path / "d.mcap"))["log_bytes"] > 0
    assert ballbot.Scenario.load("cart-arc").plan().run(log=os.fsencode(tmp_path / "e.mcap"))["log_bytes"] > 0
    for bad, what in [(lambda: ballbot.run_scenario(12), "path"), (lambda: ballbot.run_scenario("cart-arc", log=1.5), "log")]:
        with pytest.raises(TypeError, match=f"{what}: expected a path \\(str, bytes or os.PathLike\\), got"):
            bad()


def test_a_trace_holds_every_sample_as_the_log_does(tmp_path: Path) -> None:
    """trace=True keeps the run's every control sample in memory: the same
    numbers, to the bit, as the log read back when it records every sample."""
    for name in ["robot-kugle-lqr", "cart-arc"]:
        scenario = ballbot.Scenario.load(name).with_overrides(
            {"simulation.duration": 1.0, "output.state_rate": "every"}
        )
        log = tmp_path / f"{name}.mcap"
        summary = scenario.run(log=log, trace=True)
        trace, data = summary["trace"], ballbot.read_log(log)
        samples = summary["samples"]
        assert trace["x"].shape == (samples + 1, len(summary["final_state"]))
        assert trace["applied"].shape == trace["command"].shape == (samples, data["applied"].shape[1])
        for ours, theirs in [("t", "times"), ("x", "states"), ("command", "commands"), ("applied", "applied")]:
            assert trace[ours].tobytes() == data[theirs].tobytes(), (name, ours)
        assert trace["x"][-1].tobytes() == summary["final_state"].tobytes()
        assert "trace" not in scenario.run()
        plan_trace = scenario.plan().run(trace=True)["trace"]
        assert plan_trace["applied"].tobytes() == trace["applied"].tobytes()


def test_run_batch_gives_each_plan_its_own_summary() -> None:
    base = ballbot.Scenario.load("robot-kugle-lqr").with_overrides({"simulation.duration": 0.5})
    tilt = ballbot.Ballbot.from_robot("kugle").STATE_NAMES.index("psi_x")
    plans = [
        base.with_overrides({"model.params.body_mass": 13.0 + 0.5 * i, f"initial.q[{tilt}]": 0.02 * i}).plan()
        for i in range(9)
    ]
    mixed = [*plans, ballbot.Scenario.load("cart-straight").with_overrides({"simulation.duration": 0.5})]
    batch = ballbot.run_batch(mixed)
    alone = [p.run() for p in plans] + [mixed[-1].run()]
    assert len(batch) == len(alone)
    for got, want in zip(batch, alone, strict=True):
        assert got.keys() == want.keys()
        for key, value in want.items():  # every number, to the bit
            assert np.array_equal(got[key], value) if isinstance(value, np.ndarray) else got[key] == value, key
    assert len({s["final_state"][tilt] for s in batch[:9]}) == 9  # each lane its own case
    assert ballbot.run_batch([]) == []


def test_run_batch_refuses_what_is_no_plan() -> None:
    with pytest.raises(TypeError, match=r"plans\[1\]: expected a Plan or a Scenario, got int"):
        ballbot.run_batch([ballbot.Scenario.load("lqr").plan(), 3])
    with pytest.raises(TypeError, match="got a str"):
        ballbot.run_batch("lqr")
    with pytest.raises(TypeError, match="got float"):
        ballbot.run_batch(1.5)
    bad = ballbot.Scenario.load("lqr").with_overrides({"model.params.body_mass": -1.0})
    with pytest.raises(ballbot.ScenarioError):
        ballbot.run_batch([bad])
