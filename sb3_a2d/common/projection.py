"""What step 3 of A2D's Algorithm 1, the projection of the trainee onto the expert (the AIL step), minimises and
measures: a mixin of :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`, whose
:meth:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm.project_trainee` runs the step.

:class:`TraineeProjection` holds the passes over the imitation buffer D in minibatches, the loss on a minibatch
(F = KL(pi_theta(.|s) || pi_psi(.|b)), the expert's labels detached, computed once for the step) and F(psi)
measured over the newest rollout's observations in D. :class:`~sb3_a2d.RecurrentA2D` overrides them to run over
sequences.
"""

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th

from sb3_a2d.common.asymmetric.buffers import ImitationBuffer
from sb3_a2d.common.asymmetric.policies import (
    action_distribution_params,
    action_kl,
    distribution_from_params,
    latent_and_value,
)
from sb3_a2d.common.asymmetric.type_aliases import ImitationSamples
from sb3_a2d.common.mixin import AlgorithmMixin

if TYPE_CHECKING:
    from stable_baselines3.common.policies import ActorCriticPolicy

    from sb3_a2d.common.asymmetric.policies import A2DPolicy


class TraineeProjection(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """The imitation loss and the divergence F(psi) over the imitation buffer D of an A2D algorithm."""

    imitation_batch_size: int
    imitation_buffer: ImitationBuffer
    if TYPE_CHECKING:
        policy: A2DPolicy
        expert: ActorCriticPolicy

    def expert_labels(self, batch_size: int = 256) -> th.Tensor | None:
        """The expert's labels on every slot of D: the parameters of pi_theta(. | s), detached, one row per slot.

        The expert does not move during the projection, so its labels are computed once for the step, in batches
        of ``batch_size``, and read by every minibatch and by F(psi) after it, instead of an expert pass per
        minibatch and epoch. (A subclass may return None: its minibatches then label themselves.)

        :param batch_size: Observations per forward pass (see :meth:`divergence_on_buffer`)
        """
        self.policy.set_training_mode(False)
        labels = []
        with th.no_grad():
            size = self.imitation_buffer.size()
            for start in range(0, size, batch_size):
                obs = self.imitation_buffer.observations_at(slice(start, min(start + batch_size, size)))
                labels.append(self._expert_params(obs))
        self.policy.set_training_mode(True)
        return th.cat(labels) if labels else None

    def _imitation_batches(self, expert_labels: th.Tensor | None = None) -> Iterator[Any]:
        """One pass over D in minibatches of ``imitation_batch_size`` observations, each with the expert's labels on
        it (from ``expert_labels``, one row per slot of D, or computed now)."""
        for indices in self.imitation_buffer.index_batches(self.imitation_batch_size):
            observations = self.imitation_buffer.observations_at(indices)
            yield ImitationSamples(observations, self._labels_of(observations, indices, expert_labels))

    def _labels_of(self, observations: Any, indices: np.ndarray, expert_labels: th.Tensor | None) -> th.Tensor:
        """The expert's labels on the slots ``indices`` of D: rows of ``expert_labels``, or computed now."""
        if expert_labels is not None:
            return expert_labels[th.as_tensor(indices, device=expert_labels.device)]
        with th.no_grad():
            return self._expert_params(observations)

    def _expert_params(self, observations: Any) -> th.Tensor:
        """The parameters of pi_theta(. | s) on a batch of D's observations (call it without grad). SB3 updates a
        policy's distribution in place: building it here also drops the autograd graph that the expert's last update
        left in it (which a deepcopy of the expert cannot copy)."""
        latent, _ = latent_and_value(self.expert, self.policy.expert_observation(observations))
        self.expert._get_action_dist_from_latent(latent)
        return action_distribution_params(self.expert, latent)

    def imitation_loss(self, batch: Any) -> th.Tensor:
        """F on a minibatch of D (an :class:`~sb3_a2d.common.asymmetric.type_aliases.ImitationSamples`): the mean
        KL(pi_theta(.|s) || pi_psi(.|b)), the expert's labels detached, differentiable in psi."""
        expert_distribution = distribution_from_params(self.expert, batch.expert_params)
        return action_kl(expert_distribution, self.policy.trainee_distribution(batch.observations)).mean()

    def divergence_on_buffer(self, batch_size: int = 256, expert_labels: th.Tensor | None = None) -> float:
        """F(psi): the mean KL(pi_theta(.|s) || pi_psi(.|b)) under the current policies, over the newest rollout's
        observations in the imitation buffer D. Those are samples of the occupancy of the mixture now, which F's
        expectation is over; D's older rollouts came from earlier mixtures (and measuring them every iteration
        would cost a pass over D).

        :param batch_size: Observations per forward pass; on a CPU an image network costs more per observation in
            batches much larger than the projection's, whose activations no longer fit in the cache
        :param expert_labels: The expert's current labels on every slot of D (:meth:`expert_labels`); None:
            computed now
        """
        self.policy.set_training_mode(False)
        total, count = 0.0, 0
        with th.no_grad():
            newest = self.n_steps * self.n_envs
            for indices in self.imitation_buffer.index_batches(batch_size, shuffle=False, newest=newest):
                obs = self.imitation_buffer.observations_at(indices)
                labels = self._labels_of(obs, indices, expert_labels)
                expert_distribution = distribution_from_params(self.expert, labels)
                kl = action_kl(expert_distribution, self.policy.trainee_distribution(obs))
                total += kl.sum().item()
                count += len(kl)
        return total / count if count > 0 else float("nan")
