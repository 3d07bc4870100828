"""GPO: Guided Policy Optimization (Li, Xie and Lu, "Guided Policy Optimization under Partial Observability",
ICLR 2026, arXiv:2505.15418). A guider on the privileged keys acts and is updated by PPO while it is kept close to a
learner on the deployable keys; the learner imitates the guider, with an auxiliary PPO term."""

from collections import defaultdict
from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.policies import ActorCriticPolicy, BaseModel, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, PyTorchObs, Schedule
from stable_baselines3.common.utils import explained_variance
from torch.nn import functional as F

from sb3_a2d.a2d.a2d import A2D
from sb3_a2d.common.asymmetric.policies import (
    A2DPolicy,
    action_distribution_params,
    action_kl,
    actor_parameters,
    distribution_from_params,
    latent_and_value,
)
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples
from sb3_a2d.common.validation import (
    Rule,
    checked_schedule,
    non_negative,
    positive,
)
from sb3_a2d.gpo.losses import (
    GPOLosses,
    GPOMinibatch,
    backtracking_mask,
    clipped_surrogate,
    double_clipped_ratio,
)
from sb3_a2d.gpo.policies import MultiInputPolicy

#: The variants of the paper's Section 3: GPO-Clip (a second clip and a backtracking mask) and GPO-Penalty (an
#: adaptive KL penalty)
VARIANTS = ("clip", "penalty")
#: GPO-Penalty's adaptive coefficient alpha: its initial value and its range. The advantages are normalized to unit
#: standard deviation, so below the lower bound the penalty and the learner's RL term hardly matter, and above the
#: upper one the guider's and the learner's RL terms hardly do.
PENALTY_COEF_INIT = 1.0
PENALTY_COEF_RANGE = (1e-3, 10.0)

#: A2D's arguments that GPO does not take, with what to do instead
_REFUSED = {
    "beta": "GPO's guider collects every rollout (beta = 1 throughout); for a mixture of expert and trainee use "
    "sb3_a2d.A2D.",
    "beta_decay": "GPO's guider collects every rollout (beta = 1 throughout); for a decaying mixture use sb3_a2d.A2D.",
    "train_expert": "GPO always trains its guider; for AIL with a frozen expert use sb3_a2d.A2D(train_expert=False).",
    "use_q": "GPO's advantages are the guider's GAE advantages; Q-based advantages are sb3_a2d.A2D(use_q=True)'s.",
    "q_learning_rate": "GPO has no Q function (see use_q).",
    "imitation_buffer_size": "GPO's learner imitates the guider on the rollout itself, in the guider's minibatches "
    "(batch_size, n_epochs).",
    "imitation_epochs": "the learner is updated in the guider's epochs: pass n_epochs=...",
    "imitation_batch_size": "the learner is updated in the guider's minibatches: pass batch_size=...",
    "max_importance_weight": "the guider collects the rollouts, so there are no importance weights to truncate.",
    "expert_divergence_coef": "GPO keeps the guider near the learner with its own terms: inner_clip_range "
    "(variant='clip') or backtrack_kl_target (variant='penalty').",
    "target_divergence": "GPO-Penalty's KL target is backtrack_kl_target=...",
    "expert_trust_region": "GPO-Clip's trust region of the guider around the learner is inner_clip_range=...",
    "trainee_value_trains_extractor": "GPO does not fit the learner's value function (the guider's critic gives the "
    "advantages).",
}


class GPO(A2D):
    """Guided Policy Optimization (GPO; Li, Xie and Lu, "Guided Policy Optimization under Partial Observability",
    ICLR 2026): a *guider*, the expert of this package, which reads the privileged keys (``expert_keys``, and the
    trainee's keys too with ``expert_reads_trainee_keys``), and a *learner*, the trainee, which reads only the
    deployable keys (``trainee_keys``). The guider collects every rollout and is updated by PPO while it is kept
    close to the learner; the learner is trained mainly by imitation of the guider, on the same minibatches; the
    learner is what ``predict``, ``save_trainee`` and ``export_trainee`` deploy.

    Each iteration, in the three steps of :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`:

    1. :meth:`gather_under_mixture` at beta = 1: the guider acts, and GAE runs on its value function V(s) (the
       paper's behaviour policy mu(a | o_g) and critic V(o_g));
    2. :meth:`refine_expert`: ``n_epochs`` passes over the rollout in minibatches of ``batch_size``; on each, one
       step of the guider and one of the learner on the losses of :meth:`gpo_losses` (the paper's practical
       algorithm, which combines its guider update, imitation and backtracking in one PPO update). With
       ``variant="clip"`` (GPO-Clip), the guider's ratio is clipped twice,
       clip(clip(mu / pi, 1 - delta, 1 + delta) pi / beta, 1 - epsilon, 1 + epsilon), and KL(mu || pi) pulls it
       back on the samples where mu / pi has left (1 - delta, 1 + delta); the learner minimises
       KL(mu || pi) - alpha x PPO's surrogate of pi / beta. With ``variant="penalty"`` (GPO-Penalty), the guider's
       loss is PPO's plus alpha KL(mu || pi), and the learner's KL(mu || pi) - alpha x its surrogate, alpha adapted
       after each epoch to keep KL(mu || pi) near ``backtrack_kl_target``;
    3. :meth:`project_trainee`: the learner was updated in step 2; F = KL(mu || pi) is measured on the rollout.

    beta = mu_old is the guider at the rollout, the advantages are the guider's normalized GAE advantages (for both
    networks). Each network has its own optimizer: the guider's (policy and value, ``learning_rate``) and the
    learner's actor (``imitation_learning_rate``); the learner's value function is not fitted. The paper shares one
    network between the two, with the learner reading zeros in place of the state; here they are two SB3
    policies, as A2D's.

    :param policy: The policy model to use (``"MultiInputPolicy"``, i.e. :class:`~sb3_a2d.A2DPolicy`)
    :param env: The environment to learn from (if registered in Gym, can be str); its observations must be a Dict
    :param variant: ``"clip"`` (GPO-Clip, the paper's better variant) or ``"penalty"`` (GPO-Penalty)
    :param inner_clip_range: GPO-Clip's delta (float or schedule): the guider/learner ratio mu / pi beyond which the
        guider's surrogate stops moving it away from the learner and the backtracking term pulls it back
    :param learner_rl_coef: GPO-Clip's alpha, the weight of the learner's PPO term beside its imitation term (0:
        imitation only, the paper's ablation)
    :param backtrack_kl_target: GPO-Penalty's d: the KL(mu || pi) that its adaptive coefficient alpha keeps the pair
        near
    :param penalty_factor: GPO-Penalty's k: after an epoch whose mean KL(mu || pi) exceeds k d, alpha is multiplied
        by k; after one below d / k, divided by k (within [1e-3, 10], starting at 1)
    :param kwargs: The arguments of :class:`~sb3_a2d.A2D` (``n_epochs``, ``clip_range``, ``target_kl``, which acts
        on the guider's KL) and :class:`~sb3_a2d.A2DAlgorithm` that GPO takes
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": MultiInputPolicy}
    argument_rules: ClassVar[tuple[Rule, ...]] = (
        *A2D.argument_rules,
        positive("inner_clip_range", "GPO-Clip's delta, the guider/learner ratio's clip range", schedule=True),
        non_negative("learner_rl_coef", "GPO-Clip's weight of the learner's RL term; 0: imitation only"),
        positive("backtrack_kl_target", "GPO-Penalty's KL target d, in nats"),
        Rule(
            "penalty_factor",
            "float",
            low=1.0,
            low_open=True,
            why="GPO-Penalty's factor k of its coefficient's adaptation and thresholds",
        ),
    )
    refused_arguments: ClassVar[dict[str, str]] = {**A2D.refused_arguments, **_REFUSED}
    feed_forward_class: ClassVar[str] = "GPO"
    recurrent_class: ClassVar[str] = "RecurrentGPO"

    def __init__(
        self,
        policy: str | type[A2DPolicy],
        env: GymEnv | str,
        variant: str = "clip",
        inner_clip_range: float | Schedule = 0.1,
        learner_rl_coef: float = 2.0,
        backtrack_kl_target: float = 0.001,
        penalty_factor: float = 1.5,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            policy,
            env,
            beta=1.0,
            beta_decay=1.0,
            expert_divergence_coef=0.0,
            _init_setup_model=False,
            **kwargs,
        )
        self.variant = variant
        self.inner_clip_range = inner_clip_range
        self.learner_rl_coef = learner_rl_coef
        self.backtrack_kl_target = backtrack_kl_target
        self.penalty_factor = penalty_factor
        #: GPO-Penalty's adaptive coefficient alpha now (a loaded model keeps the value it was saved with)
        self.penalty_coef = PENALTY_COEF_INIT
        if _init_setup_model:
            self._setup_model()

    def _validate(self) -> None:
        super()._validate()
        if self.variant not in VARIANTS:
            raise ValueError(
                f"GPO: variant={self.variant!r} is not accepted; pass 'clip' (GPO-Clip: a second clip on the "
                "guider/learner ratio and a backtracking mask) or 'penalty' (GPO-Penalty: an adaptive KL penalty)."
            )

    def _setup_model(self) -> None:
        # D holds the newest rollout only: F is measured on it (the learner learns from the rollout buffer)
        self.imitation_buffer_size = self.n_steps * self.n_envs
        super()._setup_model()
        self.inner_clip_range = checked_schedule(
            self.inner_clip_range, self._rule("inner_clip_range"), type(self).__name__
        )

    def _stores_trainee_features(self) -> bool:
        return False  # the learner's value function is not fitted

    # ----- the losses -----

    def gpo_losses(
        self,
        guider_params: th.Tensor,
        learner_params: th.Tensor,
        actions: th.Tensor,
        behavior_log_prob: th.Tensor,
        advantages: th.Tensor,
    ) -> GPOLosses:
        """GPO's losses on a minibatch, from the parameters of both action distributions (as
        :func:`~sb3_a2d.common.asymmetric.policies.action_distribution_params` gives them, differentiable in each
        network's parameters). mu is the guider, pi the learner, beta the guider at the rollout, A the advantages:

        - GPO-Clip: guider -mean(min(r A, rho_clip A)) + mean(m KL(mu || sg pi)), with r = mu / beta, rho_clip
          :func:`double_clipped_ratio` and m :func:`backtracking_mask`; learner mean(KL(sg mu || pi)) +
          ``learner_rl_coef`` x learner_rl, with learner_rl = -mean(min(r_l A, clip(r_l, 1 - epsilon, 1 + epsilon)
          A)) and r_l = pi / beta;
        - GPO-Penalty: guider PPO's -mean(min(r A, clip(r, 1 - epsilon, 1 + epsilon) A)) + alpha
          mean(KL(mu || sg pi)); learner mean(KL(sg mu || pi)) + alpha x learner_rl (alpha: ``penalty_coef``).

        sg: held fixed (detached). KL is the joint action distribution's (summed over a Box action's dimensions).

        :param guider_params: mu's distribution parameters on the batch
        :param learner_params: pi's distribution parameters on the batch
        :param actions: The actions taken
        :param behavior_log_prob: log beta(a | s)
        :param advantages: The advantages (normalized as the update uses them)
        """
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        guider = distribution_from_params(self.expert, guider_params)
        learner = distribution_from_params(self.trainee, learner_params)
        fixed_guider = distribution_from_params(self.expert, guider_params.detach())
        fixed_learner = distribution_from_params(self.trainee, learner_params.detach())
        guider_log_prob, learner_log_prob = guider.log_prob(actions), learner.log_prob(actions)

        ratio = th.exp(guider_log_prob - behavior_log_prob)
        backtrack_kl = action_kl(guider, fixed_learner)
        imitation = action_kl(fixed_guider, learner).mean()
        learner_ratio = th.exp(learner_log_prob - behavior_log_prob)
        learner_rl = clipped_surrogate(
            learner_ratio, th.clamp(learner_ratio, 1 - clip_range, 1 + clip_range), advantages
        )
        if self.variant == "clip":
            inner_clip_range = self.inner_clip_range(self._current_progress_remaining)  # type: ignore[operator]
            clipped = double_clipped_ratio(
                guider_log_prob, learner_log_prob, behavior_log_prob, clip_range, inner_clip_range
            )
            mask = backtracking_mask(guider_log_prob, learner_log_prob, inner_clip_range)
            backtrack = (mask * backtrack_kl).mean()
            learner_coef = self.learner_rl_coef
            backtrack_fraction = mask.mean()
        else:
            clipped = th.clamp(ratio, 1 - clip_range, 1 + clip_range)
            backtrack = self.penalty_coef * backtrack_kl.mean()
            learner_coef = self.penalty_coef
            backtrack_fraction = th.zeros(())
        surrogate = clipped_surrogate(ratio, clipped, advantages)
        entropy = guider.entropy()
        return GPOLosses(
            guider=surrogate + backtrack,
            learner=imitation + learner_coef * learner_rl,
            guider_surrogate=surrogate,
            backtrack=backtrack,
            imitation=imitation,
            learner_rl=learner_rl,
            divergence=backtrack_kl.detach().mean(),
            backtrack_fraction=backtrack_fraction,
            ratio=ratio,
            entropy=None if entropy is None else entropy.mean(),
        )

    def expert_policy_loss(self, batch: A2DRolloutBufferSamples, log_prob: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """The guider's clipped surrogate on a batch, given log mu(a | s) under the current parameters, with the
        learner's current log-probabilities (held fixed): GPO-Clip's doubly clipped one, or GPO-Penalty's PPO one
        (the backtracking term is :meth:`gpo_losses`').

        :return: the loss and the ratio mu / beta
        """
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        with th.no_grad():
            learner_log_prob = self.policy.trainee_distribution(batch.observations).log_prob(self._actions(batch))
        ratio = th.exp(log_prob - batch.expert_log_prob)
        if self.variant == "clip":
            inner_clip_range = self.inner_clip_range(self._current_progress_remaining)  # type: ignore[operator]
            clipped = double_clipped_ratio(
                log_prob, learner_log_prob, batch.expert_log_prob, clip_range, inner_clip_range
            )
        else:
            clipped = th.clamp(ratio, 1 - clip_range, 1 + clip_range)
        advantages = self._normalized_advantages(batch.advantages)
        return clipped_surrogate(ratio, clipped, advantages), ratio

    def _learner_params(self, observation: PyTorchObs) -> th.Tensor:
        """The learner's distribution parameters on a (full) tensor observation, differentiable (its actor only)."""
        trainee = self.trainee
        features = BaseModel.extract_features(
            trainee, self.policy.trainee_observation(observation), trainee.pi_features_extractor
        )
        return action_distribution_params(trainee, trainee.mlp_extractor.forward_actor(features))

    def rollout_minibatches(self) -> Iterator[GPOMinibatch]:
        """One pass over the rollout in minibatches of ``batch_size`` shuffled steps, each with the learner's
        distribution parameters on it (computed when the minibatch is reached, after the previous step)."""
        for batch in self.rollout_buffer.get(self.batch_size):
            yield GPOMinibatch(
                observations=batch.observations,
                learner_params=self._learner_params(batch.observations),
                actions=self._actions(batch),
                behavior_log_prob=batch.expert_log_prob,
                advantages=batch.advantages,
                returns=batch.returns,
            )

    def minibatch_losses(self, minibatch: GPOMinibatch) -> tuple[GPOLosses, th.Tensor, th.Tensor]:
        """GPO's losses on a minibatch (:meth:`gpo_losses`, the advantages normalized over it), the guider's value
        loss (the squared error to the returns) and its entropy loss (-entropy, or its estimate -log mu(a | s) where
        the distribution has no closed form), each a mean over the minibatch's steps."""
        latent_pi, values = latent_and_value(self.expert, self.policy.expert_observation(minibatch.observations))
        losses = self.gpo_losses(
            action_distribution_params(self.expert, latent_pi),
            minibatch.learner_params,
            minibatch.actions,
            minibatch.behavior_log_prob,
            self._normalized_advantages(minibatch.advantages),
        )
        value_loss = F.mse_loss(minibatch.returns, values.flatten())
        if losses.entropy is None:
            entropy_loss = th.mean(th.log(losses.ratio) + minibatch.behavior_log_prob)
        else:
            entropy_loss = -losses.entropy
        return losses, value_loss, entropy_loss

    # ----- step 2: the guider's and the learner's update -----

    def refine_expert(self) -> None:
        """Step 2: ``n_epochs`` passes of minibatch steps of the guider and the learner on the rollout
        (:meth:`update_expert`, the losses of :meth:`gpo_losses`)."""
        super().refine_expert()

    def update_expert(self) -> None:
        """``n_epochs`` passes over the rollout in minibatches of ``batch_size`` (:meth:`rollout_minibatches`): on
        each, the guider's loss (its surrogate and backtracking term, value loss and entropy bonus) and the learner's
        (imitation and RL term), from :meth:`minibatch_losses`, are backpropagated together (the two networks share
        no parameters), and each network takes a step of its own optimizer. Stops early on ``target_kl`` (the
        guider's approximate KL to the rollout's guider); GPO-Penalty's coefficient adapts after every epoch."""
        ent_coef = self._current_ent_coef()
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        guider_parameters = list(self.expert.parameters())
        learner_parameters = actor_parameters(self.trainee)
        records: dict[str, list[float]] = defaultdict(list)
        loss = th.zeros(())
        for epoch in range(self.n_epochs):
            stop = False
            epoch_divergences = []
            for minibatch in self.rollout_minibatches():
                losses, value_loss, entropy_loss = self.minibatch_losses(minibatch)
                with th.no_grad():
                    log_ratio = th.log(losses.ratio)
                    approx_kl = th.mean(th.exp(log_ratio) - 1 - log_ratio).item()
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    if self.verbose >= 1:
                        print(f"Early stopping of the guider at epoch {epoch} due to reaching max kl: {approx_kl:.3f}")
                    stop = True
                    break
                loss = losses.guider + ent_coef * entropy_loss + self.vf_coef * value_loss + losses.learner
                self.expert.optimizer.zero_grad()
                self.imitation_optimizer.zero_grad()
                loss.backward()
                self._clip_gradients(guider_parameters)
                self._clip_gradients(learner_parameters)
                self.expert.optimizer.step()
                self.imitation_optimizer.step()

                epoch_divergences.append(losses.divergence.item())
                records["policy_gradient_loss"].append(losses.guider_surrogate.item())
                records["backtrack_loss"].append(losses.backtrack.item())
                records["backtrack_fraction"].append(losses.backtrack_fraction.item())
                records["imitation_loss"].append(losses.imitation.item())
                records["learner_rl_loss"].append(losses.learner_rl.item())
                records["expert_value_loss"].append(value_loss.item())
                records["entropy_loss"].append(entropy_loss.item())
                records["clip_fraction"].append(th.mean((th.abs(losses.ratio - 1) > clip_range).float()).item())
                records["approx_kl"].append(approx_kl)
            self._n_updates += 1
            if self.variant == "penalty" and epoch_divergences:
                self._adapt_penalty_coef(float(np.mean(epoch_divergences)))
            if stop:
                break
        for name, record in records.items():
            if name == "backtrack_fraction" and self.variant != "clip":
                continue
            self.logger.record(f"train/{name}", np.mean(record))
        if records:
            self.logger.record("train/loss", loss.item())  # the last minibatch's, as SB3's PPO logs it
        self.logger.record("train/clip_range", clip_range)
        if self.variant == "clip":
            self.logger.record("train/inner_clip_range", self.inner_clip_range(self._current_progress_remaining))  # type: ignore[operator]
            self.logger.record("train/learner_rl_coef", self.learner_rl_coef)
        else:
            self.logger.record("train/learner_rl_coef", self.penalty_coef)
        self.logger.record("train/ent_coef", ent_coef)

    def _adapt_penalty_coef(self, divergence: float) -> None:
        """GPO-Penalty's rule: alpha = k alpha if KL(mu || pi) > k d, alpha / k if it is < d / k (k:
        ``penalty_factor``, d: ``backtrack_kl_target``), within :data:`PENALTY_COEF_RANGE`."""
        if not np.isfinite(divergence):
            return
        coef, factor, target = self.penalty_coef, self.penalty_factor, self.backtrack_kl_target
        if divergence > factor * target:
            coef *= factor
        elif divergence < target / factor:
            coef /= factor
        low, high = PENALTY_COEF_RANGE
        self.penalty_coef = min(max(coef, low), high)

    # ----- step 3 -----

    def project_trainee(self) -> None:
        """Step 3: the learner imitated the guider in step 2, on the same minibatches (the paper's practical
        update); here F = KL(mu || pi) is measured on the rollout's observations (``divergence``)."""
        self.divergence = self.divergence_on_buffer()

    def _log_iteration(self) -> None:
        self.logger.record("train/divergence", self.divergence)
        self.logger.record(
            "train/explained_variance",
            explained_variance(self.rollout_buffer.values.flatten(), self.rollout_buffer.returns.flatten()),
        )
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    # ----- distributions, loading -----

    def guider_distribution(self, observation: PyTorchObs) -> Distribution:
        """mu(. | s) on a (full) tensor observation."""
        return self.policy.expert_distribution(observation)

    def learner_distribution(self, observation: PyTorchObs) -> Distribution:
        """pi(. | o) on a (full or learner-only) tensor observation."""
        return self.policy.trainee_distribution(observation)

    @property
    def guider(self) -> ActorCriticPolicy:
        """The guider mu (the expert)."""
        return self.expert

    @property
    def learner(self) -> ActorCriticPolicy:
        """The learner pi (the trainee)."""
        return self.trainee
