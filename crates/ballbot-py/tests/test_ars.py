"""``ballbot.ars``: augmented random search of a linear policy over the
vector environment on the robot's own sensors improves its return within a
small budget, gives the same training spread over Ray workers as in one
process, and the environments work under the wrappers RL libraries use."""

import signal

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import ClipAction, NormalizeObservation, RecordEpisodeStatistics
from gymnasium.wrappers.vector import NormalizeObservation as VectorNormalizeObservation
from gymnasium.wrappers.vector import RecordEpisodeStatistics as VectorRecordEpisodeStatistics

import ballbot.envs  # noqa: F401  (registers the environments)
from ballbot import ars

SENSORS = ars.Settings(robot="kugle", observation="sensors")


def test_a_small_budget_of_training_raises_the_return() -> None:
    # The full training (python -m ballbot.ars) is in the closing notes; 40
    # iterations take a few seconds and triple the return here.
    trained = ars.train(SENSORS, 40)
    history = trained["history"]
    assert np.mean(history[-5:]) > 2.0 * np.mean(history[:5]), history
    assert trained["policy"].shape == (3, 9)
    assert 0.0 <= ars.success_rate(SENSORS, trained, 8, seed=3) <= 1.0


def test_training_returns_the_best_policy_it_scored() -> None:
    settings = ars.Settings(robot="kugle", observation="true", evaluate_every=3, validation=8)
    trained = ars.train(settings, 7)
    # Scored after iterations 3, 6 and the last, 7.
    assert trained["best_iteration"] in (3, 6, 7)
    # The policy returned is the one scored: its validation episodes again.
    checks = ars.starts(settings, np.random.default_rng([settings.seed, 1]), settings.validation)
    policies = np.repeat(trained["policy"][None], settings.validation, axis=0)
    returns, survived, _ = ars.rollouts(settings, policies, trained["mean"], trained["std"], *checks)
    assert trained["validation"] == (float(np.mean(survived)), float(np.mean(returns)))


def test_rollouts_over_ray_workers_train_the_same_policy() -> None:
    here = ars.train(SENSORS, 2)
    handlers = [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)]
    spread = ars.train(SENSORS, 2, workers=2)
    assert np.array_equal(here["policy"], spread["policy"])
    assert here["history"] == spread["history"]
    # The Ray it started is gone, and with it the signal handlers it set.
    assert [signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)] == handlers


def test_the_environments_run_under_the_wrappers_rl_libraries_use() -> None:
    env = ClipAction(NormalizeObservation(RecordEpisodeStatistics(gym.make("ballbot/Balance-v0", robot="kugle"))))
    obs, _ = env.reset(seed=1)
    for _ in range(200):
        obs, _, terminated, truncated, info = env.step(env.action_space.sample() * 3.0)
        if terminated or truncated:
            assert "episode" in info
            obs, _ = env.reset()
    assert obs.shape == (10,) and np.all(np.isfinite(obs))
    vec = gym.make_vec("ballbot/Balance-v0", num_envs=4, vectorization_mode="vector_entry_point",
                       robot="kugle", observation="sensors")
    vec = VectorNormalizeObservation(VectorRecordEpisodeStatistics(vec))
    obs, _ = vec.reset(seed=2)
    ended = 0
    for _ in range(100):
        obs, _, terminated, truncated, info = vec.step(vec.action_space.sample())
        ended += int(np.sum(terminated | truncated))
    assert obs.shape == (4, 9) and np.all(np.isfinite(obs))
    assert ended > 0, "random torques end some episodes"
    vec.close()
