"""What an A2D algorithm logs besides SB3's rollout and time records: a mixin of
:class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`.

:class:`A2DLogs` keeps the episodes that the trainee acted in alone (beta = 0 at every step of them), whose returns
``rollout/trainee_ep_rew_mean`` averages, and records the ``train/`` values of an iteration: beta, the divergence F
and its weight, the importance weights, the value fits' losses and the explained variance.
"""

from collections import deque
from typing import TYPE_CHECKING, Any

import numpy as np
from stable_baselines3.common.utils import explained_variance

from sb3_a2d.common.asymmetric.buffers import A2DRolloutBuffer
from sb3_a2d.common.mixin import AlgorithmMixin

if TYPE_CHECKING:
    from sb3_a2d.common.value_fit import TraineeValueFit


class A2DLogs(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """The trainee's own episode statistics and the iteration's ``train/`` records of an A2D algorithm."""

    beta: float
    divergence: float
    divergence_coef: float
    train_expert: bool
    rollout_buffer: A2DRolloutBuffer
    trainee_ep_info_buffer: deque[dict[str, Any]]
    _episode_max_beta: np.ndarray
    if TYPE_CHECKING:
        trainee_value_fit: TraineeValueFit

    def _update_trainee_episodes(self, infos: list[dict[str, Any]], dones: np.ndarray) -> None:
        """Keep the returns of the episodes that the trainee acted in alone (beta = 0 at every step of them): the
        rollout's ``ep_rew_mean`` is the mixture's, these are the deployable trainee's own."""
        if len(self._episode_max_beta) != len(dones):
            self._episode_max_beta = np.ones(len(dones))  # episodes under way when counting starts are not counted
        self._episode_max_beta = np.maximum(self._episode_max_beta, self.beta)
        for index in np.flatnonzero(dones):
            episode = infos[index].get("episode")
            if episode is not None and self._episode_max_beta[index] == 0.0:
                self.trainee_ep_info_buffer.append(episode)
            self._episode_max_beta[index] = self.beta

    def dump_logs(self, iteration: int = 0) -> None:
        """SB3's ``dump_logs``, with ``rollout/trainee_ep_rew_mean`` and ``rollout/trainee_ep_len_mean``: the mean
        return and length of the last episodes that the trainee acted in alone (once beta is 0; before that, the
        rollouts are the mixture's, which ``rollout/ep_rew_mean`` averages)."""
        if self.trainee_ep_info_buffer:
            episodes = list(self.trainee_ep_info_buffer)
            self.logger.record("rollout/trainee_ep_rew_mean", float(np.mean([episode["r"] for episode in episodes])))
            self.logger.record("rollout/trainee_ep_len_mean", float(np.mean([episode["l"] for episode in episodes])))
        super().dump_logs(iteration)

    def _log_iteration(self) -> None:
        weights = np.exp(self.rollout_buffer.expert_log_probs - self.rollout_buffer.log_probs)
        self.logger.record("train/beta", self.beta)
        self.logger.record("train/divergence", self.divergence)
        if self.train_expert:
            self.logger.record("train/divergence_coef", self.divergence_coef)
        self.logger.record("train/importance_weight_mean", float(np.mean(weights)))
        self.logger.record("train/importance_weight_max", float(np.max(weights)))
        value_fit = self.trainee_value_fit
        if value_fit.value_losses:
            self.logger.record("train/trainee_value_loss", np.mean(value_fit.value_losses))
        if value_fit.q_losses:
            self.logger.record("train/q_loss", np.mean(value_fit.q_losses))
        self.logger.record(
            "train/explained_variance",
            explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()),
        )
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
