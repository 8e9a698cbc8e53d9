"""The Python package's speed against the Rust core, measured side by side
in one run (the Python companion of `blimpsim bench`).

- vec_python_over_native_T_threads: env steps/s of blimpsim.make_vec (8
  blimp training envs with H-infinity mixing, uniform random actions drawn
  with NumPy every step) over the native VecEnv stepping the same envs from
  Rust (random actions drawn in Rust), on T threads. Target >= 0.8.
- step_overhead_us: time of one Python env.step minus the Rust step of the
  same env, microseconds (unwrapped env; `gym.make` adds Gymnasium's own
  wrappers, reported beside). Target <= 20.

Each figure is the best of several interleaved rounds (the least-disturbed
one on a shared machine), as `blimpsim bench` does.

    .venv/bin/python bindings/python/bench.py [--rounds 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import time

import gymnasium as gym
import numpy as np

import blimpsim
from blimpsim import _core

KWARGS = {"controller": "hinf", "model": blimpsim.model_path("physical")}


def python_vec_rate(venv: blimpsim.BlimpVectorEnv, steps: int, seed: int) -> float:
    rng = np.random.default_rng(seed)
    venv.reset(seed=seed)
    shape = venv.action_space.shape
    t0 = time.perf_counter()
    for _ in range(steps):
        venv.step(rng.uniform(-1.0, 1.0, shape).astype(np.float32))
    return steps * venv.num_envs / (time.perf_counter() - t0)


def python_step_s(env: gym.Env, steps: int, seed: int) -> float:
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, 4)).astype(np.float32)
    env.reset(seed=seed)
    spent = 0.0
    for a in actions:
        t0 = time.perf_counter()
        _, _, term, trunc, _ = env.step(a)
        spent += time.perf_counter() - t0
        if term or trunc:
            env.reset()
    return spent / steps


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--rounds", type=int, default=5)
    p.add_argument("--vec-steps", type=int, default=400, help="vector steps per round")
    p.add_argument("--single-steps", type=int, default=3000, help="single-env steps per round")
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()

    figures: dict[str, float] = {}
    for threads in (1, 2):
        venv = blimpsim.make_vec("blimpsim/BlimpWaypoints-v0", num_envs=args.envs, threads=threads, controller="hinf")
        best_py = best_native = 0.0
        for r in range(args.rounds):
            best_py = max(best_py, python_vec_rate(venv, args.vec_steps, r))
            best_native = max(
                best_native, _core.native_vec_steps_per_s("waypoints", KWARGS, args.envs, threads, args.vec_steps, r)
            )
        venv.close()
        figures[f"vec_python_steps_per_s_{threads}_threads"] = best_py
        figures[f"vec_native_steps_per_s_{threads}_threads"] = best_native
        figures[f"vec_python_over_native_{threads}_threads"] = best_py / best_native

    raw = gym.make("blimpsim/BlimpWaypoints-v0", controller="hinf").unwrapped
    wrapped = gym.make("blimpsim/BlimpWaypoints-v0", controller="hinf")
    py_s = wrapped_s = native_s = float("inf")
    for r in range(args.rounds):
        py_s = min(py_s, python_step_s(raw, args.single_steps, r))
        wrapped_s = min(wrapped_s, python_step_s(wrapped, args.single_steps, r))
        native_s = min(native_s, _core.native_step_s("waypoints", KWARGS, args.single_steps, r))
    figures["step_native_us"] = native_s * 1e6
    figures["step_python_us"] = py_s * 1e6
    figures["step_gym_make_us"] = wrapped_s * 1e6
    figures["step_overhead_us"] = (py_s - native_s) * 1e6
    figures["step_overhead_gym_make_us"] = (wrapped_s - native_s) * 1e6

    if args.json:
        print(json.dumps(figures, indent=2))
        return
    width = max(map(len, figures))
    for k, v in figures.items():
        print(f"{k:<{width}} {v:>12.{3 if abs(v) < 100 else 0}f}")


if __name__ == "__main__":
    main()
