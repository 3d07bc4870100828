"""cProfile one gridworld harness run on a small budget and print where its time goes (cumulative, top entries).

Run two side by side to see them as ``--workers 2`` runs them (each run uses one torch thread):

    python benchmarks/profile_run.py TigerDoor a2d_image 20480 &
    python benchmarks/profile_run.py TigerDoor rl_image 20480
"""

import argparse
import cProfile
import pstats
import shutil
import tempfile
import time
from pathlib import Path

from a2d_experiments.gridworld import ENVS, METHODS, RunSpec, run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("env", choices=list(ENVS))
    parser.add_argument("method", choices=list(METHODS))
    parser.add_argument("budget", type=int, help="interactions (AIL and Pre-Enc need an RL (MDP) expert: not here)")
    parser.add_argument("--entries", type=int, default=45, help="profile lines to print")
    args = parser.parse_args()
    if METHODS[args.method].needs_expert:
        raise SystemExit(f"{args.method} starts from an RL (MDP) expert: profile it through the harness instead")
    out = Path(tempfile.mkdtemp(prefix="profile_run_"))
    try:
        # No evaluation during training (a huge eval_freq), and a short final one, as the harness would run it
        spec = RunSpec(args.env, args.method, 0, args.budget, str(out), eval_freq=10**9, final_eval_episodes=10)
        profile = cProfile.Profile()
        start = time.perf_counter()
        profile.enable()
        run(spec)
        profile.disable()
        print(
            f"{args.env} {args.method}, {args.budget} interactions: {time.perf_counter() - start:.1f} s under cProfile"
        )
        pstats.Stats(profile).sort_stats("cumulative").print_stats(args.entries)
    finally:
        shutil.rmtree(out)


if __name__ == "__main__":
    main()
