"""Tables and curves of a suite's runs, from their run folders.

    python -m a2d_experiments report --suite external --results results/external --out results/external/report

Every run's recorded hyperparameters are compared with what today's zoo entries resolve to for its method and
``--set`` overrides; a run that differs (or records none, made before results recorded them) is *stale* and the
report refuses it, naming the run and the differing keys, unless ``--allow-stale`` is passed: then stale runs
are counted and marked in the tables.

A run whose files are damaged (a ``result.json`` or ``progress.csv`` that cannot be read, is missing, or holds
values no run can produce, such as a return above the env's highest; a ``progress.csv`` that is not the one its
``result.json`` records) is left out of every table and figure, and named, with what is wrong, on stderr and in
the report; the next ``run`` command moves it aside and trains it again.
"""

import argparse
import json
import sys
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from a2d_experiments import storage
from a2d_experiments.families import FAMILIES, EnvConfig, Family
from a2d_experiments.scales import RANDOM_RETURNS_FILE, env_scale, read_random_returns, scale_words
from a2d_experiments.summaries import (
    curves,
    damaged_lines,
    first_reaching,
    format_interactions,
    made_at,
    median_first_reaching,
    method_of,
    quartiles,
)

#: Stale runs listed by name in the refusal (the rest are counted)
LISTED_STALE = 20
#: The share of the best final return a method must reach (interactions-to-target column)
TARGET_SHARE = 0.9
#: Where ``benchmarks/drivers.py`` writes the hand-coded drivers' scores (the report's ``--drivers`` default)
DRIVERS_FILE = Path("results") / "benchmarks" / "drivers.json"
#: The methods a user would run instead of A2D on the view alone: A2D's targets compare it with the best of them
VIEW_BASELINES = ("ppo_view", "recurrent_ppo")


def _recorded_overrides(run: dict[str, Any]) -> list[tuple[str, Any]]:
    spec = run["result"].get("spec", {})
    return [tuple(pair) for pair in spec.get("overrides", [])]  # type: ignore[misc]


def staleness(run: dict[str, Any], family: Family, today: dict[tuple, Any]) -> list[str]:
    """Why a finished (and sound: :func:`a2d_experiments.storage.check_run`) run is stale: nothing recorded,
    no record of its progress file, or the hyperparameter keys that differ from today's entries (empty if it is
    not stale).

    :param run: A run as :func:`a2d_experiments.storage.read_runs` gives it
    :param family: Its suite
    :param today: Cache of today's resolved hyperparameters, by (env, method, overrides)
    """
    from a2d_experiments.hyperparams import comparable, differing_hyperparams, resolve

    result = run["result"]
    if result is None:
        return []
    if "hyperparams" not in result or "provenance" not in result:
        return ["no recorded hyperparameters or provenance (made before results recorded them)"]
    if not isinstance(result.get("progress"), dict) or "sha256" not in result["progress"]:
        # A progress file that differs from its record is damage, which check_run finds
        return ["result.json records no digest of its progress.csv (made before results recorded it)"]
    method = method_of(run["method_folder"])
    if run["env"] not in family.envs or method not in family.methods:
        return [f"{run['env']}/{method} is not in the {family.name} suite"]
    overrides = _recorded_overrides(run)
    key = (run["env"], method, repr(overrides))
    if key not in today:
        today[key] = resolve(family.name, run["env"], method, overrides).record()
    # Constructor defaults, the policy's and the env's registration are compared where the run recorded them
    recorded = ("defaults" in result, "env_registration" in result, "policy_defaults" in result)
    return differing_hyperparams(comparable(result, *recorded), comparable(today[key], *recorded))


def check_stale(runs: list[dict[str, Any]], family: Family, allow_stale: bool) -> int:
    """Mark every run's ``stale`` reasons; refuse stale runs unless ``allow_stale``.

    :return: the number of stale runs
    :raises SystemExit: naming the stale runs and what differs, if some are and ``allow_stale`` is off
    """
    today: dict[tuple, Any] = {}
    stale = []
    for run in runs:
        run["stale"] = staleness(run, family, today)
        if run["stale"]:
            stale.append(run)
    if stale and not allow_stale:
        listed = "\n".join(f"  {run['folder']}: {', '.join(run['stale'])}" for run in stale[:LISTED_STALE])
        more = f"\n  ... and {len(stale) - LISTED_STALE} more" if len(stale) > LISTED_STALE else ""
        raise SystemExit(
            f"{len(stale)} run(s) were made with other hyperparameters than today's zoo entries resolve to "
            f"(differing keys listed):\n{listed}{more}\n"
            "Rerun them (delete their folders first), or pass --allow-stale to report them marked as stale."
        )
    return len(stale)


# ----- tables and curves shared by the driving and external suites -----
# (Markdown tables are written by hand, line by line: why in a2d_experiments.summaries)


def plot_curves(
    title: str,
    groups: dict[str, list[dict[str, Any]]],
    labels: dict[str, str],
    path: Path,
    band: tuple | None = None,
) -> Path:
    """One figure of the stochastic trainee's return against interactions, per method the median and the band
    between the quartiles over seeds.

    :param title: Figure title
    :param groups: Method folder -> runs
    :param labels: Method folder -> legend label
    :param path: PNG file to write
    :param band: The env's return range, drawn as the plot's limits where given
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for index, (folder, runs) in enumerate(sorted(groups.items())):
        x, median, low, high = curves(runs, "trainee_return")
        color = f"C{index % 10}"
        ax.plot(x, median, color=color, marker=".", markersize=3, label=f"{labels[folder]} ({len(runs)})")
        ax.fill_between(x, low, high, color=color, alpha=0.2)
    if band is not None:
        ax.set_ylim(band[0] - 0.02 * (band[1] - band[0]), band[1] + 0.02 * (band[1] - band[0]))
    ax.set_xlabel("environment interactions")
    ax.set_ylabel("return (stochastic policy)")
    ax.set_title(f"{title}: median and quartiles over seeds (n)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with storage.atomic_path(path) as temporary:
        fig.savefig(temporary, dpi=100)
    plt.close(fig)
    return path


def _label(family: Family, folder: str) -> str:
    method, *overrides = folder.split("@")
    label = family.methods[method].label if method in family.methods else method
    return label + "".join(f", {override}" for override in overrides)


def _stale_cell(runs: list[dict[str, Any]]) -> str:
    count = sum(bool(run.get("stale")) for run in runs)
    return f"{count}/{len(runs)}" if count else "—"


def _median_wall_clock(runs: Sequence[dict[str, Any]]) -> float | None:
    seconds = [run["result"]["wall_clock_s"] for run in runs if run["result"] and "wall_clock_s" in run["result"]]
    return float(np.median(seconds)) if seconds else None


def external_table(
    family: Family,
    env: str,
    groups: dict[str, list[dict[str, Any]]],
    scale: tuple[float, float] | None = None,
    random_returns: dict[str, float] | None = None,
) -> list[str]:
    """The Markdown table of one env of a suite scored by returns: final return per method, interactions and
    training wall-clock to 90 % of the best final return of any method, and A2D minus the best baseline on the
    view (PPO, or RecurrentPPO where the suite has it) as a fraction of the env's scale.

    :param scale: The returns scored 0 and 1 (:func:`env_scale`); default: the env's return range
    """
    if scale is None and family.normalisation == "return_range":
        scale = family.envs[env].return_range
    low, high = scale or (float("nan"), float("nan"))
    finals = {
        folder: [run["result"][family.report_metric] for run in runs if run["result"] is not None]
        for folder, runs in groups.items()
    }
    medians = {folder: float(np.median(values)) for folder, values in finals.items() if values}
    best = max(medians.values()) if medians else float("nan")
    # Without a scale, 90 % of the way from the worst median to the best
    floor = low if scale else min(medians.values(), default=float("nan"))
    target = floor + TARGET_SHARE * (best - floor)
    config = family.envs[env]
    references = config.reference_returns
    reference_line = []
    if references:
        named = ", ".join(f"{name} {value:g}" for name, value in references.items())
        reference_line = [f"Reference returns: {named}.", ""]
    # The env's own target (e.g. the optimum with memory), if it has one
    goal_name, goal = next(iter(references.items())) if references else ("", float("nan"))
    goal_column = f" | final return ≥ {goal_name} − {config.target_tolerance:g}" if references else ""
    wall_clock = family.normalisation != "return_range"
    wall_clock_columns = " | training wall-clock to it, median (s) | wall-clock, median (s)" if wall_clock else ""
    lines = [
        f"## {env} (`{config.env_id}`, {scale_words(family, env, scale, groups, random_returns or {})})",
        "",
        *reference_line,
        "| method | seeds | final return, median [25 %, 75 %] | per seed "
        f"| interactions to {TARGET_SHARE * 100:.0f} % of the best final return ({target:.3g}), median (a seed that "
        f"never reaches it counts as later than all){wall_clock_columns} "
        f"| seeds reaching it{goal_column} | stale runs |",
        "|---|---|---|---|---|---|" + ("---|" if references else "") + ("---|---|" if wall_clock else "") + "---|",
    ]
    to_target: dict[str, float | None] = {}
    for folder, runs in sorted(groups.items(), key=lambda item: list(family.methods).index(method_of(item[0]))):
        finished = [run for run in runs if run["result"] is not None]
        reached = [first_reaching(run, target) for run in finished]
        to_target[folder] = median_first_reaching(reached)
        wall_clock_cells = ""
        if wall_clock:
            seconds = median_first_reaching(
                [first_reaching(run, target, value="train_wall_clock_s") for run in finished]
            )
            total = _median_wall_clock(finished)
            wall_clock_cells = f" | {format_interactions(seconds)} | {format_interactions(total)}"
        goal_cell = ""
        if references:
            at_goal = sum(value >= goal - config.target_tolerance for value in finals[folder])
            goal_cell = f" | {at_goal}/{len(finals[folder])}"
        lines.append(
            f"| {_label(family, folder)} | {len(finished)} | {quartiles(finals[folder])} "
            f"| {', '.join(f'{value:.2f}' for value in finals[folder]) or '—'} "
            f"| {format_interactions(to_target[folder])}{wall_clock_cells} "
            f"| {sum(value is not None for value in reached)}/{len(finished)}{goal_cell} "
            f"| {_stale_cell(runs)} |"
        )
    baselines = [method for method in VIEW_BASELINES if method in medians]
    a2d = family.recommended
    if a2d in medians and baselines and high > low:
        baseline = max(baselines, key=lambda method: medians[method])
        ours, theirs = family.methods[a2d].label, family.methods[baseline].label
        gap = (medians[a2d] - medians[baseline]) / (high - low)
        span = "the return range" if family.normalisation == "return_range" else "the random-to-oracle span"
        lines += [
            "",
            f"{ours} − {theirs}, medians: {gap:+.3f} of {span}; interactions to {target:.3g}: {ours} "
            f"{format_interactions(to_target[a2d])}, {theirs} {format_interactions(to_target[baseline])}.",
        ]
    return [*lines, ""]


#: Driving metrics of the table: ``result.json``'s ``driving`` block, (evaluation, key, column title)
DRIVING_COLUMNS = (
    ("deterministic", "return", "return"),
    ("deterministic", "waypoints_pct", "% waypoints"),
    ("deterministic", "child_collision_pct", "% child collisions"),
    ("deterministic", "route_completion_pct", "% routes completed"),
    ("stochastic", "child_collision_pct", "% child collisions (stochastic)"),
)


def reference_driver_lines(config: EnvConfig, drivers: Sequence[dict[str, Any]]) -> tuple[list[str], float | None]:
    """The sentence naming the env's reference drivers' scores, and the target return (the first driver's), from
    the rows ``benchmarks/drivers.py`` writes (``None`` where the first driver has no row for the env)."""
    if not config.reference_drivers:
        return [], None
    rows = {row["driver"]: row for row in drivers if row.get("env") == config.env_id}
    found = [name for name in config.reference_drivers if name in rows]
    if not found:
        return [
            f"No scores of the hand-coded drivers ({', '.join(config.reference_drivers)}) for this id: "
            f"`python benchmarks/drivers.py` measures them (`{DRIVERS_FILE}`).",
            "",
        ], None
    commits = sorted({str(rows[name].get("provenance", {}).get("git_commit", "unknown"))[:7] for name in found})
    named = "; ".join(
        f"{name} {rows[name]['return']:.1f} ({100 * rows[name]['child_collision_rate']:.0f} % child collisions)"
        for name in found
    )
    lines = [
        f"Hand-coded drivers (`benchmarks/drivers.py`, {rows[found[0]]['episodes']} episodes, commit "
        f"{', '.join(commits)}): {named}.",
        "",
    ]
    first = config.reference_drivers[0]
    return lines, (float(rows[first]["return"]) if first in rows else None)


def driving_table(
    family: Family, env: str, groups: dict[str, list[dict[str, Any]]], drivers: Sequence[dict[str, Any]] = ()
) -> list[str]:
    """The Markdown table of one driving variant: the paper's metrics, median [25 %, 75 %] over seeds, and where
    the env names reference drivers, their scores (``drivers``: the rows of ``benchmarks/drivers.py``) and how
    many seeds' deterministic return comes within the env's tolerance of the first one's."""
    config = family.envs[env]
    reference_lines, target = reference_driver_lines(config, drivers)
    goal_title = (
        f" | return ≥ {config.reference_drivers[0]} − {config.target_tolerance:g}" if target is not None else ""
    )
    lines = [
        f"## {env} (`{config.env_id}`)",
        "",
        *reference_lines,
        "| method | seeds | " + " | ".join(title for _, _, title in DRIVING_COLUMNS) + f"{goal_title} | stale runs |",
        "|---|---|" + "---|" * len(DRIVING_COLUMNS) + ("---|" if target is not None else "") + "---|",
    ]
    for folder, runs in sorted(groups.items(), key=lambda item: list(family.methods).index(method_of(item[0]))):
        finished = [run["result"] for run in runs if run["result"] is not None and "driving" in run["result"]]
        cells = [
            quartiles([result["driving"][mode][key] for result in finished], 1) for mode, key, _ in DRIVING_COLUMNS
        ]
        if target is not None:
            returns = [result["driving"]["deterministic"]["return"] for result in finished]
            cells.append(f"{sum(value >= target - config.target_tolerance for value in returns)}/{len(returns)}")
        lines.append(
            f"| {_label(family, folder)} | {len(finished)} | " + " | ".join(cells) + f" | {_stale_cell(runs)} |"
        )
    return [*lines, ""]


def write_suite_report(
    family: Family,
    runs: list[dict[str, Any]],
    out: Path,
    command: str,
    drivers: Sequence[dict[str, Any]] = (),
    damaged: Sequence[str] = (),
    random_returns: dict[str, float] | None = None,
) -> list[Path]:
    """The table (``<suite>.md``) and one figure per env (``<suite>_<env>.png``) of a suite other than the
    gridworlds.

    :param drivers: The hand-coded drivers' scores (rows of ``benchmarks/drivers.py``) the driving tables show
    :param random_returns: ``env -> the random policy's mean return`` (:func:`read_random_returns`), which the
        suites with ``normalisation="random_oracle"`` score 0
    :param damaged: The lines that list the damaged runs left out (:func:`a2d_experiments.summaries.damaged_lines`)
    :return: the files written
    """
    by_env: dict[str, dict[str, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for run in runs:
        by_env[run["env"]][run["method_folder"]].append(run)
    metric = (
        "the stochastic trainee's return" if family.report_metric == "final_trainee_return" else family.report_metric
    )
    experts = any(method.needs_expert for method in family.methods.values())
    lines = [
        f"# The {family.name} suite",
        "",
        f"Written by `{command}`. Final return: {metric} (the deployed policy) over each run's final evaluation "
        "episodes. Curves and interactions: the evaluations during training"
        + ("; AIL's interactions include those of its RL (MDP) expert (its wall-clock does not)." if experts else ".")
        + (" Driving metrics: the deterministic policy unless marked." if family.final_evaluation == "driving" else ""),
        "",
        made_at(runs),
        "",
        *damaged,
    ]
    stale = sum(bool(run.get("stale")) for run in runs)
    if stale:
        lines += [
            f"**{stale} run(s) are stale** (other hyperparameters than today's entries; `stale runs` counts them).",
            "",
        ]
    files = []
    scales: dict[str, tuple[float, float] | None] = {}
    for env in sorted(by_env):
        groups = {folder: list(method_runs) for folder, method_runs in by_env[env].items()}
        scales[env] = env_scale(family, env, groups, random_returns or {}) if env in family.envs else None
        if family.final_evaluation == "driving":
            lines += driving_table(family, env, groups, drivers)
        else:
            lines += external_table(family, env, groups, scales[env], random_returns)
        labels = {folder: _label(family, folder) for folder in groups}
        figure = plot_curves(env, groups, labels, out / f"{family.name}_{env}.png", family.envs[env].return_range)
        lines += [f"![{figure.stem}]({figure.name})", ""]
        files.append(figure)
    if family.final_evaluation == "returns":
        from a2d_experiments.aggregate import write_aggregate

        normalisation = (
            "Normalised per env by its return range: 0 its lowest return, 1 its highest."
            if family.normalisation == "return_range"
            else "Normalised per env: 0 the uniformly random policy's mean return (`benchmarks/random_returns.py`), "
            "1 the median final return of the privileged oracle (RL (MDP)); envs without both are left out."
        )
        aggregate_files, aggregate_lines = write_aggregate(
            runs,
            scales.get,
            out,
            family.name,
            labels={run["method_folder"]: _label(family, run["method_folder"]) for run in runs},
            metric=family.report_metric,
            normalisation=normalisation,
        )
        files += aggregate_files
        lines += aggregate_lines
    out.mkdir(parents=True, exist_ok=True)
    with storage.atomic_write(out / f"{family.name}.md") as file:
        file.write("\n".join(lines))
    return [*files, out / f"{family.name}.md"]


def read_drivers(path: Path) -> list[dict[str, Any]]:
    """The hand-coded drivers' scores in ``path`` (``benchmarks/drivers.py``'s rows), none if it is missing.

    :raises SystemExit: naming the file, if it is not a JSON list
    """
    if not path.is_file():
        return []
    try:
        rows = json.loads(path.read_bytes())
    except ValueError as error:
        raise SystemExit(f"{path}: not JSON ({error}); write it again with python benchmarks/drivers.py") from None
    if not isinstance(rows, list) or not all(isinstance(row, dict) for row in rows):
        raise SystemExit(f"{path}: not a JSON list of rows; write it again with python benchmarks/drivers.py")
    return rows


def report_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m a2d_experiments report",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--suite", default="gridworld", choices=list(FAMILIES))
    parser.add_argument("--results", type=Path, default=None, help="results root (default: results/<suite>)")
    parser.add_argument("--out", type=Path, default=None, help="where the report goes (default: <results>/report)")
    parser.add_argument(
        "--unfinished",
        action="store_true",
        help="also draw runs still in progress (each curve ends with its shortest run)",
    )
    parser.add_argument("--allow-stale", action="store_true", help="report stale runs too, marked as such")
    parser.add_argument(
        "--drivers",
        type=Path,
        default=DRIVERS_FILE,
        help=f"the hand-coded drivers' scores that driving tables show (default: {DRIVERS_FILE}, from "
        "benchmarks/drivers.py; left out where the file is missing)",
    )
    parser.add_argument(
        "--random-returns",
        type=Path,
        default=RANDOM_RETURNS_FILE,
        help=f"the random policy's returns that the control and popgym suites score 0 (default: "
        f"{RANDOM_RETURNS_FILE}, from benchmarks/random_returns.py; without it their aggregate is left out)",
    )
    return parser


def main(argv: Sequence[str] | None = None) -> list[Path]:
    """``python -m a2d_experiments report ...``: check the runs, write the tables and figures.

    :return: the files written
    """
    args = report_parser().parse_args(argv)
    family = FAMILIES[args.suite]
    results = args.results if args.results is not None else Path("results") / family.name
    out = args.out if args.out is not None else results / "report"
    runs, damaged = storage.scan_runs(results, unfinished=args.unfinished)
    for item in damaged:
        print(f"Damaged run, left out of the report: {item}", file=sys.stderr)
    if not runs:
        hint = "" if args.unfinished else " (finished runs have a result.json; --unfinished draws runs in progress)"
        if damaged:
            hint = f"; {len(damaged)} damaged run(s), listed above (rerun the run command to redo them)"
        raise SystemExit(f"No runs under {results}: expected <env>/<method>/seed_<n>/progress.csv files{hint}")
    check_stale(runs, family, args.allow_stale)
    command = f"python -m a2d_experiments report --suite {family.name}"
    listed = damaged_lines(damaged, results)
    if family.name == "gridworld":
        from a2d_experiments.plots import group_runs, write_report

        files = write_report(group_runs(runs), out, command, listed)
    else:
        drivers = read_drivers(args.drivers)
        random_returns = read_random_returns(args.random_returns, family.name)
        files = write_suite_report(family, runs, out, command, drivers, listed, random_returns)
    print(f"Wrote {', '.join(str(path) for path in files)}")
    return files
