"""The paper's "Pre-Enc" baseline: an image encoder pretrained to regress the state from the image on rollouts of
the MDP expert, then frozen under a PPO policy head with an asymmetric value function (appendix B)."""

from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.preprocessing import preprocess_obs
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import VecEnv
from torch import nn
from torch.nn import functional as F

from sb3_a2d.common.torch_layers import SmallCNNCombinedExtractor


class StateEncoder(nn.Module):
    """Image → estimated state: a :class:`SmallCNNCombinedExtractor` and a linear read-out.

    :param image_space: Dict space of the encoder's input keys (channel-first images)
    :param state_dim: Length of the state vector it regresses
    :param cnn_output_dim: Features of the CNN
    """

    def __init__(self, image_space: spaces.Dict, state_dim: int, cnn_output_dim: int = 128) -> None:
        super().__init__()
        self.image_space = image_space
        self.cnn = SmallCNNCombinedExtractor(image_space, cnn_output_dim=cnn_output_dim)
        self.head = nn.Linear(self.cnn.features_dim, state_dim)

    def forward(self, observation: dict[str, th.Tensor]) -> th.Tensor:
        return self.head(self.cnn(preprocess_obs(observation, self.image_space)))  # type: ignore[arg-type]


def collect_expert_data(
    predict: Callable[[dict, bool], np.ndarray], env: VecEnv, image_keys: tuple[str, ...], n_samples: int
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """``n_samples`` (image, state) pairs from rollouts of the stochastic expert in ``env`` (which returns both)."""
    images: dict[str, list[np.ndarray]] = {key: [] for key in image_keys}
    states: list[np.ndarray] = []
    observation = env.reset()
    while len(states) * env.num_envs < n_samples:
        for key in image_keys:
            images[key].append(observation[key].copy())
        states.append(observation["state"].copy())
        observation, _, _, _ = env.step(predict(observation, False))
    return {key: np.concatenate(value)[:n_samples] for key, value in images.items()}, np.concatenate(states)[:n_samples]


def pretrain_state_encoder(
    images: dict[str, np.ndarray],
    states: np.ndarray,
    image_space: spaces.Dict,
    epochs: int = 100,
    batch_size: int = 256,
    learning_rate: float = 3e-4,
    seed: int = 0,
) -> tuple[StateEncoder, float]:
    """Fit a :class:`StateEncoder` by mean squared error (the paper: 100 epochs, Adam 3e-4).

    :return: the encoder and its final mean squared error on the training data
    """
    th.manual_seed(seed)
    encoder = StateEncoder(image_space, states.shape[1])
    optimizer = th.optim.Adam(encoder.parameters(), lr=learning_rate)
    tensors = {key: th.as_tensor(value) for key, value in images.items()}
    targets = th.as_tensor(states, dtype=th.float32)
    generator = np.random.default_rng(seed)
    for _ in range(epochs):
        order = generator.permutation(len(targets))
        for start in range(0, len(order), batch_size):
            index = th.as_tensor(order[start : start + batch_size])
            loss = F.mse_loss(encoder({key: value[index] for key, value in tensors.items()}), targets[index])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
    with th.no_grad():
        error = float(F.mse_loss(encoder(tensors), targets))
    return encoder, error


class PretrainedStateEncoder(BaseFeaturesExtractor):
    """Features extractor holding a frozen, pretrained :class:`StateEncoder`: its features are the estimated state.

    :param observation_space: The actor's Dict space (the encoder's image keys)
    :param encoder_path: File written by ``th.save(encoder.state_dict(), path)``
    :param state_dim: Length of the state vector the encoder estimates
    :param cnn_output_dim: Features of the encoder's CNN
    """

    def __init__(
        self, observation_space: spaces.Dict, encoder_path: str | Path, state_dim: int, cnn_output_dim: int = 128
    ) -> None:
        super().__init__(observation_space, features_dim=state_dim)
        self.encoder = StateEncoder(observation_space, state_dim, cnn_output_dim)
        self.encoder.load_state_dict(th.load(encoder_path, weights_only=True))
        self.encoder.requires_grad_(False)

    def forward(self, observations: dict[str, th.Tensor]) -> th.Tensor:
        # The policy has already scaled the images: skip the encoder's own preprocessing
        return self.encoder.head(self.encoder.cnn(observations))
