"""Training throughput of A2D against SB3's PPO with the same trainee network, on Tiger Door with images.

Both learn the same number of env steps (updates included) on one env; PPO reads only the image (the trainee's
view), A2D additionally runs its expert (an MLP on ``state``), the trainee's value function and the projection.

    python benchmarks/throughput.py --steps 8192
"""

import argparse
import time

import a2d_envs  # noqa: F401
import gymnasium as gym
import torch as th
from stable_baselines3 import PPO

from sb3_a2d import A2D


def steps_per_second(model, steps: int) -> float:
    model.learn(model.n_steps)  # warm-up: first rollout and update (allocations, lazy init)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8192)
    parser.add_argument("--n-steps", type=int, default=2048)
    parser.add_argument("--threads", type=int, default=th.get_num_threads())
    args = parser.parse_args()
    th.set_num_threads(args.threads)

    common = dict(n_steps=args.n_steps, batch_size=64, n_epochs=10, seed=0, device="cpu")
    image_env = gym.make("a2d_envs/TigerDoor-v0", observation_keys=("image",))
    ppo = PPO("MultiInputPolicy", image_env, **common)
    a2d_env = gym.make("a2d_envs/TigerDoor-v0", observation_keys=("state", "image"))
    a2d = A2D("MultiInputPolicy", a2d_env, trainee_keys=("image",), **common)

    ppo_speed = steps_per_second(ppo, args.steps)
    a2d_speed = steps_per_second(a2d, args.steps)
    print(f"Tiger Door (image), {args.steps} env steps after one warm-up iteration, {args.threads} torch threads")
    print(f"SB3 PPO : {ppo_speed:8.1f} env-steps/s")
    print(f"A2D     : {a2d_speed:8.1f} env-steps/s")
    print(f"ratio A2D / PPO = {a2d_speed / ppo_speed:.2f}")


if __name__ == "__main__":
    main()
