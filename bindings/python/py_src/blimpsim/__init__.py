"""blimpsim: the autonomous-blimp simulator as Gymnasium environments.

Importing the package registers, in the ``blimpsim/`` namespace:

- ``blimpsim/BlimpCoil-v0``: the paper's coil test (``blimpsim fly``),
- ``blimpsim/BlimpWaypoints-v0``: the training task (``blimpsim train``),
- ``blimpsim/Turtle-v0``: TurtleSim with its base controllers,

each with a native vector env (``gymnasium.make_vec`` or
:func:`blimpsim.make_vec`). The simulation is the Rust core's (MuJoCo 2.2.2,
the H-infinity and PID base controllers); a MuJoCo engine error in a step
raises :class:`blimpsim.SimulationError` with MuJoCo's message::

    import gymnasium as gym
    import blimpsim  # noqa: F401  (registers the envs)

    env = gym.make("blimpsim/BlimpCoil-v0", controller="hinf", q=1.0)
    obs, info = env.reset(seed=0)

:class:`blimpsim.Policy` acts as a trained agent (``models/policies/*``, a
``train --out`` folder) through the core's plain-Rust forward pass, without
libtorch: ``a = policy.act(obs)`` is the residual action ``fly --policy``
takes (call ``policy.reset()`` at each new episode). An agent trained with
``observe_previous_command`` (the ``original`` and default presets) needs
its env made with ``observe_previous_command=policy.observes_previous_command``;
``policy.check_env(env)`` raises :class:`blimpsim.ConfigError` otherwise.
"""

import gymnasium as _gym

from . import _core
from ._core import (
    ActionError,
    BlimpError,
    ConfigError,
    NeedsResetError,
    Policy,
    SimulationError,
    episode_seed,
)
from .envs import (
    BlimpCoilEnv,
    BlimpVectorEnv,
    BlimpWaypointsEnv,
    TurtleEnv,
    make_vec,
    model_path,
)

__version__ = _core.__version__

__all__ = [
    "ActionError",
    "BlimpCoilEnv",
    "BlimpError",
    "BlimpVectorEnv",
    "BlimpWaypointsEnv",
    "ConfigError",
    "NeedsResetError",
    "Policy",
    "SimulationError",
    "TurtleEnv",
    "episode_seed",
    "make_vec",
    "model_path",
]

_ENVS = {
    "blimpsim/BlimpCoil-v0": ("BlimpCoilEnv", "make_blimpcoil_vec"),
    "blimpsim/BlimpWaypoints-v0": ("BlimpWaypointsEnv", "make_blimpwaypoints_vec"),
    "blimpsim/Turtle-v0": ("TurtleEnv", "make_turtle_vec"),
}

for _id, (_cls, _vec) in _ENVS.items():
    if _id not in _gym.registry:
        _gym.register(
            id=_id,
            entry_point=f"blimpsim.envs:{_cls}",
            vector_entry_point=f"blimpsim.envs:{_vec}",
            # The envs end their own episodes; a TimeLimit would cut twice.
            max_episode_steps=None,
        )
