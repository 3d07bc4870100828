"""Training throughput of RecurrentA2D against sb3-contrib's RecurrentPPO with the same trainee network.

Both are built from the package's rl-zoo entries for the env (``zoo_configs/recurrent_a2d.yml`` and
``zoo_configs/ppo_lstm.yml``: the same LSTM, rollout shape and discount), learn one iteration to warm up, then
``--steps`` env steps (updates included), one after the other in this process. RecurrentPPO reads only the
trainee's view; RecurrentA2D also runs its feed-forward expert, the trainee's recurrent value fit and the
projection over the imitation buffer's sequences. Timings compare only within one run on an otherwise idle
machine.

    python benchmarks/recurrent_throughput.py --env a2d_envs/TigerDoorMemory-v0 --steps 6144
"""

import argparse
import time

import rl_zoo3
import torch as th

import a2d_envs  # noqa: F401
from sb3_a2d.zoo import load_zoo_config, register_zoo_algorithms


def steps_per_second(algo: str, env_id: str, steps: int) -> float:
    """Env steps per second of ``algo``'s zoo entry for ``env_id``, after one warm-up iteration."""
    config = load_zoo_config(algo, env_id)
    model = rl_zoo3.ALGOS[algo](env=config.make_vec_env(seed=0), seed=0, device="cpu", **config.hyperparams)
    model.learn(model.n_steps * model.n_envs)  # warm-up: first rollout and update (allocations, lazy init)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", default="a2d_envs/TigerDoorMemory-v0", help="an id with entries for both")
    parser.add_argument("--steps", type=int, default=6144)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    register_zoo_algorithms()
    recurrent_ppo = steps_per_second("ppo_lstm", args.env, args.steps)
    recurrent_a2d = steps_per_second("recurrent_a2d", args.env, args.steps)
    print(f"{args.env}, {args.steps} env steps, {args.threads} torch thread(s):")
    print(f"  RecurrentPPO: {recurrent_ppo:8.1f} env steps/s")
    print(f"  RecurrentA2D: {recurrent_a2d:8.1f} env steps/s")
    print(f"  RecurrentA2D / RecurrentPPO: {recurrent_a2d / recurrent_ppo:.2f}")


if __name__ == "__main__":
    main()
