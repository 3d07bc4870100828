"""The observation normalisation a frozen RL (MDP) expert was trained under, kept beside it and applied again.

An RL (MDP) run on an entry with ``normalize`` trains its policy on observations that ``VecNormalize`` scaled
with running statistics; the policy alone (``expert.zip``) is not the expert, since the same raw state scaled
otherwise is another input. So the run commits those statistics with its expert (:func:`statistics_of`,
:func:`save_statistics`: a JSON file, read without unpickling anything), and a method that starts from the frozen
expert (AIL) reads the expert's keys through :class:`VecFrozenNormalize`, which scales them as the expert's
``VecNormalize`` did at the end of its training and never updates the statistics, while its own ``VecNormalize``
scales the trainee's keys alone (:func:`a2d_experiments.hyperparams.resolve` leaves the expert's keys out of it).
"""

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper, VecNormalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from a2d_experiments import storage

#: The version of the file's layout, refused if it is another
FORMAT = 1


@dataclass(frozen=True)
class KeyStatistics:
    """``VecNormalize``'s running statistics of one observation key (its ``obs_rms[key]``).

    :param mean: Running mean, of the key's shape
    :param var: Running variance, of the key's shape
    :param count: The (pseudo-)count of observations they summarise
    """

    mean: np.ndarray
    var: np.ndarray
    count: float


@dataclass(frozen=True)
class ObservationStatistics:
    """What ``VecNormalize`` scales observations with: each normalised key's statistics, ``clip_obs`` and
    ``epsilon`` (an observation ``x`` of a key becomes ``clip((x - mean) / sqrt(var + epsilon), -clip_obs,
    clip_obs)`` as ``float32``).

    :param keys: Normalised key -> its statistics (none where ``VecNormalize`` does not normalise observations)
    :param clip_obs: Bound of the normalised observations
    :param epsilon: Added to the variance before its square root
    """

    keys: Mapping[str, KeyStatistics]
    clip_obs: float
    epsilon: float

    def to_json(self) -> dict[str, Any]:
        """A JSON-safe dict: Python's floats are written with as many digits as read back the same ``float64``."""
        return {
            "format": FORMAT,
            "clip_obs": float(self.clip_obs),
            "epsilon": float(self.epsilon),
            "keys": {
                key: {
                    "shape": list(stats.mean.shape),
                    "mean": np.asarray(stats.mean, dtype=np.float64).ravel().tolist(),
                    "var": np.asarray(stats.var, dtype=np.float64).ravel().tolist(),
                    "count": float(stats.count),
                }
                for key, stats in self.keys.items()
            },
        }

    @classmethod
    def from_json(cls, data: Any, source: str = "the statistics") -> "ObservationStatistics":
        """The statistics of a dict that :meth:`to_json` wrote.

        :param data: The parsed JSON
        :param source: What to name in errors (the file)
        :raises ValueError: naming what is missing or malformed
        """
        if not isinstance(data, dict) or data.get("format") != FORMAT:
            found = data.get("format") if isinstance(data, dict) else type(data).__name__
            raise ValueError(f"{source} is not a file of observation statistics of format {FORMAT} (found {found!r})")
        try:
            keys = {}
            for key, entry in data["keys"].items():
                shape = tuple(int(size) for size in entry["shape"])
                mean = np.asarray(entry["mean"], dtype=np.float64).reshape(shape)
                var = np.asarray(entry["var"], dtype=np.float64).reshape(shape)
                keys[key] = KeyStatistics(mean, var, float(entry["count"]))
            statistics = cls(keys, float(data["clip_obs"]), float(data["epsilon"]))
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            raise ValueError(f"{source} is malformed ({type(error).__name__}: {error})") from error
        bad = [key for key, stats in keys.items() if not (np.isfinite(stats.mean).all() and (stats.var >= 0).all())]
        if bad or not (statistics.clip_obs > 0 and statistics.epsilon >= 0):
            raise ValueError(
                f"{source} holds statistics no VecNormalize has (non-finite means or negative variances of {bad}, or "
                f"clip_obs={statistics.clip_obs}, epsilon={statistics.epsilon})"
            )
        return statistics


def statistics_of(vec_normalize: VecNormalize) -> ObservationStatistics:
    """The statistics ``vec_normalize`` scales observations with now (copies: later updates do not reach them).

    :param vec_normalize: A ``VecNormalize`` on a Dict observation space
    :raises ValueError: for one on another space (the runner's envs are Dicts)
    """
    if not vec_normalize.norm_obs:
        return ObservationStatistics({}, vec_normalize.clip_obs, vec_normalize.epsilon)
    if not isinstance(vec_normalize.obs_rms, dict):
        raise ValueError(
            "statistics_of reads a VecNormalize on a Dict observation space (one RunningMeanStd per key); this one "
            f"normalises a {type(vec_normalize.observation_space).__name__}"
        )
    keys = {
        key: KeyStatistics(np.array(rms.mean, dtype=np.float64), np.array(rms.var, dtype=np.float64), float(rms.count))
        for key, rms in vec_normalize.obs_rms.items()
    }
    return ObservationStatistics(keys, vec_normalize.clip_obs, vec_normalize.epsilon)


def save_statistics(statistics: ObservationStatistics, path: Path) -> None:
    """Write ``statistics`` to ``path`` as JSON, atomically (:func:`a2d_experiments.storage.write_json`)."""
    storage.write_json(path, statistics.to_json())


def load_statistics(path: Path) -> ObservationStatistics:
    """The statistics :func:`save_statistics` wrote to ``path``.

    :raises FileNotFoundError: if there is no such file
    :raises ValueError: if it is not such a file
    """
    try:
        data = json.loads(Path(path).read_text())
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not JSON ({error}): not a file of observation statistics") from error
    return ObservationStatistics.from_json(data, str(path))


class VecFrozenNormalize(VecEnvWrapper):
    """Normalises the observation keys of ``statistics`` with those statistics, fixed: what ``VecNormalize`` with
    them would return with ``training=False`` (the same ``float32`` values), its observation space unchanged as
    ``VecNormalize``'s is, the terminal observations of ``infos`` too; rewards and the other keys pass through.

    It is no ``VecNormalize``: SB3's ``get_vec_normalize_env`` and ``sync_envs_normalization`` look for those, and
    they must find the run's own (training) ``VecNormalize`` and never copy running statistics onto these.

    :param venv: The VecEnv to wrap (Dict observations holding every key of ``statistics``, of their shapes)
    :param statistics: The fixed statistics
    """

    def __init__(self, venv: VecEnv, statistics: ObservationStatistics) -> None:
        super().__init__(venv)
        space = venv.observation_space
        if not isinstance(space, spaces.Dict):
            raise ValueError(f"VecFrozenNormalize normalises keys of a Dict observation space, got {space}")
        wrong = {
            key: (stats.mean.shape, space.spaces[key].shape if key in space.spaces else None)
            for key, stats in statistics.keys.items()
            if key not in space.spaces or space.spaces[key].shape != stats.mean.shape
        }
        if wrong:
            raise ValueError(
                f"VecFrozenNormalize: the statistics do not fit the env's observations (key: statistics' shape, the "
                f"env's shape or None where it has no such key): {wrong}. They were saved on another env: use the "
                f"statistics of the run whose env this is (the env's keys are {list(space.spaces)})"
            )
        self.statistics = statistics
        # Read-only copies: nothing can update them in place
        self._scales = {}
        for key, stats in statistics.keys.items():
            mean, std = np.array(stats.mean), np.sqrt(stats.var + statistics.epsilon)
            mean.flags.writeable = std.flags.writeable = False
            self._scales[key] = (mean, std)

    def normalize_obs(self, observation: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """``observation`` with the statistics' keys normalised (a new dict; the arrays given are not changed)."""
        normalised = dict(observation)
        clip = self.statistics.clip_obs
        for key, (mean, std) in self._scales.items():
            normalised[key] = np.clip((observation[key] - mean) / std, -clip, clip).astype(np.float32)
        return normalised

    def reset(self) -> VecEnvObs:
        return self.normalize_obs(self.venv.reset())  # type: ignore[arg-type]

    def step_wait(self) -> VecEnvStepReturn:
        observation, rewards, dones, infos = self.venv.step_wait()
        for index in np.flatnonzero(dones):
            if "terminal_observation" in infos[index]:
                infos[index]["terminal_observation"] = self.normalize_obs(infos[index]["terminal_observation"])
        return self.normalize_obs(observation), rewards, dones, infos  # type: ignore[arg-type]
