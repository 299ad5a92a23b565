"""Robots of any wheel count from Python: the robot files (``ballbot.robots()``,
``Ballbot.from_robot``), shapes that follow the wheel count, controllers that
balance every shipped robot, batch stepping of three-wheel robots, the
Gymnasium environments on every robot, and hostile wheel sets.

No robot name is typed here: the robots come from ``ballbot.robots()``."""

from __future__ import annotations

import math
import os
import pickle
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import gymnasium as gym
from gymnasium.utils.env_checker import check_env

import ballbot
from ballbot.envs import ENV_ID, BalanceEnv, BalanceVectorEnv
from conftest import assert_bits_equal

ROBOTS = ballbot.robots()
NAMES = [r["name"] for r in ROBOTS]
#: An irregular wheel set (wheels' centroid off the body axis) per wheel count.
IRREGULAR = {3: [0.0, 100.0, 230.0], 5: [10.0, 80.0, 170.0, 200.0, 300.0]}


def by_wheels(count: int) -> list[str]:
    return [r["name"] for r in ROBOTS if r["wheels"] == count]


def robot(name: str) -> ballbot.Ballbot:
    return ballbot.Ballbot.from_robot(name)


def tilted(model: ballbot.Ballbot, psi_x: float = 0.0, psi_y: float = 0.0) -> np.ndarray:
    """The robot's rest state with the tilts added."""
    x = model.trim()
    x[2] += psi_x
    x[3] += psi_y
    return x


def test_the_shipped_robots() -> None:
    assert NAMES == sorted(NAMES) and len(NAMES) >= 3
    keys = {"name", "wheels", "azimuths_deg", "zenith_deg", "torque_limit", "description", "source",
            "unstable_eigenvalue"}
    for r in ROBOTS:
        assert set(r) == keys
        assert r["wheels"] == len(r["azimuths_deg"]) >= 3
        assert 0 < r["zenith_deg"] < 90 and r["torque_limit"] > 0 and r["unstable_eigenvalue"] > 0
        assert r["description"] and r["source"]
        assert ballbot.robot(r["name"]) == r
    # Three-wheel robots are shipped (the published ones).
    assert by_wheels(3)


def test_from_robot_builds_the_file_and_the_default_is_one_of_them() -> None:
    default = ballbot.Ballbot()
    matches = []
    for r in ROBOTS:
        model = robot(r["name"])
        assert model.INPUT_SIZE == r["wheels"] and model.STATE_SIZE == 10
        assert np.allclose(np.degrees(model.wheel_azimuths), r["azimuths_deg"], rtol=0, atol=1e-12)
        assert model.params["contact_zenith"] == pytest.approx(math.radians(r["zenith_deg"]), rel=1e-15)
        # The eigenvalue the description gives is the model's.
        a, _ = model.linearize(model.trim())
        assert np.max(np.linalg.eigvals(a).real) == pytest.approx(r["unstable_eigenvalue"], rel=1e-9)
        same = model.params == default.params and np.array_equal(model.wheel_azimuths, default.wheel_azimuths)
        if same:
            matches.append(r["name"])
    # Exactly one shipped robot is the constructor's default robot.
    assert len(matches) == 1


def test_from_robot_overrides() -> None:
    for name in NAMES:
        base = robot(name)
        heavier = ballbot.Ballbot.from_robot(name, body_mass=2 * base.params["body_mass"])
        assert heavier.params == {**base.params, "body_mass": 2 * base.params["body_mass"]}
        turned = ballbot.Ballbot.from_robot(name, wheel_azimuths_deg=[10.0, 130.0, 250.0, 300.0])
        assert turned.INPUT_SIZE == 4 and turned.params == base.params
        with pytest.raises(TypeError, match=r"unexpected keyword argument 'body_weight'.*body_mass.*wheel_azimuths_deg"):
            ballbot.Ballbot.from_robot(name, body_weight=1.0)
        with pytest.raises(TypeError, match="'body_mass' must be a number, got str"):
            ballbot.Ballbot.from_robot(name, body_mass="heavy")
        with pytest.raises(ValueError, match="`body_mass` = -1: must be positive"):
            ballbot.Ballbot.from_robot(name, body_mass=-1.0)
        with pytest.raises(ValueError, match=r"wheel_azimuths_deg = \[0.0, 90.0, 90.0\]: wheel 3 \(90 deg\)"):
            ballbot.Ballbot.from_robot(name, wheel_azimuths_deg=[0.0, 90.0, 90.0])


def test_missing_robots_say_what_exists(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no robot `no_such_robot`.*" + re.escape(", ".join(NAMES))):
        ballbot.Ballbot.from_robot("no_such_robot")
    with pytest.raises(ValueError, match="no robot `no_such_robot`"):
        ballbot.robot("no_such_robot")
    missing = tmp_path / "missing.toml"
    with pytest.raises(FileNotFoundError, match="missing.toml: cannot read the robot file"):
        ballbot.Ballbot.from_robot(missing)
    with pytest.raises(FileNotFoundError):
        ballbot.robot(str(missing))
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n')
    with pytest.raises(ValueError, match="bad.toml"):
        ballbot.Ballbot.from_robot(bad)
    with pytest.raises(TypeError):
        ballbot.Ballbot.from_robot(3)  # type: ignore[arg-type]
    for load in (ballbot.Ballbot.from_robot, ballbot.robot):
        with pytest.raises(IsADirectoryError, match="folder"):
            load(tmp_path)


def test_a_fifo_is_refused_without_blocking(tmp_path: Path) -> None:
    """Opening a named pipe with no writer blocks: the path must be refused
    from its metadata. Run in a child process, so a hang fails the test
    (after a generous timeout) instead of stopping the suite."""
    fifo = tmp_path / "robot.toml"
    os.mkfifo(fifo)
    code = (
        "import sys, ballbot\n"
        "for load in (ballbot.Ballbot.from_robot, ballbot.robot):\n"
        "    try:\n"
        "        load(sys.argv[1])\n"
        "    except ValueError as e:\n"
        "        print(e)\n"
    )
    done = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("not a regular file") == 2, done.stdout


def test_a_robot_file_by_path(tmp_path: Path) -> None:
    """A user's robot file: a shipped robot's numbers with five wheels."""
    r = ROBOTS[0]
    model = robot(r["name"])
    p = model.params
    lines = [
        'name = "mine"', 'description = "five wheels"', 'source = "this test"', "[wheels]",
        "azimuths_deg = [0.0, 72.0, 144.0, 216.0, 288.0]", f"zenith_deg = {r['zenith_deg']!r}", "[params]",
        *(f"{k} = {v!r}" for k, v in p.items() if k != "contact_zenith"), "[limits]", "torque = 3.5",
    ]
    path = tmp_path / "mine.toml"
    path.write_text("\n".join(lines) + "\n")
    described = ballbot.robot(path)
    assert described["name"] == "mine" and described["wheels"] == 5 and described["torque_limit"] == 3.5
    mine = ballbot.Ballbot.from_robot(str(path))
    assert mine.INPUT_SIZE == 5 and mine.is_balanced
    env = BalanceEnv(robot=str(path))
    assert env.action_space.shape == (5,) and env.max_torque == 3.5


#: Wheel sets no shipped robot has, on the first robot's numbers.
OTHER_SETS = {
    **{f"{n} equal wheels": [360.0 * i / n for i in range(n)] for n in (5, 6)},
    "5 irregular wheels": IRREGULAR[5],
}


@pytest.mark.parametrize("name", NAMES + list(OTHER_SETS))
def test_shapes_follow_the_wheel_count(name: str) -> None:
    if name in OTHER_SETS:
        model = ballbot.Ballbot.from_robot(NAMES[0], wheel_azimuths_deg=OTHER_SETS[name])
    else:
        model = robot(name)
    w = model.INPUT_SIZE
    x = tilted(model, 0.05, -0.02)
    tau = np.linspace(-0.1, 0.1, w)
    assert model.derivative(x, tau).shape == (10,)
    assert model.step(x, tau, 1e-3).shape == (10,)
    assert model.step(x, tau, 1e-2, "rk45").shape == (10,)
    a, b = model.linearize(x, tau)
    assert a.shape == (10, 10) and b.shape == (10, w)
    assert model.wheel_speeds(x).shape == (w,) and model.wheel_azimuths.shape == (w,)
    assert len(model.energy(x)) == 2 and isinstance(model.tilt(x), float)
    assert model.step_batch(np.tile(x, (3, 1)), np.tile(tau, (3, 1)), 1e-3, steps=2).shape == (3, 10)
    times, states, torques, outcome = model.simulate(x, 0.05, lambda t, s: tau, control_rate=100.0)
    assert times.shape == (6,) and states.shape == (6, 10) and torques.shape == (5, w) and outcome.completed
    pid = ballbot.BallbotPid.pole_placement(model, 20.0, 5.0)
    assert pid.mixer.shape == (w, 3) and pid.update(0.0, 1e-3, x).shape == (w,)
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(w))
    assert k.shape == (w, 10)
    assert repr(pid) == f"BallbotPid({w} wheels, without position loop)"
    # Each shape error names the expected shape.
    for wrong in (w - 1, w + 1):
        bad = np.zeros(wrong)
        with pytest.raises(ValueError, match=re.escape(f"tau must have shape ({w},), got ({wrong},)")):
            model.derivative(x, bad)
        with pytest.raises(ValueError, match=re.escape(f"tau must have shape ({w},)")):
            model.step(x, bad, 1e-3)
        with pytest.raises(ValueError, match=re.escape(f"tau must have shape ({w},)")):
            model.linearize(x, bad)
        with pytest.raises(ValueError, match=re.escape(f"tau must have shape (2, {w}), got (2, {wrong})")):
            model.step_batch(np.zeros((2, 10)), np.zeros((2, wrong)), 1e-3)
        with pytest.raises(ValueError, match=re.escape(f"torque_limit must have shape ({w},)")):
            model.simulate(x, 0.01, None, torque_limit=np.ones(wrong))
        with pytest.raises(ValueError, match=re.escape(f"the controller's return value must have shape ({w},)")):
            model.simulate(x, 0.01, lambda t, s: bad)
        gain = np.zeros((wrong, 10))
        if wrong > 6:  # more inputs than any ballbot: refused at once
            with pytest.raises(ValueError, match=f"10 states and {wrong} inputs are not supported"):
                ballbot.StateFeedback(gain)
            continue
        with pytest.raises(ValueError, match=re.escape(f"gain has shape ({wrong}, 10); this model needs ({w}, 10)")):
            model.simulate(x, 0.01, ballbot.StateFeedback(gain))


def test_a_controller_drives_only_its_own_wheel_count() -> None:
    counts = sorted({r["wheels"] for r in ROBOTS})
    models = {w: robot(by_wheels(w)[0]) for w in counts}
    for w, model in models.items():
        pid = ballbot.BallbotPid.pole_placement(model, 20.0, 5.0)
        for other, target in models.items():
            if other != w:
                with pytest.raises(ValueError, match=f"drives a model with 10 states and {w} inputs"):
                    target.simulate(target.trim(), 0.01, pid)


@pytest.mark.parametrize("name", NAMES)
def test_full_state_lqr_balances_from_a_tenth_of_a_radian(name: str) -> None:
    description = ballbot.robot(name)
    model = robot(name)
    a, b = model.linearize(model.trim())
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(model.INPUT_SIZE))
    feedback = ballbot.StateFeedback(k, x_ref=model.trim())
    for tilt in [(0.1, 0.0), (0.0, 0.1)]:
        _, states, torques, outcome = model.simulate(
            tilted(model, *tilt), 5.0, feedback, control_rate=200.0, torque_limit=description["torque_limit"]
        )
        assert outcome.completed, outcome
        tilts = model.tilt(states)
        assert np.max(tilts) < 0.15 and tilts[-1] < 0.01, (tilts.max(), tilts[-1])
        assert np.max(np.abs(torques)) <= description["torque_limit"]


@pytest.mark.parametrize("name", NAMES)
def test_pole_placement_pid_balances_from_a_tenth_of_a_radian(name: str) -> None:
    description = ballbot.robot(name)
    model = robot(name)
    # Tilt poles at three times the robot's unstable eigenvalue.
    pid = ballbot.BallbotPid.pole_placement(model, 3.0 * description["unstable_eigenvalue"], 5.0)
    for tilt in [(0.1, 0.0), (0.0, 0.1), (0.07, -0.07)]:
        _, states, _, outcome = model.simulate(
            tilted(model, *tilt), 5.0, pid, torque_limit=description["torque_limit"]
        )
        assert outcome.completed, outcome
        tilts = model.tilt(states)
        assert np.max(tilts) < 0.15 and tilts[-1] < 1e-4, (tilts.max(), tilts[-1])


@pytest.mark.parametrize("wheels", sorted(IRREGULAR))
def test_lqr_at_the_trim_balances_an_irregular_robot(wheels: int) -> None:
    model = ballbot.Ballbot.from_robot(NAMES[0], wheel_azimuths_deg=IRREGULAR[wheels])
    assert not model.is_balanced and model.INPUT_SIZE == wheels
    trim = model.trim()
    assert np.any(trim[2:4] != 0.0)
    # The trim holds at zero torque; the upright does not.
    assert np.max(np.abs(model.derivative(trim, np.zeros(wheels)))) < 1e-12
    assert np.max(np.abs(model.derivative(np.zeros(10), np.zeros(wheels)))) > 1e-6
    a, b = model.linearize(trim)
    # The default point is refused for it, the moving state named; at="trim" is the trim.
    with pytest.raises(ValueError, match=r"not an equilibrium: psi_\w+ changes .* linearize\(at=\"trim\"\)"):
        model.linearize()
    a_trim, b_trim = model.linearize(at="trim")
    assert np.array_equal(a_trim, a) and np.array_equal(b_trim, b)
    for bad, why in [({"at": "upright"}, 'at must be "trim" or None'), ({"x": trim, "at": "trim"}, "not both")]:
        with pytest.raises(ValueError, match=why):
            model.linearize(**bad)
    with pytest.raises(ValueError, match="only a Ballbot has"):
        ballbot.Cart().linearize(at="trim")
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(wheels))
    _, states, _, outcome = model.simulate(
        tilted(model, 0.1), 5.0, ballbot.StateFeedback(k, x_ref=trim), control_rate=200.0
    )
    assert outcome.completed and model.tilt(states[-1]) == pytest.approx(model.tilt(trim), abs=0.01)


def three_wheel_models() -> list[tuple[str, ballbot.Ballbot]]:
    shipped = [(name, robot(name)) for name in by_wheels(3)]
    base = shipped[0][1]
    irregular = ballbot.Ballbot(**base.params, wheel_azimuths_deg=IRREGULAR[3])
    return [*shipped, ("irregular", irregular)]


@pytest.mark.parametrize("steps", [1, 3])
def test_step_batch_is_single_stepping_bit_for_bit_for_three_wheels(steps: int, rng: np.random.Generator) -> None:
    for name, model in three_wheel_models():
        # Whole groups of SIMD lanes and a rest; enough rows for several threads.
        for rows in (1, 4, 11, 3001):
            x = np.tile(model.trim(), (rows, 1))
            x[:, 2:4] += rng.uniform(-0.2, 0.2, (rows, 2))
            x[:, 5:] = rng.uniform(-1.0, 1.0, (rows, 5))
            tau = rng.uniform(-1.0, 1.0, (rows, 3))
            alone = x.copy()
            for i in range(rows):
                for _ in range(steps):
                    alone[i] = model.step(alone[i], tau[i], 1e-3)
            assert_bits_equal(model.step_batch(x, tau, 1e-3, steps=steps), alone, f"{name}, {rows} rows")
            model.step_batch(x, tau, 1e-3, steps=steps, out=x)
            assert_bits_equal(x, alone, f"{name}, {rows} rows in place")


def test_pickling_keeps_the_wheel_set_bit_for_bit() -> None:
    for name, model in three_wheel_models():
        clone = pickle.loads(pickle.dumps(model))
        assert_bits_equal(clone.wheel_azimuths, model.wheel_azimuths, name)
        assert clone.params == model.params and clone.INPUT_SIZE == model.INPUT_SIZE
        x = tilted(model, 0.1)
        assert_bits_equal(clone.derivative(x, np.ones(3)), model.derivative(x, np.ones(3)), name)
    turned = ballbot.Ballbot(wheel_azimuths_deg=[0.0, 120.0, 240.0])
    # The degrees as written (not 119.99999999999999), which build the same robot.
    assert repr(turned) == "Ballbot(wheel_azimuths_deg=[0.0, 120.0, 240.0])"
    again = eval(repr(turned), {"Ballbot": ballbot.Ballbot})
    assert_bits_equal(again.wheel_azimuths, turned.wheel_azimuths, "repr")


@pytest.mark.parametrize("name", NAMES)
def test_env_checker_passes_on_every_robot(name: str) -> None:
    description = ballbot.robot(name)
    env = gym.make(ENV_ID, robot=name).unwrapped
    assert isinstance(env, BalanceEnv)
    assert env.action_space.shape == (description["wheels"],)
    assert env.max_torque == description["torque_limit"] and env.model.INPUT_SIZE == description["wheels"]
    check_env(env)
    vec = BalanceVectorEnv(3, robot=name)
    assert vec.single_action_space.shape == (description["wheels"],)
    assert vec.action_space.shape == (3, description["wheels"])
    vec.reset(seed=0)
    vec.step(np.zeros((3, description["wheels"])))
    with pytest.raises(ValueError, match=re.escape(f"action must have shape (3, {description['wheels']})")):
        vec.step(np.zeros((3, description["wheels"] + 1)))


@pytest.mark.parametrize("name", NAMES)
def test_an_lqr_policy_balances_in_the_env(name: str) -> None:
    env = BalanceEnv(robot=name, max_episode_seconds=2.0)
    a, b = env.model.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(10), np.eye(env.model.INPUT_SIZE))
    obs, _ = env.reset(seed=3)
    for _ in range(1000):
        obs, _, terminated, truncated, _ = env.step(np.clip(-k @ obs / env.max_torque, -1.0, 1.0))
        if terminated or truncated:
            break
    assert truncated and not terminated


def test_env_robot_arguments() -> None:
    with pytest.raises(ValueError, match="give model or robot, not both"):
        BalanceEnv(ballbot.Ballbot(), robot=NAMES[0])
    with pytest.raises(ValueError, match="max_torque is needed with model"):
        BalanceEnv(ballbot.Ballbot())
    with pytest.raises(ValueError, match="no robot `no_such_robot`"):
        BalanceVectorEnv(2, robot="no_such_robot")
    env = BalanceEnv(ballbot.Ballbot(wheel_azimuths_deg=IRREGULAR[5]), max_torque=1.0)
    assert env.action_space.shape == (5,)


def test_hostile_wheel_sets() -> None:
    r = ROBOTS[0]
    params = robot(r["name"]).params
    cases = {
        "two wheels": [0.0, 180.0],
        "seven wheels": [0.0, 50.0, 100.0, 150.0, 200.0, 250.0, 300.0],
        "no wheels": [],
        "duplicate": [0.0, 120.0, 120.0],
        "duplicate a turn apart": [0.0, 120.0, 480.0],
        "NaN": [0.0, math.nan, 240.0],
        "infinite": [0.0, 120.0, math.inf],
        "on one line": [0.0, 180.0, 0.01, 180.01],
    }
    for what, degrees in cases.items():
        with pytest.raises(ValueError, match=r"wheel_azimuths_deg") as raised:
            ballbot.Ballbot(**params, wheel_azimuths_deg=degrees)
        message = str(raised.value)
        if what.endswith("wheels"):
            assert f"has {len(degrees)} entries; a ballbot has 3 to 6 wheels" in message, message
        with pytest.raises(ValueError, match=r"wheel_azimuths_deg"):
            ballbot.Ballbot.from_robot(r["name"], wheel_azimuths_deg=degrees)
    assert "wheel 3 (120 deg) is the azimuth of an earlier wheel" in _error([0.0, 120.0, 120.0])
    assert "wheel 2 (NaN deg) must be finite" in _error([0.0, math.nan, 240.0])
    assert "must span the plane" in _error([0.0, 180.0, 0.01, 180.01])
    # A huge set is refused with a short message.
    with pytest.raises(ValueError, match=re.escape("has 1000000 entries; a ballbot has 3 to 6 wheels")) as raised:
        ballbot.Ballbot(wheel_azimuths_deg=np.arange(10**6, dtype=np.float64))
    assert len(str(raised.value)) < 200 and "[0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, ...]" in str(raised.value)
    with pytest.raises(ValueError, match=re.escape("wheel_azimuths_deg must have shape (n,), got (1, 3)")):
        ballbot.Ballbot(wheel_azimuths_deg=[[0.0, 120.0, 240.0]])
    for junk in ("0 120 240", [0.0, "x", 240.0], 1j, [1j, 2j, 3j]):
        with pytest.raises(TypeError, match="wheel_azimuths_deg"):
            ballbot.Ballbot(wheel_azimuths_deg=junk)  # type: ignore[arg-type]
    # Any real array-like of 3 to 6 numbers is a wheel set.
    for ok in (np.array([0, 120, 240], dtype=np.int32), (0.0, 90.0, 180.0, 270.0), np.arange(6) * 60.0):
        assert ballbot.Ballbot(wheel_azimuths_deg=ok).INPUT_SIZE == len(ok)


def _error(degrees: list[float]) -> str:
    with pytest.raises(ValueError) as raised:
        ballbot.Ballbot(wheel_azimuths_deg=degrees)
    return str(raised.value)


def test_trim_arguments() -> None:
    model = ballbot.Ballbot(wheel_azimuths_deg=IRREGULAR[3])
    for bad in (math.nan, math.inf):
        with pytest.raises(ValueError, match="heading must be finite"):
            model.trim(bad)
    turned = model.trim(1.0)
    assert turned[4] == 1.0 and model.tilt(turned) == pytest.approx(model.tilt(model.trim()), rel=1e-12)
    for name in NAMES:
        balanced = robot(name)
        assert balanced.is_balanced and np.all(balanced.trim(0.3) == np.array([0, 0, 0, 0, 0.3, 0, 0, 0, 0, 0]))
