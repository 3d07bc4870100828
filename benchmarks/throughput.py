"""Training throughput of A2D against SB3's PPO with the same trainee network, on Tiger Door with images.

Both learn the same number of env steps (updates included) on one env; PPO reads only the image (the trainee's
view), A2D additionally runs its expert (an MLP on ``state``), the trainee's value function and the projection.

    python benchmarks/throughput.py --steps 8192 --extractor small --n-envs 8
"""

import argparse
import time

import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.torch_layers import CombinedExtractor

import a2d_envs  # noqa: F401
from sb3_a2d import A2D, A2DTRPO
from sb3_a2d.common.torch_layers import SmallCNNCombinedExtractor

EXTRACTORS = {"nature": CombinedExtractor, "small": SmallCNNCombinedExtractor}


def steps_per_second(model, steps: int) -> float:
    model.learn(model.n_steps)  # warm-up: first rollout and update (allocations, lazy init)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8192)
    parser.add_argument("--n-steps", type=int, default=2048, help="per env")
    parser.add_argument("--n-envs", type=int, default=1)
    parser.add_argument("--extractor", choices=sorted(EXTRACTORS), default="nature", help="the trainee's CNN")
    parser.add_argument("--threads", type=int, default=th.get_num_threads())
    parser.add_argument(
        "--expert-update",
        choices=["ppo", "trpo"],
        default="ppo",
        help="ppo: A2D (like for like with PPO), trpo: A2DTRPO",
    )
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    common = dict(n_steps=args.n_steps, batch_size=64, seed=0, device="cpu")
    extractor = dict(features_extractor_class=EXTRACTORS[args.extractor])

    def make_env(keys):
        return make_vec_env("a2d_envs/TigerDoor-v0", n_envs=args.n_envs, seed=0, env_kwargs=dict(observation_keys=keys))

    ppo = PPO("MultiInputPolicy", make_env(("image",)), policy_kwargs=extractor, n_epochs=10, **common)
    # The same number of passes over the rollout for the expert's (A2D) or the value functions' (A2DTRPO) updates
    algo, epochs = (A2D, dict(n_epochs=10)) if args.expert_update == "ppo" else (A2DTRPO, dict(n_critic_updates=10))
    a2d = algo(
        "MultiInputPolicy",
        make_env(("state", "image")),
        trainee_keys=("image",),
        policy_kwargs=dict(trainee_kwargs=extractor),
        **epochs,
        **common,
    )

    ppo_speed = steps_per_second(ppo, args.steps)
    a2d_speed = steps_per_second(a2d, args.steps)
    print(
        f"Tiger Door (image, {args.extractor} CNN, {args.n_envs} envs x {args.n_steps} steps), {args.steps} env steps "
        f"after one warm-up iteration, {args.threads} torch threads, A2D's expert update {args.expert_update}"
    )
    print(f"SB3 PPO : {ppo_speed:8.1f} env-steps/s")
    print(f"A2D     : {a2d_speed:8.1f} env-steps/s")
    print(f"ratio A2D / PPO = {a2d_speed / ppo_speed:.2f}")


if __name__ == "__main__":
    main()
