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
those returns' spread. The step shrinks linearly to ``final_step`` of
itself over the training, and every ``evaluate_every`` iterations the
policy is scored on a fixed set of ``validation`` starts (the share it
balances through, then its mean return): the best one scored is what
training returns, so a late wander of the search costs nothing. Rollouts
can instead be spread over Ray workers (``workers=n``), each running a
share of the directions on its own vector environment.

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
    #: The step at the last iteration, as a share of ``step``.
    final_step: float = 0.2
    noise: float = 0.1
    #: Iterations between scorings of the policy on the validation starts.
    evaluate_every: int = 10
    validation: int = 32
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
    """Trains for ``iterations``; the best policy scored on the validation
    starts, its normalizer, the iteration it is from, its score (share
    balanced, mean return) and each iteration's mean best-of-pair return."""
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
    # The validation starts: their own generator, the same every scoring.
    checks = starts(settings, np.random.default_rng([settings.seed, 1]), settings.validation)
    best: dict[str, Any] = {"score": (-1.0, -np.inf)}

    def score(it: int) -> None:
        policy = {"policy": m.copy(), "mean": norm.mean.copy(), "std": norm.std}
        policies = np.repeat(policy["policy"][None], settings.validation, axis=0)
        returns, survived, _ = rollouts(settings, policies, policy["mean"], policy["std"], *checks)
        mark = (float(np.mean(survived)), float(np.mean(returns)))
        if mark > best["score"]:
            best.update(policy, score=mark, iteration=it)
        if log:
            print(f"iteration {it}: balances {100 * mark[0]:.1f} % of the validation starts (best {100 * best['score'][0]:.1f} %)")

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
        top = np.argsort(-np.maximum(plus, minus))[: settings.top]
        spread = np.concatenate([plus[top], minus[top]]).std() or 1.0
        step = settings.step * (1.0 - (1.0 - settings.final_step) * it / max(1, iterations - 1))
        m += step / (settings.top * spread) * np.einsum("k,kao->ao", plus[top] - minus[top], deltas[top])
        history.append(float(np.mean(np.maximum(plus, minus))))
        if log:
            print(f"iteration {it + 1}: best-of-pair mean return {history[-1]:.1f} ({time.monotonic() - started:.0f} s)")
        if (it + 1) % settings.evaluate_every == 0 or it + 1 == iterations:
            score(it + 1)
    if iterations == 0:
        score(0)
    return {"policy": best["policy"], "mean": best["mean"], "std": best["std"], "history": history,
            "best_iteration": best["iteration"], "validation": best["score"], "seconds": time.monotonic() - started}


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
