"""Behaviour cloning of a hand-coded expert into an SB3 ``ActorCriticPolicy``, the form ``A2D(expert=...)``
takes: for AIL with a frozen expert, or an A2D expert that starts from the clone.

The algorithm does not depend on this module; it needs only PyTorch, Stable-Baselines3 and Gymnasium (and, for
:func:`clone_privileged_driver`, the driving scenario's highway-env).
"""

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import MultiInputActorCriticPolicy


def collect_labelled_states(
    env: gym.Env,
    label: Callable[[dict[str, np.ndarray]], Any],
    episodes: int,
    epsilon: float,
    seed: int,
    key: str = "state",
) -> tuple[list[np.ndarray], list[Any]]:
    """Observations of ``key`` from ``episodes`` seeded episodes, each labelled with the expert's action.

    The episodes follow the expert, except that with probability ``epsilon`` a random action replaces its own,
    so that the data also covers states off the expert's path (where a trainee that imitates the clone goes).

    :param env: Env returning a Dict observation with ``key``
    :param label: The expert, ``observation -> action``
    :param episodes: Number of episodes (episode ``i`` is reset with seed ``seed * 100_000 + i``)
    :param epsilon: Probability of a random action at each step
    :param seed: Seed of the episodes and of the random actions
    :param key: The observation key the clone will read
    :return: the observations and their labels
    """
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    states: list[np.ndarray] = []
    labels: list[Any] = []
    for episode in range(episodes):
        observation, _ = env.reset(seed=seed * 100_000 + episode)
        while True:
            action = label(observation)
            states.append(np.asarray(observation[key]))
            labels.append(action)
            if rng.uniform() < epsilon:
                action = env.action_space.sample()
            observation, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    return states, labels


def clone_into_policy(
    observation_space: spaces.Dict,
    action_space: spaces.Space,
    states: Sequence[np.ndarray],
    labels: Sequence[Any],
    seed: int,
    epochs: int,
    batch_size: int,
    key: str = "state",
) -> tuple[MultiInputActorCriticPolicy, float]:
    """An SB3 ``MultiInputActorCriticPolicy`` on ``{key}`` fitted by maximum likelihood to ``labels``.

    :param observation_space: Dict space holding ``key``
    :param action_space: The env's action space
    :param states: ``key`` observations, one per row
    :param labels: The expert's action for each
    :param seed: Seed of the initialisation and of the minibatch order
    :param epochs: Passes over the data
    :param batch_size: Minibatch size
    :param key: The observation key the policy reads
    :return: the policy and its accuracy on the data (share of labels it ranks first; NaN for continuous actions)
    """
    if len(states) == 0 or len(states) != len(labels):
        raise ValueError(
            f"clone_into_policy needs as many labels as states, and some: got {len(states)} and {len(labels)}"
        )
    th.manual_seed(seed)
    space = spaces.Dict({key: observation_space[key]})
    policy = MultiInputActorCriticPolicy(space, action_space, lambda _: 1e-3)
    state_tensor = th.as_tensor(np.asarray(states), dtype=th.float32)
    label_tensor = th.as_tensor(np.asarray(labels))
    optimizer = th.optim.Adam(policy.parameters(), lr=1e-3)
    for _ in range(epochs):
        for batch in th.randperm(len(state_tensor)).split(batch_size):
            _, log_prob, _ = policy.evaluate_actions({key: state_tensor[batch]}, label_tensor[batch])
            loss = -log_prob.mean()
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    with th.no_grad():
        predicted = policy.get_distribution({key: state_tensor}).mode()
        accuracy = float((predicted == label_tensor).float().mean()) if label_tensor.ndim == 1 else float("nan")
    return policy, accuracy


def clone_privileged_driver(
    env_id: str, seed: int, episodes: int = 200, epsilon: float = 0.3, epochs: int = 40
) -> tuple[MultiInputActorCriticPolicy, float, int]:
    """The driving scenario's hand-coded ``PrivilegedDriver`` (the paper's expert) behaviour-cloned into an SB3
    ``MultiInputActorCriticPolicy`` on ``{"state"}`` (A2D's ``expert`` must be an ``ActorCriticPolicy``).

    :param env_id: A driving id, e.g. ``"a2d_envs/OccludedPedestrianDiscrete-v0"``
    :param seed: Seed of the episodes, the random actions and the fit
    :param episodes: Episodes of data
    :param epsilon: Probability of a random action in them (see :func:`collect_labelled_states`)
    :param epochs: Passes over the data
    :return: the policy, its accuracy on the data and the number of states it was fitted on
    """
    import a2d_envs  # noqa: F401  (registers the ids)
    from a2d_envs.driving import PrivilegedDriver

    env = gym.make(env_id, observation_keys=("state",))
    driver = PrivilegedDriver(env)
    states, labels = collect_labelled_states(env, lambda obs: driver.predict(obs)[0], episodes, epsilon, seed)
    policy, accuracy = clone_into_policy(env.observation_space, env.action_space, states, labels, seed, epochs, 256)
    return policy, accuracy, len(states)
