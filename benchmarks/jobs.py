"""Running a benchmark's independent runs, in this process or in worker processes that die with it."""

import json
import os
from collections.abc import Callable, Sequence
from typing import Any


def run_jobs(run: Callable[..., dict], jobs: Sequence[tuple], workers: int, record: Callable[[dict], Any]) -> None:
    """Call ``run(*job)`` for every job and hand each result to ``record`` in job order (so that a resumable
    results file grows as runs finish); ``workers > 1`` runs them in that many processes, which die with this one
    however it dies (:class:`a2d_experiments.backends.LocalProcessBackend`).

    :param run: A module-level function (worker processes must be able to import it)
    :param jobs: Its argument tuples
    :param workers: Number of processes (1: run here, one after the other)
    :param record: Called with each run's result
    """
    if workers == 1:
        for job in jobs:
            record(run(*job))
        return
    from a2d_experiments.backends import LocalProcessBackend

    backend = LocalProcessBackend(workers)
    completed = False
    try:
        handles = [backend.submit(run, *job) for job in jobs]
        for handle in handles:
            record(handle.result())
        completed = True
    finally:
        # Interrupted or failed: cancel the runs not started, so that no worker outlives the script
        backend.close(cancel=not completed)


def read_rows(path: str) -> list[dict]:
    """The runs recorded so far in a JSON-lines results file (none if it does not exist yet)."""
    if not os.path.exists(path):
        return []
    with open(path) as file:
        return [json.loads(line) for line in file if line.strip()]
