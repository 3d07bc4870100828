"""What step 3 of A2D's Algorithm 1, the projection of the trainee onto the expert (the AIL step), minimises and
measures: a mixin of :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`, whose
:meth:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm.project_trainee` runs the step.

:class:`TraineeProjection` holds the passes over the imitation buffer D in minibatches, the loss on a minibatch
(F = KL(pi_theta(.|s) || pi_psi(.|b)), the expert's labels recomputed and detached) and F(psi) measured over the
newest rollout's observations in D. :class:`~sb3_a2d.RecurrentA2D` overrides the three to run over sequences.
"""

from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

import torch as th

from sb3_a2d.common.asymmetric.buffers import ImitationBuffer
from sb3_a2d.common.asymmetric.policies import action_kl
from sb3_a2d.common.mixin import AlgorithmMixin

if TYPE_CHECKING:
    from sb3_a2d.common.asymmetric.policies import A2DPolicy


class TraineeProjection(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """The imitation loss and the divergence F(psi) over the imitation buffer D of an A2D algorithm."""

    imitation_batch_size: int
    imitation_buffer: ImitationBuffer
    if TYPE_CHECKING:
        policy: A2DPolicy

    def _imitation_batches(self) -> Iterator[Any]:
        """One pass over D in minibatches of ``imitation_batch_size`` observations."""
        return self.imitation_buffer.get(self.imitation_batch_size)

    def imitation_loss(self, batch: Any) -> th.Tensor:
        """F on a minibatch of D: the mean KL(pi_theta(.|s) || pi_psi(.|b)), the expert's labels recomputed now and
        detached, differentiable in psi."""
        with th.no_grad():
            expert_distribution = self.policy.expert_distribution(batch)
        return action_kl(expert_distribution, self.policy.trainee_distribution(batch)).mean()

    def divergence_on_buffer(self, batch_size: int = 256) -> float:
        """F(psi): the mean KL(pi_theta(.|s) || pi_psi(.|b)) under the current policies, over the newest rollout's
        observations in the imitation buffer D. Those are samples of the occupancy of the mixture now, which F's
        expectation is over; D's older rollouts came from earlier mixtures (and measuring them every iteration
        would cost a pass over D).

        :param batch_size: Observations per forward pass; on a CPU an image network costs more per observation in
            batches much larger than the projection's, whose activations no longer fit in the cache
        """
        self.policy.set_training_mode(False)
        total, count = 0.0, 0
        with th.no_grad():
            for obs in self.imitation_buffer.get(batch_size, shuffle=False, newest=self.n_steps * self.n_envs):
                kl = action_kl(self.policy.expert_distribution(obs), self.policy.trainee_distribution(obs))
                total += kl.sum().item()
                count += len(kl)
        return total / count if count > 0 else float("nan")
