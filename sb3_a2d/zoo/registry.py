"""The algorithms this package adds to rl-zoo3, and their registration.

rl-zoo3 has no plugin mechanism: an algorithm exists for ``train``/``enjoy`` once it is an entry of
``rl_zoo3.ALGOS`` (and, for ``--optimize``, of ``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER`` and
``HYPERPARAMS_CONVERTER``). :func:`register_zoo_algorithms` writes these entries before rl-zoo parses its arguments.
"""

import importlib
from collections.abc import Callable
from typing import Any

import optuna
import rl_zoo3
import rl_zoo3.hyperparams_opt
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_a2d.zoo.sampler import convert_a2d_params, sample_a2d_params, sample_a2d_trpo_params

#: rl-zoo name -> the algorithm's class path. Classes are imported on registration, so adding an algorithm of this
#: package is one line here (its YAML file goes to ``zoo_configs/<name>.yml``).
ZOO_ALGORITHMS: dict[str, str] = {
    "a2d": "sb3_a2d.A2D",
    "a2d_trpo": "sb3_a2d.A2DTRPO",
    "asym_ppo": "sb3_a2d.AsymmetricPPO",
    "gpo": "sb3_a2d.GPO",
    "recurrent_a2d": "sb3_a2d.RecurrentA2D",
    "recurrent_gpo": "sb3_a2d.RecurrentGPO",
}

Sampler = Callable[[optuna.Trial, int, int, dict], dict[str, Any]]
Converter = Callable[[dict[str, Any]], dict[str, Any]]

#: rl-zoo name -> (sampler, converter) for ``--optimize``; a name that is not here has no search space (rl-zoo then
#: stops with a ``KeyError`` naming the algorithm). An algorithm with PPO's arguments can reuse rl-zoo's own PPO
#: sampler: ``"name": (rl_zoo3.hyperparams_opt.sample_ppo_params, rl_zoo3.hyperparams_opt.convert_onpolicy_params)``.
ZOO_SAMPLERS: dict[str, tuple[Sampler, Converter]] = {
    "a2d": (sample_a2d_params, convert_a2d_params),
    "a2d_trpo": (sample_a2d_trpo_params, convert_a2d_params),
    # A2D's search space: the PPO update's arguments are RecurrentA2D's too
    "recurrent_a2d": (sample_a2d_params, convert_a2d_params),
    # PPO's search space: AsymmetricPPO takes PPO's arguments, its actor/critic keys stay the YAML entry's
    "asym_ppo": (rl_zoo3.hyperparams_opt.sample_ppo_params, rl_zoo3.hyperparams_opt.convert_onpolicy_params),
    # PPO's search space too, until GPO has its own: GPO takes PPO's arguments (n_steps, batch_size, gamma, ...),
    # its own (inner_clip_range, learner_rl_coef, variant) stay the YAML entry's
    "gpo": (rl_zoo3.hyperparams_opt.sample_ppo_params, rl_zoo3.hyperparams_opt.convert_onpolicy_params),
    # GPO's, for the same reason: RecurrentGPO takes GPO's arguments, its LSTM's size stays the YAML entry's
    "recurrent_gpo": (rl_zoo3.hyperparams_opt.sample_ppo_params, rl_zoo3.hyperparams_opt.convert_onpolicy_params),
}


def import_algorithm(class_path: str) -> type[BaseAlgorithm]:
    """The class at ``"package.module.Class"``, checked to be an SB3 algorithm."""
    module_name, _, class_name = class_path.rpartition(".")
    algorithm = getattr(importlib.import_module(module_name), class_name)
    if not (isinstance(algorithm, type) and issubclass(algorithm, BaseAlgorithm)):
        raise TypeError(
            f"{class_path} is {algorithm!r}, not a Stable-Baselines3 algorithm class (BaseAlgorithm subclass)."
        )
    return algorithm


def register_zoo_algorithms() -> None:
    """Register this package's algorithms, their ``--optimize`` samplers and the ``a2d_envs`` ids with rl-zoo3.

    Idempotent. Call it before ``rl_zoo3.train.train()`` or ``rl_zoo3.enjoy.enjoy()``: both read ``ALGOS`` when
    they build their argument parser (``--algo`` choices).
    """
    import a2d_envs  # noqa: F401  (registers the gridworld ids with Gymnasium)

    for name, class_path in ZOO_ALGORITHMS.items():
        rl_zoo3.ALGOS[name] = import_algorithm(class_path)
    for name, (sampler, converter) in ZOO_SAMPLERS.items():
        rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER[name] = sampler
        rl_zoo3.hyperparams_opt.HYPERPARAMS_CONVERTER[name] = converter
