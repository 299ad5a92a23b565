"""A short PPO run of Stable-Baselines3 on ``ballbot/Balance-v0``, unchanged:
the environments are plain Gymnasium environments, so a library that takes
one takes them. Not part of the test command (PyTorch's wheels are
gigabytes); with ``pip install stable-baselines3`` it runs in a few
minutes on two cores::

    python crates/ballbot-py/examples/ppo_sb3.py --steps 200000

and prints the trained policy's mean episode return and how many of its
episodes last the whole 10 s.
"""

import argparse

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env

import ballbot.envs  # noqa: F401  (registers the environments)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="kugle")
    parser.add_argument("--observation", choices=["true", "sensors"], default="sensors")
    parser.add_argument("--steps", type=int, default=200_000)
    args = parser.parse_args()
    kwargs = {"robot": args.robot, "observation": args.observation, "initial_tilt": 0.2}
    envs = make_vec_env("ballbot/Balance-v0", n_envs=8, env_kwargs=kwargs, seed=0)
    model = PPO("MlpPolicy", envs, n_steps=512, batch_size=256, verbose=1, seed=0)
    model.learn(total_timesteps=args.steps)
    env = gym.make("ballbot/Balance-v0", **kwargs)
    returns, whole = [], 0
    for episode in range(50):
        obs, _ = env.reset(seed=1000 + episode)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
        whole += int(truncated and not terminated)
    print(f"PPO on {args.robot}: mean return {np.mean(returns):.1f}; {whole} of 50 episodes last the whole episode")


if __name__ == "__main__":
    main()
