"""The hand-coded drivers of the occluded-pedestrian scenario: return, child collisions and route completion.

Usage::

    python benchmarks/drivers.py [--episodes 400] [--out results/benchmarks/drivers.json]

Each driver (``PrivilegedDriver``, ``CautiousDriver``, ``CarelessDriver`` from ``a2d_envs.driving``) drives
``--episodes`` episodes with seeds 0, 1, ... of each env id (continuous and discrete actions), the child drawn as
in training (present in about half of them). The env is made with the ``"state"`` key only: these drivers read
nothing else and skipping the image changes nothing but the speed.

In the scenario with a glimpse (``OccludedPedestrianGlimpse*``) three drivers that decide from the image drive as
well, with the ``"image"`` key added: ``ReactiveDriver``, which stops only while it sees the child (how a policy
without memory reacts), ``InertialDriver``, which does the same and holds a slow speed for a short stretch before
the child's path (without memory, its own speed keeps the glimpse), and ``RememberingDriver``, which stops once it
has seen the child until it has crossed. ``RememberingDriver``'s return is one that a trainee with memory can
reach there; the cautious and inertial drivers', which need no memory, ones that a trainee without memory can.

Reported per (env, driver): the mean episode return over all episodes and over the child / empty episodes, the
share of child episodes that end in a child collision, the share of episodes that reach the end of the route, and
the mean share of waypoints collected. The table is printed as Markdown and the rows are written as JSON, each with
its provenance (commit, versions).
"""

import argparse
import json
import os

import gymnasium as gym
import numpy as np

import a2d_envs
from a2d_envs.driving import (
    CarelessDriver,
    CautiousDriver,
    InertialDriver,
    PrivilegedDriver,
    ReactiveDriver,
    RememberingDriver,
)
from a2d_experiments.provenance import provenance

DRIVERS = (PrivilegedDriver, CautiousDriver, CarelessDriver)
#: The drivers of the scenario with a glimpse: the image-reading ones as well
GLIMPSE_DRIVERS = (*DRIVERS, ReactiveDriver, InertialDriver, RememberingDriver)
GLIMPSE_IDS = tuple(env_id for env_id, entry in a2d_envs.MEMORY_IDS.items() if entry.startswith("a2d_envs.driving:"))


def drive(env: gym.Env, driver, seed: int) -> dict:
    """One episode; its return, length and final ``info``."""
    obs, info = env.reset(seed=seed)
    episode_return, steps, memory = 0.0, 0, None
    while True:
        action, memory = driver.predict(obs, memory, deterministic=True)  # RememberingDriver's memory in `memory`
        obs, reward, terminated, truncated, info = env.step(action)
        episode_return += float(reward)
        steps += 1
        if terminated or truncated:
            return {"return": episode_return, "steps": steps, **info}


def evaluate(env_id: str, driver_class: type, episodes: int) -> dict:
    reads_image = issubclass(driver_class, ReactiveDriver)
    env = gym.make(env_id, observation_keys=("state", "image") if reads_image else ("state",))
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
    rows += [evaluate(env_id, driver, args.episodes) for env_id in GLIMPSE_IDS for driver in GLIMPSE_DRIVERS]
    recorded = provenance(["highway-env"])
    rows = [{**row, "provenance": recorded} for row in rows]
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
