"""Fast, batched evaluation of a policy's episode returns, as the paper measures them (stochastic policy, a fixed
budget of interactions)."""

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from stable_baselines3.common.vec_env import VecEnv

#: ``predict(observation, deterministic) -> actions`` on a batch of VecEnv observations
Predict = Callable[[dict, bool], np.ndarray]


@dataclass
class EvaluationResult:
    """Returns of the episodes completed during one evaluation.

    :param returns: Undiscounted return of each completed episode
    :param interactions: Env steps taken (unfinished episodes included)
    """

    returns: np.ndarray
    interactions: int

    @property
    def mean(self) -> float:
        return float(np.mean(self.returns)) if len(self.returns) else float("nan")

    @property
    def standard_error(self) -> float:
        if len(self.returns) < 2:
            return float("nan")
        return float(np.std(self.returns, ddof=1) / np.sqrt(len(self.returns)))


def evaluate_returns(
    predict: Predict,
    env: VecEnv,
    deterministic: bool = False,
    max_episodes: int = 500,
    max_interactions: Optional[int] = 2000,
) -> EvaluationResult:
    """Run ``predict`` in ``env`` until ``max_episodes`` episodes have ended or ``max_interactions`` env steps
    have been taken, whichever comes first; only completed episodes are counted.

    The env is reset first, so consecutive evaluations on one seeded env see fresh episodes. A policy that never
    ends an episode within ``max_interactions`` yields no returns: the env's own time limit bounds every episode.

    :param predict: The policy, on a batch of observations
    :param env: The evaluation VecEnv (its episodes must be bounded by a time limit)
    :param deterministic: Whether the policy acts deterministically
    :param max_episodes: Episodes after which to stop
    :param max_interactions: Env steps after which to stop (``None``: no limit, wait for ``max_episodes``)
    :return: the completed episodes' returns and the steps taken
    """
    if max_episodes < 1:
        raise ValueError(f"max_episodes must be at least 1, got {max_episodes}")
    observation = env.reset()
    running = np.zeros(env.num_envs)
    returns: list[float] = []
    interactions = 0
    while len(returns) < max_episodes and (max_interactions is None or interactions < max_interactions):
        actions = predict(observation, deterministic)
        observation, rewards, dones, _ = env.step(actions)
        interactions += env.num_envs
        running += rewards
        for index in np.flatnonzero(dones):
            returns.append(float(running[index]))
            running[index] = 0.0
    return EvaluationResult(np.asarray(returns[:max_episodes]), interactions)
