"""The mixture pi_beta = beta pi_theta + (1 - beta) pi_psi and what a rollout under it computes: step 1 of A2D's
Algorithm 1, a mixin of :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`, whose
:meth:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm.gather_under_mixture` runs the loop.

:class:`MixtureRollout` holds what the loop calls at each step and at its ends: the buffers it fills (the rollout
buffer and the imitation buffer D), the action sampled from pi_beta with both policies' log probabilities and
values, V_beta for the bootstraps of truncated episodes and of the rollout's last step, the checks of what the env
returns, D's update, and the schedule of beta between iterations. :class:`~sb3_a2d.RecurrentA2D` overrides the
steps that carry the trainee's LSTM states.
"""

from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import PyTorchObs
from stable_baselines3.common.vec_env import VecEnv

from sb3_a2d.common.asymmetric.buffers import A2DRolloutBuffer, ImitationBuffer
from sb3_a2d.common.asymmetric.policies import (
    action_distribution_params,
    distribution_from_params,
    latent_and_value,
    latent_and_value_from_features,
)
from sb3_a2d.common.data_checks import check_finite_inputs, check_finite_outputs
from sb3_a2d.common.mixin import AlgorithmMixin
from sb3_a2d.common.validation import checked_beta

if TYPE_CHECKING:
    from collections.abc import Callable

    from stable_baselines3.common.policies import ActorCriticPolicy

    from sb3_a2d.common.asymmetric.policies import A2DPolicy
    from sb3_a2d.common.value_fit import TraineeValueFit

#: Below this, beta is set to exactly 0 so the expert stops acting (and the gradient becomes unbiased)
BETA_EPSILON = 1e-3


def mixture_log_prob(expert_log_prob: th.Tensor, trainee_log_prob: th.Tensor, beta: float) -> th.Tensor:
    """log pi_beta(a | s, b) = log(beta pi_theta(a | s) + (1 - beta) pi_psi(a | b)), computed stably."""
    if beta >= 1.0:
        return expert_log_prob
    if beta <= 0.0:
        return trainee_log_prob
    return th.logaddexp(expert_log_prob + np.log(beta), trainee_log_prob + np.log1p(-beta))


class MixtureRollout(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """The rollout under the mixture pi_beta of an A2D algorithm: SB3's ``collect_rollouts``, which runs
    ``gather_under_mixture``, the buffers it fills, what it computes at each step and beta's schedule."""

    beta: float
    beta_decay: float
    train_expert: bool
    check_finite: bool
    imitation_buffer_size: int
    rollout_buffer: A2DRolloutBuffer
    imitation_buffer: ImitationBuffer
    _n_iterations: int
    if TYPE_CHECKING:
        policy: A2DPolicy
        expert: ActorCriticPolicy
        trainee: ActorCriticPolicy
        trainee_value_fit: TraineeValueFit
        beta_schedule: Callable[[int], float] | None

        def _networks(self) -> dict[str, th.nn.Module]: ...

        def gather_under_mixture(
            self, env: VecEnv, callback: BaseCallback, rollout_buffer: A2DRolloutBuffer, n_rollout_steps: int
        ) -> bool: ...

    def collect_rollouts(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: RolloutBuffer, n_rollout_steps: int
    ) -> bool:
        """SB3's name for the first step of A2D: see :meth:`~sb3_a2d.A2DAlgorithm.gather_under_mixture`."""
        assert isinstance(rollout_buffer, A2DRolloutBuffer)
        return self.gather_under_mixture(env, callback, rollout_buffer, n_rollout_steps)

    def _stores_trainee_features(self) -> bool:
        """Whether the rollout keeps the trainee's features: where its value fit reads them (a subclass that fits no
        trainee value keeps none)."""
        return self.trainee_value_fit.reads_stored_features

    def _build_buffers(self, stored_space: spaces.Dict) -> None:
        """The rollout buffer and the imitation buffer D, on the keys some network reads. The rollout buffer keeps
        the trainee's features when the value fit reads them without training the extractor that produced them:
        the trainee does not move between the rollout and the value fit, so they are its features then."""
        self.rollout_buffer = A2DRolloutBuffer(
            self.n_steps,
            stored_space,
            self.action_space,
            self.device,
            self.gae_lambda,
            self.gamma,
            self.n_envs,
            trainee_features_dim=self.trainee.features_dim if self._stores_trainee_features() else 0,
        )
        self.imitation_buffer = ImitationBuffer(self.imitation_buffer_size, stored_space, self.device)

    def _check_finite(self, observation: dict[str, np.ndarray], rewards: np.ndarray | None) -> None:
        """Raise at the first NaN or infinity of an observation (the keys some network reads) or a reward, naming
        the key, the env index and the step (:func:`~sb3_a2d.common.validation.check_finite_inputs`)."""
        check_finite_inputs(type(self).__name__, observation, rewards, self.policy.keys.all_keys, self.num_timesteps)

    def _act_under_mixture(self, obs: PyTorchObs) -> tuple[th.Tensor, dict[str, Any]]:
        """Sample a ~ pi_beta for a batch of full observations; return it with both policies' quantities.

        At beta = 0 the expert does not act, and nothing of it is needed before the rollout ends: its log
        probabilities and values are left at 0 here and computed for the whole rollout at once by
        :meth:`_complete_expert_quantities`, batched, which costs a fraction of a network pass per step."""
        trainee_latent, trainee_value, trainee_features = self._trainee_latent_and_value(
            self.policy.trainee_observation(obs)
        )
        trainee_params = action_distribution_params(self.trainee, trainee_latent)
        if self.beta <= 0.0:
            return self._act_as_trainee(trainee_params, trainee_value, trainee_features)
        expert_latent, expert_value = latent_and_value(self.expert, self.policy.expert_observation(obs))
        expert_params = action_distribution_params(self.expert, expert_latent)
        if self.check_finite:
            outputs = {"expert": expert_params, "trainee": trainee_params}
            check_finite_outputs(type(self).__name__, outputs, self._networks(), self.num_timesteps)
        if isinstance(self.action_space, spaces.Discrete):
            # Straight from the logits: building torch Categoricals costs more than both networks on this path
            expert_log_probs = th.log_softmax(expert_params, dim=-1)
            trainee_log_probs = th.log_softmax(trainee_params, dim=-1)
            mixture_log_probs = mixture_log_prob(expert_log_probs, trainee_log_probs, self.beta)
            # Sampling pi_beta is the same as letting the expert act with probability beta, the trainee otherwise
            actions = th.multinomial(th.exp(mixture_log_probs), 1)
            expert_log_prob = expert_log_probs.gather(1, actions).flatten()
            trainee_log_prob = trainee_log_probs.gather(1, actions).flatten()
            actions = actions.flatten()
        else:
            expert_dist = distribution_from_params(self.expert, expert_params)
            trainee_dist = distribution_from_params(self.trainee, trainee_params)
            if self.beta >= 1.0:
                actions = expert_dist.get_actions()
            elif self.beta <= 0.0:
                actions = trainee_dist.get_actions()
            else:
                expert_acts = th.rand(len(expert_value), device=self.device) < self.beta
                actions = th.where(expert_acts[:, None], expert_dist.get_actions(), trainee_dist.get_actions())
            expert_log_prob = expert_dist.log_prob(actions)
            trainee_log_prob = trainee_dist.log_prob(actions)
        return actions, {
            "expert_log_prob": expert_log_prob,
            "trainee_log_prob": trainee_log_prob,
            "mixture_log_prob": mixture_log_prob(expert_log_prob, trainee_log_prob, self.beta),
            "expert_value": expert_value,
            "trainee_value": trainee_value,
            "mixture_value": self.beta * expert_value + (1.0 - self.beta) * trainee_value,
            "trainee_distribution_params": trainee_params,
            "trainee_features": trainee_features,
        }

    def _act_as_trainee(
        self, trainee_params: th.Tensor, trainee_value: th.Tensor, trainee_features: th.Tensor | None
    ) -> tuple[th.Tensor, dict[str, Any]]:
        """The step of :meth:`_act_under_mixture` at beta = 0: a ~ pi_psi, sampled as the mixture samples it (the
        same draws of the generator), the expert's quantities left to :meth:`_complete_expert_quantities`."""
        if self.check_finite:
            check_finite_outputs(type(self).__name__, {"trainee": trainee_params}, self._networks(), self.num_timesteps)
        if isinstance(self.action_space, spaces.Discrete):
            trainee_log_probs = th.log_softmax(trainee_params, dim=-1)
            actions = th.multinomial(th.exp(trainee_log_probs), 1)
            trainee_log_prob = trainee_log_probs.gather(1, actions).flatten()
            actions = actions.flatten()
        else:
            trainee_dist = distribution_from_params(self.trainee, trainee_params)
            actions = trainee_dist.get_actions()
            trainee_log_prob = trainee_dist.log_prob(actions)
        deferred = th.zeros_like(trainee_value)
        return actions, {
            "expert_log_prob": deferred,
            "trainee_log_prob": trainee_log_prob,
            "mixture_log_prob": trainee_log_prob,
            "expert_value": deferred,
            "trainee_value": trainee_value,
            "mixture_value": trainee_value,
            "trainee_distribution_params": trainee_params,
            "trainee_features": trainee_features,
        }

    def _complete_expert_quantities(self, rollout_buffer: A2DRolloutBuffer, batch_size: int = 256) -> None:
        """After a rollout at beta = 0: log pi_theta(a | s) of the actions taken and V_theta(s), for every step at
        once, in batches of ``batch_size`` rows (the expert did not move during the rollout, so they are what each
        step would have computed); checked for NaN and infinity as a step checks them."""
        n_steps, n_envs = rollout_buffer.buffer_size, rollout_buffer.n_envs
        observations = {
            key: rollout_buffer.observations[key].reshape(n_steps * n_envs, *rollout_buffer.observations[key].shape[2:])
            for key in self.policy.keys["expert"]
        }
        actions = rollout_buffer.actions.reshape(n_steps * n_envs, -1)
        log_probs, values = [], []
        with th.no_grad():
            for start in range(0, n_steps * n_envs, batch_size):
                rows = slice(start, start + batch_size)
                obs = {key: th.as_tensor(value[rows], device=self.device) for key, value in observations.items()}
                latent, value = latent_and_value(self.expert, obs)
                params = action_distribution_params(self.expert, latent)
                if self.check_finite:
                    check_finite_outputs(type(self).__name__, {"expert": params}, self._networks(), self.num_timesteps)
                action = th.as_tensor(actions[rows], device=self.device)
                if isinstance(self.action_space, spaces.Discrete):
                    log_prob = th.log_softmax(params, dim=-1).gather(1, action.long()).flatten()
                else:
                    log_prob = distribution_from_params(self.expert, params).log_prob(action)
                log_probs.append(log_prob)
                values.append(value.flatten())
        rollout_buffer.expert_log_probs[:] = th.cat(log_probs).cpu().numpy().reshape(n_steps, n_envs)
        rollout_buffer.expert_values[:] = th.cat(values).cpu().numpy().reshape(n_steps, n_envs)

    def _trainee_latent_and_value(self, trainee_obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor, th.Tensor | None]:
        """The trainee's actor latent, V_psi(b) and, if the rollout buffer stores them, its features at a rollout
        step."""
        features = self.trainee.extract_features(trainee_obs)
        latent, value = latent_and_value_from_features(self.trainee, features)
        if self.rollout_buffer.trainee_features_dim == 0:
            return latent, value, None
        assert isinstance(features, th.Tensor)  # stored only for a shared extractor, whose output is one tensor
        return latent, value, features

    def _mixture_value(self, obs: PyTorchObs) -> th.Tensor:
        """V_beta = beta V_theta(s) + (1 - beta) V_psi(b) (Algorithm 1, line 10)."""
        expert_value = self.expert.predict_values(self.policy.expert_observation(obs)).flatten()
        trainee_value = self.trainee.predict_values(self.policy.trainee_observation(obs)).flatten()
        return self.beta * expert_value + (1.0 - self.beta) * trainee_value

    def _terminal_value(self, terminal_obs: PyTorchObs, env_index: int) -> float:
        """V_beta of the terminal observation of env ``env_index``, whose episode was truncated."""
        return self._mixture_value(terminal_obs)[0].item()

    def _last_mixture_values(self, obs: PyTorchObs, dones: np.ndarray) -> th.Tensor:
        """V_beta of the observations after the rollout's last step (GAE bootstraps from them)."""
        return self._mixture_value(obs)

    def _add_to_imitation_buffer(self, rollout_buffer: A2DRolloutBuffer) -> None:
        """Append the rollout's observations to D."""
        self.imitation_buffer.add(
            {key: obs.reshape(-1, *obs.shape[2:]) for key, obs in rollout_buffer.observations.items()}
        )

    def _next_beta(self) -> float:
        if self.beta_schedule is not None:
            beta = checked_beta(self.beta_schedule(self._n_iterations), self._n_iterations, type(self).__name__)
        elif not self.train_expert:
            beta = 0.0  # AIL: the expert acts in the first iteration only
        else:
            beta = self.beta * self.beta_decay
        return 0.0 if beta < BETA_EPSILON else beta
