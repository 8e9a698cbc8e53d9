"""Bad input raises an exception naming what is wrong; nothing a Python
caller does crashes the interpreter."""

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import blimpsim
from conftest import ROOT, run_python


@pytest.mark.parametrize(
    "kwargs, exc, name",
    [
        ({"controller": "lqr"}, ValueError, "controller"),
        ({"controller": 3}, TypeError, "controller"),
        ({"q": 1.5}, ValueError, "q"),
        ({"q": "uniform:0"}, ValueError, "q"),
        ({"q": "x"}, ValueError, "q"),
        ({"q": [0.5]}, TypeError, "q"),
        ({"wind": -1.0}, ValueError, "wind"),
        ({"wind": "calm"}, TypeError, "wind"),
        ({"wind": float("nan")}, ValueError, "wind"),
        ({"wind_dir": float("inf")}, ValueError, "wind_dir"),
        ({"buoyancy": 0.0}, ValueError, "buoyancy"),
        ({"buoyancy": True}, TypeError, "buoyancy"),
        ({"turbulence": 1}, TypeError, "turbulence"),
        ({"protocol": "exact"}, ValueError, "protocol"),
        ({"plant": "zeppelin"}, ValueError, "plant"),
        ({"plant": 7}, TypeError, "plant"),
        ({"q_mode": "sometimes"}, ValueError, "q_mode"),
        ({"render_mode": "depth_array"}, ValueError, "render_mode"),
        ({"render_mode": "rgb_array", "width": 0}, ValueError, "width"),
        ({"log_path": 3}, TypeError, "log_path"),
    ],
)
def test_bad_keyword_names_itself(kwargs, exc, name):
    with pytest.raises(exc, match=rf"\b{re.escape(name)}\b"):
        gym.make("blimpsim/BlimpCoil-v0", **kwargs)


def test_unknown_keyword_and_misplaced_ones():
    with pytest.raises(TypeError, match="gusts"):
        gym.make("blimpsim/BlimpCoil-v0", gusts=1)
    with pytest.raises(ValueError, match="episode_steps"):
        blimpsim.make_vec("blimpsim/BlimpCoil-v0", episode_steps=10)
    with pytest.raises(ValueError, match="wind"):
        blimpsim.make_vec("blimpsim/Turtle-v0", wind=1.0)
    with pytest.raises(ValueError, match="episode_steps"):
        gym.make("blimpsim/BlimpWaypoints-v0", episode_steps=0)
    with pytest.raises(TypeError, match="episode_steps"):
        gym.make("blimpsim/BlimpWaypoints-v0", episode_steps=2.5)
    with pytest.raises(ValueError, match="failure_penalty"):
        gym.make("blimpsim/BlimpWaypoints-v0", failure_penalty=5.0)


def test_reset_seed_and_options_are_checked():
    env = gym.make("blimpsim/BlimpCoil-v0").unwrapped
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=-1)
    with pytest.raises(ValueError, match="seed"):
        env.reset(seed=2**64)
    with pytest.raises(TypeError, match="seed"):
        env.reset(seed="0")
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"start": 1})
    env.reset(seed=2**64 - 1)


def test_actions_are_checked_and_the_env_must_be_reset():
    env = gym.make("blimpsim/BlimpCoil-v0").unwrapped
    with pytest.raises(blimpsim.NeedsResetError, match="reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    with pytest.raises(blimpsim.ActionError, match="3 elements.*4"):
        env.step(np.zeros(3))
    with pytest.raises(blimpsim.ActionError, match="not finite"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))
    with pytest.raises(ValueError):  # ActionError is a ValueError
        env.step(np.zeros((2, 4)))
    with pytest.raises(blimpsim.ActionError):
        env.step("up")
    # Lists and float64 work; out-of-range actions are clipped as in train.
    env.step([0.0, 0.0, 0.0, 0.0])
    _, _, _, _, info = env.step(np.full(4, 5.0))
    assert np.array_equal(info["mixed_command"], np.clip(0.5 * 1.0 + 0.5 * info["base_command"], -1, 1))


def overpowered_model(tmp_path: Path) -> Path:
    xml = (ROOT / "models" / "blimp.xml").read_text()
    new = re.sub(r'(<numeric name="main_thrust_max_n" data=")[^"]*', r"\g<1>1e7", xml)
    assert new != xml
    p = tmp_path / "overpowered.xml"
    p.write_text(new)
    return p


@pytest.mark.parametrize("command", [[0, 0, 0, 1], [0, 0, 0.5, 1], [0, 1, 0, 1], [0, 0, 0, -1]])
def test_a_diverging_configuration_ends_the_episode_or_raises_and_never_crashes(tmp_path, command):
    # 1e7 N of thrust: hundreds of m/s within a second. The physics either
    # diverges (the episode ends, info["failure"]) or refuses the state (a
    # joint limit or contact the exact added-mass solve cannot take: a
    # SimulationError with the Rust chain); which one depends on the command.
    env = gym.make("blimpsim/BlimpCoil-v0", controller="none", q=0.0, plant=overpowered_model(tmp_path)).unwrapped
    env.reset(seed=0)
    ended = raised = None
    try:
        for _ in range(300):
            obs, r, terminated, truncated, info = env.step(np.array(command, np.float32))
            if terminated or truncated:
                ended = info
                break
    except blimpsim.SimulationError as e:
        raised = e
    assert (ended is None) != (raised is None), "the configuration must go wrong within 30 s, one way"
    if ended is not None:
        assert terminated and "diverged" in ended["failure"] and "diverged" in ended["fail_reason"]
        assert not ended["success"] and ended["T_steps"] == 0
        assert np.isfinite(obs).all(), "a diverged episode's last observation stays finite"
    else:
        assert isinstance(raised, RuntimeError)
        assert "the blimp simulation failed: the model is not a usable blimp" in str(raised)
    with pytest.raises(blimpsim.NeedsResetError):
        env.step(np.zeros(4))
    env.reset(seed=1)  # usable again
    env.step(np.zeros(4))


def test_an_unusable_plant_raises_config_error_with_the_chain(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><geom size='1'/></body></worldbody></mujoco>")
    with pytest.raises(blimpsim.ConfigError, match="plant") as e:
        gym.make("blimpsim/BlimpCoil-v0", plant=bad)
    assert ":" in str(e.value)
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody>")
    with pytest.raises(blimpsim.ConfigError, match="broken.xml"):
        gym.make("blimpsim/BlimpCoil-v0", plant=broken)


def test_abuse_in_a_fresh_interpreter_never_crashes_it():
    code = r"""
import numpy as np, gymnasium as gym, blimpsim
caught = 0
env = gym.make("blimpsim/BlimpCoil-v0").unwrapped
for call in [lambda: env.step(None), lambda: env.reset(seed=0), lambda: env.step(np.full(4, np.inf)),
             lambda: env.step(np.zeros(4, np.int64)), lambda: env.step(object()), lambda: env.render(),
             lambda: blimpsim._core.Env("coil", {"model": "/nonexistent.xml"}),
             lambda: blimpsim._core.Env("rocket", {}), lambda: blimpsim._core.Env("coil", {"q": None, 1: 2}),
             lambda: blimpsim._core.VecEnv("coil", {}, -3), lambda: blimpsim._core.Renderer("/nonexistent.xml"),
             lambda: blimpsim._core.Renderer(str(blimpsim.model_path()), 0, 10)]:
    try:
        call()
    except Exception as e:
        caught += 1
print("survived", caught)
"""
    out = run_python(code)
    assert out.returncode == 0, out.stderr
    assert "survived" in out.stdout
    assert int(out.stdout.split()[-1]) >= 9, out.stdout
