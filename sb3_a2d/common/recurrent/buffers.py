"""Buffers of A2D with a recurrent trainee: the rollout with the trainee's LSTM states, and the imitation buffer D of
sequences."""

from collections.abc import Generator
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.buffers import create_sequencers
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.preprocessing import get_obs_shape

from sb3_a2d.common.asymmetric.buffers import A2DRolloutBuffer
from sb3_a2d.common.recurrent.type_aliases import ImitationSequenceSamples, RolloutSequenceSamples

#: The trainee's LSTM states the rollout keeps, as sb3-contrib's ``RecurrentDictRolloutBuffer`` names them
_STATE_FIELDS = ("hidden_states_pi", "cell_states_pi", "hidden_states_vf", "cell_states_vf")


def _states_at(hidden: np.ndarray, cell: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """LSTM states ``(n_seq, n_layers, dim)`` as the LSTM takes them, ``(n_layers, n_seq, dim)``, zero where the
    sequence starts an episode (where the rollout's LSTM reset them)."""
    keep = (1.0 - starts.astype(np.float32))[:, None, None]
    return (hidden * keep).swapaxes(0, 1), (cell * keep).swapaxes(0, 1)


class RecurrentA2DRolloutBuffer(A2DRolloutBuffer):
    """:class:`~sb3_a2d.common.asymmetric.buffers.A2DRolloutBuffer` that also keeps the trainee's LSTM states (of its
    actor and of its value function) at every step, as sb3-contrib's ``RecurrentDictRolloutBuffer`` does.

    ``get`` yields shuffled single transitions, for the feed-forward expert's update; :meth:`get_sequences` yields
    sequences, for what runs the trainee's LSTM (RecurrentA2D's value fit, RecurrentGPO's update).

    :param buffer_size: Number of steps per environment
    :param observation_space: Dict observation space (the union of expert and trainee keys)
    :param action_space: Action space (Discrete or Box)
    :param hidden_state_shape: Shape of each stored LSTM state, ``(n_steps, n_lstm_layers, n_envs, lstm_hidden_size)``
    :param args: ``A2DRolloutBuffer``'s other arguments (device, gae_lambda, gamma, n_envs)
    :param kwargs: ``A2DRolloutBuffer``'s other keyword arguments
    """

    hidden_states_pi: np.ndarray
    cell_states_pi: np.ndarray
    hidden_states_vf: np.ndarray
    cell_states_vf: np.ndarray

    _flattened_fields = (*A2DRolloutBuffer._flattened_fields, *_STATE_FIELDS, "episode_starts")

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        action_space: spaces.Space,
        hidden_state_shape: tuple[int, int, int, int],
        *args: Any,
        **kwargs: Any,
    ) -> None:
        self.hidden_state_shape = hidden_state_shape
        super().__init__(buffer_size, observation_space, action_space, *args, **kwargs)

    def reset(self) -> None:
        for name in _STATE_FIELDS:
            setattr(self, name, np.zeros(self.hidden_state_shape, dtype=np.float32))
        super().reset()

    def add(self, *args: Any, lstm_states: RNNStates, **kwargs: Any) -> None:  # type: ignore[override]
        """
        Same arguments as ``A2DRolloutBuffer.add``, plus:

        :param lstm_states: The trainee's LSTM states before this step (the rollout resets them where an episode
            starts)
        """
        for name, state in zip(_STATE_FIELDS, (*lstm_states.pi, *lstm_states.vf), strict=True):
            getattr(self, name)[self.pos] = state.cpu().numpy()
        super().add(*args, **kwargs)

    def flatten(self) -> None:
        if not self.generator_ready:
            # (n_steps, n_layers, n_envs, dim) -> (n_steps, n_envs, n_layers, dim): the env axis second, as the others
            for name in _STATE_FIELDS:
                setattr(self, name, getattr(self, name).swapaxes(1, 2))
        super().flatten()

    def get_sequences(self, batch_size: int | None = None) -> Generator[RolloutSequenceSamples, None, None]:
        """One pass over the rollout in minibatches of ``batch_size`` consecutive transitions, cut into sequences at
        episode starts and where the env changes, as sb3-contrib's recurrent buffers sample (a random rotation of
        the rows instead of a shuffle keeps each sequence in order).

        :param batch_size: Transitions per minibatch (before padding); None: the whole rollout at once
        """
        self.flatten()
        n_transitions = self.buffer_size * self.n_envs
        batch_size = n_transitions if batch_size is None else batch_size
        split = np.random.randint(n_transitions)
        indices = np.concatenate((np.arange(split, n_transitions), np.arange(split)))
        env_change = np.zeros((self.buffer_size, self.n_envs))
        env_change[0, :] = 1.0
        env_change = self.swap_and_flatten(env_change)
        for start in range(0, n_transitions, batch_size):
            yield self._get_sequence_samples(indices[start : start + batch_size], env_change)

    def _get_sequence_samples(self, batch_inds: np.ndarray, env_change: np.ndarray) -> RolloutSequenceSamples:
        # The sequencing is sb3-contrib's (RecurrentDictRolloutBuffer._get_samples, MIT)
        episode_starts = self.episode_starts[batch_inds]
        seq_starts, pad, pad_and_flatten = create_sequencers(episode_starts, env_change[batch_inds], self.device)
        padded = {key: pad(obs[batch_inds]) for key, obs in self.observations.items()}
        n_padded = int(np.prod(next(iter(padded.values())).shape[:2]))
        first = batch_inds[seq_starts]
        starts = episode_starts[seq_starts].flatten()
        states_pi = _states_at(self.hidden_states_pi[first], self.cell_states_pi[first], starts)
        states_vf = _states_at(self.hidden_states_vf[first], self.cell_states_vf[first], starts)
        return RolloutSequenceSamples(
            observations={key: obs.reshape((n_padded, *self.obs_shape[key])) for key, obs in padded.items()},
            actions=pad(self.actions[batch_inds]).reshape((n_padded, *self.actions.shape[1:])),
            expert_log_prob=pad_and_flatten(self.expert_log_probs[batch_inds]),
            advantages=pad_and_flatten(self.advantages[batch_inds]),
            returns=pad_and_flatten(self.returns[batch_inds]),
            lstm_states=RNNStates(
                tuple(self.to_torch(state).contiguous() for state in states_pi),
                tuple(self.to_torch(state).contiguous() for state in states_vf),
            ),
            mask=pad_and_flatten(np.ones_like(self.returns[batch_inds])),
        )


class SequenceImitationBuffer:
    """The imitation buffer D of A2D for a recurrent trainee: a FIFO of time steps of every env, each with its
    observation, whether it starts an episode, and the state of the trainee's actor LSTM before it.

    Labels are recomputed from the current expert whenever D is used, as in
    :class:`~sb3_a2d.common.asymmetric.buffers.ImitationBuffer`. Each env's steps stay in time order, so D is
    ``n_envs`` timelines; :meth:`get` cuts them into sequences that never cross an episode boundary, and
    :meth:`timelines` hands them out whole (for the divergence F and for refreshing the stored states with the
    current trainee).

    :param buffer_size: Maximum number of observations kept (rounded down to a multiple of ``n_envs``, at least
        ``n_envs``); the oldest steps are overwritten first
    :param observation_space: Dict observation space of the stored keys
    :param n_envs: Number of parallel environments (one timeline each)
    :param lstm_state_shape: ``(n_lstm_layers, lstm_hidden_size)`` of the trainee's actor LSTM
    :param device: PyTorch device of the sampled tensors
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Dict,
        n_envs: int,
        lstm_state_shape: tuple[int, int],
        device: th.device | str = "cpu",
    ) -> None:
        if buffer_size < 1:
            raise ValueError(f"The imitation buffer size must be a positive integer, got {buffer_size}")
        self.n_rows = max(1, buffer_size // n_envs)
        self.n_envs = n_envs
        self.observation_space = observation_space
        self.device = th.device(device)
        self.observations = {
            key: np.zeros((self.n_rows, n_envs, *get_obs_shape(space)), dtype=space.dtype)
            for key, space in observation_space.spaces.items()
        }
        self.episode_starts = np.zeros((self.n_rows, n_envs), dtype=np.float32)
        self.hidden_states = np.zeros((self.n_rows, n_envs, *lstm_state_shape), dtype=np.float32)
        self.cell_states = np.zeros((self.n_rows, n_envs, *lstm_state_shape), dtype=np.float32)
        self.pos = 0
        self.full = False

    def size(self) -> int:
        """Number of observations held."""
        return (self.n_rows if self.full else self.pos) * self.n_envs

    def add(
        self,
        observations: dict[str, np.ndarray],
        episode_starts: np.ndarray,
        lstm_states: tuple[np.ndarray, np.ndarray],
    ) -> None:
        """Append a rollout's steps, overwriting the oldest ones once full.

        :param observations: Each key's observations, ``(n_steps, n_envs, ...)``
        :param episode_starts: ``(n_steps, n_envs)``
        :param lstm_states: The actor LSTM's hidden and cell states before each step,
            ``(n_steps, n_lstm_layers, n_envs, dim)`` each (as the rollout buffer stores them)
        """
        n_new = len(episode_starts)
        first = max(0, n_new - self.n_rows)  # only the newest n_rows steps of a long rollout can survive
        rows = (self.pos + np.arange(first, n_new)) % self.n_rows
        for key, storage in self.observations.items():
            storage[rows] = observations[key][first:]
        self.episode_starts[rows] = episode_starts[first:]
        self.hidden_states[rows] = lstm_states[0][first:].swapaxes(1, 2)
        self.cell_states[rows] = lstm_states[1][first:].swapaxes(1, 2)
        if self.pos + n_new >= self.n_rows:
            self.full = True
        self.pos = (self.pos + n_new) % self.n_rows

    def _time_order(self) -> np.ndarray:
        """The rows held, oldest first."""
        if not self.full:
            return np.arange(self.pos)
        return (self.pos + np.arange(self.n_rows)) % self.n_rows

    def sequence_starts(self, sequence_length: int) -> np.ndarray:
        """Where the sequences of :meth:`get` start, ``(n_steps_held, n_envs)`` in time order: at each timeline's
        oldest step, at every episode start, and every ``sequence_length`` steps after one of those."""
        episode_starts = self.episode_starts[self._time_order()] > 0
        starts = np.zeros_like(episode_starts)
        since_start = np.zeros(self.n_envs, dtype=np.int64)
        for step, episode_start in enumerate(episode_starts):
            since_start = np.where(episode_start | (step == 0), 0, since_start + 1)
            starts[step] = since_start % sequence_length == 0
        return starts

    def get(
        self, batch_size: int, sequence_length: int, shuffle: bool = True
    ) -> Generator[ImitationSequenceSamples, None, None]:
        """One pass over D in minibatches of sequences of at most ``sequence_length`` steps (truncated
        backpropagation through time), ``max(1, batch_size // sequence_length)`` sequences each, padded to the
        longest.

        :param batch_size: Observations per minibatch (before padding)
        :param sequence_length: The longest sequence
        :param shuffle: Whether to shuffle the sequences
        """
        order = self._time_order()
        n_held = len(order)
        if n_held == 0:
            return
        # Env-major flat indices: timeline after timeline, each in time order
        starts = self.sequence_starts(sequence_length).T.flatten()
        first = np.flatnonzero(starts)
        lengths = np.diff(np.append(first, len(starts)))
        if shuffle:
            permutation = np.random.permutation(len(first))
            first, lengths = first[permutation], lengths[permutation]
        per_batch = max(1, batch_size // sequence_length)
        for batch in range(0, len(first), per_batch):
            yield self._get_samples(first[batch : batch + per_batch], lengths[batch : batch + per_batch], order)

    def _get_samples(self, first: np.ndarray, lengths: np.ndarray, order: np.ndarray) -> ImitationSequenceSamples:
        n_held = len(order)
        offsets = np.arange(lengths.max())
        mask = offsets[None, :] < lengths[:, None]
        # Padding repeats each sequence's first step, and the mask leaves it out
        flat = first[:, None] + np.where(mask, offsets[None, :], 0)
        rows, envs = order[flat % n_held], flat // n_held
        start_rows, start_envs = order[first % n_held], first // n_held
        hidden, cell = _states_at(
            self.hidden_states[start_rows, start_envs],
            self.cell_states[start_rows, start_envs],
            self.episode_starts[start_rows, start_envs],
        )
        n_padded = mask.size
        return ImitationSequenceSamples(
            observations={
                key: th.as_tensor(storage[rows, envs].reshape(n_padded, *storage.shape[2:]), device=self.device)
                for key, storage in self.observations.items()
            },
            lstm_states=(
                th.as_tensor(hidden, device=self.device).contiguous(),
                th.as_tensor(cell, device=self.device).contiguous(),
            ),
            mask=th.as_tensor(mask.reshape(-1), dtype=th.float32, device=self.device),
        )

    def timelines(self) -> tuple[dict[str, th.Tensor], th.Tensor, tuple[th.Tensor, th.Tensor]]:
        """D in time order: the observations ``(n_steps_held, n_envs, ...)``, the episode starts
        ``(n_steps_held, n_envs)``, and the stored actor LSTM state before the oldest step,
        ``(n_lstm_layers, n_envs, dim)`` each."""
        order = self._time_order()
        observations = {
            key: th.as_tensor(storage[order], device=self.device) for key, storage in self.observations.items()
        }
        first = order[:1]
        hidden, cell = self.hidden_states[first][0].swapaxes(0, 1), self.cell_states[first][0].swapaxes(0, 1)
        return (
            observations,
            th.as_tensor(self.episode_starts[order], device=self.device),
            (
                th.as_tensor(hidden, device=self.device).contiguous(),
                th.as_tensor(cell, device=self.device).contiguous(),
            ),
        )

    def set_lstm_states(self, hidden: np.ndarray, cell: np.ndarray) -> None:
        """Replace the stored actor LSTM states, given in time order, ``(n_steps_held, n_envs, n_lstm_layers, dim)``
        each (e.g. recomputed by the current trainee over :meth:`timelines`)."""
        order = self._time_order()
        self.hidden_states[order] = hidden
        self.cell_states[order] = cell
