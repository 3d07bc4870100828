"""The hand-coded drivers of the occluded-pedestrian scenario: return, child collisions and route completion.

Usage::

    python benchmarks/drivers.py [--episodes 400] [--out results/benchmarks/drivers.json]

Each driver (``PrivilegedDriver``, ``CautiousDriver``, ``CarelessDriver`` from ``a2d_envs.driving``) drives
``--episodes`` episodes with seeds 0, 1, ... of each env id (continuous and discrete actions), the child drawn as
in training (present in about half of them). The env is made with the ``"state"`` key only: the drivers read
nothing else and skipping the image changes nothing but the speed. Reported per (env, driver): the mean episode
return over all episodes and over the child / empty episodes, the share of child episodes that end in a child
collision, the share of episodes that reach the end of the route, and the mean share of waypoints collected.
The table is printed as Markdown and the rows are written as JSON.
"""

import argparse
import json
import os

import gymnasium as gym
import numpy as np

import a2d_envs
from a2d_envs.driving import CarelessDriver, CautiousDriver, PrivilegedDriver

DRIVERS = (PrivilegedDriver, CautiousDriver, CarelessDriver)


def drive(env: gym.Env, driver, seed: int) -> dict:
    """One episode; its return, length and final ``info``."""
    obs, info = env.reset(seed=seed)
    episode_return, steps = 0.0, 0
    while True:
        action, _ = driver.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        episode_return += float(reward)
        steps += 1
        if terminated or truncated:
            return {"return": episode_return, "steps": steps, **info}


def evaluate(env_id: str, driver_class: type, episodes: int) -> dict:
    env = gym.make(env_id, observation_keys=("state",))
    driver = driver_class(env)
    runs = [drive(env, driver, seed) for seed in range(episodes)]
    child = [run for run in runs if run["child_present"]]
    empty = [run for run in runs if not run["child_present"]]
    return {
        "env": env_id,
        "driver": driver_class.__name__,
        "episodes": episodes,
        "child_episodes": len(child),
        "return": float(np.mean([run["return"] for run in runs])),
        "return_child": float(np.mean([run["return"] for run in child])),
        "return_empty": float(np.mean([run["return"] for run in empty])),
        "child_collision_rate": float(np.mean([run["child_collision"] for run in child])),
        "route_completion": float(np.mean([run["is_success"] for run in runs])),
        "waypoint_fraction": float(np.mean([run["waypoint_fraction"] for run in runs])),
        "mean_steps": float(np.mean([run["steps"] for run in runs])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--episodes", type=int, default=400, help="seeded episodes per env and driver")
    parser.add_argument("--out", default=os.path.join("results", "benchmarks", "drivers.json"), help="JSON output file")
    args = parser.parse_args()

    rows = [evaluate(env_id, driver, args.episodes) for env_id in a2d_envs.DRIVING_IDS for driver in DRIVERS]
    print(
        "| env | driver | return | return (child) | return (no child) | child collisions | routes completed "
        "| waypoints |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row['env'].split('/')[1]} | {row['driver']} | {row['return']:.1f} | {row['return_child']:.1f} | "
            f"{row['return_empty']:.1f} | {100 * row['child_collision_rate']:.1f} % of {row['child_episodes']} | "
            f"{100 * row['route_completion']:.1f} % | {100 * row['waypoint_fraction']:.1f} % |"
        )
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    with open(args.out, "w") as file:
        json.dump(rows, file, indent=1)
    print(f"({args.episodes} episodes per row, seeds 0..{args.episodes - 1}; written to {args.out})")


if __name__ == "__main__":
    main()
