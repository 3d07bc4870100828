"""GPO's losses, as functions of the distributions' log-probabilities (Li, Xie and Lu, "Guided Policy Optimization
under Partial Observability", ICLR 2026): GPO-Clip's doubly clipped ratio and backtracking mask, PPO's clipped
surrogate, and the named tuples that carry a minibatch and its losses through :class:`~sb3_a2d.GPO`'s update."""

import math
from typing import NamedTuple

import torch as th
from stable_baselines3.common.type_aliases import PyTorchObs


def _log_bound(value: float) -> float | None:
    """log(value), or None (no bound) for a value <= 0, the lower end of a clip range of 1 or more."""
    return math.log(value) if value > 0 else None


def double_clipped_ratio(
    guider_log_prob: th.Tensor,
    learner_log_prob: th.Tensor,
    behavior_log_prob: th.Tensor,
    clip_range: float,
    inner_clip_range: float,
) -> th.Tensor:
    """GPO-Clip's ratio, clip(clip(mu / pi, 1 - delta, 1 + delta) * pi / beta, 1 - epsilon, 1 + epsilon), with the
    learner pi held fixed (its log-probability is detached), computed in log space.

    Where the guider mu has left the learner's delta-region on the sampled action, the inner clip makes the ratio
    constant: the clipped surrogate then stops moving mu further from pi (and still moves it back).

    :param guider_log_prob: log mu(a | s), differentiable
    :param learner_log_prob: log pi(a | o)
    :param behavior_log_prob: log beta(a | s), the guider's at the rollout
    :param clip_range: PPO's epsilon
    :param inner_clip_range: GPO's delta
    :return: the doubly clipped ratio, per sample
    """
    learner_log_prob = learner_log_prob.detach()
    inner = th.clamp(
        guider_log_prob - learner_log_prob, _log_bound(1.0 - inner_clip_range), math.log(1.0 + inner_clip_range)
    )
    return th.exp(
        th.clamp(inner + learner_log_prob - behavior_log_prob, _log_bound(1.0 - clip_range), math.log(1.0 + clip_range))
    )


def backtracking_mask(guider_log_prob: th.Tensor, learner_log_prob: th.Tensor, inner_clip_range: float) -> th.Tensor:
    """GPO-Clip's mask m(s, a) = 1[mu(a | s) / pi(a | o) outside (1 - delta, 1 + delta)], detached, as floats: the
    samples on which the guider is pulled back to the learner."""
    log_ratio = (guider_log_prob - learner_log_prob).detach()
    outside = log_ratio >= math.log(1.0 + inner_clip_range)
    low = _log_bound(1.0 - inner_clip_range)
    if low is not None:
        outside |= log_ratio <= low
    return outside.float()


def clipped_surrogate(ratio: th.Tensor, clipped_ratio: th.Tensor, advantages: th.Tensor) -> th.Tensor:
    """PPO's clipped surrogate as a loss: -mean(min(ratio A, clipped_ratio A))."""
    return -th.min(ratio * advantages, clipped_ratio * advantages).mean()


class GPOLosses(NamedTuple):
    """GPO's losses on a minibatch, and their parts (each a mean over the minibatch)."""

    #: The guider's policy loss: its clipped surrogate plus the backtracking term
    guider: th.Tensor
    #: The learner's loss: the imitation term plus its weighted RL term
    learner: th.Tensor
    #: The guider's surrogate: doubly clipped (GPO-Clip) or PPO's (GPO-Penalty)
    guider_surrogate: th.Tensor
    #: The backtracking term: mean(m KL(mu || pi)) (GPO-Clip) or alpha mean(KL(mu || pi)) (GPO-Penalty), pi fixed
    backtrack: th.Tensor
    #: The imitation term: mean(KL(mu || pi)), mu fixed
    imitation: th.Tensor
    #: The learner's RL term: PPO's clipped surrogate of pi / beta, as a loss
    learner_rl: th.Tensor
    #: mean(KL(mu || pi)), detached: GPO-Penalty's L3, which its coefficient follows
    divergence: th.Tensor
    #: The fraction of samples the backtracking mask selects (GPO-Clip; 0 for GPO-Penalty)
    backtrack_fraction: th.Tensor
    #: The guider's ratio mu / beta, per sample
    ratio: th.Tensor
    #: The guider's mean entropy (None where the distribution has none)
    entropy: th.Tensor | None


class GPOMinibatch(NamedTuple):
    """What GPO's losses read on a minibatch of the rollout's steps, one row per step."""

    #: The observations (all the stored keys: the guider's are selected from them)
    observations: PyTorchObs
    #: pi's distribution parameters on the steps, differentiable in the learner's actor
    learner_params: th.Tensor
    #: The actions taken (indices for a Discrete action space)
    actions: th.Tensor
    #: log beta(a | s), the guider's at the rollout
    behavior_log_prob: th.Tensor
    #: The guider's GAE advantages, as stored (the losses normalize them over the minibatch)
    advantages: th.Tensor
    #: The guider's GAE returns, its value function's targets
    returns: th.Tensor
