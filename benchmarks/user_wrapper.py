"""A2D's constructor defaults on an env wrapped by a user's own code, not by ``a2d_envs.wrappers``.

MiniGrid's ``MiniGrid-LavaGapS7-v0`` with ``agent_view_size=3``, wrapped as a user who has never read this
package's wrappers would: ``"state"`` is the full grid's symbolic encoding in absolute coordinates with the agent
drawn in (/10) plus the direction one-hot, ``"view"`` the egocentric 3 x 3 symbolic view (/10) plus the direction;
actions left/right/forward; 8 envs of ``make_vec_env``, ``n_steps=256``, everything else at the constructor's
defaults. A2D (``expert_keys=("state",)``, ``trainee_keys=("view",)``) and SB3's PPO on ``"view"`` alone train for
``--budget`` interactions; then the stochastic trainee (PPO's policy) plays ``--episodes`` episodes.

    python benchmarks/user_wrapper.py --seeds 7 1 --budget 150000

Target: A2D's mean return >= 0.9. Each run is a line of ``--out`` (JSON lines, with its provenance); finished runs
are skipped.
"""

import argparse
import json
import os
import time

from jobs import read_rows, run_jobs

TARGET = 0.9


def make_env():
    """The user's wrapper around ``MiniGrid-LavaGapS7-v0`` with a 3 x 3 view."""
    import gymnasium as gym
    import minigrid  # noqa: F401  (registers the MiniGrid ids)
    import numpy as np
    from gymnasium import spaces

    class Privileged(gym.Wrapper):
        def __init__(self, env):
            super().__init__(env)
            base, view = env.unwrapped, env.unwrapped.agent_view_size
            self.action_space = spaces.Discrete(3)  # left, right, forward
            self.observation_space = spaces.Dict(
                {
                    "state": spaces.Box(0.0, 1.0, (base.width * base.height * 3 + 4,), np.float32),
                    "view": spaces.Box(0.0, 1.0, (view * view * 3 + 4,), np.float32),
                }
            )

        def _obs(self, obs):
            base = self.env.unwrapped
            full = base.grid.encode()
            full[base.agent_pos[0]][base.agent_pos[1]] = np.array([10, 0, base.agent_dir])
            direction = np.zeros(4, np.float32)
            direction[base.agent_dir] = 1
            return {
                "state": np.concatenate([full.astype(np.float32).ravel() / 10, direction]),
                "view": np.concatenate([obs["image"].astype(np.float32).ravel() / 10, direction]),
            }

        def reset(self, **kwargs):
            obs, info = self.env.reset(**kwargs)
            return self._obs(obs), info

        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(int(action))
            return self._obs(obs), reward, terminated, truncated, info

    return Privileged(gym.make("MiniGrid-LavaGapS7-v0", agent_view_size=3))


def run_one(method: str, seed: int, budget: int, episodes: int) -> dict:
    import numpy as np
    import torch as th
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import VecExtractDictObs

    from a2d_experiments.provenance import provenance
    from sb3_a2d import A2D

    th.set_num_threads(1)
    env = make_vec_env(make_env, n_envs=8, seed=seed)
    start = time.time()
    if method == "a2d":
        model = A2D("MultiInputPolicy", env, expert_keys=("state",), trainee_keys=("view",), n_steps=256, seed=seed)
    else:
        # PPO on the view alone: SB3's wrapper keeps one key of the Dict (terminal observations included)
        model = PPO("MlpPolicy", VecExtractDictObs(env, "view"), n_steps=256, seed=seed)
    model.learn(budget)
    train_seconds = time.time() - start

    eval_env = make_env()
    returns = []
    for episode in range(episodes):
        obs, _ = eval_env.reset(seed=1_000_000 + 1000 * seed + episode)
        done, total = False, 0.0
        while not done:
            action, _ = model.predict(obs["view"] if method == "ppo" else {"view": obs["view"]}, deterministic=False)
            obs, reward, terminated, truncated, _ = eval_env.step(action)
            total += float(reward)
            done = terminated or truncated
        returns.append(total)
    row = {
        "method": method,
        "seed": seed,
        "budget": budget,
        "episodes": episodes,
        "mean_return": float(np.mean(returns)),
        "success": float(np.mean(np.array(returns) > 0)),
        "train_seconds": round(train_seconds, 1),
        "provenance": provenance(["minigrid"]),
    }
    if method == "a2d":
        row["divergence"] = float(model.divergence)
        row["divergence_coef"] = float(model.divergence_coef)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--methods", nargs="+", default=["a2d", "ppo"], choices=["a2d", "ppo"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[7, 1])
    parser.add_argument("--budget", type=int, default=150_000)
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default="results/benchmarks/user_wrapper.jsonl")
    args = parser.parse_args()

    def key(row: dict) -> tuple:
        return (row["method"], row["seed"], row["budget"], row["provenance"]["git_commit"])

    from a2d_experiments.provenance import provenance

    commit = provenance()["git_commit"]
    rows = read_rows(args.out)
    done = {key(row) for row in rows}
    jobs = [
        (method, seed, args.budget, args.episodes)
        for method in args.methods
        for seed in args.seeds
        if (method, seed, args.budget, commit) not in done
    ]
    print(f"{len(jobs)} runs to do at commit {commit[:7]}, {len(done)} rows already in {args.out}", flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)

    def record(row: dict) -> None:
        with open(args.out, "a") as file:
            file.write(json.dumps(row) + "\n")
        met = "" if row["method"] != "a2d" else ("  target met" if row["mean_return"] >= TARGET else "  TARGET MISSED")
        print(
            f"{row['method']:<4} seed {row['seed']}: mean return {row['mean_return']:.3f}, success "
            f"{row['success']:.0%} over {row['episodes']} episodes, {row['train_seconds']} s of training{met}",
            flush=True,
        )

    run_jobs(run_one, jobs, args.workers, record)


if __name__ == "__main__":
    main()
