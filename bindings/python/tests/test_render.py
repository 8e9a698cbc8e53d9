"""render_mode="rgb_array": OSMesa frames of the blimp."""

import gymnasium as gym
import numpy as np
import pytest

import blimpsim


def test_rgb_array_frames_show_the_flight():
    env = gym.make("blimpsim/BlimpCoil-v0", render_mode="rgb_array", width=160, height=120)
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (120, 160, 3) and first.dtype == np.uint8
    assert first.std() > 5, "a frame with structure, not a blank buffer"
    for _ in range(50):
        env.step(np.zeros(4, np.float32))
    later = env.render()
    assert later.shape == first.shape and not np.array_equal(first, later)
    # The active waypoint is drawn pure red somewhere in the top camera's view
    # (drawn without the text overlay, whose panel covers it at this size).
    top = gym.make("blimpsim/BlimpCoil-v0", render_mode="rgb_array", width=320, height=240, camera="top")
    top.reset(seed=0)
    assert top.render().shape == (240, 320, 3)
    core = top.unwrapped
    f = blimpsim._core.Renderer(core._kwargs["model"], 320, 240, "top", False).draw(core._core).astype(int)
    red = (f[..., 0] > 150) & (f[..., 1] < 80) & (f[..., 2] < 80)
    assert red.sum() > 0
    env.close()
    top.close()


def test_turtle_does_not_render():
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("blimpsim/Turtle-v0", render_mode="rgb_array")
