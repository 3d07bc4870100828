"""How far the harness's per-evaluation protocol (at most 2000 interactions over 16 envs, completed episodes only)
is from a long evaluation, for the RL (MDP) experts a harness run saved.

An evaluation leaves out the episodes still running when its interactions run out, which could favour short
episodes. This runs ``--repeats`` such evaluations of each expert's stochastic policy and one evaluation over
``--episodes`` episodes, and prints both means with their standard errors.

    python -m a2d_experiments.gridworld --env TigerDoor FrozenLake --methods rl_mdp --seeds 2 --budget 400000
    python benchmarks/eval_protocol.py --results results/gridworld --seeds 0 1
"""

import argparse
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3 import PPO

from a2d_experiments.evaluation import evaluate_returns
from a2d_experiments.gridworld import ENVS
from sb3_a2d.zoo import load_zoo_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", type=Path, default=Path("results/gridworld"))
    parser.add_argument("--env", nargs="+", default=["TigerDoor", "FrozenLake"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--repeats", type=int, default=40)
    parser.add_argument("--episodes", type=int, default=20_000)
    args = parser.parse_args()
    th.set_num_threads(1)
    for env_name in args.env:
        config = load_zoo_config("ppo", ENVS[env_name], env_kwargs={"observation_keys": ["state"]})
        for seed in args.seeds:
            path = args.results / env_name / "rl_mdp" / f"seed_{seed}" / "expert.zip"
            if not path.is_file():
                raise SystemExit(f"No expert at {path}: run the harness's rl_mdp runs first (see this script's help)")
            expert = PPO.load(path, device="cpu")
            predict = expert.predict
            env = config.make_vec_env(n_envs=16, seed=10_000 + seed, eval_env=True)
            short = [evaluate_returns(predict, env, False, 500, 2000) for _ in range(args.repeats)]
            means = np.array([result.mean for result in short])
            long = evaluate_returns(predict, env, False, args.episodes, None)
            print(
                f"{env_name} seed {seed}: {args.repeats} evaluations of 2000 interactions "
                f"({np.mean([len(result.returns) for result in short]):.0f} episodes each): "
                f"{means.mean():.3f} ± {means.std(ddof=1) / np.sqrt(len(means)):.3f}; "
                f"{args.episodes} episodes: {long.mean:.3f} ± {long.standard_error:.3f}; "
                f"difference {means.mean() - long.mean:+.3f}",
                flush=True,
            )


if __name__ == "__main__":
    main()
