"""A run's evaluations in the forms other tools read: rl-zoo3's ``evaluations.npz``, an SB3 Monitor CSV and a
TensorBoard event file.

Every committed run folder gets them (:func:`write_run_logs`, called when the run is committed), from its
``progress.csv``, one entry per evaluation, so they stay a few kilobytes each:

- ``evaluations.npz``: rl-zoo's ``EvalCallback`` file, ``timesteps`` (interactions) and ``results`` (one column,
  the evaluation's mean trainee return), plus ``expert_results``; what ``rl_zoo3.plots.all_plots`` reads;
- ``monitor.csv``: SB3's ``Monitor`` format, one row per *evaluation* (not per training episode, which would make
  it megabytes): ``r`` the mean trainee return, ``l`` the interactions since the previous evaluation (so the
  cumulative ``l`` that ``rl_zoo3.plots.plot_train`` draws against is the interactions), ``t`` the wall clock;
- ``events.out.tfevents.*``: the same curves as TensorBoard scalars (``eval/trainee_return``,
  ``eval/expert_return``, ``eval/deterministic_return``, ``train/divergence``, ``train/beta``) against the
  interactions: ``tensorboard --logdir results/<suite>`` shows every run as ``<env>/<method>/seed_<n>``.

``zoo-view`` (:mod:`a2d_experiments.zoo_view`) writes the same files into an rl-zoo log tree.

Every file is written atomically (:func:`sb3_a2d.common.save_util.atomic_path`): a write cut short leaves the
former file. This module writes files from rows and reads no run folder but the progress file it is given
(:mod:`a2d_experiments.run_data`), so that :mod:`a2d_experiments.storage` can write them at a commit.
"""

import json
import math
import os
import secrets
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from a2d_experiments.families import FAMILIES
from a2d_experiments.run_data import PROGRESS_FILE, progress_rows
from sb3_a2d.common.save_util import atomic_path

EVALUATIONS_FILE = "evaluations.npz"
MONITOR_FILE = "monitor.csv"
#: TensorBoard tag -> progress column
TENSORBOARD_TAGS = {
    "eval/trainee_return": "trainee_return",
    "eval/expert_return": "expert_return",
    "eval/deterministic_return": "deterministic_return",
    "train/divergence": "divergence",
    "train/beta": "beta",
}


def _column(rows: Sequence[dict[str, float]], name: str) -> np.ndarray:
    return np.array([row.get(name, math.nan) for row in rows], dtype=np.float64)


def write_evaluations(folder: Path, rows: Sequence[dict[str, float]]) -> Path:
    """Write rl-zoo's ``evaluations.npz`` of the progress ``rows`` into ``folder``."""
    path = folder / EVALUATIONS_FILE
    with atomic_path(path) as temporary:
        np.savez(
            temporary,
            timesteps=_column(rows, "interactions").astype(np.int64),
            results=_column(rows, "trainee_return")[:, None],
            expert_results=_column(rows, "expert_return")[:, None],
        )
    return path


def write_monitor(folder: Path, rows: Sequence[dict[str, float]], env_id: str = "") -> Path:
    """Write an SB3 Monitor CSV with one row per evaluation of the progress ``rows`` into ``folder``.

    Stable-Baselines3's ``ResultsWriter`` is not used: it ends the column names and the rows with ``\\r\\n``
    (``csv.DictWriter``'s line end) where the committed ``monitor.csv`` files end them with ``\\n``, and it writes
    in place where this file is written atomically; SB3's ``load_results`` reads both alike.
    """
    path = folder / MONITOR_FILE
    interactions = _column(rows, "interactions")
    lengths = np.diff(interactions, prepend=0.0)
    wall_clock = _column(rows, "wall_clock_s")
    with atomic_path(path) as temporary, open(temporary, "w") as file:
        file.write("#" + json.dumps({"t_start": 0.0, "env_id": env_id}) + "\n")
        file.write("r,l,t\n")
        for value, length, seconds in zip(_column(rows, "trainee_return"), lengths, wall_clock, strict=True):
            file.write(f"{value},{int(length)},{0.0 if math.isnan(seconds) else seconds}\n")
    return path


def write_tensorboard(folder: Path, rows: Sequence[dict[str, float]]) -> Path | None:
    """Write the progress ``rows`` as TensorBoard scalars into ``folder``; ``None`` without tensorboard installed.

    TensorBoard's writer names its file itself: it writes into a hidden folder inside ``folder``, and the file is
    then renamed into ``folder`` (``os.replace``) before the former event files are removed, so a write cut short
    leaves them as they were.
    """
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:
        return None
    staging = folder / f".tensorboard-{os.getpid()}-{secrets.token_hex(4)}"
    try:
        writer = SummaryWriter(log_dir=str(staging))
        try:
            for row in rows:
                step = int(row["interactions"])
                for tag, column in TENSORBOARD_TAGS.items():
                    value = row.get(column, math.nan)
                    if not math.isnan(value):
                        writer.add_scalar(tag, value, step)
        finally:
            writer.close()
        written = next(staging.glob("events.out.tfevents.*"), None)
        if written is None:
            return None
        path = folder / written.name
        with atomic_path(path) as temporary:
            os.replace(written, temporary)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    for old in folder.glob("events.out.tfevents.*"):
        if old != path:
            old.unlink()  # one event file per run: a rewrite replaces it
    return path


def write_run_logs(folder: Path, rows: Sequence[dict[str, float]] | None = None, env_id: str = "") -> list[Path]:
    """Write ``evaluations.npz``, ``monitor.csv`` and a TensorBoard event file of a run into ``folder``.

    :param folder: The run's folder (or its ``.partial`` attempt, before the commit)
    :param rows: Its progress rows (default: read from ``folder/progress.csv``)
    :param env_id: The Gymnasium id, recorded in the Monitor header
    :return: The files written
    """
    rows = progress_rows(folder / PROGRESS_FILE) if rows is None else rows
    if not rows:
        return []
    written = [write_evaluations(folder, rows), write_monitor(folder, rows, env_id)]
    event_file = write_tensorboard(folder, rows)
    return written + ([event_file] if event_file is not None else [])


def zoo_env_name(env: str) -> str:
    """rl-zoo's folder form of a runner env name: the Gymnasium id of the suite that has it, ``/`` as ``-``
    (``TigerDoor`` -> ``a2d_envs-TigerDoor-v0``), as rl-zoo's plots match env folders by this string."""
    for family in FAMILIES.values():
        if env in family.envs:
            return family.envs[env].env_id.replace("/", "-")
    return env
