"""The uniformly random policy's mean episode return on the envs of the suites normalised by it.

Usage::

    python benchmarks/random_returns.py [--suite control popgym] [--episodes 200] \
        [--out results/benchmarks/random_returns.json]

The suites whose best return is not known (``normalisation="random_oracle"`` in
:mod:`a2d_experiments.families`: the MuJoCo and POPGym suites) score a run's final return on a scale from this
policy's mean return (0) to the privileged oracle's median final return (1); their reports read the file this
writes (``report --random-returns``). Each env of each suite plays ``--episodes`` episodes with seeds 0, 1, ... and
actions drawn uniformly from its action space (the space seeded with the episode's seed), through its registered
id and time limit, made with the ``"state"`` key alone: the actions read no observation, and the view's noise or
frames change nothing else. The table is printed as Markdown and the rows are written as JSON, with their
provenance (commit, versions).
"""

import argparse
import json
from pathlib import Path

import gymnasium as gym
import numpy as np

import a2d_envs  # noqa: F401  (registers the ids)
from a2d_experiments.families import FAMILIES
from a2d_experiments.provenance import provenance
from a2d_experiments.scales import RANDOM_RETURNS_FILE
from a2d_experiments.storage import atomic_write


def random_episode_return(env: gym.Env, seed: int) -> float:
    """One episode of uniformly random actions from ``reset(seed=seed)``; its return."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    total = 0.0
    while True:
        _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        total += float(reward)
        if terminated or truncated:
            return total


def measure(suite: str, env: str, episodes: int) -> dict:
    """The random policy's returns on one env of a suite: mean, its standard error, and the episodes."""
    env_id = FAMILIES[suite].envs[env].env_id
    made = gym.make(env_id, observation_keys=["state"])
    try:
        returns = np.array([random_episode_return(made, seed) for seed in range(episodes)])
    finally:
        made.close()
    return {
        "suite": suite,
        "env": env,
        "env_id": env_id,
        "episodes": episodes,
        "mean_return": float(returns.mean()),
        "return_se": float(returns.std(ddof=1) / np.sqrt(episodes)) if episodes > 1 else float("nan"),
    }


def main(argv: list[str] | None = None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    normalised = [name for name, family in FAMILIES.items() if family.normalisation == "random_oracle"]
    parser.add_argument("--suite", nargs="+", default=normalised, choices=normalised)
    parser.add_argument("--episodes", type=int, default=200)
    parser.add_argument("--out", type=Path, default=RANDOM_RETURNS_FILE)
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be at least 1, got {args.episodes}")
    rows = [measure(suite, env, args.episodes) for suite in args.suite for env in FAMILIES[suite].envs]
    print("| suite | env | random policy's mean return | s.e. | episodes |")
    print("|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row['suite']} | {row['env']} | {row['mean_return']:.4g} | {row['return_se']:.2g} | {row['episodes']} |"
        )
    simulators = sorted(
        {package for suite in args.suite for env in FAMILIES[suite].envs.values() for package in env.requires}
    )
    record = {"rows": rows, "provenance": provenance(simulators)}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(args.out) as file:
        file.write(json.dumps(record, indent=1) + "\n")
    print(f"Wrote {args.out}")
    return rows


if __name__ == "__main__":
    main()
