"""The native vector env: Gymnasium's VectorEnv contract, SAME_STEP
auto-reset, VecEnv's seeding, and thread-count independence."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import blimpsim


def rollout(venv, seed, steps, rng_seed=0):
    rng = np.random.default_rng(rng_seed)
    obs, _ = venv.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        a = rng.uniform(-1, 1, venv.action_space.shape).astype(np.float32)
        obs, r, term, trunc, info = venv.step(a)
        out += [obs, r, term, trunc, info["q"], info["distance_m"]]
    return out


def test_make_vec_gives_the_native_env_with_batched_spaces():
    venv = gym.make_vec("blimpsim/BlimpCoil-v0", num_envs=3, threads=2)
    assert isinstance(venv, blimpsim.BlimpVectorEnv) and isinstance(venv, gym.vector.VectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    single = gym.make("blimpsim/BlimpCoil-v0").unwrapped
    assert venv.single_observation_space == single.observation_space
    assert venv.single_action_space == single.action_space
    assert venv.observation_space.shape == (3, 8) and venv.action_space.shape == (3, 4)
    obs, info = venv.reset(seed=0)
    assert obs.dtype == np.float32 and obs in venv.observation_space
    assert np.array_equal(info["env_id"], [0, 1, 2]) and info["_env_id"].all()
    obs, r, term, trunc, info = venv.step(venv.action_space.sample())
    assert obs in venv.observation_space and r.shape == (3,) and r.dtype == np.float64
    assert term.dtype == np.bool_ and trunc.shape == (3,)
    for key in ("reward_success", "reward_track", "reward_penalty", "q", "distance_m", "hits", "base_command"):
        assert info[key].shape[0] == 3 and info[f"_{key}"].all(), key
    assert info["base_command"].shape == (3, 4)
    venv.close()


def test_env_i_flies_the_single_env_episode_of_its_episode_seed():
    venv = blimpsim.make_vec("blimpsim/BlimpWaypoints-v0", num_envs=2, threads=1, episode_steps=15)
    single = gym.make("blimpsim/BlimpWaypoints-v0", episode_steps=15).unwrapped
    vobs, _ = venv.reset(seed=9)
    actions = np.random.default_rng(1).uniform(-1, 1, (40, 2, 4)).astype(np.float32)
    vsteps = [venv.step(a) for a in actions]
    for i in range(2):
        for k in range(2):
            obs, _ = single.reset(seed=blimpsim.episode_seed(9, i, k))
            if k == 0:
                assert np.array_equal(obs, vobs[i])
            else:
                # SAME_STEP: the first observation of episode 1 comes with step 15.
                assert np.array_equal(obs, vsteps[14][0][i])
            for t in range(15):
                obs, r, term, trunc, info = single.step(actions[15 * k + t, i])
                vo, vr, vterm, vtrunc, vinfo = vsteps[15 * k + t]
                assert vr[i] == r and vtrunc[i] == trunc and vterm[i] == term
                if t < 14:
                    assert np.array_equal(vo[i], obs)
            # The finished episode: final_obs and the fly figures.
            assert vinfo["_final_obs"][i] and np.array_equal(vinfo["final_obs"][i], obs)
            fi = vinfo["final_info"]
            assert fi["_T_steps"][i] and fi["T_steps"][i] == info["T_steps"]
            for key in ("L_m", "E"):
                # No value (an empty measured window): None alone, NaN in the batch.
                if info[key] is None:
                    assert np.isnan(fi[key][i]), key
                else:
                    assert fi[key][i] == info[key], key
            assert fi["episode_return"][i] == pytest.approx(info["episode_return"])


@pytest.mark.parametrize("env_id", ["blimpsim/BlimpWaypoints-v0", "blimpsim/Turtle-v0"])
def test_one_and_two_threads_give_identical_trajectories(env_id):
    kw = {"episode_steps": 25}
    one = blimpsim.make_vec(env_id, num_envs=3, threads=1, **kw)
    two = blimpsim.make_vec(env_id, num_envs=3, threads=2, **kw)
    assert (one.threads, two.threads) == (1, 2)
    a, b = rollout(one, 4, 60), rollout(two, 4, 60)
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_send_recv_is_step():
    a = blimpsim.make_vec("blimpsim/BlimpCoil-v0", num_envs=2)
    b = blimpsim.make_vec("blimpsim/BlimpCoil-v0", num_envs=2)
    a.reset(seed=1)
    b.reset(seed=1)
    act = np.zeros((2, 4), np.float32)
    a.send(act)
    x = a.recv()
    y = b.step(act)
    assert np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1])
    with pytest.raises(blimpsim.BlimpError, match="without send"):
        a.recv()


def test_vector_errors_name_the_problem():
    venv = blimpsim.make_vec("blimpsim/BlimpCoil-v0", num_envs=2)
    with pytest.raises(blimpsim.NeedsResetError):
        venv.step(np.zeros((2, 4)))
    venv.reset(seed=0)
    with pytest.raises(blimpsim.ActionError, match=r"shape \(2, 4\)"):
        venv.step(np.zeros((3, 4)))
    bad = np.zeros((2, 4))
    bad[1, 2] = np.nan
    with pytest.raises(blimpsim.ActionError, match="environment 1"):
        venv.step(bad)
    with pytest.raises(TypeError, match="seed"):
        venv.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="num_envs"):
        blimpsim.make_vec("blimpsim/BlimpCoil-v0", num_envs=0)
    with pytest.raises(ValueError, match="log_path"):
        blimpsim.make_vec("blimpsim/BlimpCoil-v0", num_envs=2, log_path="x.mcap")


def test_gymnasiums_episode_statistics_wrapper_agrees_with_the_episode_figures():
    venv = gym.wrappers.vector.RecordEpisodeStatistics(
        blimpsim.make_vec("blimpsim/BlimpWaypoints-v0", num_envs=2, episode_steps=10)
    )
    venv.reset(seed=0)
    for _ in range(10):
        _, _, _, trunc, info = venv.step(venv.action_space.sample())
    assert trunc.all() and info["_episode"].all()
    assert np.array_equal(info["episode"]["l"], [10, 10])
    assert np.allclose(info["episode"]["r"], info["final_info"]["episode_return"])
    assert np.array_equal(info["final_info"]["episode_steps"], [10, 10])
