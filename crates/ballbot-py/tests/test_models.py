"""The thesis model, the cart and the scenario runner from Python."""

from __future__ import annotations

import os
import pickle
import subprocess
from pathlib import Path

import numpy as np
import pytest

import ballbot

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "scenarios"


def test_thesis_model_has_no_gravity_slope_at_rest() -> None:
    A, _ = ballbot.ThesisBallbot().linearize()
    assert np.all(np.linalg.eigvals(A) == 0)
    A_phys, _ = ballbot.Ballbot().linearize()
    assert np.max(np.linalg.eigvals(A_phys).real) == pytest.approx(6.8375, abs=1e-3)


def test_thesis_torque_tests_move_what_the_thesis_says() -> None:
    robot = ballbot.ThesisBallbot()
    x = np.zeros(10)
    for _ in range(200):
        x = robot.step(x, [0.1, 0.0, -0.1, 0.0], 0.005)
    moved = np.abs(x[:5]) > 1e-9
    assert moved.tolist() == [True, False, False, True, False]


def test_thesis_model_takes_pid_tuning_and_params() -> None:
    robot = ballbot.ThesisBallbot(body_mass=12.0)
    assert robot.params["body_mass"] == 12.0 and robot.params["rotor_inertia"] == 2.38
    pid = ballbot.BallbotPid.pole_placement(robot, 2.0, 1.0)
    x0 = np.zeros(10)
    x0[2] = 0.1
    _, states, _, outcome = robot.simulate(x0, 20.0, pid, control_rate=200.0)
    assert outcome.completed and abs(states[-1, 2]) < 1e-3
    assert pickle.loads(pickle.dumps(robot)).params == robot.params


def test_model_errors_name_the_parameter() -> None:
    with pytest.raises(TypeError, match="unexpected keyword argument 'body_mas'"):
        ballbot.ThesisBallbot(body_mas=1.0)
    with pytest.raises(ValueError, match="body_mass"):
        ballbot.ThesisBallbot(body_mass=-1.0)
    with pytest.raises(ValueError, match="half_track"):
        ballbot.Cart(half_track=0.0)
    with pytest.raises(ValueError, match='contact must be "no_slip" or "free"'):
        ballbot.Cart(contact="sticky")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"\(6,\)"):
        ballbot.Cart().derivative(np.zeros(10), [0.0, 0.0])


def test_cart_affine_form_equals_the_derivative() -> None:
    rng = np.random.default_rng(3)
    for contact in ("free", "no_slip"):
        cart = ballbot.Cart(contact=contact, com_y=0.01)
        for _ in range(20):
            x = ballbot.Cart.rolling(*rng.uniform(-1, 1, 5))
            if contact == "free":
                x[3:] += rng.uniform(-1, 1, 3)
            tau = rng.uniform(-0.1, 0.1, 2)
            f, g = cart.affine(x)
            np.testing.assert_allclose(f + g @ tau, cart.derivative(x, tau), rtol=1e-12, atol=1e-12)


def test_no_slip_cart_keeps_no_lateral_speed_and_batches_bitwise() -> None:
    cart = ballbot.Cart()
    assert cart.contact == "no_slip"
    x0 = ballbot.Cart.rolling(0.3, 0.0, 0.0, 0.5, 0.8)
    _, states, _, outcome = cart.simulate(x0, 3.0, lambda t, x: [0.01, 0.02 * np.sin(t)])
    assert outcome.completed
    lateral = -states[:, 4] * np.sin(states[:, 0]) + states[:, 5] * np.cos(states[:, 0])
    assert np.max(np.abs(lateral)) < 1e-9
    xs = np.stack([x0, ballbot.Cart.rolling(1.0, 1.0, 2.0, -0.3, 0.1)])
    taus = np.array([[0.01, 0.02], [-0.01, 0.0]])
    batch = cart.step_batch(xs, taus, 0.01, steps=5)
    for i in range(2):
        single = xs[i]
        for _ in range(5):
            single = cart.step(single, taus[i], 0.01)
        assert batch[i].tobytes() == single.tobytes()
    assert cart.energy(x0) > 0


@pytest.fixture(scope="module")
def cli() -> Path:
    """The `ballbot` binary: $BALLBOT_BIN, else built by cargo."""
    if "BALLBOT_BIN" in os.environ:
        return Path(os.environ["BALLBOT_BIN"])
    subprocess.run(["cargo", "build", "--quiet", "-p", "ballbot-cli"], cwd=ROOT, check=True, timeout=1800)
    meta = subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps"], cwd=ROOT,
                          capture_output=True, text=True, check=True)
    import json

    return Path(json.loads(meta.stdout)["target_directory"]) / "debug" / "ballbot"


def test_run_scenario_writes_the_same_log_as_the_cli(tmp_path: Path, cli: Path) -> None:
    scenario = SCENARIOS / "push-recovery.toml"
    summary = ballbot.run_scenario(scenario, log=tmp_path / "py.mcap")
    assert summary["outcome"] == "completed" and summary["settling_time"] is not None
    assert summary["final_state"].shape == (10,) and summary["log_bytes"] > 0
    subprocess.run([cli, "run", scenario, "-o", tmp_path / "cli.mcap"], check=True, capture_output=True)
    assert (tmp_path / "py.mcap").read_bytes() == (tmp_path / "cli.mcap").read_bytes()


def test_run_scenario_returns_the_summary_the_cli_prints(tmp_path: Path, cli: Path) -> None:
    import json

    for name, body_angles in [("cart-arc.toml", False), ("push-recovery.toml", True)]:
        log = tmp_path / f"{name}.mcap"
        summary = ballbot.run_scenario(SCENARIOS / name, log=log)
        out = subprocess.run([cli, "run", SCENARIOS / name, "-o", log, "--json"], check=True,
                             capture_output=True, text=True)
        expected = json.loads(out.stdout)
        final_state = summary.pop("final_state")
        assert isinstance(final_state, np.ndarray)
        assert final_state.tolist() == expected.pop("final_state")
        assert summary.pop("log") == log and expected.pop("log") == str(log)
        assert summary == expected
        # The cart has no body angles: no tilt, nothing to settle.
        assert (summary["peak_tilt_deg"] is not None) == body_angles, summary
        assert (summary["settling_time"] is not None) == body_angles, summary


def test_run_scenario_runs_every_model_and_reports_bad_files(tmp_path: Path) -> None:
    assert ballbot.run_scenario(SCENARIOS / "cart-arc.toml")["outcome"] == "completed"
    assert ballbot.run_scenario(SCENARIOS / "thesis-torque-wheels-1-2.toml")["log"] is None
    bad = tmp_path / "bad.toml"
    bad.write_text('description = "x"\n[model]\nkind = "ballbot"\n[simulation]\nduration = -1.0\n'
                   'integrator = { kind = "rk4" }\n')
    with pytest.raises(ValueError, match=r"bad\.toml:5:12: duration = -1: expected a positive time"):
        ballbot.run_scenario(bad)
    # As `ballbot run` does: the log's missing folders are made; a folder
    # that cannot be made is an OSError naming it.
    log = tmp_path / "missing" / "deeper" / "x.mcap"
    assert ballbot.run_scenario(SCENARIOS / "cart-arc.toml", log=log)["log"] == log
    assert log.is_file()
    (tmp_path / "plain.txt").write_text("a file, not a folder")
    with pytest.raises(OSError, match="cannot create the folder"):
        ballbot.run_scenario(SCENARIOS / "cart-arc.toml", log=tmp_path / "plain.txt" / "x.mcap")


def test_run_scenario_refuses_log_paths_that_cannot_take_a_log(tmp_path: Path) -> None:
    scenario = tmp_path / "mine.toml"
    scenario.write_bytes((SCENARIOS / "cart-arc.toml").read_bytes())
    folder = tmp_path / "adir"
    folder.mkdir()
    target = tmp_path / "target.txt"
    target.write_text("keep me")
    link = tmp_path / "link.mcap"
    link.symlink_to(target)
    fifo = tmp_path / "fifo.mcap"
    os.mkfifo(fifo)
    for log, why in [
        (folder, "folder"),
        (link, "symbolic link"),
        (fifo, "FIFO"),
        (scenario, "scenario"),
    ]:
        with pytest.raises(ValueError, match=why):
            ballbot.run_scenario(scenario, log=log)
    # Nothing was replaced or left behind.
    assert scenario.read_bytes() == (SCENARIOS / "cart-arc.toml").read_bytes()
    assert target.read_text() == "keep me" and link.is_symlink() and folder.is_dir()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "fifo.mcap", "link.mcap", "mine.toml", "target.txt"]


def test_run_scenario_takes_shipped_names_as_the_cli_does(tmp_path: Path) -> None:
    by_name = ballbot.run_scenario("cart-arc")
    assert by_name["scenario"] == "cart-arc" and by_name["outcome"] == "completed"
    with_suffix = ballbot.run_scenario("cart-arc.toml")
    assert with_suffix["t_end"] == by_name["t_end"] and (with_suffix["final_state"] == by_name["final_state"]).all()
    with pytest.raises(FileNotFoundError, match="no_such_scenario: no such file, and no shipped scenario.*cart-arc"):
        ballbot.run_scenario("no_such_scenario")
    with pytest.raises(FileNotFoundError, match="missing.toml"):
        ballbot.run_scenario(tmp_path / "missing.toml")
    with pytest.raises(IsADirectoryError, match="folder"):
        ballbot.run_scenario(tmp_path)


def test_a_shipped_name_is_never_a_file_of_the_working_directory(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # A user's own ./scenarios/lqr.toml (here a cart): `lqr` still names the
    # shipped scenario, embedded in the package; a misspelt name gets a guess.
    (tmp_path / "scenarios").mkdir()
    (tmp_path / "scenarios" / "lqr.toml").write_bytes((SCENARIOS / "cart-arc.toml").read_bytes())
    monkeypatch.chdir(tmp_path)
    summary = ballbot.run_scenario("lqr")
    assert summary["scenario"] == "lqr" and summary["peak_tilt_deg"] is not None, summary
    with pytest.raises(FileNotFoundError, match="did you mean `lqr-fast`"):
        ballbot.run_scenario("lqr-fats")


def test_scenario_errors_carry_their_file_line_and_column(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('description = "x"\n[model]\nkind = "ballbot"\n[simulation]\nduration = -1.0\n'
                   'integrator = { kind = "rk4" }\n')
    with pytest.raises(ballbot.ScenarioError) as raised:
        ballbot.run_scenario(bad)
    error = raised.value
    assert isinstance(error, ValueError)
    assert (error.path, error.line, error.column) == (str(bad), 5, 12)
    assert error.message.startswith("duration = -1: expected a positive time")
    assert str(error) == f"{bad}:5:12: {error.message}"
    # A problem without a place in the file: no line or column.
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (2 << 20))
    with pytest.raises(ballbot.ScenarioError) as raised:
        ballbot.run_scenario(big)
    assert (raised.value.path, raised.value.line, raised.value.column) == (str(big), None, None)
    assert "larger than" in raised.value.message
