"""Run folders on disk: where a run writes, how it is committed, and how the report reads them back.

Layout of a results root (``--out``)::

    <out>/<env>/<method>[@key=value...]/seed_<n>/          a finished run: progress.csv and result.json (and the
                                                           same evaluations for rl-zoo and TensorBoard: zoo_logs)
    <out>/<env>/<method>[@key=value...]/seed_<n>.partial/  the attempt in progress (or one a kill cut short)
    <out>/<env>/<method>[@key=value...]/seed_<n>.lock      held by the process training the run
    <out>/<env>/<method>[@key=value...]/seed_<n>.damaged-<time>/  a finished run found damaged, moved aside
    <out>/<env>/rl_mdp/seed_<n>.expert/                    the RL (MDP) expert other methods start from (and,
                                                           on an entry with normalize, its statistics)

A run trains in its ``.partial`` folder and is committed by renaming that folder to ``seed_<n>`` (one
``rename(2)``, atomic on POSIX): a run folder therefore always holds a complete ``progress.csv`` and the
``result.json`` that describes it (``result.json`` records the row count and SHA-256 of its progress), and a kill
at any moment leaves either a finished run or a ``.partial`` folder that the next attempt removes. Every file is
written through :func:`atomic_path` (to a temporary file beside it, then renamed onto it), so a write cut short
leaves the file that was there before.

A finished run is read back only after :func:`a2d_experiments.run_data.check_run` has found its files to be
what the runner writes (:mod:`a2d_experiments.run_data`, whose names this module also gives); a run that is not
is *damaged*: the report lists it instead of drawing it, and the runner moves it aside and trains it again.
"""

import csv
import json
import os
import re
import shutil
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import IO, Any

from filelock import FileLock, Timeout

from a2d_experiments import zoo_logs
from a2d_experiments.run_data import (  # noqa: F401  (the names of a run's files and checks, given here too)
    COUNT_COLUMNS,
    GROWING_COLUMNS,
    PROGRESS_COLUMNS,
    PROGRESS_FILE,
    RESULT_FILE,
    RETURN_COLUMNS,
    WHOLE_COLUMNS,
    DamagedFile,
    check_result,
    check_rows,
    check_run,
    file_digest,
    progress_rows,
    read_result,
)
from sb3_a2d.common.save_util import atomic_path, fsync_file, fsync_folder

EXPERT_FILES = ("expert.zip", "expert.json")
#: The observation normalisation the expert was trained under, beside it where its entry normalises
#: (:mod:`a2d_experiments.normalisation`)
EXPERT_NORMALISATION_FILE = "vecnormalize.json"
PARTIAL_SUFFIX = ".partial"
DAMAGED_SUFFIX = ".damaged-"
SEED_FOLDER = re.compile(r"seed_(\d+)")


class RunBusy(Exception):
    """Another process holds the run's lock (it is training that run now)."""


class DamagedRun(RuntimeError):
    """An attempt whose data a run cannot have produced, refused at its commit."""


@dataclass
class Damaged:
    """A run folder the report and the runner do not trust.

    :param folder: The run folder
    :param problems: What is wrong, each naming the file (and the line of a CSV file)
    :param attempt: Whether it is an attempt in progress (a ``.partial`` folder) rather than a finished run
    """

    folder: Path
    problems: list[str]
    attempt: bool = False

    def __str__(self) -> str:
        return f"{self.folder}: {'; '.join(self.problems)}"


def partial_folder(folder: Path) -> Path:
    """The folder an attempt at the run of ``folder`` trains in."""
    return folder.with_name(folder.name + PARTIAL_SUFFIX)


def lock_path(folder: Path) -> Path:
    """The lock file of the run of ``folder`` (beside it, since the folder itself is replaced at commit)."""
    return folder.with_name(folder.name + ".lock")


def expert_folder(run_folder: Path) -> Path:
    """Where the RL (MDP) run of ``run_folder`` commits the expert it saves."""
    return run_folder.with_name(run_folder.name + ".expert")


def is_finished(folder: Path) -> bool:
    """Whether the run of ``folder`` is committed (whether its files are sound is :func:`check_run`'s)."""
    return (folder / RESULT_FILE).is_file()


@contextmanager
def locked(folder: Path) -> Iterator[None]:
    """Hold the run's lock (the OS releases it if the process dies, however it dies).

    :param folder: The run folder
    :raises RunBusy: at once, if another process holds it
    """
    folder.parent.mkdir(parents=True, exist_ok=True)
    lock = FileLock(lock_path(folder), timeout=0)
    try:
        lock.acquire()
    except Timeout as error:
        raise RunBusy(f"{folder} is being run by another process") from error
    try:
        yield
    finally:
        lock.release()


def is_locked(folder: Path) -> bool:
    """Whether another process holds the run's lock now: a look, which takes the lock for an instant where it is
    free (and creates no lock file where there is none).

    :param folder: The run folder
    """
    path = lock_path(folder)
    if not path.is_file():
        return False
    lock = FileLock(path, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        return True
    lock.release()
    return False


def remove_tree(path: Path) -> None:
    """Remove a folder, first renamed aside so that a kill during the removal leaves no half-removed folder under
    a name that counts."""
    if not path.exists():
        return
    aside = path.with_name(f"{path.name}.removing-{os.getpid()}")
    os.replace(path, aside)
    shutil.rmtree(aside)


def clear_attempt(folder: Path) -> None:
    """Remove what an earlier, unfinished attempt at the run left: its ``.partial`` folder and, from before runs
    were committed whole, a run folder without ``result.json``. Call under the run's lock."""
    remove_tree(partial_folder(folder))
    for leftover in folder.parent.glob(f"{folder.name}.removing-*"):
        shutil.rmtree(leftover, ignore_errors=True)
    if folder.exists() and not is_finished(folder):
        remove_tree(folder)


def set_aside(folder: Path) -> Path:
    """Move a damaged run folder to ``seed_<n>.damaged-<UTC time>/`` beside it, in one rename: kept as it was, for
    whoever wants to see what went wrong, under a name that is no run's. Call under the run's lock.

    :return: where it went
    """
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    aside = folder.with_name(f"{folder.name}{DAMAGED_SUFFIX}{stamp}")
    count = 1
    while aside.exists():
        aside = folder.with_name(f"{folder.name}{DAMAGED_SUFFIX}{stamp}-{count}")
        count += 1
    os.replace(folder, aside)
    fsync_folder(folder.parent)
    return aside


@contextmanager
def atomic_write(path: Path, mode: str = "w", **open_kwargs: Any) -> Iterator[IO[Any]]:
    """``open(path, mode)`` for writing, atomically: the file object of a temporary file beside ``path``, renamed
    onto it once the block ends (see :func:`atomic_path`).

    :param path: The file to write
    :param mode: ``"w"`` or ``"wb"``
    :param open_kwargs: More arguments of ``open`` (``newline=""`` for CSV)
    """
    with atomic_path(path) as temporary, open(temporary, mode, **open_kwargs) as file:
        yield file


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` to ``path`` atomically and flush it to disk."""
    with atomic_write(path) as file:
        json.dump(data, file, indent=1)


def write_progress(path: Path, rows: Sequence[Sequence[Any]]) -> None:
    """Write a ``progress.csv`` whole, atomically: the header (:data:`PROGRESS_COLUMNS`) and ``rows``, one list of
    values per evaluation in the header's order. A kill or a full disk leaves the former file.

    Stable-Baselines3's ``CSVOutputFormat`` is not used: it orders the columns as a set of new keys comes out and
    writes in place, and this file needs these columns in this order (its SHA-256 is recorded) and a whole rewrite.
    """
    with atomic_write(path, newline="") as file:
        writer = csv.writer(file)
        writer.writerow(PROGRESS_COLUMNS)
        writer.writerows(rows)


def commit_folder(partial: Path, folder: Path) -> None:
    """Make the attempt in ``partial`` the committed ``folder``, in one rename.

    :param partial: The attempt's folder, complete
    :param folder: Where it goes; it must not exist (the caller holds the lock and has checked)
    """
    for path in partial.iterdir():
        if path.is_file():
            fsync_file(path)
    fsync_folder(partial)
    os.replace(partial, folder)
    fsync_folder(folder.parent)


def commit_run(partial: Path, folder: Path, result: dict[str, Any]) -> None:
    """Write ``result.json`` (with the digest of the attempt's ``progress.csv``), check the attempt as a finished
    run is checked, and commit it.

    :param partial: The attempt's folder, holding its complete ``progress.csv``
    :param folder: The run folder
    :param result: The run's result; ``progress`` (its progress file's digest) is added
    :raises DamagedRun: if the attempt holds data a run cannot produce (:func:`check_run`); it is not committed
        and its folder is left for inspection (the next attempt removes it)
    """
    result["progress"] = file_digest(partial / PROGRESS_FILE)
    write_json(partial / RESULT_FILE, result)
    _, rows, problems = check_run(partial)
    if problems:
        raise DamagedRun(f"{partial}: not committed, its data cannot be a run's: {'; '.join(problems)}")
    # The same evaluations for rl-zoo's plots and TensorBoard, committed with the run (a few kB)
    env = result.get("spec", {}).get("env", "")
    zoo_logs.write_run_logs(partial, rows, env_id=zoo_logs.zoo_env_name(env).replace("-", "/", 1) if env else "")
    commit_folder(partial, folder)


def read_expert(folder: Path) -> dict[str, Any] | None:
    """The committed expert's record (``expert.json``), or ``None`` if there is no complete one."""
    if not all((folder / name).is_file() for name in EXPERT_FILES):
        return None
    try:
        return json.loads((folder / "expert.json").read_text())
    except (OSError, ValueError):
        return None


def attempt_interactions(folder: Path) -> int | None:
    """The interactions the attempt in progress at the run of ``folder`` has evaluated at so far: the
    ``own_interactions`` of the last row of its ``progress.csv`` (``None`` if it has none, or none that reads).

    This is how a command follows runs whose progress reports cannot reach it (submitit's jobs, on other machines):
    the attempt rewrites that file, atomically, at each evaluation.
    """
    try:
        rows = progress_rows(partial_folder(folder) / PROGRESS_FILE)
    except (OSError, DamagedFile):
        return None
    value = rows[-1].get("own_interactions") if rows else None
    return int(value) if value is not None and value == value else None


# ----- reading runs back, checked -----


def scan_runs(results: Path, unfinished: bool = False) -> tuple[list[dict[str, Any]], list[Damaged]]:
    """Every run under a results root, checked (:func:`check_run`): the sound ones, sorted by env, method folder
    and seed, and the damaged ones.

    :param results: The runner's ``--out`` folder
    :param unfinished: Whether to include attempts in progress (their ``.partial`` folders, and run folders an
        old harness left without ``result.json``; ``result`` is ``None`` for them)
    :return: per sound run, ``env``, ``method_folder``, ``seed`` (``"seed_<n>"``), ``folder``, ``rows`` (progress,
        as numbers) and ``result`` (``result.json``, or ``None``); and the damaged runs
    """
    runs: list[dict[str, Any]] = []
    damaged: list[Damaged] = []
    for folder in sorted(results.glob("*/*/seed_*")):
        name = folder.name
        attempt = name.endswith(PARTIAL_SUFFIX)
        if attempt:
            name = name[: -len(PARTIAL_SUFFIX)]
        if not SEED_FOLDER.fullmatch(name) or not folder.is_dir():
            continue  # a lock, an expert, a run set aside, a removal cut short
        if attempt and is_finished(folder.with_name(name)):
            continue  # an attempt of a run that is finished
        if not attempt and not is_finished(folder):
            attempt = True  # a folder an old harness left without result.json: not a finished run
        if attempt and not (unfinished and (folder / PROGRESS_FILE).is_file()):
            continue
        result, rows, problems = check_run(folder, attempt)
        if problems:
            damaged.append(Damaged(folder, problems, attempt))
            continue
        if not rows:
            continue  # an attempt that has not evaluated yet
        runs.append(
            {
                "env": folder.parent.parent.name,
                "method_folder": folder.parent.name,
                "seed": name,
                "folder": folder,
                "rows": rows,
                "result": result,
            }
        )
    runs.sort(key=lambda run: (run["env"], run["method_folder"], int(str(run["seed"]).removeprefix("seed_"))))
    return runs, damaged


def read_runs(results: Path, unfinished: bool = False) -> list[dict[str, Any]]:
    """The sound runs under a results root (:func:`scan_runs`); each damaged one is named on stderr, with what is
    wrong, and left out.

    :param results: The runner's ``--out`` folder
    :param unfinished: Whether to include attempts in progress (their ``.partial`` folders; ``result`` is
        ``None`` for them)
    :return: per run, ``env``, ``method_folder``, ``seed`` (``"seed_<n>"``), ``folder``, ``rows`` (progress, as
        numbers) and ``result`` (``result.json``, or ``None``)
    """
    runs, damaged = scan_runs(results, unfinished)
    for item in damaged:
        print(f"Damaged run, left out: {item}", file=sys.stderr)
    return runs
