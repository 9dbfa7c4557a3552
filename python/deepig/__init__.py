"""DeepIG: multi-robot information gathering with deep reinforcement learning.

A fast C++ core (``deepig._core``) with a PettingZoo parallel environment
(:func:`parallel_env`) and a batched numpy API (:class:`VecEnv`).
"""

from importlib import metadata as _metadata

from deepig import datasets, gp, planners
from deepig._core import (
    NUM_ACTIONS,
    Config,
    World,
    nn_init,
    nn_param_specs,
    render_rgb,
    write_video,
)
from deepig.adapters.gym import register_envs as _register_gym_envs
from deepig.config import CONFIG_FIELDS, config_dict, make_config
from deepig.curves import read_learning_curve
from deepig.envs import DeepIGParallelEnv, parallel_env
from deepig.evaluate import Evaluation, MethodResult, evaluate
from deepig.policy import Policy
from deepig.shipped import available as pretrained_agents
from deepig.shipped import pretrained
from deepig.torch_compat import policy_to_torch
from deepig.train import DEFAULT_PRESET, PRESETS, TABLE_I, Trainer, train
from deepig.vector import VecEnv

# gymnasium.make("deepig/DeepIG-v0") (single robot); the RL-library adapters live in
# deepig.adapters and import their libraries only when imported themselves.
_register_gym_envs()

#: The installed distribution's version (pyproject.toml is the one place it is written).
try:
    __version__ = _metadata.version("deepig")
except _metadata.PackageNotFoundError:  # a source tree on sys.path, not installed
    __version__ = "0+unknown"

__all__ = [
    "CONFIG_FIELDS",
    "Evaluation",
    "MethodResult",
    "evaluate",
    "pretrained",
    "pretrained_agents",
    "datasets",
    "gp",
    "planners",
    "TABLE_I",
    "PRESETS",
    "DEFAULT_PRESET",
    "nn_init",
    "nn_param_specs",
    "Policy",
    "Trainer",
    "policy_to_torch",
    "read_learning_curve",
    "train",
    "NUM_ACTIONS",
    "Config",
    "DeepIGParallelEnv",
    "VecEnv",
    "World",
    "config_dict",
    "make_config",
    "parallel_env",
    "render_rgb",
    "write_video",
]
