"""Summaries over the seeds of one method, shared by the suites' reports: quartiles of a metric, the
evaluation at which a run first reaches a target, the median of those over seeds, and the curves' bands.

A run is a dict as :func:`sb3_a2d.experiments.storage.read_runs` returns it (``rows``: its evaluations).
"""

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np


def quartiles(values: Sequence[float], digits: int = 2) -> str:
    """``median [25 %, 75 %]`` of ``values`` (NaN left out), or ``—``."""
    values = [value for value in values if value == value]
    if not values:
        return "—"
    median, low, high = np.percentile(values, [50, 25, 75])
    return f"{median:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def first_reaching(run: dict[str, Any], target: float, column: str = "trainee_return") -> float | None:
    """The interactions of the first evaluation of ``run`` at or above ``target``, or ``None``."""
    for row in run["rows"]:
        if row[column] >= target:
            return row["interactions"]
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
