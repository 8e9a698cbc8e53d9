"""The registered environments against Gymnasium's checker and the Rust
env's layout."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import blimpsim

IDS = ["blimpsim/BlimpCoil-v0", "blimpsim/BlimpWaypoints-v0", "blimpsim/Turtle-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_check_env_passes(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


@pytest.mark.parametrize("env_id", IDS[:2])
def test_check_env_passes_with_rgb_array_rendering(env_id):
    # Gymnasium's render check too (the test above skips it: no render_mode).
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_ids_are_registered_with_both_entry_points():
    for env_id in IDS:
        spec = gym.spec(env_id)
        assert spec.entry_point.startswith("blimpsim.envs:")
        assert spec.vector_entry_point.startswith("blimpsim.envs:")
        assert spec.max_episode_steps is None


def test_blimp_spaces_have_the_rust_layout_and_bounds():
    env = gym.make("blimpsim/BlimpCoil-v0").unwrapped
    o, a = env.observation_space, env.action_space
    # (s_z, s_l, s_theta, u_zeta, u_eta, u_eps, u_delta, q)
    assert o.shape == (8,) and o.dtype == np.float32
    assert np.array_equal(o.low, [-1] * 7 + [0]) and np.array_equal(o.high, [1] * 8)
    assert a.shape == (4,) and np.array_equal(a.low, [-1] * 4) and np.array_equal(a.high, [1] * 4)
    turtle = gym.make("blimpsim/Turtle-v0").unwrapped
    assert turtle.observation_space.shape == (5,) and turtle.action_space.shape == (2,)


def test_observation_shows_the_base_command_and_q_that_the_info_reports():
    env = gym.make("blimpsim/BlimpCoil-v0", q=0.25).unwrapped
    obs, info = env.reset(seed=3)
    assert info["seed"] == 3 and info["q"] == 0.25 and info["waypoints_m"].shape == (15, 3)
    assert obs[7] == np.float32(0.25)
    for _ in range(5):
        shown_u = obs[3:7].copy()
        obs, reward, terminated, truncated, info = env.step(np.zeros(4, np.float32))
        # The step mixed the u the agent saw: mixed = clip(0.75 * 0 + 0.25 u).
        assert np.allclose(info["base_command"], shown_u, atol=1e-6)
        assert np.allclose(info["mixed_command"], np.clip(0.25 * info["base_command"], -1, 1))
        assert reward == pytest.approx(info["reward_success"] + info["reward_track"] + info["reward_penalty"])
        assert info["hits"] == 0 and not info["hit"] and not (terminated or truncated)


def test_reset_with_a_seed_is_exact_and_none_draws_from_np_random():
    env = gym.make("blimpsim/BlimpWaypoints-v0").unwrapped
    a, ia = env.reset(seed=7)
    b, ib = env.reset(seed=7)
    assert np.array_equal(a, b) and np.array_equal(ia["waypoints_m"], ib["waypoints_m"])
    env.reset(seed=11)
    _, i1 = env.reset()
    env.reset(seed=11)
    _, i2 = env.reset()
    assert i1["seed"] == i2["seed"] != 11, "seed=None must draw from the seeded np_random"
    _, i3 = env.reset(seed=12)
    assert not np.array_equal(i3["waypoints_m"], ib["waypoints_m"])


def test_training_q_is_drawn_every_step_and_the_test_keeps_one():
    w = gym.make("blimpsim/BlimpWaypoints-v0").unwrapped
    w.reset(seed=0)
    qs = {w.step(np.zeros(4))[4]["q"] for _ in range(20)}
    assert len(qs) > 10 and all(0 <= q <= 1 for q in qs)
    c = gym.make("blimpsim/BlimpCoil-v0").unwrapped
    c.reset(seed=0)
    assert {c.step(np.zeros(4))[4]["q"] for _ in range(20)} == {0.5}


def test_turtle_training_episode_ends_at_its_first_goal_with_the_figures():
    env = gym.make("blimpsim/Turtle-v0", controller="hinf", q=1.0).unwrapped
    env.reset(seed=1)
    for t in range(2000):
        obs, r, terminated, truncated, info = env.step(np.zeros(2))
        if terminated or truncated:
            break
    assert terminated and info["goals"] == 1 and info["is_success"] and info["success"]
    assert info["T_steps"] == t + 1 and info["L_m"] > 0 and info["E"] > 0
    assert info["reward_success"] == 500.0


def test_episode_seed_is_the_rust_vectors():
    # Distinct per index and episode, and a pure function.
    seeds = {blimpsim.episode_seed(5, i, k) for i in range(4) for k in range(4)}
    assert len(seeds) == 16
    assert blimpsim.episode_seed(5, 2, 3) == blimpsim.episode_seed(5, 2, 3)
