"""Time to solve: the training wall-clock after which a gridworld method's stochastic policy first evaluates within
0.3 of its optimum (the POMDP optimum for the methods that deploy on the image, the MDP optimum for RL (MDP)).

The runs are the experiment runner's (``python -m a2d_experiments run --suite gridworld``, so every method has
its zoo entry's settings), with an evaluation after every ``--eval-freq`` interactions of the paper's size (the
stochastic policy over at most 2000 interactions). Training time leaves the evaluations out (the progress rows'
``train_wall_clock_s``); their time is printed apart. AIL's and Pre-Enc's time includes that of the RL (MDP) run
their expert comes from, counted up to the point at which it is saved; Pre-Enc's encoder pretraining (on data the
expert collects after it is saved) is not timed, though its interactions are counted. The load average and core
count are printed first and last: timings are comparable only on an otherwise idle machine.

    python benchmarks/time_to_solve.py --env TigerDoor FrozenLake --methods a2d_image --seeds 5 --workers 2 \\
        --out /tmp/time_to_solve
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from a2d_experiments import storage
from a2d_experiments.plots import TOLERANCE, optima
from a2d_experiments.runner import RunSpec
from a2d_experiments.runner import main as run_main


def machine_line() -> str:
    load = ", ".join(f"{value:.2f}" for value in os.getloadavg())
    return f"{os.cpu_count()} cores, load average {load} (1, 5, 15 min)"


def first_solved(rows: list[dict[str, float]], target: float) -> dict[str, float] | None:
    """The first progress row whose stochastic return is within the tolerance of ``target``, or ``None``."""
    return next((row for row in rows if row["trainee_return"] >= target - TOLERANCE), None)


def expert_train_seconds(out: Path, env: str, seed: int, interactions: int) -> float:
    """Training seconds of the RL (MDP) run of ``env`` and ``seed`` up to ``interactions`` (its expert's)."""
    rows = storage.progress_rows(out / env / "rl_mdp" / f"seed_{seed}" / storage.PROGRESS_FILE)
    return next(row["train_wall_clock_s"] for row in rows if row["own_interactions"] >= interactions)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", nargs="+", default=["TigerDoor", "FrozenLake"])
    parser.add_argument("--methods", default="a2d_image,rl_image,rl_asym,pre_enc,ail")
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--budget", type=int, default=122_880, help="interactions per run (60 iterations of 2048)")
    parser.add_argument("--eval-freq", type=int, default=2048, help="interactions between evaluations")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, required=True, help="results root of these runs (kept, resumable)")
    parser.add_argument("--write", type=Path, default=None, help="also write the printed lines to this file")
    args = parser.parse_args()
    lines: list[str] = []

    def say(line: str) -> None:
        print(line)
        lines.append(line)

    say(machine_line())
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    say(f"commit {commit or 'unknown'}, python {sys.version.split()[0]}")
    # The expert of AIL and Pre-Enc is saved at the suite's expert budget: the run budget must reach it
    expert_budget = min(args.budget, RunSpec.expert_budget)
    run_main(
        [
            "--suite", "gridworld", "--env", *args.env, "--methods", args.methods, "--seeds", str(args.seeds),
            "--budget", str(args.budget), "--eval-freq", str(args.eval_freq), "--workers", str(args.workers),
            "--expert-budget", str(expert_budget), "--out", str(args.out),
        ]
    )  # fmt: skip
    say(f"\nfirst evaluation within {TOLERANCE} of the optimum, {args.seeds} seeds, budget {args.budget:,}")
    say("| env | method | training s to solve, median (per seed) | interactions (median) | evaluation s | solved |")
    say("|---|---|---|---|---|---|")
    for env in args.env:
        best = optima(env)
        for method in args.methods.split(","):
            target = best["mdp"] if method == "rl_mdp" else best["pomdp"]
            seconds, interactions, eval_seconds = [], [], []
            for seed in range(args.seeds):
                folder = args.out / env / method / f"seed_{seed}"
                rows = storage.progress_rows(folder / storage.PROGRESS_FILE)
                offset = json.loads((folder / storage.RESULT_FILE).read_text())["offset"]
                # Pre-Enc's offset also counts its encoder's data, collected after the expert was saved
                expert = expert_train_seconds(args.out, env, seed, min(offset, expert_budget)) if offset else 0.0
                solved = first_solved(rows, target)
                seconds.append(None if solved is None else expert + solved["train_wall_clock_s"])
                interactions.append(None if solved is None else solved["interactions"])
                eval_seconds.append(rows[-1]["wall_clock_s"] - rows[-1]["train_wall_clock_s"])
            done = [value for value in seconds if value is not None]
            # A seed that never solves counts as slower than every seed that does
            ranked = sorted(done) + [float("inf")] * (len(seconds) - len(done))
            median = statistics.median(ranked)
            median_text = "not within budget" if median == float("inf") else f"{median:.0f}"
            per_seed = ", ".join("—" if value is None else f"{value:.0f}" for value in seconds)
            ranked_interactions = sorted(v for v in interactions if v is not None) + [float("inf")] * (
                len(interactions) - len(done)
            )
            median_interactions = statistics.median(ranked_interactions)
            interactions_text = "—" if median_interactions == float("inf") else f"{median_interactions:,.0f}"
            say(
                f"| {env} | {method} | {median_text} ({per_seed}) | {interactions_text} | "
                f"{statistics.median(eval_seconds):.0f} | {len(done)}/{len(seconds)} |"
            )
    say(machine_line())
    if args.write is not None:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
