"""rl-zoo3 glue: A2D and A2DTRPO registered as rl-zoo algorithms, their ``--optimize`` search spaces, and a loader
of the ``zoo_configs/`` YAML entries that reuses rl-zoo's own conversions. Needs the ``zoo`` extra (``pip install
"sb3-a2d[zoo]"``)."""

from sb3_a2d.zoo.config import (
    ZooConfig,
    config_folder,
    default_config_file,
    load_hyperparameters,
    load_zoo_config,
)
from sb3_a2d.zoo.experiment import A2DExperimentManager, evaluates_stochastically
from sb3_a2d.zoo.registry import ZOO_ALGORITHMS, ZOO_SAMPLERS, register_zoo_algorithms
from sb3_a2d.zoo.sampler import convert_a2d_params, sample_a2d_params, sample_a2d_trpo_params

__all__ = [
    "ZOO_ALGORITHMS",
    "ZOO_SAMPLERS",
    "A2DExperimentManager",
    "ZooConfig",
    "config_folder",
    "convert_a2d_params",
    "default_config_file",
    "evaluates_stochastically",
    "load_hyperparameters",
    "load_zoo_config",
    "register_zoo_algorithms",
    "sample_a2d_params",
    "sample_a2d_trpo_params",
]
