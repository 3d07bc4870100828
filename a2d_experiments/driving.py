"""The driving scenario's metrics (the paper's Fig. 6): return, waypoints, child collisions, completed routes."""

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecFrameStack

#: Evaluation episode ``i`` is reset with seed ``EVAL_SEED + i`` (the child drawn as in training)
EVAL_SEED = 10_000


def evaluate_driving(
    predict: Callable[[dict, Any, np.ndarray, bool], tuple[Any, Any]],
    env_id: str,
    keys: Sequence[str],
    episodes: int,
    deterministic: bool,
    frame_stack: int | None = None,
) -> dict[str, float]:
    """Drive ``episodes`` seeded episodes with a policy's ``predict``.

    :param predict: The policy's ``predict(observation, state, episode_start, deterministic) -> (action, state)``
        (SB3's signature, e.g. ``model.predict``), on a batch of one observation; a recurrent policy's state is
        carried through each episode
    :param env_id: A driving id
    :param keys: Observation keys the policy reads
    :param episodes: Number of episodes
    :param deterministic: Whether the policy acts deterministically
    :param frame_stack: Frames to stack as the policy was trained with them (SB3's ``VecFrameStack``, as rl-zoo's
        ``frame_stack`` builds it); ``None``: none
    :return: mean ``return``, ``waypoints_pct`` (waypoints collected), ``child_collision_pct`` (of the episodes
        with a child; NaN without any), ``route_completion_pct``, and ``child_episodes``
    """
    import a2d_envs  # noqa: F401  (registers the ids)

    env: VecEnv = DummyVecEnv([lambda: gym.make(env_id, observation_keys=tuple(keys))])
    if frame_stack is not None:
        env = VecFrameStack(env, frame_stack)
    returns, waypoints, successes, child_collisions = [], [], [], []
    for episode in range(episodes):
        env.seed(EVAL_SEED + episode)
        observation = env.reset()
        total = 0.0
        state, episode_start = None, np.ones(1, dtype=bool)
        while True:
            action, state = predict(observation, state, episode_start, deterministic)  # type: ignore[arg-type]
            episode_start = np.zeros(1, dtype=bool)
            observation, reward, done, infos = env.step(action)
            total += float(reward[0])
            if done[0]:
                info = infos[0]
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
