"""Named tuples of the samples that A2D's buffers yield."""

from typing import NamedTuple

import torch as th
from stable_baselines3.common.type_aliases import TensorDict


class A2DRolloutBufferSamples(NamedTuple):
    """A minibatch of transitions gathered under the mixture policy pi_beta.

    ``old_values`` and ``old_log_prob`` are the mixture's (V_beta and log pi_beta), as GAE and the importance
    weights need them; the expert's and trainee's own quantities are kept beside them.
    """

    observations: TensorDict
    actions: th.Tensor
    old_values: th.Tensor
    old_log_prob: th.Tensor
    advantages: th.Tensor
    returns: th.Tensor
    expert_log_prob: th.Tensor
    trainee_log_prob: th.Tensor
    expert_values: th.Tensor
    trainee_values: th.Tensor
    #: The parameters of the trainee's action distribution at the rollout (see ``action_distribution_params``)
    trainee_distribution_params: th.Tensor
    #: The trainee's features at the rollout, if the buffer stores them (else no columns)
    trainee_features: th.Tensor


class ValueFitSamples(NamedTuple):
    """A minibatch of the value functions' regression on the returns: only the fields it reads.

    ``observations`` holds only the keys the value functions read.
    """

    observations: TensorDict
    actions: th.Tensor
    returns: th.Tensor
    #: The trainee's features at the rollout, if the buffer stores them (else no columns)
    trainee_features: th.Tensor


#: What the value functions' fit reads: a minibatch of the expert's update, or one of the fit alone
ValueBatch = A2DRolloutBufferSamples | ValueFitSamples


class ImitationSamples(NamedTuple):
    """A minibatch of the imitation buffer D, with the expert's labels on it."""

    observations: TensorDict
    #: The parameters of pi_theta(. | s) on the observations, detached (see ``action_distribution_params``)
    expert_params: th.Tensor
