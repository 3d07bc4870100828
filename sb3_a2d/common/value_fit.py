"""The trainee's value function V_psi(b) (and, with ``use_q``, its Q(b, a)): fitted on the rollout's GAE returns,
reading the trainee's keys only, by every A2D algorithm.

V_beta = beta V_theta(s) + (1 - beta) V_psi(b) is what the rollout's GAE runs on (Algorithm 1, line 10): the
expert's value function is fitted by each expert update beside its policy, the trainee's here. One
:class:`TraineeValueFit` serves the three paths:

- the PPO update (:class:`~sb3_a2d.A2D`) and the TRPO update's critic epochs (:class:`~sb3_a2d.A2DTRPO`) fit
  V_psi on the same minibatches as the expert's value function, in one backward pass through both losses
  (:meth:`TraineeValueFit.backward_with`, then :meth:`TraineeValueFit.step`): the expert and the trainee share no
  parameters, so each gets the gradient of its own loss, for less than two passes cost;
- a recurrent trainee (:class:`~sb3_a2d.RecurrentA2D`) is fitted over the rollout's sequences, from each
  sequence's stored LSTM state (:meth:`TraineeValueFit.fit_over_sequences`).
"""

from typing import TYPE_CHECKING, Any

import torch as th
from gymnasium import spaces
from torch.nn import functional as F

from sb3_a2d.common.asymmetric.type_aliases import ValueBatch
from sb3_a2d.common.recurrent.policies import recurrent_values

if TYPE_CHECKING:
    from sb3_a2d.common.a2d_algorithm import A2DAlgorithm


class TraineeValueFit:
    """Fits the trainee's value function (and Q) of an A2D model, and records the losses of an iteration.

    :param model: The A2D model whose trainee it fits
    """

    def __init__(self, model: "A2DAlgorithm") -> None:
        self.model = model
        #: The losses of the iteration's steps (cleared by :meth:`reset`)
        self.value_losses: list[float] = []
        self.q_losses: list[float] = []
        self._listed_parameters: tuple[th.nn.Module, list[th.nn.Parameter]] | None = None

    def _trainee_parameters(self) -> list[th.nn.Parameter]:
        """The trainee's parameters, listed once per trainee: walking its modules at every minibatch costs about as
        much as a small value head's step."""
        trainee = self.model.trainee
        if self._listed_parameters is None or self._listed_parameters[0] is not trainee:
            self._listed_parameters = (trainee, list(trainee.parameters()))
        return self._listed_parameters[1]

    def reset(self) -> None:
        """Clear the loss records (at the start of an iteration)."""
        self.value_losses, self.q_losses = [], []

    @property
    def reads_stored_features(self) -> bool:
        """Whether V_psi's fit reads the features the rollout stored: when it leaves the extractor it shares with the
        actor untrained (``trainee_value_trains_extractor=False``)."""
        model = self.model
        return not model.trainee_value_trains_extractor and model.trainee.share_features_extractor

    def keys(self) -> list[str]:
        """The observation keys the value functions' fit reads: the expert's, and the trainee's where V_psi runs its
        extractor or Q(b, a) is fitted beside it."""
        policy = self.model.policy
        keys = list(policy.keys["expert"])
        if self.model.use_q or not self.reads_stored_features:
            keys += [key for key in policy.keys["trainee"] if key not in keys]
        return keys

    def values(self, batch: ValueBatch) -> th.Tensor:
        """V_psi(b) on a minibatch: from the features the rollout stored, or through the extractor."""
        trainee, policy = self.model.trainee, self.model.policy
        if not self.reads_stored_features:
            return trainee.predict_values(policy.trainee_observation(batch.observations))
        return trainee.value_net(trainee.mlp_extractor.forward_critic(batch.trainee_features))

    def loss(self, batch: ValueBatch) -> th.Tensor | None:
        """V_psi(b)'s loss on a minibatch of the expert's update, the squared error to the returns; ``None`` for a
        recurrent trainee, which :meth:`fit_over_sequences` fits."""
        if self.model.recurrent_trainee:
            return None
        return F.mse_loss(batch.returns, self.values(batch).flatten())

    def backward_with(self, expert_loss: th.Tensor, batch: ValueBatch) -> th.Tensor | None:
        """Clear both policies' gradients and backpropagate the expert's minibatch loss together with V_psi(b)'s on
        the same minibatch (one backward pass; each policy gets its own loss's gradient).

        :return: V_psi(b)'s loss, for :meth:`step` (``None`` where it is fitted over sequences)
        """
        model = self.model
        trainee_value_loss = self.loss(batch)
        model.expert.optimizer.zero_grad()
        if trainee_value_loss is None:
            expert_loss.backward()
            return None
        model.trainee.optimizer.zero_grad()
        (expert_loss + trainee_value_loss).backward()
        return trainee_value_loss

    def step(self, batch: ValueBatch, trainee_value_loss: th.Tensor | None) -> None:
        """The step of V_psi(b) on the gradient :meth:`backward_with` left, then one minibatch step of Q(b, a)
        (with ``use_q``)."""
        if trainee_value_loss is None:
            return
        model = self.model
        model._clip_gradients(self._trainee_parameters())
        model.trainee.optimizer.step()
        self.value_losses.append(trainee_value_loss.item())
        if model.use_q:
            trainee_q = model.policy.trainee_q
            assert trainee_q is not None
            trainee_obs = model.policy.trainee_observation(batch.observations)
            q_loss = F.mse_loss(batch.returns, trainee_q(trainee_obs, batch.actions))
            model.q_optimizer.zero_grad()
            q_loss.backward()
            model._clip_gradients(trainee_q.parameters())
            model.q_optimizer.step()
            self.q_losses.append(q_loss.item())

    def fit_over_sequences(self, n_epochs: int) -> None:
        """``n_epochs`` passes of a recurrent V_psi(b) over the rollout's sequences (minibatches of ``batch_size``
        consecutive transitions), regressed on the same GAE returns as the expert's value function."""
        model = self.model
        model.policy.set_training_mode(True)
        for _ in range(n_epochs):
            for batch in model.rollout_buffer.get_sequences(model.batch_size):  # type: ignore[attr-defined]
                trainee_obs = model.policy.trainee_observation(batch.observations)
                no_resets = th.zeros(len(batch.mask), device=model.device)  # sequences start at episode starts
                values = recurrent_values(
                    model.trainee,  # type: ignore[arg-type]
                    trainee_obs,
                    batch.lstm_states.vf,
                    no_resets,
                    train_extractor=model.trainee_value_trains_extractor,
                )
                value_loss = th.sum(batch.mask * (batch.returns - values) ** 2) / th.sum(batch.mask)
                model.trainee.optimizer.zero_grad()
                value_loss.backward()
                model._clip_gradients(self._trainee_parameters())
                model.trainee.optimizer.step()
                self.value_losses.append(value_loss.item())

    def replace_advantages_with_q(self) -> None:
        """Advantages Q(b, a) - V_psi(b) (appendix "Estimating the Q Function"); the returns stay GAE's."""
        model = self.model
        trainee_q = model.policy.trainee_q
        assert trainee_q is not None
        buffer = model.rollout_buffer
        n_samples = buffer.buffer_size * buffer.n_envs
        with th.no_grad():
            obs: dict[str, Any] = {
                key: th.as_tensor(
                    buffer.observations[key].reshape(n_samples, *buffer.obs_shape[key]), device=model.device
                )
                for key in model.policy.keys["trainee"]
            }
            actions = th.as_tensor(buffer.actions.reshape(n_samples, -1), device=model.device).float()
            q_values = trainee_q(obs, actions if isinstance(model.action_space, spaces.Box) else actions.flatten())
            values = model.trainee.predict_values(obs).flatten()
        buffer.advantages = (q_values - values).cpu().numpy().reshape(buffer.buffer_size, buffer.n_envs)
