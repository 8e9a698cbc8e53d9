"""observe_previous_command: the blimp envs show the base command u and q of
the step just taken (the authors' one-step-old observation, which the
`original` and default training presets use), and blimpsim.Policy tells
which one an agent was trained on."""

import json
import warnings
import zipfile

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import blimpsim
from conftest import ROOT, fly_json, run_cli

POLICIES = ROOT / "models" / "policies"
BLIMP_IDS = ["blimpsim/BlimpCoil-v0", "blimpsim/BlimpWaypoints-v0"]


def flight(env_id, on, seed, steps, **kwargs):
    """Observations and infos of `steps` zero-action steps (the flight does
    not depend on what is observed, so both settings fly the same)."""
    env = gym.make(env_id, observe_previous_command=on, **kwargs).unwrapped
    obs, _ = env.reset(seed=seed)
    out = [(obs, None)]
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(np.zeros(4, np.float32))
        assert not (terminated or truncated)
        out.append((obs, info))
    return out


@pytest.mark.parametrize(
    "env_id, kwargs",
    [
        # One q per episode: the u entries are what changes.
        ("blimpsim/BlimpCoil-v0", {"controller": "hinf", "q": 0.5}),
        # q drawn every step (train's task): the q entry changes too.
        ("blimpsim/BlimpWaypoints-v0", {"controller": "pid"}),
    ],
)
def test_the_observation_after_step_t_shows_step_ts_base_command_and_q(env_id, kwargs):
    on = flight(env_id, True, 4, 30, **kwargs)
    off = flight(env_id, False, 4, 30, **kwargs)
    # The first observation has no step behind it: both show the coming one.
    assert np.array_equal(on[0][0], off[0][0])
    differ_u = differ_q = 0
    for t in range(1, 31):
        obs_on, info = on[t]
        obs_off, info_off = off[t]
        assert np.array_equal(info["base_command"], info_off["base_command"]) and info["q"] == info_off["q"]
        assert info["q"] < 1
        # On: step t's own u and q, as float32 observations.
        assert np.array_equal(obs_on[3:7], info["base_command"].astype(np.float32))
        assert obs_on[7] == np.float32(info["q"])
        # The task part is the same either way.
        assert np.array_equal(obs_on[:3], obs_off[:3])
        if t < 30:
            # Off: the coming step's (t + 1), the ones its action is mixed with.
            nxt = on[t + 1][1]
            assert np.array_equal(obs_off[3:7], nxt["base_command"].astype(np.float32))
            assert obs_off[7] == np.float32(nxt["q"])
        differ_u += not np.array_equal(obs_on[3:7], obs_off[3:7])
        differ_q += obs_on[7] != obs_off[7]
    # The two settings do show different numbers (the base command moves).
    assert differ_u >= 20
    if env_id.endswith("Waypoints-v0"):
        assert differ_q >= 20


def test_the_vector_env_shows_what_the_single_env_shows():
    venv = blimpsim.make_vec(
        "blimpsim/BlimpWaypoints-v0", num_envs=2, threads=2, episode_steps=12, observe_previous_command=True
    )
    assert venv.observe_previous_command
    single = gym.make("blimpsim/BlimpWaypoints-v0", episode_steps=12, observe_previous_command=True).unwrapped
    actions = np.random.default_rng(3).uniform(-1, 1, (20, 2, 4)).astype(np.float32)
    vobs, _ = venv.reset(seed=5)
    vsteps = [venv.step(a) for a in actions]
    for i in range(2):
        obs, _ = single.reset(seed=blimpsim.episode_seed(5, i, 0))
        assert np.array_equal(obs, vobs[i])
        for t in range(12):
            obs, r, _, _, info = single.step(actions[t, i])
            vo, vr, _, _, vinfo = vsteps[t]
            assert vr[i] == r
            last = vinfo["final_obs"][i] if t == 11 else vo[i]
            assert np.array_equal(last, obs)
            assert np.array_equal(obs[3:7], info["base_command"].astype(np.float32))
        # The auto-reset episode starts afresh (no step behind it): like a reset.
        obs, _ = single.reset(seed=blimpsim.episode_seed(5, i, 1))
        assert np.array_equal(vsteps[11][0][i], obs)
    off = blimpsim.make_vec("blimpsim/BlimpWaypoints-v0", num_envs=2, threads=2, episode_steps=12)
    assert not off.observe_previous_command
    off.reset(seed=5)
    assert not np.array_equal(off.step(actions[0])[0][:, 3:], vsteps[0][0][:, 3:])


@pytest.mark.parametrize("value", [1, "yes", np.bool_(True), 0.0])
def test_a_non_bool_raises_type_error_naming_the_argument(value):
    for env_id in BLIMP_IDS:
        with pytest.raises(TypeError, match="observe_previous_command must be a bool"):
            gym.make(env_id, observe_previous_command=value)
        with pytest.raises(TypeError, match="observe_previous_command must be a bool"):
            blimpsim.make_vec(env_id, num_envs=1, observe_previous_command=value)


def test_it_is_a_blimp_keyword():
    with pytest.raises(ValueError, match="observe_previous_command applies to the blimp environments only"):
        blimpsim.make_vec("blimpsim/Turtle-v0", num_envs=1, observe_previous_command=True)
    with pytest.raises(TypeError, match="observe_previous_command"):
        gym.make("blimpsim/Turtle-v0", observe_previous_command=True)
    assert not gym.make("blimpsim/Turtle-v0").unwrapped.observe_previous_command


@pytest.mark.parametrize("env_id", BLIMP_IDS)
def test_check_env_passes_with_it_on(env_id):
    env = gym.make(env_id, observe_previous_command=True, render_mode="rgb_array", width=64, height=48)
    assert env.unwrapped.observe_previous_command
    assert env.unwrapped._core.config()["observe_previous_command"] is True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_a_log_observing_the_previous_command_is_not_one_fly_re_flies(cli, tmp_path):
    # A base controller's `fly` shows the coming step's u and q, so the log
    # keeps the env's own configuration rather than fly's options, and
    # `replay --verify` says it cannot re-fly it instead of failing to match.
    path = tmp_path / "opc.mcap"
    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=1.0, observe_previous_command=True, log_path=path)
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(4, np.float32))
        done = term or trunc
    env.close()
    out = run_cli(cli, "replay", str(path), "--verify", check=False)
    assert out.returncode != 0 and "not a blimpsim fly run" in out.stderr, out.stdout + out.stderr
    assert '"observe_previous_command":true' in out.stderr.replace(" ", ""), out.stderr


def previous_command_policy(tmp_path):
    """The bundled blimp agent relabelled as trained with observe_previous_command
    (its config in the policy file's meta entry, the file's length kept)."""
    src = POLICIES / "physical-blimp-hinf-ppo" / "policy.pt"
    out = tmp_path / "policy.pt"
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(out, "w", zipfile.ZIP_STORED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if data.startswith(b'{"format"'):
                meta = json.loads(data)
                assert "observe_previous_command" not in meta["config_toml"]
                meta["config_toml"] += "observe_previous_command = true\n"
                # Dropped to keep the stored tensor's length: the timings, not read by a policy.
                for key in ("sim_s", "update_s", "wall_s", "metrics"):
                    meta.pop(key)
                new = json.dumps(meta, separators=(",", ":")).encode()
                assert len(new) <= len(data)
                data = new + b" " * (len(data) - len(new))
            zout.writestr(item, data)
    return out


def test_policy_says_what_it_observes_and_check_env_catches_a_mismatch(tmp_path):
    for name in ("physical-blimp-hinf-ppo", "physical-blimp-pid-ppo", "turtle-ppo", "turtle-pid-ppo", "turtle-hinf-ppo"):
        assert blimpsim.Policy(POLICIES / name).observes_previous_command is False, name
    plain = blimpsim.Policy(POLICIES / "physical-blimp-hinf-ppo")
    relabelled = blimpsim.Policy(previous_command_policy(tmp_path))
    # Loaded, not refused; the same network acts.
    assert relabelled.observes_previous_command is True
    env_on = gym.make("blimpsim/BlimpCoil-v0", observe_previous_command=relabelled.observes_previous_command)
    env_off = gym.make("blimpsim/BlimpCoil-v0")
    obs, _ = env_on.reset(seed=0)
    assert np.array_equal(relabelled.act(obs), plain.act(obs))

    plain.check_env(env_off)
    relabelled.check_env(env_on)
    relabelled.check_env(env_on.unwrapped)
    relabelled.check_env(blimpsim.make_vec("blimpsim/BlimpCoil-v0", 2, observe_previous_command=True))
    with pytest.raises(blimpsim.ConfigError, match="observe_previous_command=True"):
        relabelled.check_env(env_off)
    with pytest.raises(blimpsim.ConfigError, match="observe_previous_command=False"):
        plain.check_env(env_on)
    with pytest.raises(blimpsim.ConfigError, match="observe_previous_command=False"):
        plain.check_env(blimpsim.make_vec("blimpsim/BlimpWaypoints-v0", 1, observe_previous_command=True))
    with pytest.raises(blimpsim.ConfigError, match=r"shape \[5\].*takes 8"):
        plain.check_env(gym.make("blimpsim/Turtle-v0"))
    with pytest.raises(TypeError, match="env must be a blimpsim environment, got int"):
        plain.check_env(3)


def test_a_previous_command_agent_flies_from_python_as_fly_flies_it(cli, tmp_path):
    # fly switches its env to one-step-old u and q from the policy itself;
    # the Python env made as the docs say must give the same flight.
    folder = tmp_path / "agent"
    folder.mkdir()
    previous_command_policy(folder)
    policy = blimpsim.Policy(folder)
    env = gym.make(
        "blimpsim/BlimpCoil-v0", controller="hinf", q=0.5, observe_previous_command=policy.observes_previous_command
    )
    policy.check_env(env)
    obs, _ = env.reset(seed=0)
    policy.reset()
    done = False
    while not done:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        done = terminated or truncated
    rep = fly_json(cli, "--policy", str(folder), "--controller", "hinf-ppo", "--q", "0.5", "--seed", "0")
    for key in ("T_steps", "L_m", "E", "hits", "success", "sim_time_s"):
        assert info[key] == rep[key], key
    # And it is not the flight of the same network shown the coming step's.
    plain = fly_json(cli, "--seed", "0")
    assert (plain["T_steps"], plain["L_m"], plain["E"]) != (rep["T_steps"], rep["L_m"], rep["E"])
