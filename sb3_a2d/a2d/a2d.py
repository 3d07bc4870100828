"""A2D: adaptive asymmetric DAgger (Warrington et al., "Robust Asymmetric Learning in POMDPs", ICML 2021), with the
expert updated by PPO's clipped surrogate."""

from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch.nn import functional as F

from sb3_a2d.a2d.policies import MultiInputPolicy
from sb3_a2d.common.a2d_algorithm import A2DAlgorithm
from sb3_a2d.common.asymmetric.policies import A2DPolicy, latent_and_value
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples
from sb3_a2d.common.validation import (
    Rule,
    checked_schedule,
    positive,
    positive_int,
)

#: The arguments of the TRPO expert update
_TRPO_ARGUMENTS = (
    "n_critic_updates",
    "cg_max_steps",
    "cg_damping",
    "line_search_shrinking_factor",
    "line_search_max_iter",
)


class A2D(A2DAlgorithm):
    """Adaptive Asymmetric DAgger (A2D), paper Algorithm 1, with the expert updated by PPO's clipped surrogate (the
    paper's update for driving); :class:`~sb3_a2d.A2DTRPO` updates it with a TRPO step instead.

    Each iteration gathers a rollout under the mixture of expert and trainee (:meth:`gather_under_mixture`),
    refines the expert on it (:meth:`refine_expert`: ``n_epochs`` passes of minibatches of ``batch_size`` over
    PPO's clipped surrogate of the importance-weighted A2D gradient, with the value loss and the entropy bonus, as
    SB3's PPO) and projects the trainee onto the expert (:meth:`project_trainee`); see
    :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm` for the algorithm and the arguments not listed here, which
    ``A2D`` takes as keyword arguments.

    :param policy: The policy model to use (``"MultiInputPolicy"``, i.e. :class:`A2DPolicy`)
    :param env: The environment to learn from (if registered in Gym, can be str); its observations must be a Dict
    :param n_epochs: Number of epochs of the expert's (PPO) and the value functions' updates per iteration, in
        minibatches of ``batch_size``
    :param clip_range: PPO clipping parameter (float or schedule)
    :param target_kl: Stop the expert's epochs early when the approximate KL between the expert before and after
        the update exceeds 1.5 x this (as SB3's PPO); None: no early stop
    :param expert_divergence_coef: Weight of the divergence term in the expert's loss (see
        :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`); ``"auto"`` by default, adapted so that F stays near
        ``target_divergence``. No fixed weight suits every env: the term keeps an expert that learns what the
        trainee cannot see (where a lava gap is, which way the agent faces) where the trainee can follow it, but
        where the trainee can follow anyway it acts as a second trust region around the trainee, which lags the
        expert by one projection, and keeps a sharpening pair more random than the task needs. 0 is the paper's
        update
    :param expert_trust_region: GPO-Clip's delta (Li et al., "Guided Policy Optimization under Partial
        Observability", ICLR 2026) as a per-sample trust region of the expert around the trainee; None (the
        default): none, the paper's update. With a delta, the surrogate's ratio pi_theta / pi_theta_old becomes
        clip(clip(pi_theta / pi_psi, 1 - delta, 1 + delta) pi_psi / pi_theta_old, 1 - epsilon, 1 + epsilon), with
        pi_psi(a | b) the trainee's probability of the action at the rollout: where the expert has left the
        trainee's delta-region on a sampled action, the surrogate stops moving it further away (and still moves it
        back), and a backtracking term, the mean over the batch of KL(pi_theta(.|s) || pi_psi(.|b)) on those
        samples only, pulls it back. ``expert_divergence_coef`` weighs F averaged over the batch, so a disagreement
        concentrated on a few states (the expert learning to cross the ice where it sees that it holds) barely
        moves it; this bound holds on every sample, so in no state can the expert's update take it more than
        delta past the trainee on the actions taken, and it has no weight to adapt
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": MultiInputPolicy}
    argument_rules: ClassVar[tuple[Rule, ...]] = (
        *A2DAlgorithm.argument_rules,
        positive_int("n_epochs", "epochs of the expert's and the value functions' updates per iteration"),
        positive("clip_range", "PPO's clipping parameter", schedule=True),
        positive("target_kl", "PPO's early stop; None: no early stop", optional=True),
        positive(
            "expert_trust_region",
            "the expert/trainee ratio's clip range, GPO-Clip's delta; None: no trust region",
            optional=True,
        ),
    )
    refused_arguments: ClassVar[dict[str, str]] = {
        **{
            name: f"it is an argument of A2DTRPO, the TRPO expert update: use sb3_a2d.A2DTRPO(..., {name}=...)."
            for name in _TRPO_ARGUMENTS
        },
        "expert_update": "A2D is the PPO expert update; for the TRPO update use sb3_a2d.A2DTRPO (without "
        "expert_update).",
        "trust_region_kl": "the TRPO trust region is A2DTRPO(target_kl=...); A2D's target_kl is PPO's early stop.",
    }

    def __init__(
        self,
        policy: str | type[A2DPolicy],
        env: GymEnv | str,
        n_epochs: int = 10,
        clip_range: float | Schedule = 0.2,
        target_kl: float | None = None,
        expert_divergence_coef: float | str = "auto",
        expert_trust_region: float | None = None,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, expert_divergence_coef=expert_divergence_coef, _init_setup_model=False, **kwargs)
        self.n_epochs = n_epochs
        self.clip_range = clip_range
        self.target_kl = target_kl
        self.expert_trust_region = expert_trust_region
        if _init_setup_model:
            self._setup_model()

    def _validate(self) -> None:
        super()._validate()
        if self.batch_size < 2 and self.normalize_advantage:
            raise ValueError(
                "batch_size must be at least 2 to normalize advantages (or pass normalize_advantage=False)."
            )

    def _setup_model(self) -> None:
        super()._setup_model()
        # Every value of a clip-range schedule is checked when it is read
        self.clip_range = checked_schedule(self.clip_range, self._rule("clip_range"), type(self).__name__)

    def expert_policy_loss(self, batch: A2DRolloutBufferSamples, log_prob: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """PPO's clipped surrogate of the A2D gradient on a minibatch: -min(w A r, w A clip(r, 1 - eps, 1 + eps)), with
        r = pi_theta / pi_theta_old. At beta = 1, w = 1 and this is exactly PPO's loss. With ``expert_trust_region``
        delta, the clipped ratio is GPO-Clip's, clip(clip(pi_theta / pi_psi, 1 - delta, 1 + delta) pi_psi /
        pi_theta_old, 1 - eps, 1 + eps), with pi_psi the trainee's probability of the action at the rollout (the
        backtracking term is :meth:`update_expert`'s).

        :param batch: Rollout samples
        :param log_prob: log pi_theta(a | s) under the current parameters
        :return: the loss and the ratio r
        """
        weighted_advantages = self.weighted_advantages(batch)
        ratio = th.exp(log_prob - batch.expert_log_prob)
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        if self.expert_trust_region is None:
            clipped = th.clamp(ratio, 1 - clip_range, 1 + clip_range)
        else:
            # Imported here: sb3_a2d.gpo's package imports this module
            from sb3_a2d.gpo.losses import double_clipped_ratio

            clipped = double_clipped_ratio(
                log_prob, batch.trainee_log_prob, batch.expert_log_prob, clip_range, self.expert_trust_region
            )
        surrogate = th.min(weighted_advantages * ratio, weighted_advantages * clipped)
        return -surrogate.mean(), ratio

    def update_expert(self) -> None:
        """``n_epochs`` passes of PPO minibatch steps on the expert (surrogate, value loss, entropy bonus, with a
        divergence weight > 0 the divergence F and, with ``expert_trust_region``, the backtracking term of
        :meth:`~sb3_a2d.common.expert_gradient.ExpertGradient.trust_region_backtrack`), each followed by a step of
        the trainee's critics; stops early on ``target_kl``."""
        clip_range = self.clip_range(self._current_progress_remaining)  # type: ignore[operator]
        ent_coef = self._current_ent_coef()
        policy_losses, value_losses, entropy_losses, clip_fractions, approx_kls, divergences = [], [], [], [], [], []
        backtrack_fractions: list[float] = []
        expert_parameters = list(self.expert.parameters())  # listed once: walking the modules costs a small step's time
        for epoch in range(self.n_epochs):
            stop = False
            for batch in self.rollout_buffer.get(self.batch_size):
                expert_obs = self.policy.expert_observation(batch.observations)
                latent_pi, values = latent_and_value(self.expert, expert_obs)
                distribution = self.expert._get_action_dist_from_latent(latent_pi)
                log_prob, entropy = distribution.log_prob(self._actions(batch)), distribution.entropy()
                policy_loss, ratio = self.expert_policy_loss(batch, log_prob)
                value_loss = F.mse_loss(batch.returns, values.flatten())
                entropy_loss = -th.mean(entropy) if entropy is not None else th.mean(log_prob)
                if self.divergence_coef > 0:
                    divergence = self.divergence_on_rollout(batch, distribution)
                    policy_loss = policy_loss + self.divergence_coef * divergence
                    divergences.append(divergence.item())
                if self.expert_trust_region is not None:
                    backtrack, fraction = self.trust_region_backtrack(
                        batch, distribution, log_prob, self.expert_trust_region
                    )
                    policy_loss = policy_loss + backtrack
                    backtrack_fractions.append(fraction.item())
                with th.no_grad():
                    log_ratio = log_prob - batch.expert_log_prob
                    approx_kl = th.mean(th.exp(log_ratio) - 1 - log_ratio).item()
                if self.target_kl is not None and approx_kl > 1.5 * self.target_kl:
                    if self.verbose >= 1:
                        print(f"Early stopping of the expert at epoch {epoch} due to reaching max kl: {approx_kl:.3f}")
                    stop = True
                    break
                loss = policy_loss + ent_coef * entropy_loss + self.vf_coef * value_loss
                trainee_value_loss = self.trainee_value_fit.backward_with(loss, batch)
                self._clip_gradients(expert_parameters)
                self.expert.optimizer.step()
                self.trainee_value_fit.step(batch, trainee_value_loss)

                policy_losses.append(policy_loss.item())
                value_losses.append(value_loss.item())
                entropy_losses.append(entropy_loss.item())
                clip_fractions.append(th.mean((th.abs(ratio - 1) > clip_range).float()).item())
                approx_kls.append(approx_kl)
            self._n_updates += 1
            if stop:
                break
        self.logger.record("train/policy_gradient_loss", np.mean(policy_losses) if policy_losses else np.nan)
        if policy_losses:
            self.logger.record("train/loss", loss.item())  # the last minibatch's, as SB3's PPO logs it
        self.logger.record("train/expert_value_loss", np.mean(value_losses) if value_losses else np.nan)
        self.logger.record("train/entropy_loss", np.mean(entropy_losses) if entropy_losses else np.nan)
        self.logger.record("train/clip_fraction", np.mean(clip_fractions) if clip_fractions else np.nan)
        self.logger.record("train/approx_kl", np.mean(approx_kls) if approx_kls else np.nan)
        self.logger.record("train/clip_range", clip_range)
        if divergences:
            self.logger.record("train/expert_divergence", np.mean(divergences))
        if backtrack_fractions:
            self.logger.record("train/trust_region_backtrack_fraction", np.mean(backtrack_fractions))
        self.logger.record("train/ent_coef", ent_coef)
