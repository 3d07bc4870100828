"""Summaries over the seeds of one method, shared by the suites' reports: quartiles of a metric, the
evaluation at which a run first reaches a target, the median of those over seeds, the curves' bands, and the
commits the runs were made at.

A run is a dict as :func:`a2d_experiments.storage.read_runs` returns it (``rows``: its evaluations).

The reports write their Markdown tables line by line (``| a | b |`` and a ``|---|---|`` rule) rather than through
tabulate or ``pandas.DataFrame.to_markdown``, because those pad every cell to its column's width and would change
the committed reports byte for byte.
"""

import warnings
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def method_of(folder: str) -> str:
    """The method of a run folder's name (``method@key=value@...``)."""
    return folder.split("@")[0]


def quartiles(values: Sequence[float], digits: int = 2) -> str:
    """``median [25 %, 75 %]`` of ``values`` (NaN left out), or ``—``."""
    values = [value for value in values if value == value]
    if not values:
        return "—"
    median, low, high = np.percentile(values, [50, 25, 75])
    return f"{median:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def first_reaching(
    run: dict[str, Any], target: float, column: str = "trainee_return", value: str = "interactions"
) -> float | None:
    """The ``value`` (interactions, or e.g. ``train_wall_clock_s``) of the first evaluation of ``run`` whose
    ``column`` is at or above ``target``, or ``None``."""
    for row in run["rows"]:
        if row[column] >= target:
            return row[value]
    return None


def median_first_reaching(reached: Sequence[float | None]) -> float | None:
    """The median over runs of the interactions at which each first reached a target (``first_reaching``), a run
    that never did counting as later than every run that did; ``None`` where that median is such a run (at most
    half the runs reached it) or there are no runs.

    A median over the runs that reached the target alone would favour a method that often never does: one that
    reaches it early on one seed of three would look faster than one that reaches it a little later on all three.
    """
    if not reached:
        return None
    median = float(np.median([np.inf if value is None else value for value in reached]))
    return median if np.isfinite(median) else None


def format_interactions(value: float | None) -> str:
    """A table cell of :func:`median_first_reaching`: ``12,345``, or ``—`` where there is none."""
    return f"{value:,.0f}" if value is not None else "—"


def curves(runs: list[dict[str, Any]], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Interactions and the median and quartiles of ``column`` over seeds, row by row (the runs of one method
    evaluate at the same interactions; curves end with the shortest run)."""
    length = min(len(run["rows"]) for run in runs)
    x = np.median([[row["interactions"] for row in run["rows"][:length]] for run in runs], axis=0)
    values = np.array([[row[column] for row in run["rows"][:length]] for run in runs])
    with warnings.catch_warnings():
        # Columns without a finite value (F(psi) before the first projection, or of a method without a trainee)
        warnings.simplefilter("ignore", RuntimeWarning)
        return x, *np.nanpercentile(values, [50, 25, 75], axis=0)  # type: ignore[return-value]


def damaged_lines(damaged: Sequence[Any], results: Path) -> list[str]:
    """The report's lines that name the damaged runs it leaves out, with what is wrong with each (none if there
    are none).

    :param damaged: :class:`a2d_experiments.storage.Damaged` runs
    :param results: The results root, which their names are relative to
    """
    if not damaged:
        return []
    lines = [
        f"**{len(damaged)} run(s) are damaged** and left out of every table and figure: their files are not what "
        "the runner writes. The next `run` command moves each finished one aside (`seed_<n>.damaged-<time>/`) and "
        "trains it again.",
        "",
    ]
    for item in damaged:
        try:
            name = item.folder.relative_to(results)
        except ValueError:
            name = item.folder
        kind = " (an attempt in progress)" if item.attempt else ""
        lines.append(f"- `{name.as_posix()}`{kind}: {'; '.join(item.problems)}")
    return [*lines, ""]


def made_at(runs: Sequence[dict[str, Any]]) -> str:
    """The commits that made the finished ``runs`` (their ``result.json``'s provenance), with how many runs each,
    most runs first: a report that mixes runs of several commits says so in its header.

    A commit recorded with uncommitted changes is marked; runs that record no provenance are counted as such.
    """
    commits: Counter = Counter()
    for run in runs:
        if run["result"] is None:
            continue
        provenance = run["result"].get("provenance") or {}
        if not provenance.get("git_commit"):
            commits["no recorded commit"] += 1
            continue
        name = f"`{provenance['git_commit'][:7]}`"
        commits[name + (" with uncommitted changes" if provenance.get("git_dirty") else "")] += 1
    if not commits:
        return "Made at: no finished runs."
    listed = ", ".join(
        f"{name} ({count} run{'s' if count != 1 else ''})"
        for name, count in sorted(commits.items(), key=lambda item: (-item[1], item[0]))
    )
    return f"Made at: {listed}. Each run's `result.json` records its commit, settings and versions."
