"""Figures and the results table of the gridworld reproduction, in the paper's style.

    python -m sb3_a2d.experiments.gridworld plot --results results/gridworld --out docs/results

Reward is normalised as in the paper (the MDP optimum sits at -1), on a symlog axis, as the median and 25-75 %
band over seeds; AIL and Pre-Enc curves start at the interactions their expert (and encoder data) cost.
"""

import argparse
import csv
import json
import warnings
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Optional

import a2d_envs  # noqa: F401  (registers the ids)
import gymnasium as gym
import numpy as np

from sb3_a2d.experiments.gridworld import ENVS, METHODS

#: What the paper reports, per method (Fig. 3 and its text; appendix B for Tiger Door 1-3)
PAPER = {
    "rl_mdp": "MDP optimum ({mdp:g})",
    "rl_image": "below the POMDP optimum within the budget",
    "rl_compact": "POMDP optimum, fast (appendix)",
    "rl_asym": "fails on one or both gridworlds",
    "ail": "{blind:g} (imitates the average expert)",
    "pre_enc": "fails on one or both gridworlds",
    "a2d_image": "POMDP optimum ({pomdp:g})",
    "a2d_compact": "POMDP optimum ({pomdp:g})",
    "a2d_compact_q": "POMDP optimum ({pomdp:g})",
}
#: Tiger Door 1 without the trainee's Q function: the paper's failure case
PAPER_OVERRIDES = {("TigerDoor1", "a2d_compact"): "fails (≈ −42) without use_q"}
#: A run has reached its optimum when its stochastic return is within this of it (the issue's 3.7 / 1.7)
TOLERANCE = 0.3


def optima(env: str) -> dict[str, float]:
    unwrapped = gym.make(ENVS[env]).unwrapped
    return {"mdp": unwrapped.mdp_optimum, "pomdp": unwrapped.pomdp_optimum, "blind": unwrapped.blind_imitation_return}


def read_runs(results: Path, unfinished: bool = False) -> dict[tuple[str, str], list[dict]]:
    """``(env, method folder) -> [run, ...]`` with each run's progress rows and result (``None`` if unfinished).

    :param results: The harness's ``--out`` folder
    :param unfinished: Whether to include runs still in progress (they have no ``result.json``); a method's curve
        ends where its shortest run does, so by default they are left out
    """
    runs: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for progress in sorted(results.glob("*/*/seed_*/progress.csv")):
        seed_folder = progress.parent
        env, method_folder = seed_folder.parent.parent.name, seed_folder.parent.name
        with open(progress) as file:
            rows = [{key: float(value) for key, value in row.items()} for row in csv.DictReader(file)]
        result_file = seed_folder / "result.json"
        result = json.loads(result_file.read_text()) if result_file.is_file() else None
        if rows and (result is not None or unfinished):
            runs[(env, method_folder)].append({"seed": seed_folder.name, "rows": rows, "result": result})
    return runs


def method_of(folder: str) -> str:
    return folder.split("@")[0]


def overrides_of(folder: str) -> dict[str, str]:
    """The ``--set`` overrides a run folder's name records (``method@key=value@...``)."""
    return dict(part.split("=", 1) for part in folder.split("@")[1:])


def paper_claim(env: str, folder: str) -> str:
    """What the paper reports for the runs of ``folder`` on ``env`` (its text, or the appendix's sweep)."""
    method, overrides = method_of(folder), overrides_of(folder)
    if env == "TigerDoor2" and "gae_lambda" in overrides:
        # The appendix's GAE lambda sweep: lambda = 1 fails, lower lambda converges
        return "fails (λ = 1)" if float(overrides["gae_lambda"]) == 1.0 else "converges (λ < 1)"
    return PAPER_OVERRIDES.get((env, method), PAPER.get(method, "—")).format(**optima(env))


def label_of(folder: str) -> str:
    method, *overrides = folder.split("@")
    label = METHODS[method].label if method in METHODS else method
    return label + "".join(f", {override}" for override in overrides)


def curves(runs: list[dict], column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Interactions and the median and quartiles of ``column`` over seeds, row by row (runs of one method
    evaluate at the same interactions)."""
    length = min(len(run["rows"]) for run in runs)
    x = np.median([[row["interactions"] for row in run["rows"][:length]] for run in runs], axis=0)
    values = np.array([[row[column] for row in run["rows"][:length]] for run in runs])
    with warnings.catch_warnings():
        # Columns without a finite value (F(psi) before the first projection, or of a method without a trainee)
        warnings.simplefilter("ignore", RuntimeWarning)
        return x, *np.nanpercentile(values, [50, 25, 75], axis=0)  # type: ignore[return-value]


def plot_env(env: str, runs: dict[tuple[str, str], list[dict]], out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    best = optima(env)
    shift = best["mdp"] + 1.0  # the paper's normalisation: the MDP optimum at -1
    fig, (reward_ax, divergence_ax) = plt.subplots(1, 2, figsize=(12, 4.2))
    env_runs = sorted((folder, method_runs) for (run_env, folder), method_runs in runs.items() if run_env == env)
    # One colour per method of this env (indexing all envs' runs made methods of one env share colours)
    for index, (folder, method_runs) in enumerate(env_runs):
        color = f"C{index % 10}"
        x, median, low, high = curves(method_runs, "trainee_return")
        reward_ax.plot(
            x, median - shift, color=color, marker=".", markersize=3, label=f"{label_of(folder)} ({len(method_runs)})"
        )
        reward_ax.fill_between(x, low - shift, high - shift, color=color, alpha=0.2)
        x, median, low, high = curves(method_runs, "divergence")
        if np.isfinite(median).any():
            divergence_ax.plot(x, median, color=color, marker=".", markersize=3, label=label_of(folder))
            divergence_ax.fill_between(x, low, high, color=color, alpha=0.2)
    reward_ax.axhline(best["mdp"] - shift, color="k", linestyle="--", linewidth=1, label="MDP optimum")
    reward_ax.axhline(best["pomdp"] - shift, color="k", linestyle=":", linewidth=1, label="POMDP optimum")
    reward_ax.set_yscale("symlog")
    reward_ax.set_xlabel("environment interactions")
    reward_ax.set_ylabel(f"normalised reward (return − {shift:g})")
    reward_ax.set_title(f"{env}: stochastic policy return, median and quartiles over seeds (n)")
    reward_ax.legend(fontsize=7, loc="lower right")
    divergence_ax.set_yscale("log")
    divergence_ax.set_xlabel("environment interactions")
    divergence_ax.set_ylabel("F(ψ) = E KL(π_θ ‖ π_ψ) over the imitation buffer")
    divergence_ax.set_title(f"{env}: policy divergence")
    if divergence_ax.lines:
        divergence_ax.legend(fontsize=7)
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"gridworld_{env}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def first_reaching(run: dict, target: float) -> Optional[float]:
    for row in run["rows"]:
        if row["trainee_return"] >= target:
            return row["interactions"]
    return None


def quartiles(values: Sequence[float]) -> str:
    if not values:
        return "—"
    median, low, high = np.percentile(values, [50, 25, 75])
    return f"{median:.2f} [{low:.2f}, {high:.2f}]"


def table(runs: dict[tuple[str, str], list[dict]]) -> str:
    lines = [
        "| env | method | final return, median [25 %, 75 %] | per seed | paper | final return ≥ optimum − 0.3 | "
        "reached it at some evaluation | interactions to first reach it (median) | wall-clock per run (median) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for (env, folder), method_runs in sorted(runs.items()):
        best = optima(env)
        method = method_of(folder)
        sees_state = METHODS[method].sees_state if method in METHODS else False
        target = (best["mdp"] if sees_state else best["pomdp"]) - TOLERANCE
        finished = [run for run in method_runs if run["result"] is not None]
        finals = [run["result"]["final_trainee_return"] for run in finished]
        reached = [first_reaching(run, target) for run in finished]
        reached_at = [value for value in reached if value is not None]
        paper = paper_claim(env, folder)
        seconds = [run["result"]["wall_clock_s"] for run in finished]
        lines.append(
            f"| {env} | {label_of(folder)} | {quartiles(finals)} | {', '.join(f'{value:.2f}' for value in finals) or '—'} "
            f"| {paper} | {sum(final >= target for final in finals)}/{len(finished)} (≥ {target:g}) "
            f"| {len(reached_at)}/{len(finished)} "
            f"| {f'{np.median(reached_at):,.0f}' if reached_at else '—'} "
            f"| {f'{np.median(seconds):.0f} s' if seconds else '—'} |"
        )
    return "\n".join(lines)


def per_seed_time(runs: dict[tuple[str, str], list[dict]]) -> str:
    """The process time of each seed (its runs' wall-clock summed), over the methods and envs it has runs of."""
    seconds: dict[str, list[float]] = defaultdict(list)
    for method_runs in runs.values():
        for run in method_runs:
            if run["result"] is not None:
                seconds[run["seed"]].append(run["result"]["wall_clock_s"])
    listed = ", ".join(
        f"{seed.removeprefix('seed_')}: {sum(values) / 60:.1f} min ({len(values)} runs)"
        for seed, values in sorted(seconds.items(), key=lambda item: int(item[0].removeprefix("seed_")))
    )
    return f"Process time per seed (its finished runs' wall-clock summed; one process per run): {listed}."


def main(argv: Optional[Sequence[str]] = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m sb3_a2d.experiments.gridworld plot", description=__doc__)
    parser.add_argument("--results", type=Path, default=Path("results/gridworld"))
    parser.add_argument("--out", type=Path, default=Path("docs/results"))
    parser.add_argument(
        "--unfinished", action="store_true", help="also draw runs still in progress (each curve ends with its shortest run)"
    )
    args = parser.parse_args(argv)
    runs = read_runs(args.results, unfinished=args.unfinished)
    if not runs:
        hint = "" if args.unfinished else " (finished runs have a result.json; --unfinished draws runs in progress)"
        raise SystemExit(f"No runs under {args.results}: expected <env>/<method>/seed_<n>/progress.csv files{hint}")
    envs = sorted({env for env, _ in runs})
    figures = [plot_env(env, runs, args.out) for env in envs]
    total = sum(run["result"]["wall_clock_s"] for method_runs in runs.values() for run in method_runs if run["result"])
    text = [
        "# Gridworld reproduction",
        "",
        "Written by `python -m sb3_a2d.experiments.gridworld plot`. Final return: the stochastic trainee (the deployed "
        "policy) over the run's final evaluation episodes; the paper's evaluations are stochastic too. "
        "Interactions include those of the expert (and encoder data) for AIL and Pre-Enc.",
        "",
        table(runs),
        "",
        f"Sum of the runs' wall-clock: {total / 60:.1f} min (runs in parallel overlap; the command prints its own total).",
        "",
        per_seed_time(runs),
        "",
        *[f"![{figure.stem}]({figure.name})" for figure in figures],
        "",
    ]
    (args.out / "gridworld.md").write_text("\n".join(text))
    print(f"Wrote {', '.join(str(figure) for figure in figures)} and {args.out / 'gridworld.md'}")
