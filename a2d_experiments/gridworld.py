"""The gridworld suite under its former command line, kept as an alias of the experiment runner:

    python -m a2d_experiments.gridworld ...       = python -m a2d_experiments run --suite gridworld ...
    python -m a2d_experiments.gridworld plot ...  = python -m a2d_experiments report --suite gridworld ...

The names scripts import from here (``ENVS``, ``METHODS``, ``RunSpec``, ``run``, ...) are the runner's, for the
gridworld family.
"""

import sys
from collections.abc import Sequence

from a2d_experiments.evaluation import evaluate_model
from a2d_experiments.families import GRIDWORLD
from a2d_experiments.planning import RunSpec, parse_overrides, plan_runs
from a2d_experiments.run_data import PROGRESS_COLUMNS
from a2d_experiments.scheduler import run_all
from a2d_experiments.storage import locked
from a2d_experiments.training import run

#: Gridworld short names (``--env``) and their Gymnasium ids
ENVS = {name: env.env_id for name, env in GRIDWORLD.envs.items()}
#: The gridworld methods
METHODS = GRIDWORLD.methods
#: ``--methods main``: the paper's Fig. 3; ``all``: every method
METHOD_GROUPS = GRIDWORLD.groups

__all__ = [
    "ENVS",
    "METHODS",
    "METHOD_GROUPS",
    "PROGRESS_COLUMNS",
    "RunSpec",
    "evaluate_model",
    "locked",
    "main",
    "parse_overrides",
    "plan_runs",
    "run",
    "run_all",
]


def main(argv: Sequence[str] | None = None) -> None:
    """Run the gridworld suite (``plot`` as first argument: its report), as the runner's command line does.

    :param argv: The arguments (default: ``sys.argv[1:]``)
    """
    from a2d_experiments.cli import main as cli_main

    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "plot":
        cli_main(["report", "--suite", "gridworld", *argv[1:]])
    else:
        cli_main(["run", "--suite", "gridworld", *argv])


if __name__ == "__main__":
    main()
