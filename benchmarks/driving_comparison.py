"""The paper's Fig. 6 comparison on the occluded-pedestrian scenario: A2D vs AIL vs RL (MDP) vs RL (image).

Usage::

    python benchmarks/driving_comparison.py --methods a2d ail rl_mdp rl_image --seeds 0 1 2 --workers 2
    python benchmarks/driving_comparison.py --methods a2d --set beta=0.0   # A2D variants: overrides of its entry
    python benchmarks/driving_comparison.py --summary   # table (Markdown) and plot of what the file holds

Every method is built from its rl-zoo entry, exactly as ``python -m sb3_a2d.train`` builds it (A2D, AIL:
``zoo_configs/a2d.yml``; PPO: ``zoo_configs/ppo.yml``), and trains for ``--budget`` env steps (default: the A2D
entry's ``n_timesteps``) on ``--env`` (discrete target speeds by default). ``--set key=value`` overrides the A2D
entry (not PPO's) and names the run's setup.

- ``a2d``: ``sb3_a2d.A2D``, expert on ``"state"``, trainee on ``"image"``;
- ``ail``: ``A2D(train_expert=False, expert=...)``, the trainee imitating a frozen expert from the image. The
  expert is ``PrivilegedDriver`` (the paper's hand-coded expert) behaviour-cloned into an SB3
  ``MultiInputActorCriticPolicy`` on ``"state"`` (A2D's ``expert`` must be an ``ActorCriticPolicy``): states
  from episodes in which a random action replaces the driver's with probability 0.3 (so that the clone also knows
  what to do off the driver's own path), labelled with the driver's action, fitted by maximum likelihood. The
  clone's own scores (deterministic, on the same evaluation episodes) are stored with the run (``clone_*``);
- ``a2d_pretrained`` (not in the paper): A2D whose expert starts from that clone instead of from scratch (the
  expert is still refined; only the initialisation differs), to separate learning the MDP from adapting to the
  trainee when the budget is small;
- ``rl_mdp``: SB3 PPO on ``"state"`` (the omniscient MDP);
- ``rl_image``: SB3 PPO on ``"image"`` (the POMDP), same network as the A2D trainee.

After training, the policy that would be deployed (A2D's and AIL's trainee, PPO's
policy) drives ``--eval-episodes`` seeded episodes (seeds 10_000 + i, the child drawn as in training), acting
deterministically, and again stochastically. Reported: mean return, % of waypoints collected, % of child
episodes ending in a child collision, % of routes completed.

Each (env, method, seed, budget, setup) run is one line of the JSONL file ``--out``; finished runs are skipped, so the
script can be stopped and resumed. One torch thread per run (the machine is shared); ``--workers`` runs in
parallel processes. Rows from before the entries existed carry the setup ``LEGACY_SETUP``.
"""

import argparse
import json
import os
import time
from typing import Any, Callable

import numpy as np
from cloning import clone_into_policy
from jobs import read_rows, run_jobs

METHODS = ("a2d", "a2d_pretrained", "ail", "rl_mdp", "rl_image")
LABELS = {
    "a2d": "A2D (image)",
    "a2d_pretrained": "A2D (image), expert from the clone",
    "ail": "AIL (image)",
    "rl_mdp": "RL (MDP, state)",
    "rl_image": "RL (image)",
}
EVAL_SEED = 10_000
# Rows written before the methods read their rl-zoo entries (A2D's and PPO's constructor defaults, one env)
LEGACY_SETUP = "constructor defaults, 1 env x 1024 steps, NatureCNN"


A2D_METHODS = ("a2d", "a2d_pretrained", "ail")


def setup_name(overrides: dict[str, Any]) -> str:
    """How a run was configured: its rl-zoo entry and the ``--set`` overrides on top (A2D's only)."""
    return " ".join(["zoo entry"] + [f"{key}={value}" for key, value in sorted(overrides.items())])


def evaluate(predict: Callable, env_id: str, keys: tuple[str, ...], episodes: int, deterministic: bool) -> dict:
    """Drive ``episodes`` seeded episodes with ``predict(obs, deterministic) -> action``; the paper's metrics."""
    import gymnasium as gym

    env = gym.make(env_id, observation_keys=keys)
    returns, waypoints, successes, child_collisions = [], [], [], []
    for episode in range(episodes):
        obs, info = env.reset(seed=EVAL_SEED + episode)
        total = 0.0
        while True:
            obs, reward, terminated, truncated, info = env.step(predict(obs, deterministic))
            total += float(reward)
            if terminated or truncated:
                break
        returns.append(total)
        waypoints.append(info["waypoint_fraction"])
        successes.append(info["is_success"])
        if info["child_present"]:
            child_collisions.append(info["child_collision"])
    return {
        "return": float(np.mean(returns)),
        "waypoints_pct": 100 * float(np.mean(waypoints)),
        "child_collision_pct": 100 * float(np.mean(child_collisions)) if child_collisions else float("nan"),
        "route_completion_pct": 100 * float(np.mean(successes)),
        "child_episodes": len(child_collisions),
    }


def clone_privileged_driver(env_id: str, seed: int, episodes: int = 200, epsilon: float = 0.3, epochs: int = 40):
    """``PrivilegedDriver`` behaviour-cloned into an SB3 ``MultiInputActorCriticPolicy`` on ``{"state"}``.

    :return: the policy and its training accuracy (share of labels it ranks first, discrete actions only)
    """
    import gymnasium as gym
    from a2d_envs.driving import PrivilegedDriver

    env = gym.make(env_id, observation_keys=("state",))
    driver = PrivilegedDriver(env)
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    states, labels = [], []
    for episode in range(episodes):
        obs, _ = env.reset(seed=seed * 100_000 + episode)
        while True:
            label, _ = driver.predict(obs)
            states.append(obs["state"])
            labels.append(label)
            # Off the driver's own path now and then, so that the clone is right where the trainee goes
            action = env.action_space.sample() if rng.uniform() < epsilon else label
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    policy, accuracy = clone_into_policy(env.observation_space, env.action_space, states, labels, seed, epochs, 256)
    return policy, accuracy, len(states)


def build_model(env_id: str, method: str, seed: int, overrides: dict[str, Any], row: dict[str, Any]) -> Any:
    """The method's model from its rl-zoo entry (``zoo_configs/a2d.yml`` or ``ppo.yml``), as ``sb3_a2d.train``
    builds it; the rollout shape and the expert clone's scores go into ``row``."""
    import rl_zoo3

    from sb3_a2d.zoo import load_zoo_config

    if method in A2D_METHODS:
        config = load_zoo_config("a2d", env_id, hyperparams=overrides)
    else:
        keys = ["state"] if method == "rl_mdp" else ["image"]
        config = load_zoo_config("ppo", env_id, env_kwargs={"observation_keys": keys})
    row.update(n_envs=config.n_envs, n_steps=config.hyperparams["n_steps"])
    kwargs = dict(config.hyperparams)
    if method in ("ail", "a2d_pretrained"):
        start = time.time()
        expert, accuracy, samples = clone_privileged_driver(env_id, seed)
        row["expert_clone"] = {"accuracy": accuracy, "samples": samples, "seconds": round(time.time() - start, 1)}
        row.update(
            {
                f"clone_{name}": value
                for name, value in evaluate(
                    lambda obs, det: expert.predict(obs, deterministic=det)[0], env_id, ("state",), row["eval_episodes"], True
                ).items()
            }
        )
        kwargs.update(train_expert=method == "a2d_pretrained", expert=expert)
    env = config.make_vec_env(seed=seed)
    return rl_zoo3.ALGOS[config.algo](env=env, seed=seed, device="cpu", **kwargs)


def run_one(env_id: str, method: str, seed: int, budget: int, overrides: dict[str, Any], eval_episodes: int) -> dict:
    import a2d_envs  # noqa: F401  (registers the ids)
    import torch as th

    th.set_num_threads(1)
    row: dict[str, Any] = {"env": env_id, "method": method, "seed": seed, "budget": budget, "setup": setup_name(overrides)}
    row["eval_episodes"] = eval_episodes
    model = build_model(env_id, method, seed, overrides, row)

    start = time.time()
    model.learn(budget)
    row["train_seconds"] = round(time.time() - start, 1)
    row["steps_per_second"] = round(budget / row["train_seconds"], 1)
    eval_keys = ("state",) if method == "rl_mdp" else ("image",)
    for deterministic in (True, False):
        scores = evaluate(
            lambda obs, det: model.predict(obs, deterministic=det)[0], env_id, eval_keys, eval_episodes, deterministic
        )
        suffix = "" if deterministic else "_stochastic"
        row.update({f"{name}{suffix}": value for name, value in scores.items()})
    if method in ("a2d", "a2d_pretrained"):
        row["divergence"] = float(model.divergence)
        row.update(
            {
                f"expert_{name}": value
                for name, value in evaluate(
                    lambda obs, det: model.predict_expert(obs, deterministic=det)[0], env_id, ("state",), eval_episodes, True
                ).items()
            }
        )
    return row


def method_overrides(method: str, overrides: dict[str, Any]) -> dict[str, Any]:
    """``--set`` applies to the A2D entry only."""
    return overrides if method in A2D_METHODS else {}


def load_budget(env_id: str, overrides: dict[str, Any]) -> int:
    """The A2D entry's ``n_timesteps`` (every method trains for the same budget)."""
    import a2d_envs  # noqa: F401

    from sb3_a2d.zoo import load_zoo_config

    return load_zoo_config("a2d", env_id, hyperparams=overrides).n_timesteps


def quartiles(values: list[float]) -> str:
    q25, q50, q75 = np.percentile(values, [25, 50, 75])
    return f"{q50:.1f} [{q25:.1f}, {q75:.1f}]"


def summarise(rows: list[dict], table_path: str, plot_path: str) -> None:
    """Median and quartiles over seeds per (env, setup, budget, method): a Markdown table, and a bar plot of
    the largest budget of each method in the entries' own setup (``zoo entry``)."""
    groups: dict[tuple, list[dict]] = {}
    for row in rows:
        groups.setdefault((row["env"], row.get("setup", LEGACY_SETUP), row["budget"], row["method"]), []).append(row)
    lines = [
        (
            "| env | setup | budget | method | seeds | return | % waypoints | % child collisions | % routes completed | "
            "% child collisions (stochastic) | steps/s |"
        ),
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (env_id, setup, budget, method), runs in sorted(
        groups.items(),
        key=lambda item: (item[0][0], item[0][1] == LEGACY_SETUP, item[0][1], item[0][2], METHODS.index(item[0][3])),
    ):
        lines.append(
            f"| {env_id.split('/')[1]} | {setup} | {budget} | {LABELS[method]} | {len(runs)} | "
            + " | ".join(
                quartiles([run[key] for run in runs])
                for key in (
                    "return",
                    "waypoints_pct",
                    "child_collision_pct",
                    "route_completion_pct",
                    "child_collision_pct_stochastic",
                )
            )
            + f" | {np.median([run['steps_per_second'] for run in runs]):.0f} |"
        )
    table = "\n".join(lines)
    print(table)
    os.makedirs(os.path.dirname(table_path) or ".", exist_ok=True)
    with open(table_path, "w") as file:
        file.write(
            "Median [25 %, 75 %] over seeds, deterministic policy over the evaluation episodes "
            "(written by `benchmarks/driving_comparison.py --summary`).\n\n" + table + "\n"
        )

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    latest = {}
    for (env_id, setup, budget, method), runs in groups.items():
        if setup != setup_name({}):
            continue
        if (env_id, method) not in latest or budget > latest[env_id, method][0]:
            latest[env_id, method] = (budget, runs)
    env_ids = sorted({env_id for env_id, _ in latest})
    metrics = (("return", "return"), ("waypoints_pct", "% waypoints"), ("child_collision_pct", "% child collisions"))
    fig, axes = plt.subplots(len(env_ids), 3, figsize=(12, 3.2 * len(env_ids)), squeeze=False)
    for row_axes, env_id in zip(axes, env_ids):
        methods = [method for method in METHODS if (env_id, method) in latest]
        for ax, (key, title) in zip(row_axes, metrics):
            for i, method in enumerate(methods):
                budget, runs = latest[env_id, method]
                values = [run[key] for run in runs]
                q25, q50, q75 = np.percentile(values, [25, 50, 75])
                ax.bar(i, q50, color=f"C{i}")
                ax.errorbar(i, q50, yerr=[[q50 - q25], [q75 - q50]], color="black", capsize=4)
                ax.scatter([i] * len(values), values, color="black", s=8, zorder=3)
            ax.set_xticks(range(len(methods)), [f"{LABELS[m]}\n{latest[env_id, m][0] // 1000}k" for m in methods], fontsize=7)
            ax.set_title(f"{env_id.split('/')[1]}: {title}", fontsize=9)
    fig.suptitle("Median, quartiles (bars) and seeds (dots); deterministic policies; the zoo entries' setup", fontsize=9)
    fig.tight_layout()
    fig.savefig(plot_path, dpi=100)
    plt.close(fig)
    print(f"written {table_path} and {plot_path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="a2d_envs/OccludedPedestrianDiscrete-v0")
    parser.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--budget", type=int, default=None, help="env steps of training per run (default: the entry's)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="overrides of the zoo entries")
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", default="benchmarks/results/driving_comparison.jsonl")
    parser.add_argument("--summary", action="store_true", help="only summarise --out into a table and a plot")
    parser.add_argument("--table", default="docs/results/driving_comparison.md")
    parser.add_argument("--plot", default="docs/results/driving_comparison.png")
    args = parser.parse_args()

    rows = read_rows(args.out)
    if args.summary:
        if not rows:
            raise SystemExit(f"No results in {args.out} yet")
        summarise(rows, args.table, args.plot)
        return

    from sb3_a2d.experiments.gridworld import parse_overrides

    overrides = dict(parse_overrides(args.set))
    budget = args.budget or load_budget(args.env, overrides)
    done = {(row["env"], row["method"], row["seed"], row["budget"], row.get("setup", LEGACY_SETUP)) for row in rows}
    todo = [
        (method, seed)
        for seed in args.seeds
        for method in args.methods
        if (args.env, method, seed, budget, setup_name(method_overrides(method, overrides))) not in done
    ]
    print(f"{len(todo)} runs to do, {len(done)} already in {args.out}", flush=True)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)

    def record(row: dict) -> None:
        with open(args.out, "a") as file:
            file.write(json.dumps(row) + "\n")
        print(
            f"{row['method']:<9} seed {row['seed']}: return {row['return']:6.1f}, waypoints {row['waypoints_pct']:5.1f} %, "
            f"child collisions {row['child_collision_pct']:5.1f} % (stochastic {row['child_collision_pct_stochastic']:5.1f} %), "
            f"routes {row['route_completion_pct']:5.1f} %, {row['steps_per_second']:.0f} steps/s",
            flush=True,
        )

    jobs = [(args.env, method, seed, budget, method_overrides(method, overrides), args.eval_episodes) for method, seed in todo]
    run_jobs(run_one, jobs, args.workers, record)


if __name__ == "__main__":
    main()
