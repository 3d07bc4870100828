"""The experiment runner and reports: every comparison of the package, from its env families to its tables.

    python -m sb3_a2d.experiments run --suite gridworld --env TigerDoor --methods main --seeds 5 --workers 2
    python -m sb3_a2d.experiments report --suite gridworld --results results/gridworld

- :mod:`~sb3_a2d.experiments.families`: the suites (``gridworld``, ``driving``, ``external``) as data;
- :mod:`~sb3_a2d.experiments.runner`: planning, training and committing runs (:func:`run_all`, :class:`RunSpec`);
- :mod:`~sb3_a2d.experiments.backends`: where runs execute (this process, or worker processes that die with it);
- :mod:`~sb3_a2d.experiments.storage`: run folders, locks and atomic commits;
- :mod:`~sb3_a2d.experiments.provenance`: what every result records about the code and the machine;
- :mod:`~sb3_a2d.experiments.report` and :mod:`~sb3_a2d.experiments.plots`: tables and figures;
- :mod:`~sb3_a2d.experiments.evaluation`, :mod:`~sb3_a2d.experiments.driving`,
  :mod:`~sb3_a2d.experiments.cloning`, :mod:`~sb3_a2d.experiments.pre_enc`: the pieces the methods use.

The runner's names are imported on first use, so that reading the families' data stays cheap.
"""

from typing import Any

from sb3_a2d.experiments.families import (
    DRIVING,
    EXTERNAL,
    FAMILIES,
    GRIDWORLD,
    MEMORY,
    MEMORY_DRIVING,
    EnvConfig,
    Family,
    Method,
)

_RUNNER_NAMES = ("RunSpec", "plan_runs", "run", "run_all", "resolve")

__all__ = [
    "DRIVING",
    "EXTERNAL",
    "FAMILIES",
    "GRIDWORLD",
    "MEMORY",
    "MEMORY_DRIVING",
    "EnvConfig",
    "Family",
    "Method",
    *_RUNNER_NAMES,
]


def __getattr__(name: str) -> Any:
    if name in _RUNNER_NAMES:
        from sb3_a2d.experiments import runner

        return getattr(runner, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
