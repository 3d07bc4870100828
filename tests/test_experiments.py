"""The gridworld reproduction harness end to end, on tiny budgets."""

import csv
import json
import shutil

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO

from sb3_a2d.experiments.gridworld import PROGRESS_COLUMNS, RunSpec, locked, main, plan_runs, run, run_parser
from sb3_a2d.experiments.plots import paper_claim, read_runs
from sb3_a2d.experiments.pre_enc import PretrainedStateEncoder, pretrain_state_encoder

TINY = ["--budget", "2048", "--expert-budget", "1024", "--eval-freq", "1024", "--eval-interactions", "1600"]
TINY += ["--final-eval-episodes", "20", "--set", "n_epochs=2"]


def read_progress(folder):
    with open(folder / "progress.csv") as file:
        return list(csv.DictReader(file))


def test_harness_runs_resumes_and_plots(tmp_path, capsys):
    out = tmp_path / "results"
    main(["--env", "TigerDoor", "--methods", "a2d_compact,ail", "--workers", "2", "--out", str(out), *TINY])
    # AIL needs the RL (MDP) expert of the same env and seed: the harness added that run
    runs = {folder.parent.name: folder for folder in out.glob("TigerDoor/*/seed_0")}
    assert set(runs) == {"rl_mdp", "ail@n_epochs=2", "a2d_compact@n_epochs=2"}
    for name, folder in runs.items():
        rows = read_progress(folder)
        assert list(rows[0]) == list(PROGRESS_COLUMNS)
        own = [int(row["own_interactions"]) for row in rows]
        assert own[0] == 0 and own[-1] == 2048 and own == sorted(own)
        assert all(np.isfinite(float(row["trainee_return"])) for row in rows)
        assert all(-300 <= float(row["trainee_return"]) <= 6 for row in rows)  # Tiger Door: 100 steps of -2, tiger -100
        result = json.loads((folder / "result.json").read_text())
        assert result["own_interactions"] == 2048 and result["final_trainee_episodes"] == 20
    assert (runs["rl_mdp"] / "expert.zip").is_file()
    expert_interactions = json.loads((runs["rl_mdp"] / "expert.json").read_text())["interactions"]
    assert expert_interactions == 2048  # the first rollout end at or past --expert-budget 1024 (8 envs x 256)
    ail = read_progress(runs["ail@n_epochs=2"])
    # AIL's curve starts where its expert's training ended; beta drops to 0 after the first iteration
    assert int(ail[0]["interactions"]) == expert_interactions
    assert float(ail[0]["beta"]) == 1.0 and float(ail[-1]["beta"]) == 0.0
    a2d = read_progress(runs["a2d_compact@n_epochs=2"])
    assert float(a2d[-1]["beta"]) == pytest.approx(0.8)  # one iteration of 2048 steps: beta x0.8
    assert np.isfinite(float(a2d[-1]["divergence"])) and np.isfinite(float(a2d[-1]["expert_return"]))

    # Resume: finished runs are skipped and left untouched
    stamps = {name: (folder / "result.json").stat().st_mtime_ns for name, folder in runs.items()}
    capsys.readouterr()
    main(["--env", "TigerDoor", "--methods", "a2d_compact,ail", "--out", str(out), *TINY])
    assert "Skipping 3 finished run(s)" in capsys.readouterr().out
    assert stamps == {name: (folder / "result.json").stat().st_mtime_ns for name, folder in runs.items()}

    # A clone has the results but not the model files: a finished RL (MDP) run whose expert an unfinished AIL run
    # needs is rerun up to its expert, which comes out the same, and its results are left as they were
    expert_files = ("expert.zip", "expert.json")
    expert = PPO.load(runs["rl_mdp"] / "expert.zip").policy.state_dict()
    kept = {name: (runs["rl_mdp"] / name).read_bytes() for name in ("progress.csv", "result.json")}
    for name in expert_files:
        (runs["rl_mdp"] / name).unlink()
    shutil.rmtree(runs["ail@n_epochs=2"])
    main(["--env", "TigerDoor", "--methods", "ail", "--out", str(out), *TINY])
    assert "Remaking the expert of 1 finished RL (MDP) run(s)" in capsys.readouterr().out
    assert kept == {name: (runs["rl_mdp"] / name).read_bytes() for name in kept}
    remade = PPO.load(runs["rl_mdp"] / "expert.zip").policy.state_dict()
    assert all(th.equal(expert[name], remade[name]) for name in expert)
    assert json.loads((runs["rl_mdp"] / "expert.json").read_text())["interactions"] == expert_interactions
    assert (runs["ail@n_epochs=2"] / "result.json").is_file()

    # Finished runs made with other settings are not mixed into this command's runs
    with pytest.raises(SystemExit, match="was run with other settings \\(eval_freq 1024 there, 2048 asked\\)"):
        main(["--env", "TigerDoor", "--methods", "ail", "--out", str(out), *TINY, "--eval-freq", "2048"])

    docs = tmp_path / "docs"
    main(["plot", "--results", str(out), "--out", str(docs)])
    assert (docs / "gridworld_TigerDoor.png").stat().st_size > 10_000
    table = (docs / "gridworld.md").read_text()
    for label in ("RL (MDP)", "AIL, n_epochs=2", "A2D (Compact), n_epochs=2"):
        assert f"| TigerDoor | {label} |" in table
    seconds = sum(json.loads((folder / "result.json").read_text())["wall_clock_s"] for folder in runs.values())
    assert f"one process per run): 0: {seconds / 60:.1f} min (3 runs)." in table

    # A run in progress (no result.json yet) would cut its method's curves short: drawn only on request
    in_progress = out / "TigerDoor" / "rl_mdp" / "seed_1"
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
        (["--env", "Lava"], "Unknown env \\['Lava'\\]"),
        (["--methods", "a2d,rl_mdp"], "Unknown method \\['a2d'\\]"),
        (["--set", "gae_lambda"], "--set expects key=value"),
        (["--methods", "rl_mdp", "--budget", "1000"], "below --expert-budget"),
        (
            ["--methods", "rl_image,a2d_compact", "--set", "expert_divergence_coef=5"],
            "argument their algorithm does not have \\(expert_divergence_coef to rl_image\\).*--methods a2d_compact",
        ),
        (["--methods", "a2d_compact", "--set", "n_envs=4", "beta_dcay=0.5"], "beta_dcay to a2d_compact.*check the name"),
        (["plot", "--results", "/nonexistent"], "No runs under /nonexistent"),
    ],
)
def test_bad_command_line(argv, message):
    with pytest.raises(SystemExit, match=message):
        main(argv)


def test_a_run_held_by_another_process_is_not_run_twice(tmp_path):
    spec = RunSpec("TigerDoor", "rl_mdp", 0, budget=2048, out=str(tmp_path))
    with locked(spec.folder):
        with pytest.raises(RuntimeError, match="is being run by another process"):
            run(spec)
    assert not (spec.folder / "progress.csv").exists()


def test_runs_are_planned_seed_by_seed_with_the_expert_first():
    # Runs are handed out in this order, so a command cut short leaves whole seeds finished
    args = run_parser().parse_args(["--env", "TigerDoor", "FrozenLake", "--methods", "ail,rl_image", "--seeds", "2"])
    planned = [(spec.seed, spec.method, spec.env) for spec in plan_runs(args)]
    assert planned == [
        (seed, method, env)
        for seed in (0, 1)
        for method in ("rl_mdp", "ail", "rl_image")
        for env in ("TigerDoor", "FrozenLake")
    ]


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
