"""Python flights against the CLI's: the same seed gives the same flight,
and a log written from Python is the log `fly --log` writes."""

import gymnasium as gym
import numpy as np
import pytest

import blimpsim
from conftest import fly_json, run_cli


def fly_python(env, seed):
    env.reset(seed=seed)
    zero = np.zeros(env.action_space.shape, np.float32)
    steps = 0
    while True:
        obs, reward, terminated, truncated, info = env.step(zero)
        steps += 1
        if terminated or truncated:
            return info, steps


def test_coil_flight_equals_fly_json_exactly(cli):
    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=1.0)
    info, _ = fly_python(env, 0)
    cli_report = fly_json(cli, "--controller", "hinf", "--seed", "0")
    for key in ("T_steps", "L_m", "E", "hits", "success", "fail_reason", "sim_time_s"):
        assert info[key] == cli_report[key], key
    assert cli_report["success"] and info["is_success"]


def test_gazebo_plant_flies_as_fly_plant_gazebo(cli):
    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=1.0, plant="gazebo")
    _, reset_info = env.reset(seed=1)
    assert reset_info["plant"] == "gazebo"
    info, _ = fly_python(env, 1)
    rep = fly_json(cli, "--controller", "hinf", "--seed", "1", "--plant", "gazebo")
    assert rep["plant"] == "gazebo"
    for key in ("T_steps", "L_m", "E", "hits", "success", "sim_time_s"):
        assert info[key] == rep[key], key


def test_pid_coil_in_paper_wind_equals_fly_json(cli):
    env = gym.make("blimpsim/BlimpCoil-v0", controller="pid", q=1.0, wind=1.0, buoyancy=1.07)
    info, _ = fly_python(env, 3)
    rep = fly_json(cli, "--controller", "pid", "--seed", "3", "--wind", "1.0", "--buoyancy", "1.07")
    assert (info["T_steps"], info["L_m"], info["E"], info["success"]) == (rep["T_steps"], rep["L_m"], rep["E"], rep["success"])


def test_turtle_test_episode_equals_fly_json(cli):
    env = gym.make("blimpsim/Turtle-v0", controller="hinf", q=1.0, episode="test")
    info, _ = fly_python(env, 2)
    rep = fly_json(cli, "--env", "turtle", "--controller", "hinf", "--seed", "2")
    for key in ("T_steps", "L_m", "E", "goals", "goals_of", "success"):
        assert info[key] == rep[key], key


@pytest.mark.parametrize("plant", ["physical", "gazebo"])
def test_python_log_passes_replay_verify(cli, tmp_path, plant):
    path = tmp_path / "coil.mcap"
    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=1.0, plant=plant, log_path=path)
    info, steps = fly_python(env, 0)
    env.close()
    out = run_cli(cli, "replay", str(path), "--verify")
    assert "verify: OK" in out.stdout, out.stdout + out.stderr
    assert f"{steps} steps" in out.stdout


def test_python_turtle_test_log_passes_replay_verify(cli, tmp_path):
    path = tmp_path / "turtle.mcap"
    env = gym.make("blimpsim/Turtle-v0", controller="pid", q=1.0, episode="test", log_path=path)
    fly_python(env, 5)
    env.close()
    out = run_cli(cli, "replay", str(path), "--verify")
    assert "verify: OK" in out.stdout, out.stdout + out.stderr


def test_each_episode_gets_its_own_log_and_a_python_agent_log_is_read_back(cli, tmp_path):
    path = tmp_path / "flight.mcap"
    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=0.5, log_path=path).unwrapped
    for seed in (4, 5):
        env.reset(seed=seed)
        for _ in range(30):
            env.step(np.full(4, 0.3, np.float32))
    env.close()
    assert path.is_file() and (tmp_path / "flight-1.mcap").is_file()
    out = run_cli(cli, "replay", str(tmp_path / "flight-1.mcap"))
    # 30 steps of the second episode, cut off by close(): readable, not verified.
    assert "30" in out.stdout, out.stdout + out.stderr


def test_waypoints_log_is_readable_and_verify_says_it_is_not_a_fly_run(cli, tmp_path):
    path = tmp_path / "w.mcap"
    env = gym.make("blimpsim/BlimpWaypoints-v0", log_path=path, episode_steps=20).unwrapped
    env.reset(seed=1)
    done = False
    while not done:
        _, _, term, trunc, _ = env.step(np.zeros(4))
        done = term or trunc
    out = run_cli(cli, "replay", str(path), "--verify", check=False)
    assert out.returncode != 0 and "not a blimpsim fly run" in out.stderr, out.stdout + out.stderr
    assert "python_env" in out.stderr
