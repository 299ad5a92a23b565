"""Augmented random search (Mania, Guy and Recht, 2018, "ARS V2-t") of a
linear policy over the vector environment, with numpy alone: no
deep-learning framework.

The policy is ``action = clip(M (obs - mean) / std, -1, 1)``, the
observation's mean and spread kept from every state visited. Each
iteration perturbs ``M`` along ``directions`` random directions both ways
(``M +- noise * delta``), runs each perturbed policy for one episode on
its own robot of one :class:`ballbot.envs.BalanceVectorEnv` (all
``2 directions`` robots stepped together in Rust), and moves ``M`` along the
``top`` best directions by the difference of their returns, scaled by
those returns' spread. Rollouts can instead be spread over Ray workers
(``workers=n``), each running a share of the directions on its own vector
environment.

``python -m ballbot.ars --robot kugle --observation sensors`` trains to
balance from tilts up to 0.2 rad on the robot's own sensors and prints the
learned policy's success rate over fresh starts.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ballbot.envs import BalanceVectorEnv
from ballbot.sweeps import ray_session

_FloatArray = npt.NDArray[np.float64]


@dataclass
class Settings:
    """What is trained, and how."""

    robot: str = "kugle"
    observation: str = "sensors"
    initial_tilt: float = 0.2
    max_tilt: float = 0.35
    episode_seconds: float = 5.0
    control_rate: float = 100.0
    directions: int = 16
    top: int = 8
    step: float = 0.05
    noise: float = 0.1
    seed: int = 0

    def env(self, num_envs: int) -> BalanceVectorEnv:
        return BalanceVectorEnv(
            num_envs,
            robot=self.robot,
            observation=self.observation,
            initial_tilt=self.initial_tilt,
            max_tilt=self.max_tilt,
            max_episode_seconds=self.episode_seconds,
            control_rate=self.control_rate,
        )


@dataclass
class Normalizer:
    """The running mean and spread of the observations (Welford's)."""

    size: int
    count: float = 0.0
    mean: _FloatArray = field(init=False)
    m2: _FloatArray = field(init=False)

    def __post_init__(self) -> None:
        self.mean = np.zeros(self.size)
        self.m2 = np.zeros(self.size)

    def add(self, rows: _FloatArray) -> None:
        for row in rows:
            self.count += 1
            delta = row - self.mean
            self.mean += delta / self.count
            self.m2 += delta * (row - self.mean)

    @property
    def std(self) -> _FloatArray:
        if self.count < 2:
            return np.ones(self.size)
        return np.sqrt(np.maximum(self.m2 / (self.count - 1), 1e-8))


def starts(settings: Settings, rng: np.random.Generator, n: int) -> tuple[_FloatArray, list[int]]:
    """``n`` starting states (upright at rest, both tilts uniform within
    ``initial_tilt``) and sensor noise seeds."""
    probe = settings.env(1)
    names = probe.model.STATE_NAMES
    probe.close()
    states = np.zeros((n, len(names)))
    for name in ("psi_x", "psi_y"):
        states[:, names.index(name)] = rng.uniform(-settings.initial_tilt, settings.initial_tilt, n)
    return states, [int(k) for k in rng.integers(2**31, size=n)]


def rollouts(
    settings: Settings,
    policies: _FloatArray,
    mean: _FloatArray,
    std: _FloatArray,
    states: _FloatArray,
    noise: list[int],
) -> tuple[_FloatArray, _FloatArray, _FloatArray]:
    """One episode of each policy (``(n, actions, observations)``) on its own
    robot from its start (``states``, ``noise``): the returns, whether each
    lasted the whole episode, and every tenth observation each robot saw, in
    robot order (for the normalizer). A robot's episode depends on its policy and start only,
    not on which robots share its vector environment."""
    n = len(policies)
    env = settings.env(n)
    options: dict[str, Any] = {"state": states}
    if settings.observation == "sensors":
        options["noise_seed"] = noise
    obs, _ = env.reset(seed=0, options=options)
    returns = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    survived = np.zeros(n, dtype=bool)
    history, living = [obs], [alive.copy()]
    while alive.any():
        actions = np.clip(np.einsum("nao,no->na", policies, (obs - mean) / std), -1.0, 1.0)
        obs, reward, terminated, truncated, _ = env.step(actions)
        returns += np.where(alive, reward, 0.0)
        survived |= alive & truncated
        alive &= ~(terminated | truncated)
        history.append(obs)
        living.append(alive.copy())
    env.close()
    # Robot by robot, every tenth observation of its episode.
    h, a = np.stack(history), np.stack(living)
    seen = np.concatenate([h[a[:, i], i][::10] for i in range(n)])
    return returns, survived, seen


def _remote_rollouts(
    settings: Settings, policies: _FloatArray, mean: _FloatArray, std: _FloatArray, states: _FloatArray, noise: list[int]
) -> Any:
    """A Ray task: :func:`rollouts` on a worker."""
    return rollouts(settings, policies, mean, std, states, noise)


def train(settings: Settings, iterations: int, *, workers: int = 0, log: bool = False) -> dict[str, Any]:
    """Trains for ``iterations``; the policy, its normalizer and the returns
    of the unperturbed policy's evaluations along the way."""
    rng = np.random.default_rng(settings.seed)
    probe = settings.env(1)
    obs_shape, act_shape = probe.single_observation_space.shape, probe.single_action_space.shape
    assert obs_shape is not None and act_shape is not None  # boxes have shapes
    n_obs, n_act = obs_shape[0], act_shape[0]
    probe.close()
    m = np.zeros((n_act, n_obs))
    norm = Normalizer(n_obs)
    if not workers:
        return _iterate(settings, iterations, rng, m, norm, None, workers, log)
    with ray_session(num_cpus=workers) as ray:
        return _iterate(settings, iterations, rng, m, norm, ray.remote(_remote_rollouts), workers, log)


def _iterate(
    settings: Settings,
    iterations: int,
    rng: np.random.Generator,
    m: _FloatArray,
    norm: Normalizer,
    remote: Any,
    workers: int,
    log: bool,
) -> dict[str, Any]:
    n_act, n_obs = m.shape
    history = []
    started = time.monotonic()
    for it in range(iterations):
        deltas = rng.standard_normal((settings.directions, n_act, n_obs))
        policies = np.concatenate([m + settings.noise * deltas, m - settings.noise * deltas])
        # The two policies of a direction start alike: their returns
        # differ by the policy only.
        states, noise = starts(settings, rng, settings.directions)
        states, noise = np.concatenate([states, states]), noise + noise
        mean, std = norm.mean.copy(), norm.std
        if remote is None:
            returns, _, seen = rollouts(settings, policies, mean, std, states, noise)
        else:
            import ray

            # Each worker a share of the robots; the same episodes as here.
            shares = np.array_split(np.arange(len(policies)), workers)
            parts = ray.get([
                remote.remote(settings, policies[k], mean, std, states[k], [noise[i] for i in k]) for k in shares
            ])
            returns = np.concatenate([p[0] for p in parts])
            seen = np.concatenate([p[2] for p in parts])
        norm.add(seen)
        plus, minus = returns[: settings.directions], returns[settings.directions :]
        best = np.argsort(-np.maximum(plus, minus))[: settings.top]
        spread = np.concatenate([plus[best], minus[best]]).std() or 1.0
        m += settings.step / (settings.top * spread) * np.einsum("k,kao->ao", plus[best] - minus[best], deltas[best])
        history.append(float(np.mean(np.maximum(plus, minus))))
        if log:
            print(f"iteration {it + 1}: best-of-pair mean return {history[-1]:.1f} ({time.monotonic() - started:.0f} s)")
    return {"policy": m, "mean": norm.mean, "std": norm.std, "history": history, "seconds": time.monotonic() - started}


def success_rate(settings: Settings, trained: dict[str, Any], episodes: int, seed: int) -> float:
    """The share of ``episodes`` fresh starts the policy balances through."""
    policies = np.repeat(trained["policy"][None], episodes, axis=0)
    states, noise = starts(settings, np.random.default_rng(seed), episodes)
    _, survived, _ = rollouts(settings, policies, trained["mean"], trained["std"], states, noise)
    return float(np.mean(survived))


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m ballbot.ars", description=__doc__.splitlines()[0])
    parser.add_argument("--robot", default="kugle")
    parser.add_argument("--observation", choices=["true", "sensors"], default="sensors")
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--workers", type=int, default=0, help="Ray workers for the rollouts (0: this process)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    settings = Settings(robot=args.robot, observation=args.observation, seed=args.seed)
    trained = train(settings, args.iterations, workers=args.workers, log=True)
    rate = success_rate(settings, trained, 200, seed=args.seed + 1)
    print(f"{args.robot}: trained in {trained['seconds']:.1f} s; balances {100 * rate:.1f} % of 200 fresh starts")


if __name__ == "__main__":
    main()
