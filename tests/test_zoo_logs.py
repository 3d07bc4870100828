"""The runner's runs as rl-zoo's plots and TensorBoard read them (:mod:`a2d_experiments.zoo_logs`), on
synthetic run folders: each reader is run on what the package writes."""

import csv
import pickle
import runpy
import sys
from pathlib import Path

import numpy as np
import pytest

from a2d_experiments import storage
from a2d_experiments.cli import main as experiments_main
from a2d_experiments.zoo_logs import (
    EVALUATIONS_FILE,
    MONITOR_FILE,
    write_evaluations,
    write_monitor,
    write_run_logs,
    zoo_env_name,
)

COLUMNS = ["interactions", "own_interactions", "trainee_return", "trainee_return_se", "trainee_episodes",
           "deterministic_return", "expert_return", "divergence", "beta", "wall_clock_s"]  # fmt: skip


def make_run(results: Path, env: str, method: str, seed: int, n_evals: int = 6) -> Path:
    """A committed run folder with ``n_evals`` evaluations every 1000 interactions."""
    partial = storage.partial_folder(results / env / method / f"seed_{seed}")
    partial.mkdir(parents=True)
    with open(partial / storage.PROGRESS_FILE, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(COLUMNS)
        for index in range(n_evals):
            value = -50.0 + 10 * index + seed
            writer.writerow([1000 * (index + 1), 0, value, 1.0, 20, value, 6.0, 0.1 / (index + 1), 0.8**index, index])
    folder = results / env / method / f"seed_{seed}"
    storage.commit_run(partial, folder, {"spec": {"env": env, "method": method, "seed": seed}})
    return folder


@pytest.fixture(scope="module")
def results(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("results")
    for method in ("a2d_image", "ail"):
        for seed in range(2):
            make_run(root, "TigerDoor", method, seed)
    make_run(root, "TigerDoor1", "a2d_image", 0)
    return root


def test_committed_runs_have_the_zoo_files(results):
    folder = results / "TigerDoor" / "a2d_image" / "seed_1"
    evaluations = np.load(folder / EVALUATIONS_FILE)
    assert list(evaluations["timesteps"]) == [1000 * (index + 1) for index in range(6)]
    assert evaluations["results"].shape == (6, 1) and evaluations["results"][0, 0] == -49.0
    header = (folder / MONITOR_FILE).read_text().splitlines()[0]
    assert '"env_id": "a2d_envs/TigerDoor-v0"' in header
    # Small: the whole run folder stays a few kB
    assert sum(path.stat().st_size for path in folder.iterdir()) < 20_000
    # The run is still what result.json describes (the report's staleness check reads this)
    [run] = [run for run in storage.read_runs(results) if run["folder"] == folder]
    assert storage.file_digest(folder / storage.PROGRESS_FILE) == run["result"]["progress"]


def test_tensorboard_reads_a_run(results):
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    accumulator = EventAccumulator(str(results / "TigerDoor" / "ail" / "seed_0"))
    accumulator.Reload()
    assert {"eval/trainee_return", "eval/expert_return", "train/divergence", "train/beta"} <= set(
        accumulator.Tags()["scalars"]
    )
    events = accumulator.Scalars("eval/trainee_return")
    assert [event.step for event in events] == [1000 * (index + 1) for index in range(6)]
    assert events[-1].value == pytest.approx(0.0)


def test_sb3_monitor_reader_and_rewrite(tmp_path):
    from stable_baselines3.common.monitor import load_results

    folder = make_run(tmp_path, "FrozenLake", "rl_mdp", 0, n_evals=3)
    frame = load_results(str(folder))
    assert list(frame["l"].cumsum()) == [1000, 2000, 3000] and list(frame["r"]) == [-50.0, -40.0, -30.0]
    # Rewriting (zoo-view does) replaces the event file instead of adding one
    write_run_logs(folder)
    assert len(list(folder.glob("events.out.tfevents.*"))) == 1


def _run_script(module: str, argv: list[str], monkeypatch) -> None:
    pytest.importorskip("seaborn")
    import matplotlib

    matplotlib.use("Agg")
    monkeypatch.setattr(sys, "argv", [module, *argv])
    runpy.run_module(module, run_name="__main__")


def test_zoo_view_and_rl_zoo_plots(results, tmp_path, monkeypatch):
    pytest.importorskip("rl_zoo3")
    view = tmp_path / "view"
    folders = experiments_main(["zoo-view", "--results", str(results), "--out", str(view)])
    assert len(folders) == 5
    assert (view / "ail" / "a2d_envs-TigerDoor-v0_2" / EVALUATIONS_FILE).is_file()
    assert zoo_env_name("LavaGapS7-View3") == "a2d_envs-MiniGrid-LavaGapS7-View3-v0"

    # all_plots: the mean of both seeds' final evaluations, for each method; TigerDoor1's folder is not matched
    output = tmp_path / "all_plots"
    _run_script(
        "rl_zoo3.plots.all_plots",
        ["-a", "a2d_image", "ail", "-e", "a2d_envs-TigerDoor-v0", "-f", str(view), "--no-display", "-o", str(output)],
        monkeypatch,
    )
    with open(f"{output}.pkl", "rb") as file:
        table = pickle.load(file)
    curves = table["a2d_envs-TigerDoor-v0"]
    assert set(curves) == {f"A2D_IMAGE-{view}", f"AIL-{view}"}
    # Both seeds merged: the mean curve of the two runs (seed 1's returns are seed 0's + 1)
    assert list(curves[f"AIL-{view}"]["timesteps"]) == [1000 * (index + 1) for index in range(6)]
    assert curves[f"AIL-{view}"]["mean"][-1] == pytest.approx(0.5)

    # plot_train: every run's monitor.csv, drawn against the interactions
    import matplotlib.pyplot as plt

    drawn = []
    monkeypatch.setattr(plt, "show", lambda: drawn.extend(line.get_xdata() for line in plt.gca().get_lines()))
    _run_script(
        "rl_zoo3.plots.plot_train",
        ["-a", "a2d_image", "-e", "a2d_envs-TigerDoor-v0", "-f", str(view), "-w", "2"],
        monkeypatch,
    )
    assert len(drawn) == 2 and all(list(x)[-1] == 6000 for x in drawn)
    plt.close("all")


REPO = Path(__file__).resolve().parent.parent


def test_committed_zoo_files_are_what_the_writers_write_today(tmp_path):
    """Every committed run's ``monitor.csv`` is rewritten byte for byte, and its ``evaluations.npz`` array for array,
    from its ``progress.csv``: the writers (hand-written where SB3's ``ResultsWriter`` would end lines otherwise)
    still make the files the committed runs have."""
    folders = [folder for folder in sorted((REPO / "results").glob("*/*/*/seed_*")) if storage.is_finished(folder)]
    if not folders:
        pytest.skip("no committed results in this checkout")
    for index, folder in enumerate(folders):
        rows = storage.progress_rows(folder / storage.PROGRESS_FILE)
        env_id = zoo_env_name(folder.parent.parent.name).replace("-", "/", 1)
        out = tmp_path / str(index)
        out.mkdir()
        assert write_monitor(out, rows, env_id).read_bytes() == (folder / MONITOR_FILE).read_bytes(), folder
        rewritten, committed = np.load(write_evaluations(out, rows)), np.load(folder / EVALUATIONS_FILE)
        assert sorted(rewritten) == sorted(committed), folder
        for key in committed:
            assert rewritten[key].dtype == committed[key].dtype, (folder, key)
            np.testing.assert_array_equal(rewritten[key], committed[key], err_msg=str(folder))
