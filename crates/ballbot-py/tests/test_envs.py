"""The Gymnasium environments: API checks, seeding, the task's rules, and
the vector environment against the single one."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ballbot
from ballbot.envs import ENV_ID, BalanceEnv, BalanceVectorEnv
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
