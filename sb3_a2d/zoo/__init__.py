"""rl-zoo3 glue: A2D and A2DTRPO registered as rl-zoo algorithms, their ``--optimize`` search spaces, and a loader
of the ``zoo_configs/`` YAML entries that reuses rl-zoo's own conversions. Needs the ``zoo`` extra (``pip install
"sb3-a2d[zoo]"``), which importing it checks first."""

from a2d_envs.optional import require

#: What needs the zoo extra, for the error that names it where rl-zoo3 or Optuna is missing
ZOO_PURPOSE = "sb3_a2d.zoo (python -m sb3_a2d.train, enjoy, record_video, push_to_hub, load_from_hub)"

# Every module below imports rl-zoo3 or Optuna: name the extra before the first of them fails
require("rl_zoo3", "zoo", ZOO_PURPOSE)
require("optuna", "zoo", ZOO_PURPOSE)

from sb3_a2d.zoo.config import (  # noqa: E402
    ZooConfig,
    config_folder,
    default_config_file,
    load_hyperparameters,
    load_zoo_config,
)
from sb3_a2d.zoo.experiment import (  # noqa: E402
    A2DExperimentManager,
    default_norm_obs_keys,
    evaluates_stochastically,
)
from sb3_a2d.zoo.registry import ZOO_ALGORITHMS, ZOO_SAMPLERS, register_zoo_algorithms  # noqa: E402
from sb3_a2d.zoo.sampler import convert_a2d_params, sample_a2d_params, sample_a2d_trpo_params  # noqa: E402

__all__ = [
    "ZOO_ALGORITHMS",
    "ZOO_SAMPLERS",
    "A2DExperimentManager",
    "ZooConfig",
    "config_folder",
    "convert_a2d_params",
    "default_config_file",
    "default_norm_obs_keys",
    "evaluates_stochastically",
    "load_hyperparameters",
    "load_zoo_config",
    "register_zoo_algorithms",
    "sample_a2d_params",
    "sample_a2d_trpo_params",
]
