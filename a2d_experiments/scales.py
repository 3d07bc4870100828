"""The returns that score 0 and 1 on an env of a suite (:attr:`a2d_experiments.families.Family.normalisation`): its
return range, or the uniformly random policy's mean return (``benchmarks/random_returns.py`` writes them to
:data:`RANDOM_RETURNS_FILE`) and the privileged oracle's median final return; the report's tables and aggregate
read them from here."""

import json
from pathlib import Path
from typing import Any

import numpy as np

from a2d_experiments.families import FAMILIES, Family
from a2d_experiments.summaries import method_of

#: Where ``benchmarks/random_returns.py`` writes the random policy's returns (the report's ``--random-returns``
#: default), which the suites with ``normalisation="random_oracle"`` score 0
RANDOM_RETURNS_FILE = Path("results") / "benchmarks" / "random_returns.json"
#: The method whose median final return scores 1 under ``normalisation="random_oracle"``
ORACLE = "rl_mdp"


def env_scale(
    family: Family, env: str, groups: dict[str, list[dict[str, Any]]], random_returns: dict[str, float]
) -> tuple[float, float] | None:
    """The returns that score 0 and 1 on ``env`` (``family.normalisation``): its return range, or the random
    policy's mean return and the oracle's median final return; ``None`` where one of them is not known.

    :param groups: The env's runs, by method folder
    :param random_returns: ``env -> the random policy's mean return`` (:func:`read_random_returns`)
    """
    if family.normalisation == "return_range":
        return family.envs[env].return_range
    oracle = [
        run["result"][family.report_metric]
        for folder, runs in groups.items()
        if method_of(folder) == ORACLE and "@" not in folder
        for run in runs
        if run["result"] is not None
    ]
    if env not in random_returns or not oracle:
        return None
    low, high = random_returns[env], float(np.median(oracle))
    return (low, high) if high > low else None


def scale_words(
    family: Family, env: str, scale: tuple[float, float] | None, groups: dict[str, list[dict[str, Any]]],
    random_returns: dict[str, float],
) -> str:  # fmt: skip
    """How a table's title states the env's scale, or why it has none."""
    if family.normalisation == "return_range":
        return f"returns in [{scale[0]:g}, {scale[1]:g}]" if scale else "return range not known"
    if scale is not None:
        return f"normalised from the random policy's {scale[0]:.3g} to the oracle's median {scale[1]:.3g}"
    if env not in random_returns:
        return "not normalised: the random policy's return is missing (python benchmarks/random_returns.py)"
    if not any(method_of(folder) == ORACLE for folder in groups):
        return "not normalised: the oracle (RL (MDP)) has no finished run"
    return f"not normalised: the oracle's median is not above the random policy's {random_returns[env]:.3g}"


def read_random_returns(path: Path, suite: str) -> dict[str, float]:
    """``env -> the random policy's mean return`` on the envs of ``suite`` in ``path`` (the rows of
    ``benchmarks/random_returns.py``), empty if the file is missing.

    :raises SystemExit: naming the file and the command that writes it, if it is not such a file
    """
    if not path.is_file():
        return {}
    fix = "write it again with python benchmarks/random_returns.py"
    try:
        record = json.loads(path.read_bytes())
        rows = [row for row in record["rows"] if row["suite"] == suite]
        returns = {row["env"]: float(row["mean_return"]) for row in rows}
        env_ids = {row["env"]: row["env_id"] for row in rows}
    except (ValueError, KeyError, TypeError) as error:
        raise SystemExit(f"{path}: not the random policy's returns ({error!r}); {fix}") from None
    envs = FAMILIES[suite].envs
    moved = [f"{env} ({env_id})" for env, env_id in env_ids.items() if env in envs and envs[env].env_id != env_id]
    if moved:
        raise SystemExit(f"{path}: measured on other ids than the {suite} suite's: {', '.join(moved)}; {fix}")
    return returns
