"""A2D at its constructor's defaults on the paper's gridworlds: does a new user's first ``A2D(...)`` reach the POMDP
optimum (within 0.3) within the budget, on every seed?

Each run is what a new user writes after the README's example: one env (``make_vec_env(env_id, n_envs=1)``, the
same as the README's ``gym.make`` env, which A2D wraps in a one-env ``DummyVecEnv`` with a ``Monitor``; pass
``--n-envs 8`` for the quick start's rollout shape), and ``A2D("MultiInputPolicy", env, seed=s)`` with nothing
else but the trainee's keys: the default trainee reads the ``image`` key through SB3's default extractor
(NatureCNN), the ``compact`` configs pass ``trainee_keys=["compact"]``. ``--set key=value`` (YAML-typed values, as
the experiment runner's) adds constructor arguments, so that a candidate default is tried without a code change.

The score is the gridworld protocol's: the stochastic trainee's mean return over ``--final-episodes`` whole
episodes (every one of 8 seeded evaluation envs contributes the same number) after the budget, against the env's
``pomdp_optimum``; reached means within 0.3 of it. Every ``--eval-freq`` interactions the stochastic trainee and
expert are evaluated on ``--eval-episodes`` episodes (the evaluations fork torch's generator and use envs of
their own, so they leave the training as it was), and a line prints them with the iteration's logged diagnostics:
beta, F (``train/divergence``), the adapted divergence weight, the importance weights' mean and max, the expert's
value loss, the explained variance of V_beta, the expert's entropy loss and the clip fraction. With ``--out``
each run also writes SB3's ``progress.csv`` (every logged key, every iteration) and its evaluations
(``evaluations.csv``) into ``OUT/<config>/<tag>/seed_<s>/``, and ``--write`` writes the table with provenance
(commit, versions, machine) as JSON.

Besides the four gridworld configs (budgets: image 300k, compact 200k interactions), ``cartpole-view``
(CartPole-HiddenVelocity, 100k, the trainee on the stacked positions; A2D at its defaults should reach the return
PPO on the view reaches) and ``pendulum-view`` (Pendulum-HiddenVelocity, 200k) check that a candidate default does
not break a non-gridworld env; they have no POMDP optimum, so the table prints their return only (and, for
CartPole, whether it reached 450, 90 % of the maximum).

Image runs are slow on a CPU (the expert and the trainee each run an image encoder): start with a few seeds.

    python benchmarks/default_targets.py --configs frozenlake-compact tigerdoor-image --seeds 3 --workers 2
    python benchmarks/default_targets.py --configs frozenlake-compact --seeds 3 --set ent_coef=0.01 \\
        --out /tmp/default_targets --write /tmp/default_targets/ent_coef.json
"""

import argparse
import json
import multiprocessing
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: How close to the POMDP optimum counts as reached (the gridworld reports' tolerance)
TOLERANCE = 0.3


@dataclass(frozen=True)
class Config:
    """One (env, trainee) pair: the env id, the env's arguments, the trainee's keys (``None``: the default), the
    budget and the target (``None``: the env's ``pomdp_optimum``), with ``tolerance`` below it counted as reached
    (``target=nan``: no target)."""

    env_id: str
    budget: int
    trainee_keys: tuple[str, ...] | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    target: float | None = None
    tolerance: float = TOLERANCE


CONFIGS = {
    "tigerdoor-image": Config("a2d_envs/TigerDoor-v0", 300_000),
    "tigerdoor-compact": Config("a2d_envs/TigerDoor-v0", 200_000, ("compact",)),
    "frozenlake-image": Config("a2d_envs/FrozenLake-v0", 300_000),
    "frozenlake-compact": Config("a2d_envs/FrozenLake-v0", 200_000, ("compact",)),
    "cartpole-view": Config(
        "a2d_envs/CartPole-HiddenVelocity-v0",
        100_000,
        ("view",),
        {"observation_keys": ("state", "view")},
        target=450.0,
        tolerance=0.0,
    ),
    "pendulum-view": Config(
        "a2d_envs/Pendulum-HiddenVelocity-v0",
        200_000,
        ("view",),
        {"observation_keys": ("state", "view")},
        target=float("nan"),
    ),
}

#: The logged keys each evaluation line prints (the last iteration's values), by short name
DIAGNOSTICS = {
    "beta": "train/beta",
    "F": "train/divergence",
    "coef": "train/divergence_coef",
    "w_mean": "train/importance_weight_mean",
    "w_max": "train/importance_weight_max",
    "v_loss": "train/expert_value_loss",
    "ev": "train/explained_variance",
    "ent": "train/entropy_loss",
    "clip": "train/clip_fraction",
    "rollout": "rollout/trainee_ep_rew_mean",
}


def target_of(config: Config) -> float:
    """The config's target: its own, or the env's ``pomdp_optimum``."""
    if config.target is not None:
        return config.target
    import gymnasium as gym

    import a2d_envs  # noqa: F401

    env = gym.make(config.env_id, **config.env_kwargs)
    try:
        return float(env.unwrapped.pomdp_optimum)
    finally:
        env.close()


def run_one(job: dict[str, Any]) -> dict[str, Any]:
    """Train one seed of one config at the defaults (plus ``job["overrides"]``) and evaluate its trainee."""
    import torch as th

    th.set_num_threads(1)
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.logger import configure

    import a2d_envs  # noqa: F401
    from a2d_experiments.evaluation import evaluate_model
    from sb3_a2d import A2D

    config: Config = CONFIGS[job["config"]]
    seed, overrides = job["seed"], dict(job["overrides"])
    budget = job["budget"] or config.budget
    target = target_of(config)
    label = f"{job['config']} seed {seed}"
    folder = None
    if job["out"] is not None:
        folder = Path(job["out"]) / job["config"] / job["tag"] / f"seed_{seed}"
        folder.mkdir(parents=True, exist_ok=True)

    env = make_vec_env(config.env_id, n_envs=job["n_envs"], seed=seed, env_kwargs=config.env_kwargs)
    eval_env = make_vec_env(config.env_id, n_envs=8, seed=10_000 + seed, env_kwargs=config.env_kwargs)
    kwargs = dict(overrides)
    if config.trainee_keys is not None:
        kwargs.setdefault("trainee_keys", list(config.trainee_keys))
    model = A2D("MultiInputPolicy", env, seed=seed, **kwargs)
    if folder is not None:
        model.set_logger(configure(str(folder), ["csv"]))
    rows: list[dict[str, Any]] = []
    start = time.perf_counter()

    class Evaluations(BaseCallback):
        """Every ``eval_freq`` interactions, at the end of a rollout: the stochastic trainee's and expert's returns,
        with the last iteration's logged diagnostics (recorded by ``train``, not dumped until after this rollout)."""

        def __init__(self) -> None:
            super().__init__()
            self.next_eval = job["eval_freq"]

        def _on_step(self) -> bool:
            return True

        def _on_rollout_end(self) -> None:
            if job["eval_freq"] <= 0 or self.num_timesteps < self.next_eval:
                return
            self.next_eval += job["eval_freq"]
            logged = dict(self.model.logger.name_to_value)
            evaluated = evaluate_model(self.model, eval_env, job["eval_episodes"], None, balanced=True)
            row = {
                "interactions": self.num_timesteps,
                "wall_clock_s": round(time.perf_counter() - start, 1),
                "trainee": evaluated["trainee_return"],
                "expert": evaluated["expert_return"],
                **{name: logged.get(key, float("nan")) for name, key in DIAGNOSTICS.items()},
            }
            rows.append(row)
            print(f"[{label}] " + "  ".join(f"{k}={_short(v)}" for k, v in row.items()), flush=True)

    model.learn(budget, callback=Evaluations())
    train_seconds = time.perf_counter() - start
    final = evaluate_model(model, eval_env, job["final_episodes"], None, balanced=True)
    if folder is not None and rows:
        with (folder / "evaluations.csv").open("w") as handle:
            handle.write(",".join(rows[0]) + "\n")
            for row in rows:
                handle.write(",".join(str(value) for value in row.values()) + "\n")
    result = {
        "config": job["config"],
        "tag": job["tag"],
        "seed": seed,
        "overrides": job["overrides"],
        "n_envs": job["n_envs"],
        "budget": budget,
        "interactions": model.num_timesteps,
        "return": final["trainee_return"],
        "return_se": final["trainee_return_se"],
        "episodes": final["trainee_episodes"],
        "deterministic_return": final["deterministic_return"],
        "expert_return": final["expert_return"],
        "divergence": final["divergence"],
        "target": target,
        "reached": bool(final["trainee_return"] >= target - config.tolerance) if np.isfinite(target) else None,
        "train_s": round(train_seconds, 1),
        "evaluations": rows,
    }
    print(
        f"[{label}] done: return {result['return']:.2f} (target {target:.2f}), expert {result['expert_return']:.2f}, "
        f"{train_seconds:.0f} s",
        flush=True,
    )
    env.close()
    eval_env.close()
    return result


def _short(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3g}" if abs(value) < 1000 else f"{value:.0f}"
    return str(value)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--configs", nargs="+", default=list(CONFIGS)[:4], choices=list(CONFIGS))
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--n-envs", type=int, default=1, help="envs of the training VecEnv (the README: 1)")
    parser.add_argument("--budget", type=int, default=None, help="interactions per run (default: the config's)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="A2D constructor arguments")
    parser.add_argument("--eval-freq", type=int, default=20_000, help="interactions between evaluations (0: none)")
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--final-episodes", type=int, default=500)
    parser.add_argument("--workers", type=int, default=1, help="runs at once (one process each, one thread each)")
    parser.add_argument("--out", type=Path, default=None, help="folder for each run's progress.csv and evaluations")
    parser.add_argument("--write", type=Path, default=None, help="write the table and provenance here (JSON)")
    args = parser.parse_args()

    from a2d_experiments.planning import parse_overrides

    overrides = parse_overrides(args.set)
    tag = "@".join(f"{key}={value}" for key, value in overrides) or "defaults"
    jobs = [
        {
            "config": name,
            "seed": seed,
            "overrides": list(overrides),
            "tag": tag,
            "n_envs": args.n_envs,
            "budget": args.budget,
            "eval_freq": args.eval_freq,
            "eval_episodes": args.eval_episodes,
            "final_episodes": args.final_episodes,
            "out": None if args.out is None else str(args.out),
        }
        for seed in range(args.first_seed, args.first_seed + args.seeds)
        for name in args.configs
    ]
    print(f"{os.cpu_count()} cores, load average {', '.join(f'{v:.2f}' for v in os.getloadavg())}; settings: {tag}")
    start = time.perf_counter()
    if args.workers > 1:
        with multiprocessing.get_context("spawn").Pool(args.workers, maxtasksperchild=1) as pool:
            results = pool.map(run_one, jobs, chunksize=1)
    else:
        results = [run_one(job) for job in jobs]

    print(f'\nA2D("MultiInputPolicy", make_vec_env(env_id, n_envs={args.n_envs}), seed=s) with {tag}')
    print(f"final: stochastic trainee over {args.final_episodes} episodes; reached: within the tolerance of the target")
    print("| config | seed | budget | return | target | reached | expert | F | best eval (at) | train s |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for result in results:
        best = max(result["evaluations"], key=lambda row: row["trainee"], default=None)
        best_text = "—" if best is None else f"{best['trainee']:.2f} ({best['interactions'] // 1000}k)"
        reached = {True: "yes", False: "no", None: "—"}[result["reached"]]
        print(
            f"| {result['config']} | {result['seed']} | {result['budget']:,} | {result['return']:.2f} | "
            f"{result['target']:.2f} | {reached} | {result['expert_return']:.2f} | {result['divergence']:.3g} | "
            f"{best_text} | {result['train_s']:.0f} |"
        )
    load = ", ".join(f"{value:.2f}" for value in os.getloadavg())
    print(f"wall-clock {time.perf_counter() - start:.0f} s; load average {load}")
    if args.write is not None:
        from a2d_experiments.provenance import provenance

        args.write.parent.mkdir(parents=True, exist_ok=True)
        record = {"command": vars(args) | {"out": str(args.out), "write": str(args.write)}, "provenance": provenance()}
        args.write.write_text(json.dumps(record | {"runs": results}, indent=1, default=str) + "\n")


if __name__ == "__main__":
    main()
