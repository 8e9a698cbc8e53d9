"""Gymnasium environments over blimpsim's Rust core.

Every tunable is a keyword argument with its default in the signature, named
as the CLI's flag (``controller``, ``q``, ``wind``, ``wind_dir``,
``buoyancy``, ``protocol``, ``plant``, ``log_path``). The residual mixing
happens inside: the action is the agent's ``a_rl`` in [-1, 1]^n, the env
mixes ``clip((1 - q) a_rl + q u, -1, 1)`` with the base controller's ``u``
and observes ``(task state, u, q)``, exactly as ``blimpsim train`` does; at
``q = 1`` the base controller alone flies.

``reset(seed=s)`` starts an episode with exactly the seed ``s`` (``blimpsim
fly --seed s``); ``seed=None`` draws one from ``self.np_random``. The env
ends its own episodes (19 coil hits or 1200 s, 2400 training steps, ...), so
no ``TimeLimit`` is registered.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core

PLANTS = ("physical", "gazebo")
_PLANT_MODELS = {"physical": "blimp.xml", "gazebo": "blimp-gazebo.xml"}


def model_path(plant: str | os.PathLike[str] = "physical") -> str:
    """The MJCF file of ``plant``: a bundled plant's name or an MJCF path."""
    if not isinstance(plant, (str, os.PathLike)):
        raise TypeError(f"plant must be 'physical', 'gazebo' or the path of an MJCF file, got {type(plant).__name__}")
    if isinstance(plant, str) and plant in _PLANT_MODELS:
        path = resources.files("blimpsim") / "models" / _PLANT_MODELS[plant]
        if not path.is_file():
            raise ValueError(f"plant {plant!r}: the package data has no {_PLANT_MODELS[plant]}")
        return str(path)
    path = Path(plant)
    if path.suffix.lower() != ".xml" or not path.is_file():
        raise ValueError(
            f"plant must be one of {', '.join(map(repr, PLANTS))} or the path of an existing MJCF (.xml) file, got {str(plant)!r}"
        )
    return str(path.resolve())


def _resolve_plant(kwargs: dict[str, Any]) -> None:
    """Adds ``model``, the MJCF of ``kwargs["plant"]`` (default "physical")."""
    plant = kwargs.get("plant", "physical")
    kwargs["model"] = model_path(plant)
    kwargs["plant"] = plant if isinstance(plant, str) else os.fspath(plant)


def _seed_of(seed: Any) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"seed must be an int or None, got {type(seed).__name__}")
    seed = int(seed)
    if not 0 <= seed < 2**64:
        raise ValueError(f"seed must be in [0, 2**64), got {seed}")
    return seed


def _check_options(options: dict[str, Any] | None) -> None:
    if options:
        raise ValueError(f"options: this environment takes no reset options, got {sorted(options)}")


def _keywords(names: dict[str, Any], *drop: str) -> dict[str, Any]:
    """A subclass's keyword arguments (its ``locals()``) for the shared ``__init__``."""
    return {k: v for k, v in names.items() if k not in ("self", "__class__", *drop)}


def _box(bounds: tuple[np.ndarray, np.ndarray]) -> spaces.Box:
    low, high = bounds
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


class _BlimpsimEnv(gym.Env[np.ndarray, np.ndarray]):
    """Shared body of the registered environments (see the subclasses)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}
    _task: str

    def __init__(self, render_mode: str | None, width: int, height: int, camera: str, **kwargs: Any) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        if render_mode is not None:
            for name, v in (("width", width), ("height", height)):
                if isinstance(v, bool) or not isinstance(v, int):
                    raise TypeError(f"{name} must be an int, got {type(v).__name__}")
                if not 1 <= v <= 8192:
                    raise ValueError(f"{name} must be in [1, 8192] pixels, got {v}")
            if camera not in ("follow", "orbit", "top", "side"):
                raise ValueError(f"camera must be one of 'follow', 'orbit', 'top', 'side', got {camera!r}")
        if kwargs.get("log_path") is not None:
            kwargs["log_path"] = os.fspath(kwargs["log_path"])
        if self._task != "turtle":
            _resolve_plant(kwargs)
        self._kwargs = kwargs
        self._core = _core.Env(self._task, kwargs)
        self.observation_space = _box(self._core.observation_bounds())
        self.action_space = _box(self._core.action_bounds())
        self.render_mode = render_mode
        self._render_size = (width, height, camera)
        self._renderer: _core.Renderer | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        _check_options(options)
        if seed is not None:
            seed = _seed_of(seed)
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(0, 2**64, dtype=np.uint64))
        return self._core.reset(seed)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, SupportsFloat, bool, bool, dict[str, Any]]:
        return self._core.step(action)

    def render(self) -> np.ndarray | None:
        """The current frame, (height, width, 3) uint8, with render_mode="rgb_array"."""
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' to the constructor")
            return None
        if self._renderer is None:
            width, height, camera = self._render_size
            self._renderer = _core.Renderer(self._kwargs["model"], width, height, camera)
        return self._renderer.draw(self._core)

    def close(self) -> None:
        self._core.close()
        self._renderer = None

    @property
    def observe_previous_command(self) -> bool:
        """True when the observation shows the u and q of the step just taken."""
        return bool(self._kwargs.get("observe_previous_command") or False)

    @property
    def episode_seed(self) -> int:
        """The seed of the current episode (as ``blimpsim fly --seed``)."""
        return self._core.seed


class BlimpCoilEnv(_BlimpsimEnv):
    """``blimpsim/BlimpCoil-v0``: the paper's coil test (``blimpsim fly``).

    Observation (float32, 8): s_z, s_l, s_theta (scaled altitude, distance and
    yaw errors to the active waypoint, noisy), the base command u (rudder,
    elevator, servo, thrust) and q, all in [-1, 1] (q in [0, 1]). Action
    (float32, 4): the agent's a_rl in [-1, 1]. An episode ends at 19 waypoint
    hits (terminated, success), at 1200 s of simulated time (truncated), on
    the ground or on divergence (terminated, ``info["failure"]``); its last
    info carries ``T_steps``, ``L_m``, ``E``, ``success``, ``fail_reason``,
    ``hits``, ``sim_time_s`` as ``fly --json`` names them.

    Args:
        controller: base controller, "hinf", "pid" or "none".
        q: mixing factor in [0, 1] (default 0.5, the paper's residual test;
            0 with controller="none"), or a distribution "uniform:A,B",
            "beta:A,B" drawn once per episode.
        wind: mean wind speed, m/s. protocol="paper" draws the mean wind per
            episode within +-wind (vertical +-wind/10) and caps the applied
            thrust at 0.4, as the original test; "strict" blows exactly
            ``wind`` toward ``wind_dir`` (degrees counter-clockwise from +x).
        turbulence: Dryden turbulence around the mean wind.
        buoyancy: lift as a fraction of nominal, in (0, 2].
        plant: "physical" (the bundled model), "gazebo", or an MJCF path.
        observe_previous_command: show in the observation after step t the
            base command u and q that step t was mixed with (one step old,
            the authors' observation, which the ``original`` and default
            training presets use) instead of those of the coming step. Named
            as the trainer's config key; the CLI has no flag because ``fly``
            reads it from the policy: make the env with
            ``observe_previous_command=policy.observes_previous_command``
            (:meth:`blimpsim.Policy.check_env` catches a mismatch).
        log_path: write each episode as the MCAP log ``fly --log`` writes
            (episode k > 0 to ``stem-k.mcap``, or put ``{episode}`` in the path;
            with observe_previous_command the log is not one ``fly`` re-flies).
        render_mode: None or "rgb_array" (OSMesa, no display needed).
    """

    _task = "coil"

    def __init__(
        self,
        *,
        controller: str = "hinf",
        q: float | str | None = None,
        q_mode: str = "episode",
        wind: float = 0.0,
        wind_dir: float = 0.0,
        turbulence: bool = True,
        buoyancy: float = 1.0,
        protocol: str = "paper",
        plant: str | os.PathLike[str] = "physical",
        observe_previous_command: bool = False,
        log_path: str | os.PathLike[str] | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "follow",
    ) -> None:
        super().__init__(**_keywords(locals()))


class BlimpWaypointsEnv(_BlimpsimEnv):
    """``blimpsim/BlimpWaypoints-v0``: the training task of ``blimpsim train``.

    Random lists of 4-7 waypoints (5 m trigger) flown cyclically for 2400
    steps, with the paper preset's rules: -100 reward when an episode fails,
    failure beyond 173.2 m from the waypoint, q drawn every step from
    U(0, 1). Spaces as :class:`BlimpCoilEnv`. Same keywords, plus:

    Args:
        terminate_on_hit: end the episode at the first hit (the paper's
            mode) instead of flying the list cyclically.
        failure_penalty: reward added on a failing step (<= 0).
        envelope_m: the episode fails farther than this from the waypoint.
        episode_steps: truncation length in control steps.
        observe_previous_command: as :class:`BlimpCoilEnv`; the ``original``
            and default presets of ``blimpsim train`` train with it on.
        protocol: default "strict" here (calm air, full thrust, as ``train``).
    """

    _task = "waypoints"

    def __init__(
        self,
        *,
        controller: str = "hinf",
        q: float | str | None = None,
        q_mode: str = "step",
        wind: float = 0.0,
        wind_dir: float = 0.0,
        turbulence: bool = True,
        buoyancy: float = 1.0,
        protocol: str = "strict",
        plant: str | os.PathLike[str] = "physical",
        terminate_on_hit: bool = False,
        failure_penalty: float = -100.0,
        envelope_m: float = 173.2,
        episode_steps: int = 2400,
        observe_previous_command: bool = False,
        log_path: str | os.PathLike[str] | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str = "follow",
    ) -> None:
        super().__init__(**_keywords(locals()))


class TurtleEnv(_BlimpsimEnv):
    """``blimpsim/Turtle-v0``: TurtleSim (a unicycle at 100 Hz) to random goals.

    Observation (float32, 5): s_theta, s_l, u_v, u_omega, q. Action (float32,
    2): a_v, a_omega in [-1, 1]. ``episode="train"`` is ``train``'s episode
    (a reached goal ends it, 2000 steps at most, disturbance bound 1, q drawn
    every step from U(0, 1)); ``episode="test"`` is ``fly --env turtle``'s
    (100 goals of 2000 steps each, disturbance bound 5, q = 0.5 per episode).
    No rendering.
    """

    metadata = {"render_modes": [], "render_fps": 100}
    _task = "turtle"

    def __init__(
        self,
        *,
        controller: str = "hinf",
        q: float | str | None = None,
        q_mode: str | None = None,
        episode: str = "train",
        terminate_on_hit: bool | None = None,
        episode_steps: int | None = None,
        log_path: str | os.PathLike[str] | None = None,
        render_mode: str | None = None,
    ) -> None:
        super().__init__(render_mode, 0, 0, "follow", **_keywords(locals(), "render_mode"))


_TASKS = {
    "blimpsim/BlimpCoil-v0": ("coil", BlimpCoilEnv),
    "blimpsim/BlimpWaypoints-v0": ("waypoints", BlimpWaypointsEnv),
    "blimpsim/Turtle-v0": ("turtle", TurtleEnv),
}


class BlimpVectorEnv(VectorEnv):
    """N environments stepped in Rust on worker threads, the GIL released.

    Observations are float32 (num_envs, obs_dim), rewards float64, the flags
    bool. Auto-reset happens in the same step (``AutoresetMode.SAME_STEP``,
    what blimpsim's own runner and PPO bootstrap use):

    ========  ==============================  =====================================
    step t    env i's episode ends            returned for env i
    ========  ==============================  =====================================
    obs       new episode's first observation ``info["final_obs"][i]``: the last one
    reward    the last step's reward          ``info["final_info"]``: T_steps, L_m, E,
    flags     terminated/truncated True       success, hits, fail_reason (masked)
    ========  ==============================  =====================================

    ``reset(seed=s)`` seeds env i with ``episode_seed(s, i, 0)`` and its k-th
    auto-reset episode with ``episode_seed(s, i, k)`` (as ``blimpsim train``),
    identical for any thread count. ``step`` is ``send`` then ``recv``.
    ``info`` holds flat arrays (``env_id``, ``reward_<term>``, ``q``,
    ``distance_m``, ``hits``, ``base_command``, ...) each with its ``_key`` mask.
    """

    metadata = {"autoreset_mode": AutoresetMode.SAME_STEP, "render_modes": []}

    def __init__(self, id: str = "blimpsim/BlimpCoil-v0", num_envs: int = 1, threads: int = 0, **kwargs: Any) -> None:
        if id not in _TASKS:
            raise ValueError(f"id must be one of {sorted(_TASKS)}, got {id!r}")
        for name, v in (("num_envs", num_envs), ("threads", threads)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)):
                raise TypeError(f"{name} must be an int, got {type(v).__name__}")
        if kwargs.get("render_mode") is not None:
            raise ValueError("render_mode: the vector env does not render; render a single env (gymnasium.make)")
        kwargs.pop("render_mode", None)
        task, _ = _TASKS[id]
        if task != "turtle":
            _resolve_plant(kwargs)
        if kwargs.get("log_path") is not None:
            raise ValueError("log_path is for single environments (gymnasium.make); the vector env writes no logs")
        self._core = _core.VecEnv(task, kwargs, int(num_envs), int(threads))
        # Checked by the core (a bool, blimp only).
        self._observe_previous_command = bool(kwargs.get("observe_previous_command") or False)
        self.num_envs = int(num_envs)
        self.single_observation_space = _box(self._core.observation_bounds())
        self.single_action_space = _box(self._core.action_bounds())
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self.spec = None
        self._np_random = None

    @property
    def observe_previous_command(self) -> bool:
        """True when the observations show the u and q of the step just taken."""
        return self._observe_previous_command

    @property
    def threads(self) -> int:
        """Threads stepping the envs (the calling thread included)."""
        return self._core.threads

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every env; ``seed`` is one int (env i: ``episode_seed(seed, i, 0)``) or None."""
        _check_options(options)
        if isinstance(seed, (list, tuple, np.ndarray)):
            raise TypeError("seed must be one int or None: env i's seeds derive from it as episode_seed(seed, i, k)")
        if seed is not None:
            seed = _seed_of(seed)
        self._np_random, _ = gym.utils.seeding.np_random(seed)
        if seed is None:
            seed = int(self._np_random.integers(0, 2**64, dtype=np.uint64))
        return self._core.reset(seed)

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        return self._core.step(actions)

    def send(self, actions: np.ndarray) -> None:
        self._core.send(actions)

    def recv(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        return self._core.recv()

    def close_extras(self, **kwargs: Any) -> None:
        self._core = None


def make_vec(id: str, num_envs: int = 1, threads: int = 0, **kwargs: Any) -> BlimpVectorEnv:
    """The native vector env of a registered id (``gymnasium.make_vec`` gives the same).

    ``kwargs`` are the single env's, e.g. ``observe_previous_command=True``
    (blimp envs) to show each env's u and q of the step just taken, as a
    policy trained with the ``original`` or default preset expects
    (``observe_previous_command=policy.observes_previous_command``; the CLI
    has no such flag, ``fly`` reads it from the policy).
    """
    return BlimpVectorEnv(id, num_envs=num_envs, threads=threads, **kwargs)


def _vector_entry(id: str):
    def make(num_envs: int = 1, threads: int = 0, **kwargs: Any) -> BlimpVectorEnv:
        return BlimpVectorEnv(id, num_envs=num_envs, threads=threads, **kwargs)

    make.__name__ = make.__qualname__ = "make_" + id.split("/")[1].split("-")[0].lower() + "_vec"
    return make


make_blimpcoil_vec = _vector_entry("blimpsim/BlimpCoil-v0")
make_blimpwaypoints_vec = _vector_entry("blimpsim/BlimpWaypoints-v0")
make_turtle_vec = _vector_entry("blimpsim/Turtle-v0")
