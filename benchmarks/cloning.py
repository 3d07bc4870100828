"""Behaviour cloning of a hand-coded expert into an SB3 policy, which is what ``A2D(expert=...)`` takes."""

from typing import Any

import numpy as np


def clone_into_policy(
    observation_space: Any, action_space: Any, states: np.ndarray, labels: np.ndarray, seed: int, epochs: int, batch_size: int
) -> tuple[Any, float]:
    """An SB3 ``MultiInputActorCriticPolicy`` on ``{"state"}`` fitted by maximum likelihood to ``labels``.

    :param observation_space: Dict space holding ``"state"``
    :param action_space: The env's action space
    :param states: ``"state"`` observations, one per row
    :param labels: The expert's action for each
    :param seed: Seed of the initialisation and of the minibatch order
    :param epochs: Passes over the data
    :param batch_size: Minibatch size
    :return: the policy and its accuracy on the data (share of labels it ranks first; NaN for continuous actions)
    """
    import torch as th
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    th.manual_seed(seed)
    policy = MultiInputActorCriticPolicy(observation_space, action_space, lambda _: 1e-3)
    state_tensor = th.as_tensor(np.asarray(states), dtype=th.float32)
    label_tensor = th.as_tensor(np.asarray(labels))
    optimizer = th.optim.Adam(policy.parameters(), lr=1e-3)
    for _ in range(epochs):
        for batch in th.randperm(len(state_tensor)).split(batch_size):
            _, log_prob, _ = policy.evaluate_actions({"state": state_tensor[batch]}, label_tensor[batch])
            loss = -log_prob.mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    with th.no_grad():
        predicted = policy.get_distribution({"state": state_tensor}).mode()
        accuracy = float((predicted == label_tensor).float().mean()) if label_tensor.ndim == 1 else float("nan")
    return policy, accuracy
