"""Learning targets of A2D on the gridworlds, measured at the END of the budget.

Each (env, trainee view, seed) run trains ``A2D`` (``--algo a2d``) or ``A2DTRPO`` (``--algo a2d_trpo``) with its
defaults and then evaluates the stochastic trainee and expert over ``--eval-episodes`` episodes. Results go to a
JSON-lines file, one line per run; finished runs are skipped, so the script can be stopped and resumed
(``--workers`` runs in parallel processes). A run is identified by its settings, the class and its defaults of the
arguments in ``CHANGED_DEFAULTS`` included, so that rows written under earlier defaults are not taken for runs of
today's.

    python benchmarks/learning.py --envs TigerDoor FrozenLake --trainee-keys compact --seeds 0 1 2 --budget 200000
"""

import argparse
import inspect
import json
import os
import time

from jobs import read_rows, run_jobs

TARGETS = {"TigerDoor": 1.7, "FrozenLake": 3.7}
#: A2D arguments whose defaults have changed; rows without "settings" were written under ``EARLIER_DEFAULTS``
CHANGED_DEFAULTS = ("expert_divergence_coef",)
EARLIER_DEFAULTS = {"expert_update": "ppo", "expert_divergence_coef": 0.0}
#: --algo -> the class, and the ``expert_update`` rows written before the TRPO update was its own class name
ALGOS = {"a2d": "A2D", "a2d_trpo": "A2DTRPO"}
EXPERT_UPDATES = {"ppo": "a2d", "trpo": "a2d_trpo"}


def settings_of(algo: str, extra: dict) -> dict:
    """The run's settings: the algorithm and its defaults of ``CHANGED_DEFAULTS``, updated with the extra
    arguments."""
    import sb3_a2d

    parameters = inspect.signature(getattr(sb3_a2d, ALGOS[algo]).__init__).parameters
    return {"algo": algo, **{name: parameters[name].default for name in CHANGED_DEFAULTS}, **extra}


def settings_key(row: dict) -> str:
    settings = dict(row.get("settings", {**EARLIER_DEFAULTS, **row["extra"]}))
    if "expert_update" in settings:  # a row of A2D(expert_update=...)
        settings["algo"] = EXPERT_UPDATES[settings.pop("expert_update")]
    return json.dumps(settings, sort_keys=True)


def run_one(
    env_name: str, trainee_key: str, seed: int, budget: int, eval_episodes: int, algo: str, extra: dict
) -> dict:
    import torch as th
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    import a2d_envs  # noqa: F401
    import sb3_a2d

    th.set_num_threads(1)
    env_id = f"a2d_envs/{env_name}-v0"
    keys = ("state", trainee_key)
    env = make_vec_env(env_id, n_envs=1, seed=seed, env_kwargs={"observation_keys": keys})
    model = getattr(sb3_a2d, ALGOS[algo])("MultiInputPolicy", env, trainee_keys=(trainee_key,), seed=seed, **extra)
    start = time.time()
    model.learn(budget)
    train_seconds = time.time() - start
    eval_env = make_vec_env(env_id, n_envs=8, seed=seed + 1000, env_kwargs={"observation_keys": keys})
    trainee_return, _ = evaluate_policy(model, eval_env, n_eval_episodes=eval_episodes, deterministic=False)
    trainee_det, _ = evaluate_policy(model, eval_env, n_eval_episodes=50, deterministic=True)

    class Expert:
        def predict(self, obs, state=None, episode_start=None, deterministic=False):
            return model.predict_expert(obs, state, episode_start, deterministic)

    expert_return, _ = evaluate_policy(Expert(), eval_env, n_eval_episodes=eval_episodes, deterministic=False)
    return {
        "env": env_name,
        "trainee_key": trainee_key,
        "seed": seed,
        "budget": budget,
        "extra": extra,
        "settings": settings_of(algo, extra),
        "trainee_return": float(trainee_return),
        "trainee_deterministic_return": float(trainee_det),
        "expert_return": float(expert_return),
        "divergence": float(model.divergence),
        "train_seconds": round(train_seconds, 1),
        "steps_per_second": round(budget / train_seconds, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=["TigerDoor", "FrozenLake"], choices=sorted(TARGETS))
    parser.add_argument("--trainee-keys", nargs="+", default=["compact"], choices=["compact", "image"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--budget", type=int, default=200_000)
    parser.add_argument("--eval-episodes", type=int, default=500)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--algo", choices=sorted(ALGOS), default="a2d", help="a2d: A2D (PPO update), a2d_trpo: A2DTRPO")
    parser.add_argument("--extra", type=json.loads, default={}, help="JSON dict of extra arguments of the class")
    parser.add_argument("--out", default="results/benchmarks/learning.jsonl")
    args = parser.parse_args()

    done = {
        (row["env"], row["trainee_key"], row["seed"], row["budget"], settings_key(row)) for row in read_rows(args.out)
    }
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    extra_key = json.dumps(settings_of(args.algo, args.extra), sort_keys=True)
    todo = [
        (env, key, seed)
        for env in args.envs
        for key in args.trainee_keys
        for seed in args.seeds
        if (env, key, seed, args.budget, extra_key) not in done
    ]
    print(f"{len(todo)} runs to do, {len(done)} already in {args.out}")

    def record(row: dict) -> None:
        with open(args.out, "a") as file:
            file.write(json.dumps(row) + "\n")
        target = TARGETS[row["env"]]
        verdict = "ok" if row["trainee_return"] >= target else "BELOW TARGET"
        print(
            f"{row['env']:<10} {row['trainee_key']:<8} seed {row['seed']}: trainee {row['trainee_return']:7.2f} "
            f"(target >= {target}, {verdict}), deterministic {row['trainee_deterministic_return']:7.2f}, "
            f"expert {row['expert_return']:7.2f}, F {row['divergence']:.4f}, "
            f"{row['steps_per_second']:.0f} steps/s",
            flush=True,
        )

    jobs = [(env, key, seed, args.budget, args.eval_episodes, args.algo, args.extra) for env, key, seed in todo]
    run_jobs(run_one, jobs, args.workers, record)


if __name__ == "__main__":
    main()
