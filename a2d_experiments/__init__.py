"""The experiment runner and reports: every comparison of the package, from its env families to its tables.

    python -m a2d_experiments run --suite gridworld --env TigerDoor --methods main --seeds 5 --workers 2
    python -m a2d_experiments report --suite gridworld --results results/gridworld

- :mod:`~a2d_experiments.families`: the suites (``gridworld``, ``driving``, ``external``, ``memory``,
  ``memory_driving``, ``control``, ``popgym``) as data;
- :mod:`~a2d_experiments.cli`: the command line (``run``, ``report``, ``zoo-view``);
- :mod:`~a2d_experiments.planning`: what runs a command asks for (:class:`RunSpec`, :func:`plan_runs`), with
  :mod:`~a2d_experiments.hyperparams` (what each is built with) and :mod:`~a2d_experiments.experts` (the
  RL (MDP) expert AIL and Pre-Enc start from, with :mod:`~a2d_experiments.normalisation`: the observation
  normalisation it was trained under);
- :mod:`~a2d_experiments.training`: running one run in its attempt folder and committing it;
- :mod:`~a2d_experiments.evaluation`: the evaluation loop and a run's evaluations;
- :mod:`~a2d_experiments.scheduler`: running many (:func:`run_all`), with the progress bar of
  :mod:`~a2d_experiments.progress`;
- :mod:`~a2d_experiments.backends`: where runs execute (this process, worker processes that die with it, or
  submitit's jobs);
- :mod:`~a2d_experiments.storage`: run folders, locks and atomic commits; :mod:`~a2d_experiments.run_data`:
  what a run's files hold and the checks that they are what the runner writes;
- :mod:`~a2d_experiments.provenance`: what every result records about the code and the machine;
- :mod:`~a2d_experiments.report`, :mod:`~a2d_experiments.plots`, :mod:`~a2d_experiments.aggregate`
  and :mod:`~a2d_experiments.summaries`: tables and figures; :mod:`~a2d_experiments.zoo_logs` and
  :mod:`~a2d_experiments.zoo_view`: the runs in rl-zoo's and TensorBoard's files;
- :mod:`~a2d_experiments.driving`, :mod:`~a2d_experiments.cloning`, :mod:`~a2d_experiments.pre_enc`:
  the pieces the methods use;
- :mod:`~a2d_experiments.runner`: the runner's names in one place, as scripts import them.

The runner's names are imported on first use, so that reading the families' data stays cheap.
"""

from typing import Any

from a2d_experiments.families import (
    CONTROL,
    DRIVING,
    EXTERNAL,
    FAMILIES,
    GRIDWORLD,
    MEMORY,
    MEMORY_DRIVING,
    POPGYM,
    EnvConfig,
    Family,
    Method,
)

_RUNNER_NAMES = ("RunSpec", "plan_runs", "run", "run_all", "resolve")

__all__ = [
    "CONTROL",
    "DRIVING",
    "EXTERNAL",
    "FAMILIES",
    "GRIDWORLD",
    "MEMORY",
    "MEMORY_DRIVING",
    "POPGYM",
    "EnvConfig",
    "Family",
    "Method",
    *_RUNNER_NAMES,
]


def __getattr__(name: str) -> Any:
    if name in _RUNNER_NAMES:
        from a2d_experiments import runner

        return getattr(runner, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
