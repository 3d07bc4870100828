"""The driving scenario's metrics (the paper's Fig. 6): return, waypoints, child collisions, completed routes."""

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

#: Evaluation episode ``i`` is reset with seed ``EVAL_SEED + i`` (the child drawn as in training)
EVAL_SEED = 10_000


def evaluate_driving(
    predict: Callable[[dict, Any, np.ndarray, bool], tuple[Any, Any]],
    env_id: str,
    keys: Sequence[str],
    episodes: int,
    deterministic: bool,
) -> dict[str, float]:
    """Drive ``episodes`` seeded episodes with a policy's ``predict``.

    :param predict: The policy's ``predict(observation, state, episode_start, deterministic) -> (action, state)``
        (SB3's signature, e.g. ``model.predict``), on one observation; a recurrent policy's state is carried
        through each episode
    :param env_id: A driving id
    :param keys: Observation keys the policy reads
    :param episodes: Number of episodes
    :param deterministic: Whether the policy acts deterministically
    :return: mean ``return``, ``waypoints_pct`` (waypoints collected), ``child_collision_pct`` (of the episodes
        with a child; NaN without any), ``route_completion_pct``, and ``child_episodes``
    """
    import a2d_envs  # noqa: F401  (registers the ids)

    env = gym.make(env_id, observation_keys=tuple(keys))
    returns, waypoints, successes, child_collisions = [], [], [], []
    for episode in range(episodes):
        observation, info = env.reset(seed=EVAL_SEED + episode)
        total = 0.0
        state, episode_start = None, np.ones(1, dtype=bool)
        while True:
            action, state = predict(observation, state, episode_start, deterministic)
            episode_start = np.zeros(1, dtype=bool)
            observation, reward, terminated, truncated, info = env.step(action)
            total += float(reward)
            if terminated or truncated:
                break
        returns.append(total)
        waypoints.append(info["waypoint_fraction"])
        successes.append(info["is_success"])
        if info["child_present"]:
            child_collisions.append(info["child_collision"])
    env.close()
    return {
        "return": float(np.mean(returns)),
        "waypoints_pct": 100 * float(np.mean(waypoints)),
        "child_collision_pct": 100 * float(np.mean(child_collisions)) if child_collisions else float("nan"),
        "route_completion_pct": 100 * float(np.mean(successes)),
        "child_episodes": len(child_collisions),
    }
