"""A2D with the expert updated by a TRPO step (the paper's update for its gridworlds)."""

import copy
from typing import Any, ClassVar, NamedTuple

import numpy as np
import torch as th
from sb3_contrib.common.utils import conjugate_gradient_solver, flat_grad
from stable_baselines3.common.distributions import Distribution, kl_divergence
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv
from torch.nn import functional as F

from sb3_a2d.a2d_trpo.policies import MultiInputPolicy
from sb3_a2d.common.a2d_algorithm import A2DAlgorithm
from sb3_a2d.common.asymmetric.policies import A2DPolicy, actor_parameters
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples
from sb3_a2d.common.validation import (
    Rule,
    non_negative,
    positive,
    positive_int,
)


class ExpertObjective(NamedTuple):
    """The objective the TRPO step maximises, and its parts, for one set of the expert's parameters."""

    #: -(expert_policy_loss) + ent_coef * entropy - divergence_coef * divergence
    objective: th.Tensor
    #: The expert's mean entropy on the rollout
    entropy: th.Tensor
    #: F on the rollout (None when the divergence weight is 0: it is not computed then)
    divergence: th.Tensor | None


class A2DTRPO(A2DAlgorithm):
    """Adaptive Asymmetric DAgger (A2D), paper Algorithm 1, with the expert updated by a TRPO step (the paper's
    update for its gridworlds); :class:`~sb3_a2d.A2D` updates it with PPO instead.

    Each iteration gathers a rollout under the mixture of expert and trainee (:meth:`gather_under_mixture`),
    refines the expert on it (:meth:`refine_expert`: one natural-gradient step of the importance-weighted A2D
    objective in a KL trust region of ``target_kl``, then ``n_critic_updates`` epochs of minibatches of
    ``batch_size`` on the value functions, as sb3-contrib's TRPO) and projects the trainee onto the expert
    (:meth:`project_trainee`); see :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm` for the algorithm and the
    arguments not listed here, which ``A2DTRPO`` takes as keyword arguments. The arguments of the step have
    sb3-contrib TRPO's names and meanings (rl-zoo's TRPO hyperparameters carry over); unlike sb3-contrib's TRPO, the
    objective has an entropy bonus (``ent_coef``). As in sb3-contrib's TRPO, ``learning_rate`` is the value
    functions' (the expert's policy takes the TRPO step); its default is lower than sb3-contrib's, because a faster
    value fit sharpens the expert's advantages, and with them its steps towards behaviour the trainee cannot copy,
    faster than the divergence term holds it back.

    A TRPO step always has the trust region's size, so before the first reward is seen it moves the expert by that
    much along noise at every iteration, and can make it deterministic before it has explored; PPO's step
    (:class:`~sb3_a2d.A2D`) shrinks with the signal.

    :param policy: The policy model to use (``"MultiInputPolicy"``, i.e. :class:`A2DPolicy`)
    :param env: The environment to learn from (if registered in Gym, can be str); its observations must be a Dict
    :param imitation_batch_size: Minibatch size of the projection step; larger than :class:`~sb3_a2d.A2D`'s (SB3's
        PPO minibatch): the projection is a regression on D, and on a CPU a small minibatch costs much more per
        sample (the network's fixed cost per call, one optimizer step per minibatch), while the trainee, fitted to
        a trust-region step of the expert, follows it as closely with fewer, larger steps
    :param batch_size: Minibatch size of the value functions' updates, sb3-contrib TRPO's. It also sets how many
        steps the value functions take per iteration, which the expert's advantages depend on: smaller minibatches
        fit them more closely per interaction, but each step of these small networks costs a CPU mostly its fixed
        overhead, so halving the minibatch nearly doubles the fit's cost, which is the largest part of an
        iteration's update
    :param target_kl: The trust region: the largest KL between the expert before and after the step; larger than
        sb3-contrib TRPO's 0.01: the expert's reinforcement learning is the part of A2D that takes the most
        interactions, and the divergence term (a fixed weight by default) bounds each step too, towards behaviour
        the trainee can follow. With a divergence weight > 0 the step is no longer than the one that maximises the
        objective's quadratic model, in which the divergence's curvature is the Fisher's: a step to the trust
        region's edge would lose more divergence than it gains, and the line search could reject every shortening
        of it
    :param n_critic_updates: Number of epochs of the value functions' updates per iteration
    :param cg_max_steps: Maximum number of steps of the conjugate gradient solver of the Fisher-vector product
    :param cg_damping: Damping of the Fisher-vector product
    :param line_search_shrinking_factor: Step-size reduction factor of the backtracking line search
    :param line_search_max_iter: Maximum number of steps of the line search
    :param expert_divergence_coef: Weight of the divergence term in the expert's objective (see
        :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`); a fixed 1.0 by default, unlike
        :class:`~sb3_a2d.A2D`'s adapted weight: a TRPO step has the trust region's size however weak the signal,
        and can carry the expert in one iteration to behaviour that the trainee cannot copy before F, measured
        after it, could raise an adapted weight; the term also bounds the step (see ``target_kl``). ``"auto"``
        adapts it as for :class:`~sb3_a2d.A2D`
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": MultiInputPolicy}
    argument_rules: ClassVar[tuple[Rule, ...]] = (
        *A2DAlgorithm.argument_rules,
        positive("target_kl", "the trust region of the TRPO step"),
        positive_int("n_critic_updates", "epochs of the value functions' updates per iteration"),
        positive_int("cg_max_steps", "steps of the conjugate gradient solver"),
        non_negative("cg_damping", "the damping of the Fisher-vector product"),
        Rule("line_search_shrinking_factor", "float", low=0.0, high=1.0, low_open=True, why="the step shrinks by it"),
        positive_int("line_search_max_iter", "steps of the line search"),
    )
    refused_arguments: ClassVar[dict[str, str]] = {
        "n_epochs": "it is PPO's number of epochs, an argument of A2D (sb3_a2d.A2D, the PPO expert update); "
        "A2DTRPO fits its value functions for n_critic_updates epochs: use A2DTRPO(..., n_critic_updates=...).",
        "clip_range": "it is an argument of A2D (sb3_a2d.A2D, the PPO expert update); A2DTRPO's step is bounded by "
        "its trust region, target_kl.",
        "vf_coef": "it is an argument of A2D (sb3_a2d.A2D, the PPO expert update, whose loss adds the value loss); "
        "A2DTRPO fits its value functions on their own.",
        "expert_update": "A2DTRPO is the TRPO expert update; for the PPO update use sb3_a2d.A2D (without "
        "expert_update).",
        "trust_region_kl": "the trust region is A2DTRPO(target_kl=...).",
    }

    def __init__(
        self,
        policy: str | type[A2DPolicy],
        env: GymEnv | str,
        imitation_batch_size: int = 256,
        batch_size: int = 128,
        target_kl: float = 0.015,
        n_critic_updates: int = 10,
        cg_max_steps: int = 15,
        cg_damping: float = 0.1,
        line_search_shrinking_factor: float = 0.8,
        line_search_max_iter: int = 10,
        expert_divergence_coef: float | str = 1.0,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            policy,
            env,
            imitation_batch_size=imitation_batch_size,
            batch_size=batch_size,
            expert_divergence_coef=expert_divergence_coef,
            vf_coef=0.0,  # the value functions are fitted on their own
            _init_setup_model=False,
            **kwargs,
        )
        self.target_kl = target_kl
        self.n_critic_updates = n_critic_updates
        self.cg_max_steps = cg_max_steps
        self.cg_damping = cg_damping
        self.line_search_shrinking_factor = line_search_shrinking_factor
        self.line_search_max_iter = line_search_max_iter
        if _init_setup_model:
            self._setup_model()

    def expert_policy_loss(self, batch: A2DRolloutBufferSamples, log_prob: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """TRPO's surrogate of the A2D gradient: -w A r, with r = pi_theta / pi_theta_old. At beta = 1, w = 1 and this
        is exactly TRPO's loss.

        :param batch: Rollout samples
        :param log_prob: log pi_theta(a | s) under the current parameters
        :return: the loss and the ratio r
        """
        weighted_advantages = self.weighted_advantages(batch)
        ratio = th.exp(log_prob - batch.expert_log_prob)
        return -(weighted_advantages * ratio).mean(), ratio

    def expert_objective(
        self, batch: A2DRolloutBufferSamples, actions: th.Tensor, distribution: Distribution, ent_coef: float
    ) -> ExpertObjective:
        """What the TRPO step maximises, for the expert's distribution on the rollout under some parameters (those
        of the gradient, and each candidate of the line search): the surrogate, the entropy bonus and, with
        a divergence weight > 0, minus the weighted divergence F.

        :param batch: The whole rollout
        :param actions: Its actions, as the distribution takes them
        :param distribution: The expert's action distribution on the rollout
        :param ent_coef: The entropy coefficient now
        """
        policy_loss, _ = self.expert_policy_loss(batch, distribution.log_prob(actions))
        entropies = distribution.entropy()
        assert entropies is not None  # Categorical and DiagGaussian distributions have one
        entropy = entropies.mean()
        objective = -policy_loss + ent_coef * entropy
        divergence = None
        if self.divergence_coef > 0:
            divergence = self.divergence_on_rollout(batch, distribution)
            objective = objective - self.divergence_coef * divergence
        return ExpertObjective(objective, entropy, divergence)

    def update_expert(self) -> None:
        """One natural-gradient step of :meth:`expert_objective` in the trust region ``target_kl``, found by a
        backtracking line search, then ``n_critic_updates`` epochs of minibatch steps on the value functions."""
        # The natural-gradient step follows sb3-contrib's TRPO (MIT), reusing its solver and flat_grad
        batch = next(self.rollout_buffer.get(batch_size=None))
        expert_obs = self.policy.expert_observation(batch.observations)
        actions = self._actions(batch)
        params = actor_parameters(self.expert)
        ent_coef = self._current_ent_coef()
        with th.no_grad():
            old_distribution = copy.copy(self.expert.get_distribution(expert_obs))
        distribution = self.expert.get_distribution(expert_obs)
        current = self.expert_objective(batch, actions, distribution, ent_coef)
        kl_div = kl_divergence(distribution, old_distribution).mean()

        objective_grad = flat_grad(current.objective, params, retain_graph=True)
        kl_grad = flat_grad(kl_div, params, create_graph=True, retain_graph=True)

        def fisher_vector_product(vector: th.Tensor, retain_graph: bool = True) -> th.Tensor:
            return flat_grad((kl_grad * vector).sum(), params, retain_graph=retain_graph) + self.cg_damping * vector

        direction = conjugate_gradient_solver(fisher_vector_product, objective_grad, max_iter=self.cg_max_steps)
        curvature = max(float(th.dot(direction, fisher_vector_product(direction, retain_graph=False))), 1e-12)
        max_step = np.sqrt(2 * self.target_kl / curvature)
        if self.divergence_coef > 0:
            # The divergence's curvature along the direction is about coef x the Fisher's (the trainee imitates the
            # old expert): the quadratic model's maximum along it lies at gain / (coef x curvature)
            gain = float(th.dot(objective_grad, direction))
            max_step = min(max_step, max(gain, 0.0) / (self.divergence_coef * curvature))
        originals = [param.detach().clone() for param in params]
        success, step_kl, accepted = False, 0.0, current
        with th.no_grad():
            coefficient = 1.0
            for _ in range(self.line_search_max_iter):
                self._set_flat(params, originals, coefficient * max_step * direction)
                distribution = self.expert.get_distribution(expert_obs)
                candidate = self.expert_objective(batch, actions, distribution, ent_coef)
                step_kl = kl_divergence(distribution, old_distribution).mean().item()
                if step_kl < self.target_kl and candidate.objective.item() > current.objective.item():
                    success, accepted = True, candidate
                    break
                coefficient *= self.line_search_shrinking_factor
            if not success:
                self._set_flat(params, originals, th.zeros_like(direction))
                step_kl = 0.0

        value_losses = []
        expert_parameters = list(self.expert.parameters())  # listed once: walking the modules costs a small step's time
        for _ in range(self.n_critic_updates):
            for minibatch in self.rollout_buffer.get_value_fit_samples(self.batch_size, self.trainee_value_fit.keys()):
                values = self.expert.predict_values(self.policy.expert_observation(minibatch.observations)).flatten()
                value_loss = F.mse_loss(minibatch.returns, values)
                trainee_value_loss = self.trainee_value_fit.backward_with(value_loss, minibatch)
                # The actor moved in its trust region already: keep value gradients off shared parameters
                for param in params:
                    param.grad = None
                self._clip_gradients(expert_parameters)
                self.expert.optimizer.step()
                self.trainee_value_fit.step(minibatch, trainee_value_loss)
                value_losses.append(value_loss.item())
        self._n_updates += 1
        self.logger.record("train/policy_objective", accepted.objective.item())
        self.logger.record("train/kl_divergence_loss", step_kl)
        self.logger.record("train/is_line_search_success", float(success))
        if accepted.divergence is not None:
            self.logger.record("train/expert_divergence", accepted.divergence.item())
        self.logger.record("train/entropy_loss", -current.entropy.item())
        self.logger.record("train/ent_coef", ent_coef)
        self.logger.record("train/expert_value_loss", np.mean(value_losses))

    @staticmethod
    def _set_flat(params: list[th.nn.Parameter], originals: list[th.Tensor], step: th.Tensor) -> None:
        start = 0
        for param, original in zip(params, originals):
            n_params = param.numel()
            param.data = original + step[start : start + n_params].view(param.shape)
            start += n_params
