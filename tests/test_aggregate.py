"""The rliable aggregate of the reports (:mod:`a2d_experiments.aggregate`), on synthetic run folders whose
normalised scores are known."""

import csv
from pathlib import Path

import numpy as np
import pytest

from a2d_experiments import storage
from a2d_experiments.aggregate import TAUS, aggregate, score_matrices, write_aggregate
from a2d_experiments.plots import gridworld_normaliser

pytest.importorskip("rliable")

#: Final returns per (env, method): A2D at the POMDP optimum, AIL at blind imitation, give or take a seed's noise
FINALS = {
    ("TigerDoor", "a2d_image"): [2.0, 2.0, 2.0, 1.4],
    ("TigerDoor", "ail"): [-54.0, -54.0, -48.0],
    ("FrozenLake", "a2d_image"): [4.0, 4.0, 4.0],
    ("FrozenLake", "ail"): [-240.0 / 9.0] * 3,
}


def _run(results: Path, env: str, method: str, seed: int, final: float) -> None:
    partial = storage.partial_folder(results / env / method / f"seed_{seed}")
    partial.mkdir(parents=True)
    with open(partial / storage.PROGRESS_FILE, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(["interactions", "trainee_return", "wall_clock_s"])
        writer.writerow([1000, final, 1.0])
    storage.commit_run(partial, results / env / method / f"seed_{seed}", {"final_trainee_return": final})


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> list[dict]:
    results = tmp_path_factory.mktemp("results")
    for (env, method), finals in FINALS.items():
        for seed, final in enumerate(finals):
            _run(results, env, method, seed, final)
    return storage.read_runs(results)


def test_scores_are_normalised_by_blind_imitation_and_the_mdp_optimum(runs):
    assert gridworld_normaliser("TigerDoor") == (-54.0, 6.0)
    assert gridworld_normaliser("NotAGridworld") is None
    scores = score_matrices(runs, gridworld_normaliser, "final_trainee_return")
    assert scores["ail"]["FrozenLake"] == pytest.approx([0.0] * 3)
    # The POMDP optimum: (2 + 54) / 60 on Tiger Door, (4 + 26.67) / 37.33 on Frozen Lake
    assert scores["a2d_image"]["TigerDoor"][:3] == pytest.approx([56 / 60] * 3)
    assert scores["a2d_image"]["FrozenLake"] == pytest.approx([(4 + 240 / 9) / (96 / 9 + 240 / 9)] * 3)


def test_iqm_intervals_and_profiles(runs):
    scores = score_matrices(runs, gridworld_normaliser, "final_trainee_return")
    iqm, iqm_ci, profiles, profile_cis = aggregate(scores, reps=200)
    # A2D: 3 seeds per env (Tiger Door's fourth is cut), all at the POMDP optimum
    pomdp = sorted([56 / 60, (4 + 240 / 9) / (96 / 9 + 240 / 9)])
    assert pomdp[0] <= iqm["a2d_image"][0] <= pomdp[1]
    assert iqm_ci["a2d_image"][0, 0] <= iqm["a2d_image"][0] <= iqm_ci["a2d_image"][1, 0]
    assert iqm["ail"][0] == pytest.approx(0.0, abs=0.05) and iqm_ci["ail"][1, 0] < 0.2
    half = int(np.argmin(np.abs(TAUS - 0.5)))
    assert profiles["a2d_image"][half] == 1.0 and profiles["ail"][half] == 0.0
    assert profile_cis["ail"].shape == (2, len(TAUS))


def test_intervals_do_not_depend_on_numpys_global_generator():
    # rliable resamples with NumPy's global generator: whatever drew from it before, a report is the same
    spread = np.linspace(0.0, 1.0, 8)
    scores = {"method": {"one": spread, "two": spread[::-1] ** 2}}
    intervals = []
    for state in (1, 2):
        np.random.seed(state)
        np.random.random(state)
        _, iqm_ci, _, profile_cis = aggregate(scores, reps=200)
        intervals.append((iqm_ci["method"], profile_cis["method"]))
    np.testing.assert_array_equal(intervals[0][0], intervals[1][0])
    np.testing.assert_array_equal(intervals[0][1], intervals[1][1])


def test_write_aggregate(runs, tmp_path):
    files, lines = write_aggregate(
        runs, gridworld_normaliser, tmp_path, "gridworld", labels={"a2d_image": "A2D (image)", "ail": "AIL"}, reps=200
    )
    assert files == [tmp_path / "gridworld_aggregate.png"] and files[0].stat().st_size > 10_000
    rows = [line for line in lines if line.startswith("| A2D (image)") or line.startswith("| AIL")]
    assert len(rows) == 2 and rows[0].endswith("| 2 | 6 |")  # two envs, 3 seeds each
    # Nothing to normalise: no figure
    assert write_aggregate(runs, lambda env: None, tmp_path, "none") == ([], [])
