"""The terms of the expert's update in step 2 of A2D's Algorithm 1, eq. ``a2d_update``: a mixin of
:class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`, whose
:meth:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm.refine_expert` runs the step and whose subclasses build their
update from these terms (:class:`~sb3_a2d.A2D`'s clipped surrogate, :class:`~sb3_a2d.A2DTRPO`'s TRPO step,
:class:`~sb3_a2d.GPO`'s guider update).

:class:`ExpertGradient` holds the importance weights pi_theta_old / pi_beta, the advantages' normalization with its
floor relative to the returns' scale, the divergence term F on the rollout and the adaptation of its weight
(``expert_divergence_coef="auto"``), the entropy coefficient now, the batch's actions, and the clipping that every
gradient step of the algorithm goes through (the expert's, the value fits' and the projection's), which refuses a
non-finite gradient.
"""

from collections.abc import Iterable
from typing import TYPE_CHECKING

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.distributions import Distribution

from sb3_a2d.common.asymmetric.buffers import A2DRolloutBuffer
from sb3_a2d.common.asymmetric.policies import action_kl, distribution_from_params
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples
from sb3_a2d.common.data_checks import raise_non_finite_gradient
from sb3_a2d.common.mixin import AlgorithmMixin
from sb3_a2d.common.validation import ADAPTIVE_DIVERGENCE_COEF_RANGE

if TYPE_CHECKING:
    from stable_baselines3.common.policies import ActorCriticPolicy

    from sb3_a2d.common.validation import CheckedSchedule


class ExpertGradient(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """The importance-weighted advantages, the divergence term and the gradient clipping of an A2D algorithm."""

    normalize_advantage: bool
    relative_advantage_std_floor: float
    return_scale: float
    max_importance_weight: float | None
    target_divergence: float
    divergence_coef: float
    divergence: float
    train_expert: bool
    check_finite: bool
    rollout_buffer: A2DRolloutBuffer
    _divergence_coef_adapts: bool
    if TYPE_CHECKING:
        trainee: ActorCriticPolicy
        ent_coef_schedule: CheckedSchedule

        def _networks(self) -> dict[str, th.nn.Module]: ...

    def _current_ent_coef(self) -> float:
        return self.ent_coef_schedule(self._current_progress_remaining)

    def importance_weights(self, batch: A2DRolloutBufferSamples) -> th.Tensor:
        """w = pi_theta_old(a | s) / pi_beta(a | s, b), detached, optionally truncated at ``max_importance_weight``."""
        weights = th.exp(batch.expert_log_prob - batch.old_log_prob)
        if self.max_importance_weight is not None:
            weights = th.clamp(weights, max=self.max_importance_weight)
        return weights

    def weighted_advantages(self, batch: A2DRolloutBufferSamples) -> th.Tensor:
        """w A: the importance weights times the (normalized) advantages of the batch."""
        return self.importance_weights(batch) * self._normalized_advantages(batch.advantages)

    def update_return_scale(self) -> None:
        """Take the std of the rollout's returns into ``return_scale``, the largest so far."""
        self.return_scale = max(self.return_scale, float(np.std(self.rollout_buffer.returns)))

    def advantage_std_floor(self) -> float:
        """The lower bound of the advantages' normalizing std now: ``relative_advantage_std_floor`` x the largest std
        of a rollout's returns so far."""
        return self.relative_advantage_std_floor * self.return_scale

    def _normalized_advantages(self, advantages: th.Tensor) -> th.Tensor:
        if not self.normalize_advantage or len(advantages) < 2:
            return advantages
        if self.return_scale == 0.0:
            # Every return so far was the same (no reward seen yet, say): the advantages are the value functions'
            # noise, and normalized they would be full-size steps along it
            return th.zeros_like(advantages)
        std = th.clamp(advantages.std(), min=self.advantage_std_floor()) + 1e-8
        return (advantages - advantages.mean()) / std

    def divergence_on_rollout(self, batch: A2DRolloutBufferSamples, distribution: Distribution) -> th.Tensor:
        """F on a rollout batch: the mean KL(pi_theta(.|s) || pi_psi(.|b)), differentiable in theta only.

        The trainee's distribution is the one the rollout stored: the trainee does not move between the rollout and
        the expert's update, so it is the trainee's now, held fixed while its value function is fitted.

        :param batch: Rollout samples
        :param distribution: The expert's action distribution on the batch, under the current parameters
        :return: the mean divergence
        """
        trainee_distribution = distribution_from_params(self.trainee, batch.trainee_distribution_params)
        return action_kl(distribution, trainee_distribution).mean()

    def trust_region_backtrack(
        self, batch: A2DRolloutBufferSamples, distribution: Distribution, log_prob: th.Tensor, delta: float
    ) -> tuple[th.Tensor, th.Tensor]:
        """GPO-Clip's backtracking term on a rollout batch, the expert's trust region around the trainee
        (``expert_trust_region``): mean(m KL(pi_theta(.|s) || pi_psi(.|b))), with m = 1 on the samples whose
        expert/trainee ratio pi_theta(a | s) / pi_psi(a | b) lies outside (1 - delta, 1 + delta) and 0 elsewhere,
        differentiable in theta only (the trainee is the rollout's, as in :meth:`divergence_on_rollout`).

        :param batch: Rollout samples
        :param distribution: The expert's action distribution on the batch, under the current parameters
        :param log_prob: log pi_theta(a | s) of the batch's actions under the current parameters
        :param delta: The trust region's clip range
        :return: the term and the fraction of samples outside the region (detached)
        """
        # Imported here: sb3_a2d.gpo's package imports A2D, which this module is a part of
        from sb3_a2d.gpo.losses import backtracking_mask

        mask = backtracking_mask(log_prob, batch.trainee_log_prob, delta)
        trainee_distribution = distribution_from_params(self.trainee, batch.trainee_distribution_params)
        return (mask * action_kl(distribution, trainee_distribution)).mean(), mask.mean()

    def _adapt_divergence_coef(self) -> None:
        """With ``expert_divergence_coef="auto"``: PPO's adaptive KL penalty rule on F after the projection (see the
        class docstring); the next expert update uses the new weight."""
        if not (self._divergence_coef_adapts and self.train_expert) or not np.isfinite(self.divergence):
            return
        coef = self.divergence_coef
        if self.divergence > 1.5 * self.target_divergence:
            coef *= 2.0
        elif self.divergence < self.target_divergence / 1.5:
            coef /= 2.0
        low, high = ADAPTIVE_DIVERGENCE_COEF_RANGE
        self.divergence_coef = min(max(coef, low), high)

    def _actions(self, batch: A2DRolloutBufferSamples) -> th.Tensor:
        if isinstance(self.action_space, spaces.Discrete):
            return batch.actions.long().flatten()
        return batch.actions

    def _clip_gradients(self, parameters: Iterable[th.nn.Parameter]) -> None:
        """Scale the gradients of ``parameters`` to a total 2-norm of at most ``max_grad_norm`` (SB3's clipping);
        with ``check_finite``, refuse a non-finite gradient before the step that would take it."""
        params = list(parameters)
        total_norm = th.nn.utils.clip_grad_norm_(params, self.max_grad_norm)
        if self.check_finite and not bool(th.isfinite(total_norm)):
            raise_non_finite_gradient(type(self).__name__, params, self._networks(), self.num_timesteps)
