"""``python -m a2d_experiments zoo-view``: a results root's finished runs as rl-zoo log folders.

rl-zoo's plotting scripts look for ``<folder>/<algo>/<env id>_<n>/``; :func:`write_zoo_view` lays out such a tree
(``python -m a2d_experiments zoo-view --results results/gridworld --out zoo_view``) with the files of
:func:`a2d_experiments.zoo_logs.write_run_logs` written afresh from each run's ``progress.csv``, so it also
serves runs committed before these files existed and never writes into the results folder; damaged runs
(:func:`a2d_experiments.storage.check_run`) are named and left out.
"""

import argparse
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from a2d_experiments import storage
from a2d_experiments.zoo_logs import write_run_logs, zoo_env_name


def write_zoo_view(results: Path, out: Path) -> list[Path]:
    """Lay out a results root's finished runs as rl-zoo log folders, ``<out>/<method folder>/<env id>_<seed + 1>/``,
    each with the files of :func:`write_run_logs` (written from its ``progress.csv``).

    :param results: The runner's ``--out`` folder
    :param out: Where the view goes (replaced)
    :return: The run folders of the view
    """
    if out.exists():
        shutil.rmtree(out)
    folders = []
    runs, damaged = storage.scan_runs(results)
    for item in damaged:
        print(f"Damaged run, left out of the view: {item}", file=sys.stderr)
    for run in runs:
        seed = int(run["seed"].removeprefix("seed_"))
        env_name = zoo_env_name(run["env"])
        folder = out / run["method_folder"] / f"{env_name}_{seed + 1}"
        folder.mkdir(parents=True)
        write_run_logs(folder, run["rows"], env_name.replace("-", "/", 1))
        folders.append(folder)
    return folders


def main(argv: Sequence[str] | None = None) -> Any:
    """``python -m a2d_experiments zoo-view --results R --out V``: see :func:`write_zoo_view`."""
    parser = argparse.ArgumentParser(
        prog="python -m a2d_experiments zoo-view",
        description="Lay out a suite's finished runs as rl-zoo log folders, for rl_zoo3.plots (all_plots, plot_train)",
        epilog="then: python -m rl_zoo3.plots.all_plots -a <method> -e <env id> -f <out> --no-display",
    )
    parser.add_argument("--results", type=Path, required=True, help="the runner's results root")
    parser.add_argument("--out", type=Path, required=True, help="where the view goes (replaced)")
    args = parser.parse_args(argv)
    folders = write_zoo_view(args.results, args.out)
    print(f"Wrote {len(folders)} run folders under {args.out}")
    return folders
