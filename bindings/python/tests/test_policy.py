"""blimpsim.Policy: trained agents act from Python through the core's
plain-Rust forward pass (no libtorch), exactly as `fly --policy` flies them."""

import gymnasium as gym
import numpy as np
import pytest

import blimpsim
from conftest import ROOT, fly_json

POLICIES = ROOT / "models" / "policies"


def fly_policy(env, policy, seed):
    obs, _ = env.reset(seed=seed)
    policy.reset()
    while True:
        obs, _, terminated, truncated, info = env.step(policy.act(obs))
        if terminated or truncated:
            return info


def test_bundled_blimp_agent_flies_the_coil_as_fly_does(cli):
    policy = blimpsim.Policy(POLICIES / "physical-blimp-hinf-ppo")
    assert (policy.env, policy.base, policy.obs_dim, policy.act_dim) == ("blimp", "hinf", 8, 4)
    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=0.5)
    # Twice: reset() starts the agent's LSTM afresh, so the second flight is the first.
    first = fly_policy(env, policy, 0)
    info = fly_policy(env, policy, 0)
    # Plain `fly` is the bundled H-infinity-PPO agent at q = 0.5.
    rep = fly_json(cli, "--seed", "0")
    assert rep["controller"] == "hinf-ppo" and rep["q"] == 0.5
    for key in ("T_steps", "L_m", "E", "hits", "success", "sim_time_s"):
        assert info[key] == rep[key] == first[key], key


def test_bundled_turtle_agent_flies_the_test_as_fly_does(cli):
    policy = blimpsim.Policy(POLICIES / "turtle-pid-ppo" / "policy.pt")
    assert (policy.env, policy.base, policy.obs_dim, policy.act_dim) == ("turtle", "pid", 5, 2)
    env = gym.make("blimpsim/Turtle-v0", controller="pid", q=0.5, episode="test")
    info = fly_policy(env, policy, 2)
    rep = fly_json(cli, "--env", "turtle", "--controller", "pid-ppo", "--q", "0.5", "--seed", "2")
    for key in ("T_steps", "L_m", "E", "goals", "goals_of", "success"):
        assert info[key] == rep[key], key


def test_bad_policies_and_observations_raise_naming_the_problem(tmp_path):
    with pytest.raises(blimpsim.ConfigError, match="no-such"):
        blimpsim.Policy(tmp_path / "no-such")
    garbage = tmp_path / "policy.pt"
    garbage.write_bytes(b"not a policy")
    with pytest.raises(blimpsim.ConfigError, match="policy.pt"):
        blimpsim.Policy(garbage)
    with pytest.raises(TypeError):
        blimpsim.Policy(3)
    p = blimpsim.Policy(POLICIES / "turtle-ppo")
    with pytest.raises(blimpsim.ActionError, match="8 elements, this policy takes 5"):
        p.act(np.zeros(8))
    with pytest.raises(blimpsim.ActionError, match="element 1 is not finite"):
        p.act(np.array([0.0, np.nan, 0.0, 0.0, 0.0]))
    with pytest.raises(blimpsim.ActionError, match="1-D"):
        p.act(np.zeros((2, 5)))
    a = p.act(np.zeros(5, np.float32))
    assert a.shape == (2,) and a.dtype == np.float64 and np.all(np.abs(a) <= 1)
