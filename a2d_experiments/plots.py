"""Figures and the results table of the gridworld reproduction, in the paper's style.

    python -m a2d_experiments report --suite gridworld --results results/gridworld --out results/gridworld/report

Reward is normalised as in the paper (the MDP optimum sits at -1), on a symlog axis, as the median and 25-75 %
band over seeds; AIL and Pre-Enc curves start at the interactions their expert (and encoder data) cost.
"""

from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import a2d_envs  # noqa: F401  (registers the ids)
from a2d_experiments.families import GRIDWORLD
from a2d_experiments.storage import atomic_path, atomic_write
from a2d_experiments.storage import read_runs as read_run_list
from a2d_experiments.summaries import (
    curves,
    first_reaching,
    format_interactions,
    made_at,
    median_first_reaching,
    method_of,
    quartiles,
)

ENVS = {name: env.env_id for name, env in GRIDWORLD.envs.items()}
METHODS = GRIDWORLD.methods
#: ``(env, method folder) -> [run, ...]``, each run as :func:`a2d_experiments.storage.read_runs` gives it
Runs = dict[tuple[str, str], list[dict[str, Any]]]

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
#: A run has reached its optimum when its stochastic return is within this of it (the learning targets' margin)
TOLERANCE = 0.3


def optima(env: str) -> dict[str, float]:
    """The MDP and POMDP optima of a gridworld and the return of imitating the MDP expert blindly."""
    unwrapped = gym.make(ENVS[env]).unwrapped
    return {"mdp": unwrapped.mdp_optimum, "pomdp": unwrapped.pomdp_optimum, "blind": unwrapped.blind_imitation_return}


def gridworld_normaliser(env: str) -> tuple[float, float] | None:
    """The returns a gridworld's normalised score maps to 0 and 1 (blind imitation, MDP optimum), or ``None`` for
    an env without both."""
    if env not in ENVS:
        return None
    unwrapped = gym.make(ENVS[env]).unwrapped
    blind, mdp = getattr(unwrapped, "blind_imitation_return", None), getattr(unwrapped, "mdp_optimum", None)
    return None if blind is None or mdp is None else (float(blind), float(mdp))


def group_runs(runs: list[dict[str, Any]]) -> Runs:
    """``(env, method folder) -> [run, ...]`` from a list of runs."""
    grouped: Runs = defaultdict(list)
    for run in runs:
        grouped[(run["env"], run["method_folder"])].append(run)
    return dict(grouped)


def read_runs(results: Path, unfinished: bool = False) -> Runs:
    """``(env, method folder) -> [run, ...]`` with each run's progress rows and result (``None`` if unfinished).

    :param results: The runner's ``--out`` folder
    :param unfinished: Whether to include runs still in progress (they have no ``result.json``); a method's curve
        ends where its shortest run does, so by default they are left out
    """
    return group_runs(read_run_list(results, unfinished=unfinished))


def stale_count(method_runs: list[dict[str, Any]]) -> int:
    """How many of these runs the report marked as stale (made with other settings than today's entries)."""
    return sum(bool(run.get("stale")) for run in method_runs)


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


def plot_env(env: str, runs: Runs, out: Path) -> Path:
    """The paper-style figure of one gridworld: normalised reward and F(psi), median and quartiles over seeds."""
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
        stale = " [stale]" if stale_count(method_runs) else ""
        reward_ax.plot(
            x,
            median - shift,
            color=color,
            marker=".",
            markersize=3,
            label=f"{label_of(folder)} ({len(method_runs)}){stale}",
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
    with atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=110)
    plt.close(fig)
    return path


def table(runs: Runs) -> str:
    """The results table: per (env, method folder), final returns against the paper's, how many seeds reached
    the optimum and when, wall-clock per run, and how many runs are stale."""
    # Markdown tables are written by hand (why: a2d_experiments.summaries)
    lines = [
        "| env | method | final return, median [25 %, 75 %] | per seed | paper | final return ≥ optimum − 0.3 | "
        "reached it at some evaluation | interactions to first reach it, median (a seed that never does counts as "
        "later than all) | wall-clock per run (median) | "
        "stale runs |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (env, folder), method_runs in sorted(runs.items()):
        best = optima(env)
        method = method_of(folder)
        sees_state = METHODS[method].sees_state if method in METHODS else False
        target = (best["mdp"] if sees_state else best["pomdp"]) - TOLERANCE
        finished = [run for run in method_runs if run["result"] is not None]
        finals = [run["result"]["final_trainee_return"] for run in finished]
        reached = [first_reaching(run, target) for run in finished]
        paper = paper_claim(env, folder)
        seconds = [run["result"]["wall_clock_s"] for run in finished]
        lines.append(
            f"| {env} | {label_of(folder)} | {quartiles(finals)} "
            f"| {', '.join(f'{value:.2f}' for value in finals) or '—'} "
            f"| {paper} | {sum(final >= target for final in finals)}/{len(finished)} (≥ {target:g}) "
            f"| {sum(value is not None for value in reached)}/{len(finished)} "
            f"| {format_interactions(median_first_reaching(reached))} "
            f"| {f'{np.median(seconds):.0f} s' if seconds else '—'} "
            f"| {f'{stale_count(method_runs)}/{len(method_runs)}' if stale_count(method_runs) else '—'} |"
        )
    return "\n".join(lines)


def per_seed_time(runs: Runs) -> str:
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


def write_report(runs: Runs, out: Path, command: str, damaged: Sequence[str] = ()) -> list[Path]:
    """Write the figures (``gridworld_<env>.png``) and the table (``gridworld.md``) of ``runs`` into ``out``.

    :param runs: The runs, grouped (:func:`group_runs`); a run with a non-empty ``stale`` list is marked
    :param out: Folder of the report
    :param command: The command that wrote it, quoted in the table's header
    :param damaged: The lines that list the damaged runs left out (:func:`a2d_experiments.summaries.damaged_lines`)
    :return: the files written
    """
    from a2d_experiments.aggregate import write_aggregate

    envs = sorted({env for env, _ in runs})
    figures = [plot_env(env, runs, out) for env in envs]
    aggregate_files, aggregate_lines = write_aggregate(
        [run for method_runs in runs.values() for run in method_runs],
        gridworld_normaliser,
        out,
        "gridworld",
        labels={folder: label_of(folder) for _, folder in runs},
        normalisation="Normalised per env: 0 is the return of imitating the MDP expert blindly, 1 the MDP optimum.",
    )
    total = sum(run["result"]["wall_clock_s"] for method_runs in runs.values() for run in method_runs if run["result"])
    stale = sum(stale_count(method_runs) for method_runs in runs.values())
    text = [
        "# Gridworld reproduction",
        "",
        f"Written by `{command}`. Final return: the stochastic trainee (the deployed "
        "policy) over the run's final evaluation episodes; the paper's evaluations are stochastic too. "
        "Interactions include those of the expert (and encoder data) for AIL and Pre-Enc.",
        "",
        made_at([run for method_runs in runs.values() for run in method_runs]),
        "",
        *damaged,
        *(
            [
                f"**{stale} run(s) are stale**: they record other hyperparameters than today's zoo entries resolve to, "
                "or none (made before results recorded them); `stale runs` counts them per row.",
                "",
            ]
            if stale
            else []
        ),
        table(runs),
        "",
        f"Sum of the runs' wall-clock: {total / 60:.1f} min (runs in parallel overlap; the command prints its own "
        "total).",
        "",
        per_seed_time(runs),
        "",
        *[f"![{figure.stem}]({figure.name})" for figure in figures],
        "",
        *aggregate_lines,
    ]
    out.mkdir(parents=True, exist_ok=True)
    with atomic_write(out / "gridworld.md") as file:
        file.write("\n".join(text))
    return [*figures, *aggregate_files, out / "gridworld.md"]
