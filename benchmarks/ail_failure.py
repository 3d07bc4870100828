"""AIL's failure on the gridworlds: asymmetric DAgger with an MDP-optimal expert.

The expert is exactly MDP-optimal: in every layout, the shortest path to the goal that avoids the hazard (every
step costs the same and the goal ends the episode, so this is the MDP optimum), computed by breadth-first search
on the env's own walls, goal and hazard cells. It is cloned into an SB3 ``MultiInputActorCriticPolicy`` on
``"state"`` (A2D's ``expert`` must be an ``ActorCriticPolicy``) from every (layout, cell) state, and then the
trainee of ``A2DTRPO(train_expert=False, expert=clone)`` imitates it, with the rest of the gridworld A2D zoo entry's
settings (``zoo_configs/a2d_trpo.yml``; with a frozen expert the expert update never runs).
Reported at the END of the budget: the stochastic trainee's and the expert's mean returns, F(ψ).

    python benchmarks/ail_failure.py --envs TigerDoor FrozenLake --trainee-keys compact image --seeds 0 1 2

Targets: AIL ≤ −40 on Tiger Door and ≤ −20 on Frozen Lake while the expert earns ≥ 5.5 / ≥ 10. Each run is a
line of ``--out`` (JSON lines) with its provenance (commit, versions, cores), the entry's resolved hyperparameters
and the constructor's defaults of the others; runs finished at this commit are skipped.
"""

import argparse
import json
import os
import time
from typing import Any

import numpy as np
from jobs import read_rows, run_jobs

from a2d_envs.gridworlds import shortest_path_actions
from a2d_experiments.cloning import clone_into_policy

TARGETS = {"TigerDoor": (-40.0, 5.5), "FrozenLake": (-20.0, 10.0)}


def clone_mdp_expert(
    env_id: str, seed: int, layouts: int = 400, epochs: int = 300, sharpness: float = 10.0
) -> tuple[Any, float, int]:
    """The shortest-path expert behaviour-cloned into a policy on ``{"state"}``; returns it, its label accuracy and
    the number of labelled states (every cell of every layout drawn in ``layouts`` resets, button pressed or not).
    The clone's logits are multiplied by ``sharpness`` at the end."""
    import gymnasium as gym
    import torch as th

    env = gym.make(env_id, observation_keys=("state",))
    base = env.unwrapped
    samples: dict[bytes, tuple[np.ndarray, int]] = {}
    for episode in range(layouts):
        env.reset(seed=seed * 100_000 + episode)
        for cell, action in shortest_path_actions(base).items():
            for pressed in (False, True):
                base.agent, base.pressed = cell, pressed
                state = base._observation()["state"]
                samples[state.tobytes()] = (state, action)
    states = np.array([state for state, _ in samples.values()])
    labels = np.array([action for _, action in samples.values()])
    policy, _ = clone_into_policy(env.observation_space, env.action_space, states, labels, seed, epochs, 64)
    with th.no_grad():
        # Scaled logits keep every choice and make the stochastic expert as good as the deterministic one
        policy.action_net.weight.mul_(sharpness)
        policy.action_net.bias.mul_(sharpness)
        predicted = policy.get_distribution({"state": th.as_tensor(states)}).mode().numpy()
    accuracy = float(np.mean(predicted == labels))
    return policy, accuracy, len(states)


def run_one(env_name: str, trainee_key: str, seed: int, budget: int, eval_episodes: int) -> dict:
    import rl_zoo3
    import torch as th

    import a2d_envs  # noqa: F401
    from a2d_experiments.evaluation import evaluate_returns
    from a2d_experiments.provenance import jsonable, provenance
    from a2d_experiments.runner import constructor_defaults
    from sb3_a2d.zoo import load_zoo_config

    th.set_num_threads(1)
    env_id = f"a2d_envs/{env_name}-v0"
    expert, accuracy, samples = clone_mdp_expert(env_id, seed)
    config = load_zoo_config(
        "a2d_trpo",
        env_id,
        hyperparams={"trainee_keys": [trainee_key], "train_expert": False},
        env_kwargs={"observation_keys": ["state", trainee_key]},
    )
    model = rl_zoo3.ALGOS["a2d_trpo"](
        env=config.make_vec_env(seed=seed), seed=seed, device="cpu", expert=expert, **config.hyperparams
    )
    start = time.time()
    model.learn(budget)
    train_seconds = time.time() - start
    eval_env = config.make_vec_env(n_envs=16, seed=10_000 + seed, eval_env=True)

    def score(predict, deterministic: bool) -> float:
        return evaluate_returns(
            predict, eval_env, deterministic, max_episodes=eval_episodes, max_interactions=None
        ).mean

    trainee_return = score(model.predict, False)
    expert_return = score(model.predict_expert, False)
    expert_deterministic = score(model.predict_expert, True)
    return {
        "env": env_name,
        "trainee_key": trainee_key,
        "seed": seed,
        "budget": budget,
        "expert_clone": {"accuracy": accuracy, "states": samples},
        "trainee_return": float(trainee_return),
        "expert_return": float(expert_return),
        "expert_deterministic_return": float(expert_deterministic),
        "divergence": float(model.divergence),
        "train_seconds": round(train_seconds, 1),
        "hyperparams": jsonable(config.hyperparams),
        "defaults": jsonable(
            {key: value for key, value in constructor_defaults("a2d_trpo").items() if key not in config.hyperparams}
        ),
        "provenance": provenance(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["TigerDoor", "FrozenLake"], choices=sorted(TARGETS))
    parser.add_argument("--trainee-keys", nargs="+", default=["compact"], choices=["compact", "image"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--budget", type=int, default=60_000, help="AIL interactions per run")
    parser.add_argument("--eval-episodes", type=int, default=500)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default="results/benchmarks/ail_failure.jsonl")
    args = parser.parse_args()

    from a2d_experiments.provenance import provenance

    commit = provenance()["git_commit"]
    rows = read_rows(args.out)
    done = {
        (row["env"], row["trainee_key"], row["seed"], row["budget"], row.get("provenance", {}).get("git_commit"))
        for row in rows
    }
    jobs = [
        (env, key, seed, args.budget, args.eval_episodes)
        for env in args.envs
        for key in args.trainee_keys
        for seed in args.seeds
        if (env, key, seed, args.budget, commit) not in done
    ]
    print(f"{len(jobs)} runs to do at commit {commit[:7]}, {len(done)} rows already in {args.out}", flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)

    def record(row: dict) -> None:
        rows.append(row)
        with open(args.out, "a") as file:
            file.write(json.dumps(row) + "\n")
        trainee_target, expert_target = TARGETS[row["env"]]
        met = row["trainee_return"] <= trainee_target and row["expert_return"] >= expert_target
        print(
            f"{row['env']:<10} {row['trainee_key']:<7} seed {row['seed']}: trainee {row['trainee_return']:7.2f} "
            f"(target <= {trainee_target}), expert {row['expert_return']:6.2f} (target >= {expert_target}), "
            f"F {row['divergence']:.3f}, {'met' if met else 'NOT met'}",
            flush=True,
        )

    run_jobs(run_one, jobs, args.workers, record)


if __name__ == "__main__":
    main()
