"""Buffers of A2D: the rollout under the mixture policy and the imitation buffer D."""

from collections.abc import Collection, Generator
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import DictRolloutBuffer
from stable_baselines3.common.preprocessing import get_obs_shape
from stable_baselines3.common.type_aliases import TensorDict
from stable_baselines3.common.vec_env import VecNormalize

from sb3_a2d.common.asymmetric.policies import distribution_params_dim
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples, ValueFitSamples


class A2DRolloutBuffer(DictRolloutBuffer):
    """Dict rollout buffer for transitions gathered under the mixture ``pi_beta = beta pi_theta + (1 - beta) pi_psi``.

    Besides what ``DictRolloutBuffer`` keeps (with ``values`` = V_beta and ``log_probs`` = log pi_beta, so that
    GAE runs on the mixture's value), it stores the expert's and the trainee's log-probabilities of the action
    taken, their own value estimates V_theta(s) and V_psi(b), and the parameters of the trainee's action
    distribution pi_psi(. | b) (see :func:`~sb3_a2d.common.asymmetric.policies.action_distribution_params`): the
    expert's update reads the trainee's distribution from them instead of running the trainee again. With
    ``trainee_features_dim`` > 0 it also stores the output of the trainee's features extractor, which the value fit
    reads when the value loss does not train that extractor.

    :param buffer_size: Number of steps per environment
    :param observation_space: Dict observation space (the union of expert and trainee keys)
    :param action_space: Action space (Discrete or Box)
    :param device: PyTorch device
    :param gae_lambda: Factor for trade-off of bias vs variance for Generalized Advantage Estimator
    :param gamma: Discount factor
    :param n_envs: Number of parallel environments
    :param trainee_features_dim: Size of the trainee's features to store at every step; 0 stores none
    """

    expert_log_probs: np.ndarray
    trainee_log_probs: np.ndarray
    expert_values: np.ndarray
    trainee_values: np.ndarray
    trainee_distribution_params: np.ndarray
    trainee_features: np.ndarray

    _extra_fields = ("expert_log_probs", "trainee_log_probs", "expert_values", "trainee_values")

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        *args: Any,
        trainee_features_dim: int = 0,
        **kwargs: Any,
    ):
        # Read by reset(), which the parent's __init__ calls
        self.n_distribution_params = distribution_params_dim(action_space)
        self.trainee_features_dim = trainee_features_dim
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)

    def reset(self) -> None:
        for name in self._extra_fields:
            setattr(self, name, np.zeros((self.buffer_size, self.n_envs), dtype=np.float32))
        self.trainee_distribution_params = np.zeros(
            (self.buffer_size, self.n_envs, self.n_distribution_params), dtype=np.float32
        )
        self.trainee_features = np.zeros((self.buffer_size, self.n_envs, self.trainee_features_dim), dtype=np.float32)
        super().reset()

    def add(  # type: ignore[override]
        self,
        *args: Any,
        expert_log_prob: th.Tensor,
        trainee_log_prob: th.Tensor,
        expert_value: th.Tensor,
        trainee_value: th.Tensor,
        trainee_distribution_params: th.Tensor,
        trainee_features: th.Tensor | None = None,
        **kwargs: Any,
    ) -> None:
        """
        Same arguments as ``DictRolloutBuffer.add`` (``value`` = V_beta, ``log_prob`` = log pi_beta), plus:

        :param expert_log_prob: log pi_theta(a | s) of the action taken
        :param trainee_log_prob: log pi_psi(a | b) of the action taken
        :param expert_value: V_theta(s)
        :param trainee_value: V_psi(b)
        :param trainee_distribution_params: The parameters of pi_psi(. | b), one row per env
        :param trainee_features: The output of the trainee's features extractor, one row per env (needed exactly
            when the buffer stores features)
        """
        if (trainee_features is not None) != (self.trainee_features_dim > 0):
            raise ValueError(
                f"This buffer stores trainee features of size {self.trainee_features_dim}: pass trainee_features "
                "exactly when that size is positive"
            )
        if trainee_features is not None:
            self.trainee_features[self.pos] = trainee_features.cpu().numpy()
        self.expert_log_probs[self.pos] = expert_log_prob.cpu().numpy().flatten()
        self.trainee_log_probs[self.pos] = trainee_log_prob.cpu().numpy().flatten()
        self.expert_values[self.pos] = expert_value.cpu().numpy().flatten()
        self.trainee_values[self.pos] = trainee_value.cpu().numpy().flatten()
        self.trainee_distribution_params[self.pos] = trainee_distribution_params.cpu().numpy()
        super().add(*args, **kwargs)

    #: The per-step fields, besides the observations, that ``flatten`` brings to one row per transition
    _flattened_fields: tuple[str, ...] = (
        "actions",
        "values",
        "log_probs",
        "advantages",
        "returns",
        *_extra_fields,
        "trainee_distribution_params",
        "trainee_features",
    )

    def flatten(self) -> None:
        """Bring every field from shape (n_steps, n_envs, ...) to (n_envs * n_steps, ...), once: env after env, each
        env's steps in time order (SB3's ``swap_and_flatten``), so that a sequence of one env is a run of rows."""
        if self.generator_ready:
            return
        for key, obs in self.observations.items():
            self.observations[key] = self.swap_and_flatten(obs)
        for name in self._flattened_fields:
            setattr(self, name, self.swap_and_flatten(getattr(self, name)))
        self.generator_ready = True

    def get(self, batch_size: int | None = None) -> Generator[A2DRolloutBufferSamples, None, None]:  # type: ignore[override]
        self.flatten()
        # The parent, its fields flattened, yields minibatches of shuffled transitions via ``_get_samples``
        yield from super().get(batch_size)  # type: ignore[misc]

    def get_value_fit_samples(
        self, batch_size: int, observation_keys: Collection[str]
    ) -> Generator[ValueFitSamples, None, None]:
        """One pass over the transitions in minibatches for the value functions' fit, shuffled as :meth:`get`
        shuffles them (SB3's one permutation per pass, drawn from NumPy's global generator the same way), but
        converting only ``observation_keys``, the actions, the returns and the trainee's features: a fit takes
        hundreds of small minibatches per iteration, and converting every other field for each is a large part of
        its cost on a CPU.

        :param batch_size: Transitions per minibatch
        :param observation_keys: The observation keys the value functions read
        """
        self.flatten()
        n_samples = self.buffer_size * self.n_envs
        indices = np.random.permutation(n_samples)
        for start in range(0, n_samples, batch_size):
            batch_inds = indices[start : start + batch_size]
            yield ValueFitSamples(
                observations={key: self.to_torch(self.observations[key][batch_inds]) for key in observation_keys},
                actions=self.to_torch(self.actions[batch_inds]),
                returns=self.to_torch(self.returns[batch_inds].flatten()),
                trainee_features=self.to_torch(self.trainee_features[batch_inds]),
            )

    def _get_samples(  # type: ignore[override]
        self,
        batch_inds: np.ndarray,
        env: VecNormalize | None = None,
    ) -> A2DRolloutBufferSamples:
        samples = super()._get_samples(batch_inds, env)
        return A2DRolloutBufferSamples(
            *samples,
            expert_log_prob=self.to_torch(self.expert_log_probs[batch_inds].flatten()),
            trainee_log_prob=self.to_torch(self.trainee_log_probs[batch_inds].flatten()),
            expert_values=self.to_torch(self.expert_values[batch_inds].flatten()),
            trainee_values=self.to_torch(self.trainee_values[batch_inds].flatten()),
            trainee_distribution_params=self.to_torch(self.trainee_distribution_params[batch_inds]),
            trainee_features=self.to_torch(self.trainee_features[batch_inds]),
        )


class ImitationBuffer:
    """The imitation buffer D of A2D/DAgger: a FIFO of observations, without labels.

    Labels are recomputed from the current expert whenever D is used, so only observations are kept (each key in
    its own dtype: uint8 images stay uint8; each in the shape SB3's ``DictRolloutBuffer`` gives it).

    :param buffer_size: Maximum number of observations kept; the oldest are overwritten first
    :param observation_space: Dict observation space of the stored keys
    :param device: PyTorch device of the sampled tensors
    """

    def __init__(self, buffer_size: int, observation_space: spaces.Dict, device: th.device | str = "cpu") -> None:
        if buffer_size < 1:
            raise ValueError(f"The imitation buffer size must be a positive integer, got {buffer_size}")
        self.buffer_size = buffer_size
        self.observation_space = observation_space
        self.device = th.device(device)
        # The shapes SB3's DictRolloutBuffer stores (a Discrete key as shape (1,)), which is what the rollout hands on
        self.observations = {
            key: np.zeros((buffer_size, *get_obs_shape(space)), dtype=space.dtype)
            for key, space in observation_space.spaces.items()
        }
        self.pos = 0
        self.full = False

    def size(self) -> int:
        """Number of observations held."""
        return self.buffer_size if self.full else self.pos

    def add(self, observations: dict[str, np.ndarray]) -> None:
        """Append a batch of observations (first axis: batch), overwriting the oldest ones once full."""
        n_new = len(next(iter(observations.values())))
        # Only the newest ``buffer_size`` observations of a large batch can survive
        first = max(0, n_new - self.buffer_size)
        indices = (self.pos + np.arange(first, n_new)) % self.buffer_size
        for key, storage in self.observations.items():
            storage[indices] = observations[key][first:]
        if self.pos + n_new >= self.buffer_size:
            self.full = True
        self.pos = (self.pos + n_new) % self.buffer_size

    def get(
        self, batch_size: int | None = None, shuffle: bool = True, newest: int | None = None
    ) -> Generator[TensorDict, None, None]:
        """Yield the held observations as tensor dicts in minibatches (one pass over D).

        :param batch_size: Minibatch size (``None``: one batch)
        :param shuffle: Whether the minibatches are drawn in a random order
        :param newest: If given, only the newest this many observations (all of D if it holds fewer)
        """
        for batch in self.index_batches(batch_size, shuffle, newest):
            yield self.observations_at(batch)

    def index_batches(
        self, batch_size: int | None = None, shuffle: bool = True, newest: int | None = None
    ) -> Generator[np.ndarray, None, None]:
        """The slots of D that :meth:`get` yields, minibatch by minibatch (same arguments, the same draws of NumPy's
        global generator): to read something kept per slot, such as the expert's labels, beside the observations."""
        size = self.size() if newest is None else min(newest, self.size())
        indices = np.random.permutation(size) if shuffle else np.arange(size)
        if size < self.size():
            # The newest observations are the `size` slots before pos (wrapping around)
            indices = (self.pos - size + indices) % self.buffer_size
        batch_size = size if batch_size is None else batch_size
        for start in range(0, size, batch_size):
            yield indices[start : start + batch_size]

    def observations_at(self, indices: np.ndarray | slice) -> TensorDict:
        """The observations held in the slots ``indices``, as a tensor dict."""
        return {key: th.as_tensor(storage[indices], device=self.device) for key, storage in self.observations.items()}
