"""Running a benchmark's independent runs, in this process or in parallel worker processes."""

from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Sequence


def run_jobs(run: Callable[..., dict], jobs: Sequence[tuple], workers: int, record: Callable[[dict], Any]) -> None:
    """Call ``run(*job)`` for every job and hand each result to ``record`` in job order (so that a resumable
    results file grows as runs finish); ``workers > 1`` runs them in that many processes.

    :param run: A module-level function (worker processes must be able to import it)
    :param jobs: Its argument tuples
    :param workers: Number of processes (1: run here, one after the other)
    :param record: Called with each run's result
    """
    if workers == 1:
        for job in jobs:
            record(run(*job))
        return
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for future in [pool.submit(run, *job) for job in jobs]:
            record(future.result())


def read_rows(path: str) -> list[dict]:
    """The runs recorded so far in a JSON-lines results file (none if it does not exist yet)."""
    import json
    import os

    if not os.path.exists(path):
        return []
    with open(path) as file:
        return [json.loads(line) for line in file if line.strip()]
