"""The README's main job, start to exit: the wall-clock of the command a new user runs first, and the trainee's
return it prints, against Tiger Door's POMDP optimum.

The job is the README's command, run as a fresh process per seed (``--seed`` added, so that runs can be repeated:
without it rl-zoo draws a seed, and the episode lengths of the evaluations with it), with the working directory a
temporary folder, so that its ``logs/`` go nowhere. Each line prints the seconds from the process's start to its
exit (imports, env creation, training, evaluations and the final evaluation included) and the printed trainee
return; the last line the median seconds and whether every run reached the optimum (within 0.3). The load average
is printed first and last: time on an otherwise idle machine.

    python benchmarks/readme_job.py --seeds 3
"""

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The README's command, after ``python``
COMMAND = ["-m", "sb3_a2d.train", "--algo", "a2d_trpo", "--env", "a2d_envs/TigerDoor-v0"]
#: Tiger Door's best return without the hidden state, and how close counts as reached
OPTIMUM, TOLERANCE = 2.0, 0.3
TRAINEE_RETURN = re.compile(r"trainee return:\s+(-?[0-9.]+)")


def load_line() -> str:
    load = ", ".join(f"{value:.2f}" for value in os.getloadavg())
    return f"{os.cpu_count()} cores, load average {load} (1, 5, 15 min)"


def run_job(seed: int, extra: list[str]) -> tuple[float, float]:
    """The job with ``seed``: its seconds from start to exit and the trainee return it printed."""
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        result = subprocess.run(
            [sys.executable, *COMMAND, "--seed", str(seed), *extra], cwd=folder, capture_output=True, text=True
        )
        seconds = time.perf_counter() - start
    if result.returncode != 0:
        raise RuntimeError(f"The job with seed {seed} failed (exit {result.returncode}):\n{result.stderr[-3000:]}")
    match = TRAINEE_RETURN.search(result.stdout)
    if match is None:
        raise RuntimeError(f"The job with seed {seed} printed no trainee return:\n{result.stdout[-3000:]}")
    return seconds, float(match.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=3, help="runs, with seeds 0, 1, ...")
    parser.add_argument("--write", type=Path, default=None, help="also write the printed lines to this file")
    args, extra = parser.parse_known_args()
    lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    say(f"commit {commit or 'unknown'}; python {' '.join(COMMAND + extra)}; {load_line()}")
    seconds, returns = [], []
    for seed in range(args.seeds):
        elapsed, trainee_return = run_job(seed, extra)
        seconds.append(elapsed)
        returns.append(trainee_return)
        say(f"seed {seed}: {elapsed:6.1f} s start to exit, trainee return {trainee_return:.2f}")
    reached = all(value >= OPTIMUM - TOLERANCE for value in returns)
    say(f"median {statistics.median(seconds):.1f} s (min {min(seconds):.1f}, max {max(seconds):.1f}); trainee at the "
        f"optimum {OPTIMUM} (within {TOLERANCE}) on every seed: {reached}; {load_line()}")  # fmt: skip
    if args.write is not None:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
