"""``render_mode="rgb_array"``: the robot's side and top views as pixels,
the same for the same state, through Gymnasium's checker and wrappers."""

from __future__ import annotations

import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import RenderCollection

import ballbot
from ballbot import render
from ballbot.envs import ENV_ID, BalanceEnv, BalanceVectorEnv

TILTED = [0.1, -0.2, 0.15, -0.1, 0.7, 0, 0, 0, 0, 0]


def frame_of(env: BalanceEnv, state: list[float]) -> np.ndarray:
    env.reset(options={"state": state})
    frame = env.render()
    assert isinstance(frame, np.ndarray)
    return frame


def test_the_checker_passes_with_its_render_check() -> None:
    env = gym.make(ENV_ID, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()
    assert env.metadata["render_fps"] == 100.0
    assert BalanceEnv(control_rate=50.0, render_mode="rgb_array").metadata["render_fps"] == 50.0


def test_a_frame_is_rgb_pixels_and_the_same_for_the_same_state() -> None:
    env = BalanceEnv(render_mode="rgb_array")
    frame = frame_of(env, TILTED)
    assert frame.shape == (render.HEIGHT, render.WIDTH, 3) and frame.dtype == np.uint8
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 3  # more than a blank canvas
    again = frame_of(BalanceEnv(render_mode="rgb_array"), TILTED)
    assert np.array_equal(frame, again)
    assert np.array_equal(frame, render.draw(env.model, TILTED, arena=2.0))


def test_frames_show_the_state_and_the_robot() -> None:
    env = BalanceEnv(render_mode="rgb_array")
    upright = frame_of(env, [0.0] * 10)
    half = render.WIDTH // 2
    # A tilt changes both views; a move along y only the top view (the side
    # view follows the robot along x and looks along y).
    tilted = frame_of(env, [0, 0, 0.0, 0.2, 0, 0, 0, 0, 0, 0])
    assert not np.array_equal(upright[:, :half], tilted[:, :half])
    assert not np.array_equal(upright[:, half:], tilted[:, half:])
    moved = frame_of(env, [0, 0.5, 0, 0, 0, 0, 0, 0, 0, 0])
    assert np.array_equal(upright[:, :half], moved[:, :half])
    assert not np.array_equal(upright[:, half:], moved[:, half:])
    # The wheels are drawn at their azimuths: a turn of the heading or a
    # three-wheel robot moves them.
    turned = frame_of(env, [0, 0, 0, 0, 0.5, 0, 0, 0, 0, 0])
    assert not np.array_equal(upright[:, half:], turned[:, half:])
    three = frame_of(BalanceEnv(robot="kugle", render_mode="rgb_array"), [0.0] * 10)
    assert not np.array_equal(upright, three)


def test_frames_of_an_episode_for_video() -> None:
    """What ``RecordVideo`` stores: one frame per reset and step, each
    the picture of that step's state (moviepy, which writes the file, is not
    among the pinned test dependencies)."""
    env = RenderCollection(gym.make(ENV_ID, render_mode="rgb_array"))
    env.reset(seed=1)
    states = [env.unwrapped.state]  # type: ignore[attr-defined]
    for _ in range(3):
        env.step(np.full(4, 0.5))
        states.append(env.unwrapped.state)  # type: ignore[attr-defined]
    frames = env.render()
    assert isinstance(frames, list) and len(frames) == len(states)
    model = env.unwrapped.model  # type: ignore[attr-defined]
    for frame, state in zip(frames, states):
        assert np.array_equal(frame, render.draw(model, state, arena=2.0))
    assert not np.array_equal(frames[0], frames[-1])


def test_the_vector_env_renders_each_robot() -> None:
    vec = BalanceVectorEnv(3, render_mode="rgb_array")
    vec.reset(seed=4)
    vec.step(np.zeros((3, 4)))
    frames = vec.render()
    assert isinstance(frames, tuple) and len(frames) == 3
    single = BalanceEnv(render_mode="rgb_array")
    for frame, state in zip(frames, vec.states):
        assert np.array_equal(frame, frame_of(single, list(state)))
    assert BalanceVectorEnv(2).render() is None


def test_render_without_a_mode_or_a_reset() -> None:
    assert BalanceEnv().render() is None
    for env in (BalanceEnv(render_mode="rgb_array"), BalanceVectorEnv(2, render_mode="rgb_array")):
        with pytest.raises(RuntimeError, match=r"call reset\(\) before render\(\)"):
            env.render()


def test_without_matplotlib_the_error_says_how_to_install_it(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib.backends.backend_agg", None)
    with pytest.raises(ImportError, match=r"pip install 'ballbot\[render\]'"):
        BalanceEnv(render_mode="rgb_array")
    with pytest.raises(ImportError, match=r"pip install 'ballbot\[render\]'"):
        render.draw(ballbot.Ballbot(), np.zeros(10), arena=1.0)
    BalanceEnv()  # no rendering asked for, none needed
