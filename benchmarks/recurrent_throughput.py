"""Training throughput of RecurrentA2D against sb3-contrib's RecurrentPPO with the same trainee network.

Both are built from the package's rl-zoo entries for the env (``zoo_configs/recurrent_a2d.yml`` and
``zoo_configs/ppo_lstm.yml``: the same LSTM, rollout shape and discount), learn one iteration to warm up, then
``--steps`` env steps (updates included), one after the other in this process. RecurrentPPO reads only the
trainee's view; RecurrentA2D also runs its feed-forward expert, the trainee's recurrent value fit and the
projection over the imitation buffer's sequences. Timings compare only within one run on an otherwise idle
machine; the load average is printed after each pair.

    python benchmarks/recurrent_throughput.py --env a2d_envs/TigerDoorMemory-v0 a2d_envs/MiniGrid-MemoryS7-View3-v0 \\
        --write results/benchmarks/recurrent_throughput.txt
"""

import argparse
import os
import time
from pathlib import Path

import rl_zoo3
import torch as th

import a2d_envs  # noqa: F401
from a2d_experiments.provenance import git_state
from sb3_a2d.zoo import load_zoo_config, register_zoo_algorithms


def steps_per_second(algo: str, env_id: str, steps: int) -> float:
    """Env steps per second of ``algo``'s zoo entry for ``env_id``, after one warm-up iteration."""
    config = load_zoo_config(algo, env_id)
    model = rl_zoo3.ALGOS[algo](env=config.make_vec_env(seed=0), seed=0, device="cpu", **config.hyperparams)
    model.learn(model.n_steps * model.n_envs)  # warm-up: first rollout and update (allocations, lazy init)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def load_line() -> str:
    return "load average " + ", ".join(f"{value:.2f}" for value in os.getloadavg()) + f" on {os.cpu_count()} cores"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", nargs="+", default=["a2d_envs/TigerDoorMemory-v0"], help="ids with entries for both")
    parser.add_argument("--steps", type=int, default=6144)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--write", type=Path, default=None, help="also write the printed lines to this file")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    register_zoo_algorithms()
    lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    git = git_state()
    commit = (git["git_commit"] or "unknown")[:7] + (" (with uncommitted changes)" if git["git_dirty"] else "")
    say(f"commit {commit}, torch {th.__version__}, {args.steps} timed env steps per model, "
        f"{args.threads} torch thread(s)")  # fmt: skip
    for env_id in args.env:
        recurrent_ppo = steps_per_second("ppo_lstm", env_id, args.steps)
        recurrent_a2d = steps_per_second("recurrent_a2d", env_id, args.steps)
        say(f"{env_id}: RecurrentPPO {recurrent_ppo:7.1f}, RecurrentA2D {recurrent_a2d:7.1f} env-steps/s, "
            f"ratio RecurrentA2D / RecurrentPPO = {recurrent_a2d / recurrent_ppo:.2f} ({load_line()})")  # fmt: skip
    if args.write is not None:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
