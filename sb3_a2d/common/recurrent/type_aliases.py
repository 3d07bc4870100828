"""Named tuples of the sequence samples that the buffers of a recurrent trainee yield."""

from typing import NamedTuple

import torch as th
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.type_aliases import TensorDict


class RolloutSequenceSamples(NamedTuple):
    """A minibatch of whole sequences of the rollout, padded to one length, for what runs the trainee's LSTM over the
    rollout: RecurrentA2D's value fit, RecurrentGPO's update.

    Tensors of per-step quantities are flat, ``(n_seq * max_length, ...)``, sequence after sequence; ``mask`` is 0 on
    the padding. No sequence crosses an episode boundary, and ``lstm_states`` is the trainee's state at each
    sequence's first step (zero where it is an episode's first step), so the LSTM runs without resets.
    """

    observations: TensorDict
    actions: th.Tensor
    #: log pi_theta(a | s), the expert's log-probability of the action at the rollout
    expert_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    lstm_states: RNNStates
    mask: th.Tensor


class ImitationSequenceSamples(NamedTuple):
    """A minibatch of sequences of the imitation buffer D, padded to one length (see :class:`RolloutSequenceSamples`).

    ``lstm_states`` is the state of the trainee's actor LSTM at each sequence's first step.
    """

    observations: TensorDict
    lstm_states: tuple[th.Tensor, th.Tensor]
    mask: th.Tensor
