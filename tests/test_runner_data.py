"""The runner's data is evidence: a run folder is read only after its files are checked, and a damaged one is
named (the file, the line, what is wrong), never drawn, and trained again; every file is written atomically.

The run folders here are written directly (no training), so that each test takes well under a second or two.
"""

import csv
import errno
import functools
import json
import math
import os
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import a2d_envs  # noqa: F401  (registers the ids)
from a2d_experiments import FAMILIES, runner, storage, training, zoo_logs
from a2d_experiments.cli import main
from a2d_experiments.families import DRIVING_RETURNS, GRIDWORLD_RETURNS
from a2d_experiments.provenance import provenance
from a2d_experiments.runner import PROGRESS_COLUMNS, RunSpec, execute, resolve

#: One PPO iteration of 8 envs x 256 steps (as tests/test_runner_faults.py trains its tiny runs)
TINY = ["--budget", "2048", "--expert-budget", "1024", "--eval-freq", "1024", "--eval-interactions", "800"]
TINY += ["--final-eval-episodes", "10", "--set", "n_epochs=2"]
TIGER_DOOR = (-300.0, 6.0)


def progress_row(interactions: float, trainee_return: float, **columns: float) -> dict[str, float]:
    """A row of ``progress.csv`` as a PPO run on Tiger Door writes it."""
    row = dict.fromkeys(PROGRESS_COLUMNS, math.nan)
    row.update(
        interactions=interactions,
        own_interactions=interactions,
        trainee_return=trainee_return,
        trainee_return_se=0.5,
        trainee_episodes=40,
        deterministic_return=trainee_return,
        wall_clock_s=interactions / 1000,
        train_wall_clock_s=interactions / 2000,
    )
    row.update(columns)
    return row


def write_progress(path: Path, rows: list[dict[str, float]]) -> None:
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(PROGRESS_COLUMNS)
        writer.writerows([[row[column] for column in PROGRESS_COLUMNS] for row in rows])


@functools.cache
def todays_record(suite: str, env: str, method: str, overrides: tuple = ()) -> str:
    """What a run made today records of its hyperparameters and provenance (JSON: each run gets a copy)."""
    return json.dumps({**resolve(suite, env, method, overrides).record(), "provenance": provenance()})


def write_run(
    spec: RunSpec, final: float = 2.0, rows: list[dict[str, float]] | None = None, commit: bool = False, **result
) -> Path:
    """A finished run of ``spec``, as the runner commits it: written in place (``commit=False``: so that data no
    run can produce can be written too) or through :func:`a2d_experiments.storage.commit_run`."""
    rows = rows if rows is not None else [progress_row(0, -54.0), progress_row(2048, final)]
    record = {
        "final_trainee_return": final,
        "final_trainee_return_se": 0.1,
        "final_trainee_episodes": 10,
        "final_deterministic_return": final,
        "final_expert_return": math.nan,
        "interactions": rows[-1]["interactions"],
        "own_interactions": rows[-1]["own_interactions"],
        "offset": 0,
        "wall_clock_s": 3.0,
        "spec": asdict(spec),
        **json.loads(todays_record(spec.suite, spec.env, spec.method, spec.overrides)),
        **result,
    }
    folder = storage.partial_folder(spec.folder) if commit else spec.folder
    folder.mkdir(parents=True)
    write_progress(folder / storage.PROGRESS_FILE, rows)
    if commit:
        storage.commit_run(folder, spec.folder, record)
    else:
        record["progress"] = storage.file_digest(folder / storage.PROGRESS_FILE)
        (folder / storage.RESULT_FILE).write_text(json.dumps(record, indent=1))
    return spec.folder


def tiger_door(out: Path, seed: int, method: str = "rl_compact") -> RunSpec:
    return RunSpec("TigerDoor", method, seed, 2048, str(out))


def tiny_specs(out: Path, seeds: int) -> list[RunSpec]:
    argv = ["--env", "TigerDoor", "--methods", "rl_compact", "--seeds", str(seeds), "--out", str(out), *TINY]
    return runner.plan_runs(runner.run_parser().parse_args(argv))


def rewrite_result(folder: Path, **changes) -> None:
    path = folder / storage.RESULT_FILE
    result = json.loads(path.read_text())
    result.update(changes)
    path.write_text(json.dumps(result))


def rewrite_progress(folder: Path, rows: list[dict[str, float]]) -> None:
    """Replace a run's progress and record it in its result, as a commit would: only the values are wrong."""
    write_progress(folder / storage.PROGRESS_FILE, rows)
    rewrite_result(folder, progress=storage.file_digest(folder / storage.PROGRESS_FILE))


# ----- a bad number names the file and the line -----


def test_a_bad_number_in_a_progress_file_names_the_file_and_the_line(tmp_path):
    path = tmp_path / "progress.csv"
    path.write_text("interactions,trainee_return\n0,1.5\n1024,abc\n2048,2.0\n")
    with pytest.raises(ValueError) as error:
        storage.progress_rows(path)
    assert str(error.value) == f"{path}: line 3, column trainee_return: 'abc' is not a number"
    path.write_text("interactions,trainee_return\n0,1.5\n\n1024,1.0\n2048\n")  # a blank line, then a cut row
    with pytest.raises(ValueError, match=r"progress\.csv: line 5: 1 values, but the header names 2$"):
        storage.progress_rows(path)
    path.write_bytes(b"interactions,trainee_return\n0,1.5\n1024,\xff\n")
    with pytest.raises(ValueError, match=r"progress\.csv: line 3: not UTF-8 text"):
        storage.progress_rows(path)


# ----- what makes a run damaged -----

#: (how a sound Tiger Door run with rows at 0 and 2048 interactions is damaged, what its damage names)
DAMAGE = {
    "result.json cut short": (
        lambda folder: (folder / "result.json").write_text('{"final_trainee_return": 2.0, "spe'),
        "result.json: not JSON (Unterminated string starting at: line 1 column 31 (char 30))",
    ),
    "result.json not an object": (
        lambda folder: (folder / "result.json").write_text("[2.0]"),
        "result.json: not a JSON object but a list",
    ),
    "a bad number in progress.csv": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0), progress_row(2048, 2.0, beta="x")]),
        "progress.csv: line 3, column beta: 'x' is not a number",
    ),
    "progress.csv deleted": (
        lambda folder: (folder / "progress.csv").unlink(),
        "progress.csv is missing (result.json records 2 rows)",
    ),
    "progress.csv changed": (
        lambda folder: write_progress(folder / "progress.csv", [progress_row(0, -54.0), progress_row(2048, 6.0)]),
        "progress.csv is not the one result.json records (2 rows, SHA-256 ",
    ),
    "a digest that is none": (
        lambda folder: rewrite_result(folder, progress={"rows": 2, "sha256": None}),
        "result.json: progress is {'rows': 2, 'sha256': None}, not the digest of a progress file",
    ),
    "progress.csv emptied": (
        lambda folder: rewrite_progress(folder, []),
        "progress.csv has no rows",
    ),
    "a return above the env's highest": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0), progress_row(2048, 6.5)]),
        "progress.csv: line 3, column trainee_return: 6.5 is above 6, the highest return an episode of TigerDoor "
        "can have",
    ),
    "a return below the env's lowest": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0, expert_return=-301.0), progress_row(2048, 2)]),
        "progress.csv: line 2, column expert_return: -301 is below -300, the lowest return an episode of TigerDoor",
    ),
    "a final return above the env's highest": (
        lambda folder: rewrite_result(folder, final_trainee_return=7.25),
        "result.json: final_trainee_return: 7.25 is above 6, the highest return",
    ),
    "interactions that drop": (
        lambda folder: rewrite_progress(
            folder, [progress_row(0, -54.0), progress_row(2048, 1.0), progress_row(1024, 2.0, wall_clock_s=9)]
        ),
        "progress.csv: line 4, column interactions: 1024 is below 2048 on line 3 (it only grows)",
    ),
    "negative interactions": (
        lambda folder: rewrite_progress(folder, [progress_row(-2048, -54.0), progress_row(2048, 2.0)]),
        "progress.csv: line 2, column interactions: -2048 is negative",
    ),
    "negative interactions in result.json": (
        lambda folder: rewrite_result(folder, own_interactions=-1),
        "result.json: own_interactions is -1, negative",
    ),
    "an infinity": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0), progress_row(2048, 2.0, divergence=math.inf)]),
        "progress.csv: line 3, column divergence: inf is not a finite number",
    ),
    "an infinite final return": (
        lambda folder: rewrite_result(folder, final_deterministic_return=-math.inf),
        "result.json: final_deterministic_return is -inf, not a finite number",
    ),
    "a NaN count": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0), progress_row(math.nan, 2.0)]),
        "progress.csv: line 3, column interactions: nan is not a count",
    ),
    "a return without episodes": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0), progress_row(2048, 2.0, trainee_episodes=0)]),
        "progress.csv: line 3, column trainee_return: 2 over no episode",
    ),
    "a beta outside [0, 1]": (
        lambda folder: rewrite_progress(folder, [progress_row(0, -54.0), progress_row(2048, 2.0, beta=1.5)]),
        "progress.csv: line 3, column beta: 1.5 is outside [0, 1]",
    ),
}


@pytest.mark.parametrize("damage", list(DAMAGE))
def test_a_damaged_run_is_named_and_never_read_as_a_run(tmp_path, capsys, damage):
    damage_run, message = DAMAGE[damage]
    write_run(tiger_door(tmp_path, 0))
    folder = write_run(tiger_door(tmp_path, 1))
    assert [run["seed"] for run in storage.read_runs(tmp_path)] == ["seed_0", "seed_1"]
    damage_run(folder)
    # The run is left out of what the report and zoo-view read, and named with what is wrong, without a traceback
    assert [run["seed"] for run in storage.read_runs(tmp_path)] == ["seed_0"]
    assert f"Damaged run, left out: {folder}: " in capsys.readouterr().err
    _, [damaged] = storage.scan_runs(tmp_path)
    assert damaged.folder == folder and not damaged.attempt
    assert any(problem.startswith(message) for problem in damaged.problems), damaged.problems
    # The runner counts it as unfinished
    assert tiger_door(tmp_path, 1).finished and tiger_door(tmp_path, 1).damage() == damaged.problems
    assert not tiger_door(tmp_path, 1).sound and tiger_door(tmp_path, 0).sound


def test_sound_runs_are_not_damaged(tmp_path):
    """What runs do produce: NaN where an evaluation completed no episode or a column does not apply, returns at
    the env's bounds, interactions that stay the same between two rows."""
    rows = [
        progress_row(0, -300.0, deterministic_return=math.nan, trainee_return_se=math.nan, trainee_episodes=1),
        progress_row(1024, math.nan, trainee_return_se=math.nan, trainee_episodes=0, deterministic_return=6.0),
        progress_row(1024, 6.0, expert_return=6.0, divergence=0.0, beta=1.0),
        progress_row(2048, 2.0, divergence=-1e-9, beta=0.0),
    ]
    folder = write_run(tiger_door(tmp_path, 0), rows=rows, final_expert_return=math.nan, final_beta=math.nan)
    assert storage.check_run(folder)[2] == []
    assert len(storage.read_runs(tmp_path)) == 1


def test_the_bounds_are_each_suites_envs(tmp_path):
    # The external suite's return ranges: CartPole's episodes pay at most 500
    cartpole = RunSpec("CartPole-HiddenVelocity", "ppo_view", 0, 4096, str(tmp_path), suite="external")
    write_run(cartpole, final=500.0, rows=[progress_row(0, 20.0), progress_row(4096, 500.0)])
    assert cartpole.sound
    rewrite_result(cartpole.folder, final_trainee_return=501.0)
    assert cartpole.damage() == [
        "result.json: final_trainee_return: 501 is above 500, the highest return an episode of "
        "CartPole-HiddenVelocity can have"
    ]
    # The driving scenario's metrics: its returns and percentages
    driving = RunSpec("OccludedPedestrian", "rl_mdp", 0, 4096, str(tmp_path), suite="driving")
    metrics = {"return": 40.0, "waypoints_pct": 100.0, "child_collision_pct": math.nan, "route_completion_pct": 90.0}
    write_run(driving, final=40.0, rows=[progress_row(0, -20.0), progress_row(4096, 40.0)], driving={
        "deterministic": {**metrics, "child_episodes": 0}, "stochastic": {**metrics, "child_episodes": 0}
    })  # fmt: skip
    assert driving.sound
    rewrite_result(
        driving.folder,
        driving={"deterministic": {**metrics, "return": 95.0}, "stochastic": {**metrics, "waypoints_pct": 101}},
    )
    assert driving.damage() == [
        "result.json: driving.deterministic.return: 95 is above 90, the highest return an episode of "
        "OccludedPedestrian can have",
        "result.json: driving.stochastic.waypoints_pct is 101, outside [0, 100]",
    ]


def test_return_bounds_are_the_envs_own():
    """The bounds the checks use are the envs' own: a gridworld episode costs 2 a step for at most ``max_steps``
    steps and the hazard 100 more, and pays 20 at the goal after the fewest moves that reach it in some layout
    (those the MDP expert takes); a driving step pays at most 1 and the episode at most one penalty."""
    from a2d_envs.gridworlds import HAZARD_REWARD, STEP_REWARD, shortest_path_actions

    gridworlds = {name: config.possible_returns for name, config in FAMILIES["gridworld"].envs.items()}
    assert gridworlds == GRIDWORLD_RETURNS
    gridworlds["TigerDoorMemory"] = FAMILIES["memory"].envs["TigerDoorMemory"].possible_returns
    for name, (low, high) in gridworlds.items():
        env = gym.make(f"a2d_envs/{name}-v0").unwrapped
        assert low == STEP_REWARD * env.max_steps + HAZARD_REWARD
        best = -math.inf
        for seed in range(20):
            env.reset(seed=seed)
            actions, total, done = shortest_path_actions(env), 0.0, False
            while not done:
                _, reward, terminated, truncated, _ = env.step(actions[env.agent])
                total, done = total + reward, terminated or truncated
            best = max(best, total)
        assert high == best >= env.mdp_optimum
    pytest.importorskip("highway_env")
    for family in ("driving", "memory_driving"):
        for config in FAMILIES[family].envs.values():
            assert config.possible_returns == DRIVING_RETURNS
            env = gym.make(config.env_id).unwrapped
            assert DRIVING_RETURNS == (-max(env.collision_penalty, env.offroad_penalty), env.max_steps)


# ----- the report lists damaged runs and leaves them out -----


def test_the_report_lists_damaged_runs_and_leaves_them_out(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("a2d_experiments.aggregate.BOOTSTRAP_REPS", 100)
    results = tmp_path / "results"
    write_run(tiger_door(results, 0), final=2.0)
    write_run(tiger_door(results, 1), final=1.75)
    damaged = {
        2: ("result.json cut short", "result.json: not JSON"),
        3: ("progress.csv deleted", "progress.csv is missing (result.json records 2 rows)"),
        4: ("a return above the env's highest", "progress.csv: line 3, column trainee_return: 6.5 is above 6"),
    }
    for seed, (damage, _) in damaged.items():
        DAMAGE[damage][0](write_run(tiger_door(results, seed), final=-5.0))
    out = tmp_path / "report"
    files = main(["report", "--suite", "gridworld", "--results", str(results), "--out", str(out)])
    errors = capsys.readouterr().err
    table = (out / "gridworld.md").read_text()
    assert out / "gridworld.md" in files and (out / "gridworld_TigerDoor.png").is_file()
    assert "**3 run(s) are damaged** and left out of every table and figure" in table
    for seed, (_, message) in damaged.items():
        assert f"Damaged run, left out of the report: {results}/TigerDoor/rl_compact/seed_{seed}: {message}" in errors
        assert f"- `TigerDoor/rl_compact/seed_{seed}`: {message}" in table
    # Only the two sound runs are in the table: their final returns, two seeds
    row = next(line for line in table.splitlines() if line.startswith("| TigerDoor | RL (Compact) |"))
    assert "| 2.00, 1.75 |" in row and "| 2/2 (≥ 1.7) |" in row and "-5.00" not in row
    # zoo-view lays out the sound runs alone, and names the others
    view = main(["zoo-view", "--results", str(results), "--out", str(tmp_path / "view")])
    assert len(view) == 2 and "Damaged run, left out of the view" in capsys.readouterr().err
    # With no sound run left, the report says why instead of drawing nothing
    for seed in (0, 1):
        (results / "TigerDoor" / "rl_compact" / f"seed_{seed}" / "result.json").write_text("")
    with pytest.raises(SystemExit, match="5 damaged run"):
        main(["report", "--suite", "gridworld", "--results", str(results), "--out", str(out)])


# ----- the runner redoes damaged runs -----


def fake_train(spec: RunSpec, expert_only: bool = False) -> dict:
    """Train ``spec`` as the runner does, in an instant: an attempt folder, committed whole."""
    storage.clear_attempt(spec.folder)
    write_run(spec, final=1.5, commit=True, by="the rerun")
    return json.loads((spec.folder / "result.json").read_text())


def test_the_runner_moves_damaged_runs_aside_and_trains_them_again(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(training, "train", fake_train)
    specs = tiny_specs(tmp_path, seeds=4)
    for spec in specs:
        write_run(spec, commit=True)
    damages = ["result.json cut short", "progress.csv deleted", "a return above the env's highest"]
    before = {}
    for spec, damage in zip(specs, damages, strict=False):
        DAMAGE[damage][0](spec.folder)
        before[spec.seed] = {path.name: path.read_bytes() for path in spec.folder.iterdir()}
    sound = {path.name: path.read_bytes() for path in specs[3].folder.iterdir()}
    capsys.readouterr()
    counts = main(
        ["run", "--env", "TigerDoor", "--methods", "rl_compact", "--seeds", "4", "--out", str(tmp_path), *TINY]
    )
    output = capsys.readouterr().out
    assert counts["trained"] == 3 and counts["damaged"] == 3 and counts["skipped"] == 1
    assert (
        ": trained 3, 1 finished before, 0 finished by another command meanwhile, 3 damaged finished run(s) " in output
    )
    for spec, damage in zip(specs, damages, strict=False):
        # Said, with what was wrong and where the run went; kept there as it was; trained again
        [aside] = spec.folder.parent.glob(f"seed_{spec.seed}.damaged-*")
        assert f"{spec.folder} is damaged ({DAMAGE[damage][1][:20]}" in output
        assert f"): moved it aside to {aside.name}, to train it again" in output
        assert {path.name: path.read_bytes() for path in aside.iterdir()} == before[spec.seed]
        assert spec.sound and json.loads((spec.folder / "result.json").read_text())["by"] == "the rerun"
    assert {path.name: path.read_bytes() for path in specs[3].folder.iterdir()} == sound
    # A run set aside is no run of the report's
    assert [run["seed"] for run in storage.read_runs(tmp_path)] == ["seed_0", "seed_1", "seed_2", "seed_3"]


def test_a_run_damaged_after_planning_is_trained_under_its_lock(tmp_path, monkeypatch):
    monkeypatch.setattr(training, "train", fake_train)
    [spec] = tiny_specs(tmp_path, seeds=1)
    write_run(spec, commit=True)
    assert execute(spec).status == "finished"
    (spec.folder / "progress.csv").unlink()
    outcome = execute(spec)
    assert outcome.status == "trained" and outcome.result["by"] == "the rerun" and spec.sound
    assert len(list(spec.folder.parent.glob("seed_0.damaged-*"))) == 1


def test_a_commit_refuses_data_no_run_can_produce(tmp_path):
    spec = tiger_door(tmp_path, 0)
    rows = [progress_row(2048, -54.0), progress_row(1024, 2.0)]
    with pytest.raises(RuntimeError, match="line 3, column interactions: 1024 is below 2048 on line 2") as error:
        write_run(spec, rows=rows, commit=True)
    assert isinstance(error.value, storage.DamagedRun) and "not committed" in str(error.value)
    assert not spec.folder.exists() and (storage.partial_folder(spec.folder) / "result.json").is_file()


# ----- every file is written atomically -----


def test_atomic_write_leaves_the_former_file_when_a_write_fails(tmp_path):
    path = tmp_path / "result.json"
    storage.write_json(path, {"final_trainee_return": 2.0})
    former = path.read_bytes()
    # json.dump writes the first keys before it meets the one it cannot write
    with pytest.raises(TypeError, match="not JSON serializable"):
        storage.write_json(path, {"final_trainee_return": 3.0, "model": object()})
    assert path.read_bytes() == former
    with pytest.raises(OSError, match="No space left"), storage.atomic_write(path) as file:
        file.write('{"final_trainee_return": ')
        raise OSError(errno.ENOSPC, "No space left on device")
    assert path.read_bytes() == former
    assert sorted(tmp_path.iterdir()) == [path]  # no temporary file left


def test_the_zoo_files_are_left_whole_when_a_write_fails(tmp_path, monkeypatch):
    rows = [progress_row(0, -54.0), progress_row(2048, 2.0)]
    written = zoo_logs.write_run_logs(tmp_path, rows, "a2d_envs/TigerDoor-v0")
    former = {path.name: path.read_bytes() for path in written}

    def savez_cut_short(file, **arrays):
        Path(file).write_bytes(b"PK\x03\x04 cut short")
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savez", savez_cut_short)
    with pytest.raises(OSError, match="No space left"):
        zoo_logs.write_evaluations(tmp_path, rows)
    # A count that is not a number stops the monitor file after its header
    with pytest.raises(ValueError, match="cannot convert float NaN to integer"):
        zoo_logs.write_monitor(tmp_path, [progress_row(0, -54.0), progress_row(math.nan, 2.0)])
    assert {path.name: path.read_bytes() for path in tmp_path.iterdir()} == former


@pytest.fixture
def replaced(monkeypatch) -> list[tuple[Path, Path]]:
    """Every ``os.replace(source, target)`` made while the test runs."""
    calls: list[tuple[Path, Path]] = []
    real = os.replace

    def spy(source, target):
        calls.append((Path(source), Path(target)))
        real(source, target)

    monkeypatch.setattr(os, "replace", spy)
    return calls


def assert_written_atomically(
    folder: Path, replaced: list[tuple[Path, Path]], written_in: Path | None = None, but: tuple[str, ...] = ()
) -> None:
    """Every file in ``folder`` (but those named) was renamed into place from a hidden temporary file beside it,
    in ``written_in`` (the attempt's folder of a committed run; default ``folder``)."""
    written_in = folder if written_in is None else written_in
    targets = {target: source for source, target in replaced}
    files = [path for path in folder.iterdir() if path.is_file() and path.name not in but]
    assert files
    for path in files:
        target = written_in / path.name
        assert target in targets, f"{path.name} was not written atomically"
        assert targets[target].parent == written_in and targets[target].name.startswith(f".{path.stem}.")


def test_the_report_and_a_commit_write_every_file_atomically(tmp_path, replaced, monkeypatch):
    monkeypatch.setattr("a2d_experiments.aggregate.BOOTSTRAP_REPS", 100)
    results = tmp_path / "results"
    folder = write_run(tiger_door(results, 0), commit=True)
    assert {"result.json", "evaluations.npz", "monitor.csv"} <= {path.name for path in folder.iterdir()}
    # (progress.csv is this test's; a run's own is test_a_training_run_writes_every_file_atomically's)
    assert_written_atomically(folder, replaced, storage.partial_folder(folder), but=("progress.csv",))
    main(["report", "--suite", "gridworld", "--results", str(results), "--out", str(tmp_path / "report")])
    assert {path.name for path in (tmp_path / "report").iterdir()} >= {"gridworld.md", "gridworld_TigerDoor.png"}
    assert_written_atomically(tmp_path / "report", replaced)
    view = main(["zoo-view", "--results", str(results), "--out", str(tmp_path / "view")])
    assert_written_atomically(view[0], replaced)


@pytest.mark.slow
def test_a_training_run_writes_every_file_atomically(tmp_path, replaced):
    """An RL (MDP) run that saves the expert of the gridworld's AIL: its progress, result, logs and the expert."""
    [spec, _] = runner.plan_runs(
        runner.run_parser().parse_args(
            ["--env", "TigerDoor", "--methods", "ail", "--out", str(tmp_path), *TINY[: TINY.index("--set")]]
        )
    )
    assert spec.saves_expert
    assert execute(spec).status == "trained" and spec.sound
    assert_written_atomically(spec.folder, replaced, storage.partial_folder(spec.folder))
    assert {path.name for path in spec.expert_folder.iterdir()} == {"expert.zip", "expert.json"}
    assert_written_atomically(spec.expert_folder, replaced, storage.partial_folder(spec.expert_folder))
    # progress.csv was rewritten whole at each evaluation
    progress = spec.folder / "progress.csv"
    rewrites = [source for source, target in replaced if target.name == "progress.csv"]
    assert len(rewrites) == 1 + len(storage.progress_rows(progress))


def test_a_progress_file_keeps_its_format(tmp_path):
    """``progress.csv`` as every committed run has it: the columns in their order, ``csv``'s ``\\r\\n`` line ends,
    numbers as Python writes them (its SHA-256 is recorded, so a change of format would make new runs' files
    differ from the committed ones')."""
    path = tmp_path / storage.PROGRESS_FILE
    storage.write_progress(path, [[0, 0, -54.0, math.nan, 20, 1.5, math.nan, math.nan, math.nan, 0.25, 0.25]])
    header = ",".join(PROGRESS_COLUMNS)
    assert path.read_bytes() == f"{header}\r\n0,0,-54.0,nan,20,1.5,nan,nan,nan,0.25,0.25\r\n".encode()
    repo = Path(__file__).resolve().parent.parent
    committed = sorted(repo.glob("results/gridworld/TigerDoor/*/seed_0/progress.csv"))
    for other in committed:
        assert other.read_bytes().startswith(f"{header}\r\n".encode()), other


# ----- suites scored from the random policy to the oracle -----


def test_the_control_report_scores_returns_from_the_random_policy_to_the_oracle(tmp_path, monkeypatch):
    """On a suite whose best return is not known, 0 is the random policy's mean return (from
    ``benchmarks/random_returns.py``'s file) and 1 the oracle's median final return: the table's A2D-versus-baseline
    gap and the aggregate are in those units, and without the file the aggregate is left out, saying why."""
    pytest.importorskip("mujoco")
    monkeypatch.setattr("a2d_experiments.aggregate.BOOTSTRAP_REPS", 100)
    results = tmp_path / "results"
    finals = {"rl_mdp": (1000.0, 1200.0, 1100.0), "a2d": (500.0, 600.0, 550.0), "ppo_view": (300.0, 400.0, 350.0)}
    for method, returns in finals.items():
        for seed, final in enumerate(returns):
            rows = [progress_row(0, 10.0), progress_row(51_200, final / 2), progress_row(102_400, final)]
            write_run(RunSpec("HopperP", method, seed, 102_400, str(results), suite="control"), final, rows)
    random_file = tmp_path / "random_returns.json"
    measured = {"suite": "control", "env": "HopperP", "env_id": "a2d_envs/HopperP-v0", "mean_return": 100.0}
    random_file.write_text(json.dumps({"rows": [measured]}))
    out = tmp_path / "report"
    argv = ["report", "--suite", "control", "--results", str(results), "--out", str(out)]
    main([*argv, "--random-returns", str(random_file)])
    table = (out / "control.md").read_text()
    assert "normalised from the random policy's 100 to the oracle's median 1.1e+03" in table
    # (550 - 350) / (1100 - 100)
    assert "A2D (4 frames) − PPO (view, 4 frames), medians: +0.200 of the random-to-oracle span" in table
    # IQM of A2D's scores (400, 450, 500) / 1000 and the oracle's (0.9, 1.0, 1.1): each method's middle seed
    aggregate = {line.split(" | ")[0]: line for line in table.splitlines() if line.startswith("| ")}
    assert aggregate["| A2D (4 frames)"].startswith("| A2D (4 frames) | 0.45 |")
    assert aggregate["| RL (MDP, oracle)"].startswith("| RL (MDP, oracle) | 1.00 |")
    # Wall-clock to 90 % of the best median (1100): the oracle's seeds reach it at their last evaluation
    row = next(line for line in table.splitlines() if line.startswith("| RL (MDP, oracle) | 3 |"))
    assert "| 51 | 3 |" in row  # train_wall_clock_s of the row at 102,400 interactions, and the run's wall-clock
    main([*argv, "--random-returns", str(tmp_path / "missing.json")])
    table = (out / "control.md").read_text()
    assert "not normalised: the random policy's return is missing (python benchmarks/random_returns.py)" in table
    assert "## Aggregate" not in table
    # A file measured on another registration of the env is refused, as is one that is not such a file at all
    random_file.write_text(json.dumps({"rows": [{**measured, "env_id": "a2d_envs/HopperP-Noise0.1-v0"}]}))
    with pytest.raises(SystemExit, match="measured on other ids than the control suite's: HopperP"):
        main([*argv, "--random-returns", str(random_file)])
    random_file.write_text("[1, 2]")
    with pytest.raises(SystemExit, match="write it again with python benchmarks/random_returns"):
        main([*argv, "--random-returns", str(random_file)])


def test_the_committed_random_returns_cover_every_env_they_normalise():
    """``results/benchmarks/random_returns.json`` has a row for every env of the suites scored from the random
    policy, measured on today's id, with its provenance; the popgym suite's tasks are the registered ones."""
    from a2d_envs.popgym_tasks import POPGYM_TASKS
    from a2d_experiments.families import POPGYM_SUITE_TASKS
    from a2d_experiments.scales import RANDOM_RETURNS_FILE, read_random_returns

    path = Path(__file__).resolve().parent.parent / RANDOM_RETURNS_FILE
    record = json.loads(path.read_text())
    assert record["provenance"]["git_commit"] and "versions" in record["provenance"]
    for name, family in FAMILIES.items():
        if family.normalisation == "random_oracle":
            returns = read_random_returns(path, name)
            assert sorted(returns) == sorted(family.envs), name
            assert all(math.isfinite(value) for value in returns.values())
    assert set(POPGYM_SUITE_TASKS) <= set(POPGYM_TASKS)


def test_the_console_script_runs_the_command_line(monkeypatch, capsys):
    """``sb3-a2d-experiments`` is :func:`a2d_experiments.cli.main` without its return value, which a console
    script would hand to ``sys.exit`` as a failure; a bad command still exits non-zero."""
    from a2d_experiments.cli import console_main

    monkeypatch.setattr("sys.argv", ["sb3-a2d-experiments", "--help"])
    assert console_main() is None
    assert "run" in capsys.readouterr().out
    monkeypatch.setattr("sys.argv", ["sb3-a2d-experiments", "nothing"])
    with pytest.raises(SystemExit, match="expected run, report or zoo-view, got nothing"):
        console_main()
