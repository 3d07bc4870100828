"""The experiment runner end to end on tiny budgets, its families' data, the reports, cloning and evaluation."""

import csv
import importlib.util
import json
import shutil

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from a2d_experiments import FAMILIES, storage
from a2d_experiments.cli import main
from a2d_experiments.cloning import clone_into_policy, clone_privileged_driver, collect_labelled_states
from a2d_experiments.evaluation import evaluate_returns
from a2d_experiments.families import EXTERNAL, PENDULUM_MIN_RETURN
from a2d_experiments.gridworld import main as gridworld_main
from a2d_experiments.plots import paper_claim, read_runs
from a2d_experiments.pre_enc import PretrainedStateEncoder, pretrain_state_encoder
from a2d_experiments.provenance import jsonable
from a2d_experiments.report import driving_table, external_table
from a2d_experiments.runner import (
    PROGRESS_COLUMNS,
    RunSpec,
    comparable,
    default_budget,
    differing_hyperparams,
    plan_runs,
    resolve,
    run,
    run_parser,
)
from a2d_experiments.summaries import median_first_reaching

TINY = ["--budget", "2048", "--expert-budget", "1024", "--eval-freq", "1024", "--eval-interactions", "1600"]
# A2DTRPO (the gridworlds' A2D and AIL) fits its critics for n_critic_updates epochs
TINY += ["--final-eval-episodes", "20", "--set", "n_critic_updates=2"]


# The runner trains with one torch thread; a test that changes the count gets it back
pytestmark = pytest.mark.usefixtures("one_torch_thread")


def read_progress(folder):
    with open(folder / "progress.csv") as file:
        return list(csv.DictReader(file))


@pytest.mark.slow
def test_runner_trains_resumes_and_reports(tmp_path, capsys):
    out = tmp_path / "results"
    main(["run", "--env", "TigerDoor", "--methods", "a2d_compact,ail", "--workers", "2", "--out", str(out), *TINY])
    # AIL needs the RL (MDP) expert of the same env and seed: the runner added that run
    runs = {folder.parent.name: folder for folder in out.glob("TigerDoor/*/seed_0")}
    assert set(runs) == {"rl_mdp", "ail@n_critic_updates=2", "a2d_compact@n_critic_updates=2"}
    assert not list(out.glob("**/*.partial"))
    for _name, folder in runs.items():
        rows = read_progress(folder)
        assert list(rows[0]) == list(PROGRESS_COLUMNS)
        own = [int(row["own_interactions"]) for row in rows]
        assert own[0] == 0 and own[-1] == 2048 and own == sorted(own)
        assert all(-300 <= float(row["trainee_return"]) <= 6 for row in rows)  # Tiger Door: 100 steps of -2, tiger -100
        # Training time leaves the evaluations out: it grows, and by less than the wall-clock
        train = [float(row["train_wall_clock_s"]) for row in rows]
        wall = [float(row["wall_clock_s"]) for row in rows]
        assert train == sorted(train) and all(t < w for t, w in zip(train, wall, strict=True))
        assert wall[-1] - train[-1] > wall[0] - train[0]  # every evaluation added its time
        result = json.loads((folder / "result.json").read_text())
        assert result["own_interactions"] == 2048 and result["final_trainee_episodes"] == 20
        assert result["progress"]["rows"] == len(rows)
    expert = storage.expert_folder(runs["rl_mdp"])
    assert (expert / "expert.zip").is_file()
    expert_interactions = json.loads((expert / "expert.json").read_text())["interactions"]
    assert expert_interactions == 2048  # the first rollout end at or past --expert-budget 1024 (8 envs x 256)
    ail = read_progress(runs["ail@n_critic_updates=2"])
    # AIL's curve starts where its expert's training ended; beta drops to 0 after the first iteration
    assert int(ail[0]["interactions"]) == expert_interactions
    assert float(ail[0]["beta"]) == 1.0 and float(ail[-1]["beta"]) == 0.0
    a2d = read_progress(runs["a2d_compact@n_critic_updates=2"])
    assert float(a2d[-1]["beta"]) == pytest.approx(0.8)  # one iteration of 2048 steps: beta x0.8
    assert np.isfinite(float(a2d[-1]["divergence"])) and np.isfinite(float(a2d[-1]["expert_return"]))

    # Resume, through the former command line: finished runs are skipped and left untouched
    stamps = {name: (folder / "result.json").stat().st_mtime_ns for name, folder in runs.items()}
    capsys.readouterr()
    gridworld_main(["--env", "TigerDoor", "--methods", "a2d_compact,ail", "--out", str(out), *TINY])
    assert "Skipping 3 finished run(s)" in capsys.readouterr().out
    assert stamps == {name: (folder / "result.json").stat().st_mtime_ns for name, folder in runs.items()}

    # A clone has the results but not the model files: a finished RL (MDP) run whose expert an unfinished AIL run
    # needs is rerun up to its expert, which comes out the same, and its results are left as they were
    weights = PPO.load(expert / "expert.zip").policy.state_dict()
    kept = {name: (runs["rl_mdp"] / name).read_bytes() for name in ("progress.csv", "result.json")}
    shutil.rmtree(expert)
    shutil.rmtree(runs["ail@n_critic_updates=2"])
    main(["run", "--env", "TigerDoor", "--methods", "ail", "--out", str(out), *TINY])
    assert "Remaking the expert of 1 finished RL (MDP) run(s)" in capsys.readouterr().out
    assert kept == {name: (runs["rl_mdp"] / name).read_bytes() for name in kept}
    remade = PPO.load(expert / "expert.zip").policy.state_dict()
    assert all(th.equal(weights[name], remade[name]) for name in weights)
    assert json.loads((expert / "expert.json").read_text())["interactions"] == expert_interactions
    assert (runs["ail@n_critic_updates=2"] / "result.json").is_file()

    # Finished runs made with other settings are not mixed into this command's runs
    with pytest.raises(SystemExit, match="was run with other settings \\(eval_freq 1024 there, 2048 asked\\)"):
        main(["run", "--env", "TigerDoor", "--methods", "ail", "--out", str(out), *TINY, "--eval-freq", "2048"])

    report = tmp_path / "report"
    gridworld_main(["plot", "--results", str(out), "--out", str(report)])
    assert (report / "gridworld_TigerDoor.png").stat().st_size > 10_000
    table = (report / "gridworld.md").read_text()
    for label in ("RL (MDP)", "AIL, n_critic_updates=2", "A2D (Compact), n_critic_updates=2"):
        assert f"| TigerDoor | {label} |" in table
    assert "stale" not in table.split("| stale runs |")[1]  # none of these runs is stale
    seconds = sum(json.loads((folder / "result.json").read_text())["wall_clock_s"] for folder in runs.values())
    assert f"one process per run): 0: {seconds / 60:.1f} min (3 runs)." in table
    provenance = json.loads((runs["rl_mdp"] / "result.json").read_text())["provenance"]
    made = f"`{provenance['git_commit'][:7]}`" + (" with uncommitted changes" if provenance["git_dirty"] else "")
    assert f"Made at: {made} (3 runs). Each run's" in table

    # A run in progress (no result.json yet) would cut its method's curves short: drawn only on request
    in_progress = storage.partial_folder(out / "TigerDoor" / "rl_mdp" / "seed_1")
    in_progress.mkdir()
    header, first_row = (runs["rl_mdp"] / "progress.csv").read_text().splitlines()[:2]
    (in_progress / "progress.csv").write_text(f"{header}\n{first_row}\n")
    assert [len(method_runs) for method_runs in read_runs(out).values()] == [1, 1, 1]
    assert len(read_runs(out, unfinished=True)[("TigerDoor", "rl_mdp")]) == 2


@pytest.mark.parametrize(
    "env, folder, claim",
    [
        ("TigerDoor2", "a2d_compact@gae_lambda=1.0@expert_divergence_coef=0.0", "fails (λ = 1)"),
        ("TigerDoor2", "a2d_compact@gae_lambda=0.25", "converges (λ < 1)"),
        ("TigerDoor2", "a2d_compact", "POMDP optimum (14)"),
        ("TigerDoor1", "a2d_compact@expert_divergence_coef=0.0", "fails (≈ −42) without use_q"),
        ("TigerDoor", "ail", "-54 (imitates the average expert)"),
    ],
)
def test_table_states_the_papers_claim(env, folder, claim):
    assert paper_claim(env, folder) == claim


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "--env", "Lava"], "Unknown env \\['Lava'\\] in the gridworld suite"),
        (["run", "--methods", "a2d,rl_mdp"], "Unknown method \\['a2d'\\]"),
        (["run", "--suite", "external", "--methods", "a2d_image"], "Unknown method \\['a2d_image'\\] in the external"),
        (["run", "--set", "gae_lambda"], "--set expects key=value"),
        (["run", "--methods", "rl_mdp,ail", "--budget", "1000"], "below --expert-budget"),
        (
            ["run", "--methods", "rl_image,a2d_compact", "--set", "expert_divergence_coef=5"],
            "argument their algorithm does not have \\(expert_divergence_coef to rl_image\\).*--methods a2d_compact",
        ),
        (
            ["run", "--methods", "a2d_compact", "--set", "n_envs=4", "beta_dcay=0.5"],
            "beta_dcay to a2d_compact.*check the name",
        ),
        (["report", "--results", "/nonexistent"], "No runs under /nonexistent"),
        (["train"], "expected run, report or zoo-view, got train"),
    ],
)
def test_bad_command_line(argv, message):
    with pytest.raises(SystemExit, match=message):
        main(argv)


def test_a_run_held_by_another_process_is_not_run_twice(tmp_path):
    spec = RunSpec("TigerDoor", "rl_mdp", 0, budget=2048, out=str(tmp_path))
    with storage.locked(spec.folder):
        with pytest.raises(RuntimeError, match="is being run by another process"):
            run(spec)
    assert not spec.folder.exists() and not storage.partial_folder(spec.folder).exists()


def test_runs_are_planned_seed_by_seed_with_the_expert_first():
    # Runs are handed out in this order, so a command cut short leaves whole seeds finished
    args = run_parser().parse_args(["--env", "TigerDoor", "FrozenLake", "--methods", "ail,rl_image", "--seeds", "2"])
    specs = plan_runs(args)
    assert [(spec.seed, spec.method, spec.env) for spec in specs] == [
        (seed, method, env)
        for seed in (0, 1)
        for method in ("rl_mdp", "ail", "rl_image")
        for env in ("TigerDoor", "FrozenLake")
    ]
    # Every method of a config gets the same budget by default: the largest of its entries' (PPO's 200k on Tiger
    # Door, where A2D's entry has 100k)
    assert {spec.env: spec.budget for spec in specs} == {"TigerDoor": 200_000, "FrozenLake": 200_000}
    assert all(spec.out == "results/gridworld" and spec.suite == "gridworld" for spec in specs)


def test_an_env_with_its_own_evaluation_size_gets_it_unless_the_command_asks_for_another():
    envs = ["--suite", "external", "--env", "LavaGapS7-View3", "MemoryS7-View3-Stack4", "--methods", "ppo_view"]
    planned = {spec.env: spec.eval_episodes for spec in plan_runs(run_parser().parse_args(envs))}
    assert planned == {"LavaGapS7-View3": EXTERNAL.eval_episodes, "MemoryS7-View3-Stack4": 256}
    asked = plan_runs(run_parser().parse_args([*envs, "--eval-episodes", "8"]))
    assert [spec.eval_episodes for spec in asked] == [8, 8]


def test_external_suite_is_built_from_the_zoo_entries():
    budgets = {
        "LavaGapS7-View3": 150_000,
        "LavaCrossingS9N1-View3": 300_000,
        "DoorKey-5x5-View3": 200_000,
        "LavaGapS7-RGB": 200_000,
        "MemoryS7-View3-Stack4": 300_000,
        "CartPole-HiddenVelocity": 100_000,
        "Pendulum-HiddenVelocity": 200_000,
    }
    assert {env: default_budget("external", env) for env in EXTERNAL.envs} == budgets
    assert EXTERNAL.envs["Pendulum-HiddenVelocity"].return_range == (PENDULUM_MIN_RETURN, 0.0)
    assert PENDULUM_MIN_RETURN == pytest.approx(-16.2736 * 200, abs=0.1)
    for env in ("LavaGapS7-View3", "LavaGapS7-RGB"):
        view = "image" if env.endswith("RGB") else "view"
        entries = {method: resolve("external", env, method) for method in EXTERNAL.methods}
        assert entries["a2d"].hyperparams["trainee_keys"] == [view]
        assert entries["a2d"].config.env_kwargs == {"observation_keys": ["state", view]}
        assert entries["ppo_view"].config.env_kwargs == {"observation_keys": [view]}
        assert entries["rl_mdp"].config.env_kwargs == {"observation_keys": ["state"]}
        assert entries["rl_asym"].hyperparams["actor_keys"] == [view]
        assert entries["ail"].hyperparams["train_expert"] is False
        for resolved in entries.values():
            assert resolved.config.n_envs == 8 and resolved.hyperparams["n_steps"] == 256
        # A2D with the constructor's defaults: the entry's keys, rollout shape and (RGB) CNN, nothing else
        kept = {"policy", "expert_keys", "trainee_keys", "n_steps", "policy_kwargs"}
        assert set(entries["a2d"].hyperparams) <= kept
        if view == "image":
            # The small CNN with one 12-px cell per patch
            for method in ("a2d", "ppo_view", "rl_asym"):
                policy_kwargs = json.dumps(jsonable(entries[method].hyperparams["policy_kwargs"]))
                assert "SmallCNNCombinedExtractor" in policy_kwargs and '"patch_size": 12' in policy_kwargs


@pytest.mark.parametrize(
    ("suite", "env", "view"),
    [("memory", "TigerDoorMemory", "compact"), ("memory_driving", "OccludedPedestrianGlimpseDiscrete", "image")],
)
def test_memory_suites_are_built_from_the_zoo_entries(suite, env, view):
    entries = {method: resolve(suite, env, method) for method in FAMILIES[suite].methods}
    assert entries["recurrent_a2d"].algo == "recurrent_a2d" and entries["recurrent_ppo"].algo == "ppo_lstm"
    for method in ("recurrent_a2d", "a2d", "a2d_stack4", "recurrent_ail"):
        assert entries[method].hyperparams["trainee_keys"] == [view]
        assert entries[method].config.env_kwargs == {"observation_keys": ["state", view]}
    assert entries["recurrent_ppo"].config.env_kwargs == {"observation_keys": [view]}
    assert entries["rl_mdp"].config.env_kwargs == {"observation_keys": ["state"]}
    # Only the stacked baseline sees past frames without a memory of its own
    assert {method: resolved.config.frame_stack for method, resolved in entries.items()} == {
        method: 4 if method == "a2d_stack4" else None for method in entries
    }
    assert entries["recurrent_ail"].hyperparams["train_expert"] is False
    assert FAMILIES[suite].methods["recurrent_ail"].needs_expert
    # One budget for every method of the env
    assert len({resolved.config.n_timesteps for resolved in entries.values()}) == 1


def test_every_family_method_resolves():
    # The report compares every run with what its entry resolves to today: every (env, method) must resolve
    for family in FAMILIES.values():
        for env in family.envs:
            for method in family.methods:
                record = resolve(family.name, env, method).record()
                assert json.loads(json.dumps(record)) == record


def test_results_recorded_before_a2dtrpo_compare_with_todays_entries():
    """Runs recorded A2D's TRPO update as ``algo: a2d`` with ``expert_update: trpo``: the report reads them under
    today's names (``a2d_trpo``, A2DTRPO's arguments), so that they are not stale for the rename alone."""
    for method in ("a2d_compact", "ail"):
        today = resolve("gridworld", "TigerDoor", method).record()
        assert today["algo"] == "a2d_trpo"
        recorded = {**today, "algo": "a2d", "hyperparams": {**today["hyperparams"], "expert_update": "trpo"}}
        assert differing_hyperparams(comparable(recorded), comparable(today)) == []
    # The step's arguments under their old names; PPO's early stop, which the TRPO step did not read, is dropped
    old = {
        "algo": "a2d",
        "hyperparams": {"expert_update": "trpo", "trust_region_kl": 0.02, "n_epochs": 5, "target_kl": 0.1},
    }
    assert comparable(old) == {"algo": "a2d_trpo", "target_kl": 0.02, "n_critic_updates": 5}
    # The PPO update is A2D's, as before
    assert comparable({"algo": "a2d", "hyperparams": {"expert_update": "ppo", "n_epochs": 5}}) == {
        "algo": "a2d",
        "n_epochs": 5,
    }
    # and a record that names a TRPO setting today differs from one without it
    assert differing_hyperparams(comparable(old), {"algo": "a2d_trpo", "n_critic_updates": 5}) == ["target_kl"]


def test_jsonable():
    from stable_baselines3.common.torch_layers import CombinedExtractor

    from sb3_a2d.zoo import load_hyperparameters

    kwargs = load_hyperparameters("ppo", "a2d_envs/TigerDoor-v0")
    assert jsonable(kwargs)["learning_rate"] == "SimpleLinearSchedule(initial_value=0.0003)"
    assert jsonable(kwargs)["policy_kwargs"] == {
        "features_extractor_class": "sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor",
        "optimizer_kwargs": {"eps": 1e-5, "fused": True},
    }
    assert jsonable({"a": (np.float32(0.5), np.arange(2)), "b": CombinedExtractor, "c": object()}) == {
        "a": [0.5, [0, 1]],
        "b": "stable_baselines3.common.torch_layers.CombinedExtractor",
        "c": "<builtins.object>",
    }


def _fake_run(out, env, method, seed, final, rows, overrides=(), commit=None, dirty=False):
    """A committed run whose recorded hyperparameters are today's, made at ``commit``."""
    folder = RunSpec(env, method, seed, 4096, str(out), overrides=tuple(overrides), suite="external").folder
    partial = storage.partial_folder(folder)
    partial.mkdir(parents=True)
    with open(partial / "progress.csv", "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(PROGRESS_COLUMNS)
        for interactions, value in rows:
            writer.writerow([interactions, interactions, value, 0, 10, value, "nan", "nan", "nan", 1.0, 1.0])
    result = {
        "final_trainee_return": final,
        "wall_clock_s": 1.0,
        "spec": {"overrides": [list(pair) for pair in overrides]},
        **resolve("external", env, method, overrides).record(),
        "provenance": {"git_commit": commit, "git_dirty": dirty},
    }
    storage.commit_run(partial, folder, result)
    return folder


def test_external_report_table(tmp_path, monkeypatch):
    monkeypatch.setattr("a2d_experiments.aggregate.BOOTSTRAP_REPS", 200)  # the aggregate's numbers are exact here
    out = tmp_path / "results"
    env = "CartPole-HiddenVelocity"
    for seed, (a2d, ppo) in enumerate([(500.0, 100.0), (400.0, 200.0), (450.0, 150.0)]):
        _fake_run(out, env, "a2d", seed, a2d, [(0, 20.0), (2048, 300.0), (4096, 420.0 + seed)], commit="a" * 40)
        commit, dirty = ("b" * 40, seed == 2) if seed else (None, False)
        _fake_run(out, env, "ppo_view", seed, ppo, [(0, 20.0), (2048, 60.0), (4096, ppo)], commit=commit, dirty=dirty)
    main(["report", "--suite", "external", "--results", str(out), "--out", str(tmp_path / "report")])
    table = (tmp_path / "report" / "external.md").read_text()
    # The header says which commits made the runs: most runs first, uncommitted changes and unrecorded ones apart
    assert (
        "Made at: `aaaaaaa` (3 runs), `bbbbbbb` (1 run), `bbbbbbb` with uncommitted changes (1 run), "
        "no recorded commit (1 run). Each run's `result.json` records its commit, settings and versions." in table
    )
    assert (tmp_path / "report" / f"external_{env}.png").is_file()
    # The best median final return is A2D's 450: the target is 405, which A2D's seeds 0-2 reach at 4096
    assert "interactions to 90 % of the best final return (405)" in table
    assert "| A2D | 3 | 450.00 [425.00, 475.00] | 500.00, 400.00, 450.00 | 4,096 | 3/3 | — |" in table
    assert "| PPO (view) | 3 | 150.00 [125.00, 175.00] | 100.00, 200.00, 150.00 | — | 0/3 | — |" in table
    # (450 - 150) / 500; PPO never reaches 405
    assert (
        "A2D − PPO (view), medians: +0.600 of the return range; interactions to 405: A2D 4,096, PPO (view) —." in table
    )
    if importlib.util.find_spec("rliable") is not None:
        # The aggregate, normalised by CartPole's return range (0, 500): A2D's IQM over 3 runs is the middle one
        assert (tmp_path / "report" / "external_aggregate.png").is_file()
        assert "| A2D | 0.90 |" in table and "| PPO (view) | 0.30 |" in table


def test_driving_table_shows_the_reference_drivers_and_the_seeds_within_reach():
    family, env = FAMILIES["memory_driving"], "OccludedPedestrianGlimpseDiscrete"
    config = family.envs[env]
    assert config.reference_drivers[0] == "RememberingDriver" and config.target_tolerance == 5.0

    def run(deterministic_return):
        metrics = {"return": deterministic_return, "waypoints_pct": 100.0, "child_collision_pct": 0.0,
                   "route_completion_pct": 100.0}  # fmt: skip
        return {"result": {"driving": {"deterministic": metrics, "stochastic": metrics}}}

    groups = {"recurrent_a2d": [run(45.0), run(42.0), run(48.0)], "a2d": [run(39.0)]}
    provenance = {"git_commit": "0123456789abcdef"}
    drivers = [
        {"env": config.env_id, "driver": "RememberingDriver", "episodes": 400, "return": 48.0,
         "child_collision_rate": 0.0, "provenance": provenance},
        {"env": config.env_id, "driver": "ReactiveDriver", "episodes": 400, "return": 18.0,
         "child_collision_rate": 1.0, "provenance": provenance},
        # Another id's row is not this env's reference
        {"env": "a2d_envs/OccludedPedestrianGlimpse-v0", "driver": "CautiousDriver", "episodes": 400,
         "return": 40.0, "child_collision_rate": 0.0, "provenance": provenance},
    ]  # fmt: skip
    table = "\n".join(driving_table(family, env, groups, drivers))
    assert (
        "Hand-coded drivers (`benchmarks/drivers.py`, 400 episodes, commit 0123456): RememberingDriver 48.0 "
        "(0 % child collisions); ReactiveDriver 18.0 (100 % child collisions)." in table
    )
    # Within 5 of the remembering driver's 48: 45 and 48, not 42
    assert "| return ≥ RememberingDriver − 5 | stale runs |" in table
    assert "| A2D (LSTM) | 3 | 45.0 [43.5, 46.5] |" in table and "| 2/3 | — |" in table
    assert "| A2D (feed-forward) | 1 | 39.0 [39.0, 39.0] |" in table and "| 0/1 | — |" in table
    # Without the drivers' file the table says where their scores come from, and has no target column
    bare = "\n".join(driving_table(family, env, groups))
    assert "`python benchmarks/drivers.py` measures them" in bare and "RememberingDriver −" not in bare


def test_median_first_reaching_counts_a_run_that_never_reaches_as_the_latest():
    assert median_first_reaching([20.0, 30.0, 20.0]) == 20.0
    assert median_first_reaching([10.0, None, 40.0]) == 40.0
    assert median_first_reaching([10.0, 30.0, 20.0, None]) == 25.0
    # Reached on at most half the runs: no median, however early the ones that did
    assert median_first_reaching([10.0, None, None]) is None
    assert median_first_reaching([10.0, None]) is None
    assert median_first_reaching([]) is None


def test_external_table_does_not_favour_a_method_that_seldom_reaches_the_target():
    family, env = FAMILIES["external"], "LavaGapS7-View3"

    def run(*returns):
        rows = [{"interactions": 10_000.0 * (i + 1), "trainee_return": value} for i, value in enumerate(returns)]
        return {"rows": rows, "result": {family.report_metric: returns[-1]}}

    # The best final median is 0.9, so the target is 0.81: A2D reaches it at 20k on every seed, PPO at 10k on one
    groups = {
        "a2d": [run(0.5, 0.85, 0.9), run(0.5, 0.82, 0.9), run(0.1, 0.9, 0.9)],
        "ppo_view": [run(0.85, 0.8, 0.85), run(0.5, 0.6, 0.7), run(0.5, 0.6, 0.8)],
    }
    lines = external_table(family, env, groups)
    a2d_row = next(line for line in lines if line.startswith("| A2D |"))
    ppo_row = next(line for line in lines if line.startswith("| PPO (view) |"))
    assert "(0.81), median (a seed that never reaches it counts as later than all)" in lines[2]
    assert "| 20,000 | 3/3 |" in a2d_row
    assert "| — | 1/3 |" in ppo_row


def test_clone_fits_a_rule():
    space = spaces.Dict({"state": spaces.Box(-1, 1, (2,), dtype=np.float32)})
    states = np.random.default_rng(0).uniform(-1, 1, (512, 2)).astype(np.float32)
    labels = (states[:, 0] > states[:, 1]).astype(int)
    _policy, accuracy = clone_into_policy(space, spaces.Discrete(2), states, labels, seed=0, epochs=10, batch_size=64)
    assert accuracy > 0.95
    with pytest.raises(ValueError, match="as many labels as states"):
        clone_into_policy(space, spaces.Discrete(2), states, labels[:3], seed=0, epochs=1, batch_size=64)


def test_clone_privileged_driver_and_labelled_states():
    pytest.importorskip("highway_env")
    _policy, accuracy, samples = clone_privileged_driver(
        "a2d_envs/OccludedPedestrianDiscrete-v0", seed=0, episodes=2, epochs=2
    )
    assert samples > 20 and 0 <= accuracy <= 1
    env = gym.make("a2d_envs/TigerDoor-v0", observation_keys=("state",))
    states, labels = collect_labelled_states(env, lambda obs: 0, episodes=2, epsilon=1.0, seed=0)
    assert len(states) == len(labels) and set(labels) == {0} and states[0].shape == env.observation_space["state"].shape


class _FixedLength(gym.Env):
    """Episodes of ``length`` steps with reward 1 per step: the return is the length."""

    observation_space = spaces.Box(0, 1, (1,))
    action_space = spaces.Discrete(2)

    def __init__(self, length):
        self.length, self.t = length, 0

    def reset(self, *, seed=None, options=None):
        self.t = 0
        return np.zeros(1, dtype=np.float32), {}

    def step(self, action):
        self.t += 1
        return np.zeros(1, dtype=np.float32), 1.0, self.t >= self.length, False, {}


def test_balanced_evaluation_counts_long_episodes_equally():
    env = DummyVecEnv([lambda: _FixedLength(1), lambda: _FixedLength(10)])

    def predict(observation, state, episode_start, deterministic):
        return np.zeros(2, dtype=int), None

    first_to_end = evaluate_returns(predict, env, max_episodes=10, max_interactions=None)
    assert list(first_to_end.returns) == [1.0] * 10  # the short episodes end first: the long one is left out
    balanced = evaluate_returns(predict, env, max_episodes=10, max_interactions=None, balanced=True)
    assert sorted(balanced.returns) == [1.0] * 5 + [10.0] * 5


def test_pretrained_encoder_regresses_state_and_stays_frozen(tmp_path):
    # Images whose brightness encodes a one-hot "state": the encoder must learn that map
    rng = np.random.default_rng(0)
    labels = rng.integers(0, 3, 512)
    images = np.zeros((512, 3, 24, 24), dtype=np.uint8)
    for index, label in enumerate(labels):
        images[index, label] = 255
    states = np.eye(3, dtype=np.float32)[labels]
    space = spaces.Dict({"image": spaces.Box(0, 255, (3, 24, 24), dtype=np.uint8)})
    _, untrained = pretrain_state_encoder({"image": images}, states, space, epochs=0)
    encoder, trained = pretrain_state_encoder({"image": images}, states, space, epochs=30, batch_size=64)
    assert trained < 0.02 < untrained
    th.save(encoder.state_dict(), tmp_path / "encoder.pt")
    extractor = PretrainedStateEncoder(space, tmp_path / "encoder.pt", state_dim=3)
    assert extractor.features_dim == 3 and not any(p.requires_grad for p in extractor.parameters())
    with th.no_grad():
        estimate = extractor({"image": th.as_tensor(images[:8]).float() / 255})
    assert th.allclose(estimate, th.as_tensor(states[:8]), atol=0.3)


def test_minigrid_memory_reference_returns_are_derived():
    # The report's references are the breadth-first optima of a2d_envs, and the MDP optimum's routes, walked in
    # MiniGrid's own env from every start and layout, pay what it says
    pytest.importorskip("minigrid")
    import gymnasium as gym

    from a2d_envs.external import minigrid_memory_optima

    optima = minigrid_memory_optima(7)
    references = FAMILIES["memory"].envs["MemoryS7-View3"].reference_returns
    assert list(references) == list(optima)
    for name, value in optima.items():
        assert references[name] == pytest.approx(value, abs=1e-12), name
    assert references["best memoryless"] < references["optimum with memory"] < references["MDP optimum"]
    env = gym.make("MiniGrid-MemoryS7-v0", agent_view_size=3).unwrapped
    returns: dict[int, set[float]] = {}
    for seed in range(200):
        env.reset(seed=seed)
        start_x, success_y = int(env.agent_pos[0]), env.success_pos[1]
        reward, terminated = 0.0, False
        while not terminated:
            x, y = env.agent_pos
            if x < env.success_pos[0]:
                action = env.actions.forward  # along the hallway, facing the junction
            elif env.agent_dir == 0:
                action = env.actions.left if success_y < y else env.actions.right
            else:
                action = env.actions.forward
            _, reward, terminated, _, _ = env.step(action)
        returns.setdefault(start_x, set()).add(float(reward))
    # Each start's route pays one return whatever the layout, and the starts are uniform over the 4 cells
    assert sorted(returns) == [1, 2, 3, 4] and all(len(paid) == 1 for paid in returns.values())
    assert min(min(paid) for paid in returns.values()) > 0.0  # every walk reached the matching end
    mean = np.mean([paid.pop() for paid in returns.values()])
    assert mean == pytest.approx(references["MDP optimum"], abs=1e-6)


def test_memory_reference_returns_are_the_envs_own():
    from a2d_envs.gridworlds import TigerDoorMemoryEnv

    references = FAMILIES["memory"].envs["TigerDoorMemory"].reference_returns
    assert references == {
        "optimum with memory": TigerDoorMemoryEnv.pomdp_optimum,
        "best memoryless": TigerDoorMemoryEnv.memoryless_optimum,
        "MDP optimum": TigerDoorMemoryEnv.mdp_optimum,
    }


def test_evaluation_leaves_training_as_it_would_be_without_it(tmp_path):
    """An evaluation is a function of the model and its step count: torch's global generator is as before, an
    evaluation repeats exactly at the same step, and a run evaluated twice as often trains to the same networks and
    ends with the same final evaluation."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    from a2d_experiments.evaluation import evaluate_model

    env = make_vec_env(lambda: gym.make("CartPole-v1"), n_envs=2, seed=0)
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=3)
    th.manual_seed(11)
    before = th.get_rng_state()
    first = evaluate_model(model, make_vec_env(lambda: gym.make("CartPole-v1"), n_envs=2, seed=1), 6, None)
    assert th.equal(th.get_rng_state(), before)
    # whatever seed the evaluation env was made with: the evaluation seeds it
    again = evaluate_model(model, make_vec_env(lambda: gym.make("CartPole-v1"), n_envs=2, seed=5), 6, None)
    compared = ("trainee_return", "trainee_return_se", "trainee_episodes", "deterministic_return")
    assert [first[key] for key in compared] == [again[key] for key in compared]

    runs = []
    for eval_freq in ("2048", "4096"):
        out = tmp_path / eval_freq
        argv = ["run", "--env", "TigerDoor", "--methods", "a2d_compact", "--out", str(out), *TINY]
        main([*argv, "--budget", "4096", "--eval-freq", eval_freq])
        folder = next((out / "TigerDoor").glob("a2d_compact*/seed_0"))
        result = json.loads((folder / "result.json").read_text())
        # F(psi) after the last projection is a number of the training alone
        runs.append((len(read_progress(folder)), result["final_divergence"], result["final_trainee_return"]))
    assert runs[0][0] > runs[1][0]  # evaluated more often
    assert runs[0][1:] == runs[1][1:]  # trained to the same networks, and its final evaluation is the same


def test_the_runner_module_gives_every_name_and_takes_assignments(monkeypatch):
    """``a2d_experiments.runner`` was the whole runner: its names are still there, and a monkeypatch of one (as
    tests and ``benchmarks/wallclock_floor.py`` make) reaches the module whose code uses it."""
    from a2d_experiments import evaluation, runner, scheduler, training

    assert runner.RunSpec is RunSpec and runner.run_all is scheduler.run_all and runner.train is training.train
    assert all(hasattr(runner, name) for name in runner.__all__)

    original = training.evaluate_model

    def counted(*args, **kwargs):
        return original(*args, **kwargs)

    monkeypatch.setattr(runner, "evaluate_model", counted)
    monkeypatch.setattr(runner, "BUSY_RETRY_SECONDS", 0.5)
    # Where the runner's code reads them: the evaluation callback (and the final evaluation), the scheduler
    assert training.evaluate_model is counted and evaluation.evaluate_model is counted
    assert scheduler.BUSY_RETRY_SECONDS == 0.5
    monkeypatch.undo()
    assert training.evaluate_model is original and evaluation.evaluate_model is original
    assert scheduler.BUSY_RETRY_SECONDS == 2.0 and runner.BUSY_RETRY_SECONDS == 2.0


def test_the_control_and_popgym_entries_give_each_method_its_frames_and_keys():
    """The runner keeps an entry's env arguments beside the method's keys: on MuJoCo the feed-forward methods read
    the view's last 4 frames, the recurrent ones one frame, RL (MDP) the state alone; every method of an env has
    one budget, one rollout shape and the same normalisation."""
    pytest.importorskip("mujoco")
    for suite, env in (("control", "HopperP-Noise0.1"), ("popgym", "RepeatPreviousEasy")):
        entries = {method: resolve(suite, env, method) for method in FAMILIES[suite].methods}
        for method, resolved in entries.items():
            env_kwargs = resolved.config.env_kwargs
            keys = ["state"] if method == "rl_mdp" else ["view"] if method in ("ppo_view", "recurrent_ppo") else None
            assert env_kwargs["observation_keys"] == (keys or ["state", "view"]), method
            recurrent = resolved.algo in ("recurrent_a2d", "recurrent_gpo", "ppo_lstm")
            stacked = suite == "control" and not recurrent
            assert env_kwargs.get("n_stack", 1) == (4 if stacked else 1), method
            assert resolved.config.normalize == (suite == "control"), method
        assert len({(r.config.n_timesteps, r.config.n_envs, r.hyperparams["n_steps"]) for r in entries.values()}) == 1


def test_methods_that_use_the_expert_outside_their_algorithm_refuse_normalised_entries(tmp_path):
    """AIL reads the RL (MDP) expert's keys scaled as in its training (tests/test_expert_normalisation.py); Pre-Enc
    uses the expert on rollouts of its own, where nothing does so: it is refused on an entry that normalises, before
    any run starts, naming the methods and the way out, and AIL beside it is not."""
    with pytest.raises(SystemExit, match=r"^pre_enc on TigerDoor: these methods use the RL \(MDP\) expert outside"):
        plan_runs(
            run_parser().parse_args(
                ["--env", "TigerDoor", "--methods", "ail,pre_enc", "--out", str(tmp_path), "--set", "normalize=True"]
            )
        )  # fmt: skip
    assert FAMILIES["control"].methods["ail"].needs_expert


def test_a_normalised_entry_records_the_keys_its_env_normalises(tmp_path):
    """The zoo fills VecNormalize's ``norm_obs_keys`` with the non-image keys when it makes the env: what a run
    records after making it and what today's entry resolves to without an env are the same, so a finished run on a
    normalised entry is not stale for it."""
    pytest.importorskip("mujoco")
    resolved = resolve("control", "HopperP", "a2d")
    before = resolved.record()["env_settings"]["normalize_kwargs"]
    resolved.config.make_vec_env(n_envs=1).close()
    assert resolved.config.normalize_kwargs == {"norm_obs_keys": ["state", "view"]}  # what making the env filled in
    assert resolved.record()["env_settings"]["normalize_kwargs"] == before == {"norm_obs_keys": ["state", "view"]}
    # The image keys are left out where there are any
    rgb = resolve("external", "LavaGapS7-RGB", "a2d", (("normalize", True),)).record()["env_settings"]
    assert rgb["normalize_kwargs"] == {"norm_obs_keys": ["state"]}
