"""Learning per interaction before and after a change of settings: each method's median stochastic return over its
seeds at a few budget points, from two results roots of the experiment runner (e.g. the committed runs of an
earlier commit, checked out with ``git worktree add``, and today's).

A method learns worse when its median after the change is below the one before at some point, by more than
``--margin``; the table marks it. The value at a budget point is a run's last evaluation at or before it.
``--csv`` writes the table with both roots' commits (from their runs' provenance); ``--write`` writes the printed
lines as a Markdown page for the docs, with the commits in place of the roots' paths.

    python benchmarks/fairness.py --suite gridworld --before /tmp/old/results/gridworld --after results/gridworld \\
        --points 102400 204800 389120 --write results/benchmarks/fairness_gridworld.md
"""

import argparse
import csv
import statistics
import subprocess
from collections import defaultdict
from pathlib import Path

from a2d_experiments import storage
from a2d_experiments.families import FAMILIES
from a2d_experiments.summaries import method_of


def at_points(results: Path, points: list[int]) -> tuple[dict[tuple[str, str], list[list[float]]], set[str]]:
    """``(env, method) -> per point, the finished runs' returns there`` and the commits the runs record."""
    values: dict[tuple[str, str], list[list[float]]] = defaultdict(lambda: [[] for _ in points])
    commits = set()
    for run in storage.read_runs(results):
        if run["result"] is None:
            continue
        commits.add(str(run["result"].get("provenance", {}).get("git_commit", "unrecorded"))[:10])
        rows = storage.progress_rows(run["folder"] / storage.PROGRESS_FILE)
        key = (run["env"], method_of(run["method_folder"]))
        for index, point in enumerate(points):
            reached = [row for row in rows if row["interactions"] <= point]
            if reached:
                values[key][index].append(reached[-1]["trainee_return"])
    return values, commits


def describe(commits: set[str], root: Path) -> str:
    """The commits a root's runs record; for runs that record none, the commit of the checkout holding the root."""
    named = sorted(commit for commit in commits if commit != "unrecorded")
    if len(named) < len(commits):
        checkout = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short=10", "HEAD"], capture_output=True, text=True
        )
        where = checkout.stdout.strip() or "unknown"
        named.append(f"runs that record no commit, from a checkout at {where}")
    return ", ".join(named)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--suite", default="gridworld", choices=list(FAMILIES))
    parser.add_argument("--before", type=Path, required=True, help="results root of the earlier settings")
    parser.add_argument("--after", type=Path, required=True, help="results root of the new settings")
    parser.add_argument("--points", type=int, nargs="+", required=True, help="budget points, in interactions")
    parser.add_argument("--margin", type=float, default=0.3, help="a drop of more than this counts as worse")
    parser.add_argument("--min-seeds", type=int, default=3, help="points with fewer seeds on either side: —")
    parser.add_argument("--csv", type=Path, default=None)
    parser.add_argument("--write", type=Path, default=None, help="also write the table as a Markdown page")
    args = parser.parse_args()
    before, before_commits = at_points(args.before, args.points)
    after, after_commits = at_points(args.after, args.points)
    before_text, after_text = describe(before_commits, args.before), describe(after_commits, args.after)
    print(f"before: {args.before} ({before_text})")
    print(f"after : {args.after} ({after_text})")
    header = ["env", "method"] + [f"{point:,}: before → after (seeds)" for point in args.points] + ["worse"]
    table = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    print("\n".join(table))
    rows = []
    for key in sorted(set(before) & set(after)):
        cells, worse = [], False
        for index in range(len(args.points)):
            old, new = before[key][index], after[key][index]
            if min(len(old), len(new)) < args.min_seeds:
                cells.append("—")
                continue
            old_median, new_median = statistics.median(old), statistics.median(new)
            worse = worse or new_median < old_median - args.margin
            cells.append(f"{old_median:.2f} → {new_median:.2f} ({len(old)}, {len(new)})")
        rows.append([*key, *cells, "yes" if worse else "no"])
        table.append("| " + " | ".join(rows[-1]) + " |")
        print(table[-1])
    if args.write is not None:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        page = [
            f"Written by `python benchmarks/fairness.py --suite {args.suite} --points "
            + " ".join(str(point) for point in args.points)
            + f"`. Median stochastic return over seeds at each budget point (a run's last evaluation at or before it); "
            f"before: {before_text}; after: {after_text}. `worse`: the median after is below the one before by "
            f"more than {args.margin} at some point; `—`: fewer than {args.min_seeds} seeds on a side.",
            "",
            *table,
        ]
        args.write.write_text("\n".join(page) + "\n")
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with open(args.csv, "w", newline="") as file:
            writer = csv.writer(file)
            writer.writerow(["# before", str(args.before), before_text])
            writer.writerow(["# after", str(args.after), after_text])
            writer.writerow(header)
            writer.writerows(rows)


if __name__ == "__main__":
    main()
