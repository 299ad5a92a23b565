"""The Gymnasium environments: API checks, seeding, the task's rules, the
vector environment against the single one, and the velocity-command task."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ballbot
from ballbot.envs import ENV_ID, VELOCITY_ENV_ID, BalanceEnv, BalanceVectorEnv, VelocityEnv
from conftest import assert_bits_equal


def lqr_policy(env: BalanceEnv):
    """Balancing actions from an LQR gain on the env's model."""
    a, b = env.model.linearize()
    k, _ = ballbot.lqr(a, b, np.eye(env.model.STATE_SIZE), np.eye(env.model.INPUT_SIZE))
    return lambda obs: np.clip(-k @ obs / env.max_torque, -1.0, 1.0)


def test_registered_and_passes_the_checker() -> None:
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, BalanceEnv)
    check_env(env.unwrapped)
    env.close()


def test_spaces() -> None:
    env = BalanceEnv()
    assert env.observation_space.shape == (10,)
    assert env.observation_space.dtype == np.float64
    assert np.all(np.isfinite(env.observation_space.high))
    assert env.action_space.shape == (4,)
    assert np.all(env.action_space.low == -1.0) and np.all(env.action_space.high == 1.0)


def run_episode(env: gym.Env, seed: int, action_seed: int) -> list[np.ndarray]:
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(action_seed)
    trajectory = [obs]
    while True:
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        trajectory.append(np.append(obs, reward))
        if terminated or truncated:
            return trajectory


def test_seeded_episode_is_reproducible() -> None:
    first = run_episode(gym.make(ENV_ID), seed=42, action_seed=3)
    second = run_episode(gym.make(ENV_ID), seed=42, action_seed=3)
    assert len(first) == len(second) > 1
    for a, b in zip(first, second):
        assert_bits_equal(a, b, "episode")
    other = run_episode(gym.make(ENV_ID), seed=43, action_seed=3)
    assert not np.array_equal(first[0], other[0])


def test_reset_draws_random_initial_tilts() -> None:
    env = BalanceEnv(initial_tilt=0.1)
    tilts = np.array([env.reset(seed=s)[0][2:4] for s in range(200)])
    assert np.all(np.abs(tilts) <= 0.1)
    assert tilts.std(axis=0).min() > 0.04  # uniform on [-0.1, 0.1]: std 0.058
    obs, _ = env.reset(seed=0)
    assert np.all(obs[[0, 1, 4, 5, 6, 7, 8, 9]] == 0.0)


def test_unactuated_robot_falls_and_terminates() -> None:
    env = BalanceEnv(max_tilt=0.3)
    obs, _ = env.reset(options={"state": [0, 0, 0.05, 0, 0, 0, 0, 0, 0, 0]})
    for step in range(1, 1000):
        obs, reward, terminated, truncated, info = env.step(np.zeros(4))
        if terminated:
            break
    assert terminated and not truncated
    assert info["tilt"] > 0.3
    assert 10 < step < 200
    assert obs in env.observation_space


def test_balancing_policy_is_truncated_by_time() -> None:
    env = BalanceEnv(max_episode_seconds=2.0, initial_tilt=0.05)
    policy = lqr_policy(env)
    obs, _ = env.reset(seed=1)
    rewards = []
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        rewards.append(reward)
        if terminated or truncated:
            break
    assert truncated and not terminated
    assert len(rewards) == 200 and info["time"] == pytest.approx(2.0)
    # Upright, near the start, moderate torque: close to the best reward of 1.
    assert np.mean(rewards[-50:]) > 0.95


def test_reward_prefers_upright_centred_and_gentle() -> None:
    env = BalanceEnv()
    def reward(state, action):
        env.reset(options={"state": state})
        return env.step(np.asarray(action, dtype=float))[1]
    upright = reward(np.zeros(10), np.zeros(4))
    assert upright == pytest.approx(1.0)
    assert reward([0, 0, 0.2, 0, 0, 0, 0, 0, 0, 0], np.zeros(4)) < upright
    assert reward([1.0, 0, 0, 0, 0, 0, 0, 0, 0, 0], np.zeros(4)) < upright
    assert reward(np.zeros(10), [0.5, -0.5, 0.5, -0.5]) < upright


def test_leaving_the_arena_terminates() -> None:
    env = BalanceEnv(arena=0.5)
    env.reset(options={"state": [0.499, 0, 0, 0, 0, 1.0, 0, 0, 0, 0]})
    obs, _, terminated, _, _ = env.step(np.zeros(4))
    assert terminated
    assert obs[0] == 0.5  # clipped to the bound


def test_render_mode_must_be_known() -> None:
    for env in (BalanceEnv, BalanceVectorEnv):
        with pytest.raises(ValueError, match=r"render_mode must be None or one of \['rgb_array'\], got 'human'"):
            env(render_mode="human")


def test_vector_env_equals_single_envs(rng: np.random.Generator) -> None:
    n = 5
    vec = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point")
    assert isinstance(vec.unwrapped, BalanceVectorEnv)
    starts = np.zeros((n, 10))
    starts[:, 2:4] = rng.uniform(-0.05, 0.05, (n, 2))
    obs, _ = vec.reset(seed=0, options={"state": starts})
    singles = [BalanceEnv() for _ in range(n)]
    single_obs = np.array([env.reset(options={"state": s})[0] for env, s in zip(singles, starts)])
    assert_bits_equal(obs, single_obs, "reset")
    for _ in range(30):
        # Up to 0.6 N m per wheel: the robots stay up for these 30 steps.
        actions = rng.uniform(-0.6, 0.6, (n, 4)) / vec.unwrapped.max_torque
        obs, reward, terminated, truncated, _ = vec.step(actions)
        results = [env.step(a) for env, a in zip(singles, actions)]
        assert_bits_equal(obs, np.array([r[0] for r in results]), "observations")
        assert_bits_equal(reward, np.array([r[1] for r in results]), "rewards")
        assert list(terminated) == [r[2] for r in results]
        assert list(truncated) == [r[3] for r in results]
        assert not terminated.any()


def test_vector_env_resets_ended_robots_on_the_next_step() -> None:
    vec = BalanceVectorEnv(num_envs=3, max_tilt=0.2)
    starts = np.zeros((3, 10))
    starts[0, 3] = 0.19  # falls first
    obs, _ = vec.reset(seed=5, options={"state": starts})
    for _ in range(100):
        obs, reward, terminated, truncated, _ = vec.step(np.zeros((3, 4)))
        if terminated[0]:
            break
    assert terminated[0] and not terminated[1:].any()
    obs, reward, terminated, truncated, _ = vec.step(np.ones((3, 4)))
    assert reward[0] == 0.0 and not terminated[0] and not truncated[0]
    assert np.abs(obs[0, 2:4]).max() <= 0.05 and np.all(obs[0, 5:] == 0.0)  # a fresh start
    assert reward[1] != 0.0
    assert obs in vec.observation_space


def test_vector_env_seeding_is_reproducible() -> None:
    def rollout(seed: int) -> np.ndarray:
        vec = BalanceVectorEnv(num_envs=4)
        vec.action_space.seed(11)
        frames = [vec.reset(seed=seed)[0]]
        for _ in range(80):
            frames.append(vec.step(vec.action_space.sample())[0])
        return np.array(frames)

    assert_bits_equal(rollout(9), rollout(9), "vector rollout")
    assert not np.array_equal(rollout(9)[0], rollout(10)[0])


# observation="sensors": what the firmware reads.


def test_sensor_observations_pass_the_checker_and_have_the_readings_shape() -> None:
    env = gym.make(ENV_ID, observation="sensors", robot="kugle")
    check_env(env.unwrapped)
    wheels = env.unwrapped.model.INPUT_SIZE
    assert env.observation_space.shape == (6 + wheels,) and env.observation_space.dtype == np.float64
    assert np.all(np.isfinite(env.observation_space.high)) and np.all(env.observation_space.low < 0)
    obs, _ = env.reset(seed=2)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
        assert obs in env.observation_space
    env.close()
    vec = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", observation="sensors")
    obs, _ = vec.reset(seed=0)
    assert obs.shape == (3, 10) and obs in vec.observation_space


def test_a_noise_free_imu_at_rest_upright_observes_gravity_and_still_wheels() -> None:
    env = BalanceEnv(observation="sensors", imu=ballbot.Imu(), encoders=ballbot.Encoders())
    obs, _ = env.reset(options={"state": np.zeros(10)})
    g = env.model.params["gravity"]
    np.testing.assert_allclose(obs, [0, 0, 0, 0, 0, g, 0, 0, 0, 0], rtol=0, atol=1e-12)
    obs, *_ = env.step(np.zeros(4))
    np.testing.assert_allclose(obs, [0, 0, 0, 0, 0, g, 0, 0, 0, 0], rtol=0, atol=1e-12)


def test_sensor_episodes_are_reproducible_per_seed_and_the_noise_is_seeded() -> None:
    def episode(seed: int) -> list[np.ndarray]:
        return run_episode(BalanceEnv(observation="sensors", max_episode_seconds=0.5), seed=seed, action_seed=3)

    first, again = episode(42), episode(42)
    assert len(first) == len(again) > 1
    for a, b in zip(first, again):
        assert_bits_equal(a, b, "sensor episode")
    assert not np.array_equal(first[0], episode(43)[0])
    # The same start with another noise seed: other readings.
    env = BalanceEnv(observation="sensors")
    start = {"state": np.zeros(10)}
    a = env.reset(options={**start, "noise_seed": 1})[0]
    b = env.reset(options={**start, "noise_seed": 2})[0]
    assert_bits_equal(a, env.reset(options={**start, "noise_seed": 1})[0], "noise seed")
    assert not np.array_equal(a, b)


def test_the_sensors_read_the_plant_without_moving_it() -> None:
    """The same actions give the same states, rewards and ends whatever the
    environment observes."""
    true, sensed = BalanceEnv(), BalanceEnv(observation="sensors")
    true.reset(seed=7)
    sensed.reset(seed=7)
    rng = np.random.default_rng(1)
    for _ in range(40):
        action = rng.uniform(-0.3, 0.3, 4)
        _, r1, d1, t1, i1 = true.step(action)
        _, r2, d2, t2, i2 = sensed.step(action)
        assert r1 == r2 and d1 == d2 and t1 == t2 and i1 == i2


def test_the_vector_env_senses_as_single_envs(rng: np.random.Generator) -> None:
    n = 4
    vec = BalanceVectorEnv(num_envs=n, observation="sensors")
    starts = np.zeros((n, 10))
    starts[:, 2:4] = rng.uniform(-0.05, 0.05, (n, 2))
    seeds = np.arange(100, 100 + n)
    obs, _ = vec.reset(seed=0, options={"state": starts, "noise_seed": seeds})
    singles = [BalanceEnv(observation="sensors") for _ in range(n)]
    single_obs = [env.reset(options={"state": s, "noise_seed": int(k)})[0] for env, s, k in zip(singles, starts, seeds)]
    assert_bits_equal(obs, np.array(single_obs), "reset")
    for _ in range(25):
        actions = rng.uniform(-0.6, 0.6, (n, 4)) / vec.max_torque
        obs, reward, terminated, _, _ = vec.step(actions)
        results = [env.step(a) for env, a in zip(singles, actions)]
        assert_bits_equal(obs, np.array([r[0] for r in results]), "observations")
        assert_bits_equal(reward, np.array([r[1] for r in results]), "rewards")
        assert not terminated.any()


def test_the_vector_env_restarts_an_ended_robots_sensors() -> None:
    vec = BalanceVectorEnv(num_envs=2, max_tilt=0.2, observation="sensors", imu=ballbot.Imu())
    starts = np.zeros((2, 10))
    starts[0, 3] = 0.19  # falls first
    vec.reset(seed=5, options={"state": starts})
    for _ in range(100):
        obs, reward, terminated, truncated, _ = vec.step(np.zeros((2, 4)))
        if terminated[0]:
            break
    assert terminated[0] and not terminated[1]
    obs, reward, terminated, _, _ = vec.step(np.ones((2, 4)))
    assert reward[0] == 0.0 and not terminated[0]
    # A fresh start at rest: one encoder reading, no wheel speed yet.
    assert np.all(obs[0, 6:] == 0.0) and np.any(obs[1, 6:] != 0.0)


@pytest.mark.parametrize("kwargs, options, error, message", [
    ({"observation": "state"}, None, ValueError, r"observation must be one of \['true', 'sensors'\], got 'state'"),
    ({"imu": ballbot.Imu()}, None, ValueError, r'imu and encoders are read with observation="sensors" only'),
    ({"observation": "sensors", "imu": ballbot.Imu(rate=300.0)}, None, ValueError, r"imu.rate = 300 Hz"),
    ({"observation": "sensors"}, {"noise_seed": -1}, ValueError, r"noise_seed"),
    ({"observation": "sensors"}, {"noise_seed": 1.5}, TypeError, r"noise_seed"),
    ({"observation": "sensors"}, {"noise_seed": [1, 2]}, ValueError, r"noise_seed'\] must have shape \(\)"),
])
def test_bad_sensor_settings_are_clear_errors(kwargs, options, error, message) -> None:
    with pytest.raises(error, match=message):
        BalanceEnv(**kwargs).reset(options=options)


def test_the_sensor_batch_checks_its_arguments() -> None:
    robot = ballbot.Ballbot.from_robot("kugle")
    imu, encoders = ballbot.Imu(), ballbot.Encoders()
    with pytest.raises(TypeError, match="model must be a ballbot.Ballbot"):
        ballbot.SensorBatch(ballbot.Cart(), 2, imu=imu, encoders=encoders, dt=1e-3, steps=10)
    with pytest.raises(ValueError, match="size must be at least 1"):
        ballbot.SensorBatch(robot, 0, imu=imu, encoders=encoders, dt=1e-3, steps=10)
    batch = ballbot.SensorBatch(robot, 2, imu=imu, encoders=encoders, dt=1e-3, steps=10)
    assert batch.size == 2 and batch.observation_size == 6 + robot.INPUT_SIZE
    states = np.zeros((2, robot.STATE_SIZE))
    with pytest.raises(ValueError, match="restart every robot before the first step"):
        batch.step(states, np.zeros((2, robot.INPUT_SIZE)))
    with pytest.raises(ValueError, match="rows must be indices from 0 to 1"):
        batch.restart([0, 2], states, [1, 2])
    with pytest.raises(ValueError, match="seeds has 1 entries"):
        batch.restart([0, 1], states, [1])
    with pytest.raises(ValueError, match="states"):
        batch.restart([0, 1], np.zeros((2, 3)), [1, 2])
    batch.restart([0, 1], states, [1, 2])
    with pytest.raises(TypeError, match="states must be a float64 array"):
        batch.step(states.astype(np.float32), np.zeros((2, robot.INPUT_SIZE)))
    with pytest.raises(ValueError, match="tau"):
        batch.step(states, np.zeros((2, 4)))
    batch.step(states, np.zeros((2, robot.INPUT_SIZE)))
    assert batch.observations().shape == (2, 6 + robot.INPUT_SIZE)
    # A state that stops being finite is an error, as step_batch's.
    tau = np.zeros((2, robot.INPUT_SIZE))
    tau[1, 0] = np.nan
    with pytest.raises(ballbot.IntegrationError, match=r"1 of 2 states became non-finite .*first: row 1") as e:
        batch.step(states, tau)
    assert e.value.outcome.kind == "diverged" and e.value.outcome.cause == "non_finite"


def test_the_episode_batch_checks_its_arguments() -> None:
    robot = ballbot.Ballbot.from_robot("kugle")
    task = {"dt": 1e-3, "steps": 10, "max_torque": 2.0, "max_tilt": 0.35, "arena": 2.0, "initial_tilt": 0.05,
            "max_steps": 100}
    with pytest.raises(TypeError, match="model must be a ballbot.Ballbot"):
        ballbot.EpisodeBatch(ballbot.Cart(), 2, **task)  # type: ignore[arg-type]
    for name, value, message in [("max_tilt", -1.0, "max_tilt must be positive"),
                                 ("initial_tilt", 0.5, r"initial_tilt must lie in \[0, max_tilt = 0.35\)"),
                                 ("max_steps", 0, "max_steps must be at least 1"),
                                 ("steps", 0, "steps must be at least 1"),
                                 ("arena", math.nan, "arena must be positive and finite")]:
        with pytest.raises(ValueError, match=message):
            ballbot.EpisodeBatch(robot, 2, **{**task, name: value})
    with pytest.raises(ValueError, match="goal must be 'balance' or 'velocity', got \"run\""):
        ballbot.EpisodeBatch(robot, 2, **task, goal="run")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="the velocity goal needs max_speed"):
        ballbot.EpisodeBatch(robot, 2, **task, goal="velocity")
    with pytest.raises(ValueError, match="give both imu and encoders, or neither"):
        ballbot.EpisodeBatch(robot, 2, **task, imu=ballbot.Imu())
    with pytest.raises(ValueError, match="the velocity task observes the true state"):
        ballbot.EpisodeBatch(robot, 2, **task, goal="velocity", max_speed=0.5, imu=ballbot.Imu(),
                             encoders=ballbot.Encoders())
    batch = ballbot.EpisodeBatch(robot, 2, **task)
    with pytest.raises(ValueError, match="reset the batch before the first step"):
        batch.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match="states must be finite"):
        batch.reset(np.full((2, 10), np.nan), seed=0)
    batch.reset(np.zeros((2, 10)), seed=0)
    with pytest.raises(ValueError, match="actions"):
        batch.step(np.zeros((2, 4)))
    actions = np.zeros((2, 3))
    actions[1, 2] = np.inf
    with pytest.raises(ValueError, match="actions must be finite: robot 1 has inf"):
        batch.step(actions)
    sensed = ballbot.EpisodeBatch(robot, 2, **task, imu=ballbot.Imu(), encoders=ballbot.Encoders())
    with pytest.raises(ValueError, match=r"noise_seeds has 0 entries: expected one per robot \(2\)"):
        sensed.reset(np.zeros((2, 10)), seed=0)
    # Clipped actions: 10 and 1 are the same torque.
    a = ballbot.EpisodeBatch(robot, 1, **task)
    b = ballbot.EpisodeBatch(robot, 1, **task)
    a.reset(np.zeros((1, 10)), seed=0)
    b.reset(np.zeros((1, 10)), seed=0)
    a.step(np.full((1, 3), 10.0))
    b.step(np.ones((1, 3)))
    assert_bits_equal(a.states, b.states, "clipped")


def test_a_robots_restarts_depend_on_its_index_and_the_seed_alone() -> None:
    """Robot 0 falls at once and restarts every other step: its fresh starts
    are the same in batches of one and of four, and change with the seed."""
    robot = ballbot.Ballbot.from_robot("rezero")
    task = {"dt": 1e-3, "steps": 10, "max_torque": 1.0, "max_tilt": 0.2, "arena": 2.0, "initial_tilt": 0.1,
            "max_steps": 1000}

    def restarts(size: int, seed: int) -> list[np.ndarray]:
        batch = ballbot.EpisodeBatch(robot, size, **task)
        starts = np.zeros((size, 10))
        starts[0, 2] = 0.25  # beyond max_tilt: it ends on its first step
        batch.reset(starts, seed=seed)
        fresh = []
        for _ in range(8):
            obs, reward, terminated, truncated = batch.step(np.zeros((size, 3)))
            if reward[0] == 0.0:
                fresh.append(obs[0].copy())
                assert not terminated[0] and not truncated[0]
                assert np.all(np.abs(obs[0, 2:4]) <= 0.1) and np.all(obs[0, 5:] == 0.0)
        return fresh

    alone = restarts(1, 7)
    assert len(alone) >= 1
    for got, want in zip(restarts(4, 7), alone):
        assert_bits_equal(got, want, "restart")
    assert not np.array_equal(restarts(1, 8)[0], alone[0])


def velocity_policy(env: VelocityEnv, follow: bool):
    """An LQR on everything but the position, about the commanded velocity
    (``follow``) or about rest."""
    a, b = env.model.linearize()
    q = np.eye(env.model.STATE_SIZE)
    k, _ = ballbot.lqr(a, b, q, np.eye(env.model.INPUT_SIZE))
    k = k[:, 2:]  # the observation has no position

    def act(obs):
        error = obs[:8].copy()
        if follow:
            error[3:5] -= obs[8:10]
        return np.clip(-k @ error / env.max_torque, -1.0, 1.0)

    return act


def test_the_velocity_env_is_registered_and_passes_the_checker() -> None:
    env = gym.make(VELOCITY_ENV_ID)
    assert isinstance(env.unwrapped, VelocityEnv)
    check_env(env.unwrapped)
    assert env.observation_space.shape == (10,)
    env.close()


def test_following_the_command_earns_more_than_holding_still() -> None:
    def episode(follow: bool) -> tuple[float, list[np.ndarray]]:
        env = VelocityEnv(robot="kugle", max_episode_seconds=11.0, command_seconds=4.0)
        policy = velocity_policy(env, follow)
        obs, info = env.reset(seed=3)
        commands, rewards = [info["command"]], []
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            rewards.append(reward)
            if not np.array_equal(info["command"], commands[-1]):
                commands.append(info["command"])
            assert not terminated, "the LQR keeps it up"
            if truncated:
                return float(np.mean(rewards)), commands
    followed, commands = episode(True)
    held, _ = episode(False)
    # A new command every 4 s (at 0, 4 and 8 s), each within the disc of 0.5 m/s.
    assert len(commands) == 3 and all(np.hypot(*c) <= 0.5 for c in commands)
    # Measured: 0.87 against 0.54 per step.
    assert followed > held + 0.2, (followed, held)
    # The command is in the observation, and the position is not.
    env = VelocityEnv()
    obs, info = env.reset(seed=0)
    assert np.array_equal(obs[8:], info["command"]) and obs.shape == (10,)


def test_the_velocity_env_is_seeded_and_checks_its_numbers() -> None:
    a, b = VelocityEnv(), VelocityEnv()
    for env in (a, b):
        env.reset(seed=42)
    assert np.array_equal(a.command, b.command)
    for kwargs, message in [({"max_speed": 0.0}, "max_speed must be positive"),
                            ({"command_seconds": float("nan")}, "command_seconds must be positive")]:
        with pytest.raises(ValueError, match=message):
            VelocityEnv(**kwargs)  # type: ignore[arg-type]
