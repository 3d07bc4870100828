"""Run folders on disk: where a run writes, how it is committed, and how the report reads them back.

Layout of a results root (``--out``)::

    <out>/<env>/<method>[@key=value...]/seed_<n>/          a finished run: progress.csv and result.json (and the
                                                           same evaluations for rl-zoo and TensorBoard: zoo_logs)
    <out>/<env>/<method>[@key=value...]/seed_<n>.partial/  the attempt in progress (or one a kill cut short)
    <out>/<env>/<method>[@key=value...]/seed_<n>.lock      held by the process training the run
    <out>/<env>/rl_mdp/seed_<n>.expert/                    the RL (MDP) expert other methods start from

A run trains in its ``.partial`` folder and is committed by renaming that folder to ``seed_<n>`` (one
``rename(2)``, atomic on POSIX): a run folder therefore always holds a complete ``progress.csv`` and the
``result.json`` that describes it (``result.json`` records the row count and SHA-256 of its progress), and a kill
at any moment leaves either a finished run or a ``.partial`` folder that the next attempt removes.
"""

import csv
import hashlib
import json
import os
import re
import shutil
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from filelock import FileLock, Timeout

PROGRESS_FILE = "progress.csv"
RESULT_FILE = "result.json"
EXPERT_FILES = ("expert.zip", "expert.json")
PARTIAL_SUFFIX = ".partial"
SEED_FOLDER = re.compile(r"seed_(\d+)")


class RunBusy(Exception):
    """Another process holds the run's lock (it is training that run now)."""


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
    """Whether the run of ``folder`` is committed."""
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


def _fsync_folder(folder: Path) -> None:
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def write_json(path: Path, data: Any) -> None:
    """Write ``data`` to ``path`` and flush it to disk."""
    with open(path, "w") as file:
        json.dump(data, file, indent=1)
        file.flush()
        os.fsync(file.fileno())


def file_digest(path: Path) -> dict[str, Any]:
    """The row count (header excluded) and SHA-256 of a progress file, as ``result.json`` records them."""
    data = path.read_bytes()
    rows = max(len(data.decode().splitlines()) - 1, 0)
    return {"file": path.name, "rows": rows, "sha256": hashlib.sha256(data).hexdigest()}


def commit_folder(partial: Path, folder: Path) -> None:
    """Make the attempt in ``partial`` the committed ``folder``, in one rename.

    :param partial: The attempt's folder, complete
    :param folder: Where it goes; it must not exist (the caller holds the lock and has checked)
    """
    for path in partial.iterdir():
        if path.is_file():
            with open(path, "rb") as file:
                os.fsync(file.fileno())
    _fsync_folder(partial)
    os.replace(partial, folder)
    _fsync_folder(folder.parent)


def commit_run(partial: Path, folder: Path, result: dict[str, Any]) -> None:
    """Write ``result.json`` (with the digest of the attempt's ``progress.csv``) and commit the run.

    :param partial: The attempt's folder, holding its complete ``progress.csv``
    :param folder: The run folder
    :param result: The run's result; ``progress`` (its progress file's digest) is added
    """
    from sb3_a2d.experiments.zoo_logs import write_run_logs, zoo_env_name

    result["progress"] = file_digest(partial / PROGRESS_FILE)
    # The same evaluations for rl-zoo's plots and TensorBoard, committed with the run (a few kB)
    env = result.get("spec", {}).get("env", "")
    write_run_logs(partial, env_id=zoo_env_name(env).replace("-", "/", 1) if env else "")
    write_json(partial / RESULT_FILE, result)
    commit_folder(partial, folder)


def read_expert(folder: Path) -> dict[str, Any] | None:
    """The committed expert's record (``expert.json``), or ``None`` if there is no complete one."""
    if not all((folder / name).is_file() for name in EXPERT_FILES):
        return None
    try:
        return json.loads((folder / "expert.json").read_text())
    except (OSError, ValueError):
        return None


def progress_rows(path: Path) -> list[dict[str, float]]:
    """The rows of a progress file, as numbers."""
    with open(path) as file:
        return [{key: float(value) for key, value in row.items()} for row in csv.DictReader(file)]


def read_runs(results: Path, unfinished: bool = False) -> list[dict[str, Any]]:
    """Every run under a results root, sorted by env, method folder and seed.

    :param results: The runner's ``--out`` folder
    :param unfinished: Whether to include attempts in progress (their ``.partial`` folders; ``result`` is
        ``None`` for them)
    :return: per run, ``env``, ``method_folder``, ``seed`` (``"seed_<n>"``), ``folder``, ``rows`` (progress, as
        numbers) and ``result`` (``result.json``, or ``None``)
    """
    runs = []
    for progress in results.glob(f"*/*/seed_*/{PROGRESS_FILE}"):
        seed_folder = progress.parent
        name = seed_folder.name
        attempt = name.endswith(PARTIAL_SUFFIX)
        if attempt:
            name = name[: -len(PARTIAL_SUFFIX)]
        if not SEED_FOLDER.fullmatch(name) or (attempt and not unfinished):
            continue
        result_file = seed_folder / RESULT_FILE
        result = json.loads(result_file.read_text()) if result_file.is_file() and not attempt else None
        if result is None and not (attempt or unfinished):
            continue  # a folder an old harness left without result.json: not a finished run
        if attempt and (seed_folder.with_name(name) / RESULT_FILE).is_file():
            continue  # an attempt of a run that is finished
        rows = progress_rows(progress)
        if not rows:
            continue
        runs.append(
            {
                "env": seed_folder.parent.parent.name,
                "method_folder": seed_folder.parent.name,
                "seed": name,
                "folder": seed_folder,
                "rows": rows,
                "result": result,
            }
        )
    return sorted(runs, key=lambda run: (run["env"], run["method_folder"], int(run["seed"].removeprefix("seed_"))))
