"""RecurrentGPO: GPO (Li, Xie and Lu, "Guided Policy Optimization under Partial Observability", ICLR 2026) with a
recurrent learner, for POMDPs in which one observation is not enough: the guider reads the Markov state, the learner
an LSTM's belief over its history."""

from collections.abc import Iterator
from typing import Any, ClassVar

import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from stable_baselines3.common.distributions import Distribution
from stable_baselines3.common.policies import BaseModel, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, PyTorchObs

from sb3_a2d.common.a2d_algorithm import A2DAlgorithm
from sb3_a2d.common.asymmetric.policies import action_distribution_params
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples
from sb3_a2d.common.recurrent.buffers import RecurrentA2DRolloutBuffer, SequenceImitationBuffer
from sb3_a2d.common.recurrent.policies import RecurrentA2DPolicy
from sb3_a2d.common.recurrent.type_aliases import RolloutSequenceSamples
from sb3_a2d.gpo.gpo import GPO, GPOMinibatch
from sb3_a2d.recurrent_a2d.recurrent_a2d import RecurrentA2D
from sb3_a2d.recurrent_gpo.policies import MultiInputLstmPolicy

#: RecurrentA2D's arguments that RecurrentGPO does not take (GPO's refusals hold too), with what to do instead
_REFUSED = {
    "imitation_sequence_length": "RecurrentGPO has no projection over an imitation buffer: the learner's LSTM runs "
    "over the rollout's sequences, cut at episode starts and at the ends of each minibatch of batch_size consecutive "
    "transitions (as RecurrentPPO samples them). Pass batch_size=... above the longest span the learner must "
    "remember across.",
}


class RecurrentGPO(GPO, RecurrentA2D):
    """GPO (:class:`~sb3_a2d.GPO`) with a recurrent learner: the guider mu(a | s) stays feed-forward on the privileged
    keys (``expert_keys``), which are Markov, and the learner pi(a | b) is an sb3-contrib LSTM policy
    (``RecurrentMultiInputActorCriticPolicy``, as :class:`~sb3_a2d.RecurrentA2D`'s trainee) on the deployable keys
    (``trainee_keys``), whose state is the belief b over its history.

    The iteration is GPO's (the guider collects every rollout, the guider and the learner step together on GPO's
    losses, F = KL(mu || pi) is measured after), over sequences where the learner needs them:

    1. :meth:`gather_under_mixture` at beta = 1, carrying the learner's LSTM states (reset at episode starts) and
       storing them with every step, as RecurrentA2D's and ``RecurrentPPO``'s rollouts do;
    2. :meth:`refine_expert`: ``n_epochs`` passes over the rollout in minibatches of ``batch_size`` consecutive
       transitions, cut into sequences at episode starts and where the env changes (:meth:`rollout_minibatches`, as
       ``RecurrentPPO`` samples). The learner's LSTM runs along each sequence from its stored state; the padding is
       then left out (:meth:`sequence_minibatch`), so GPO's losses (:meth:`~sb3_a2d.GPO.gpo_losses`, GPO-Clip or
       GPO-Penalty) and the guider's value and entropy losses are means over the real steps, each network stepping on
       its own. The learner's value function is not fitted, as in GPO (RecurrentA2D's recurrent value fit does not
       run);
    3. :meth:`project_trainee`: F is measured along the rollout's timelines, each env's steps in time order, from
       the learner's LSTM state before the first (:meth:`~sb3_a2d.RecurrentA2D.divergence_on_buffer`).

    A gradient reaches the step that should store something only from a step of the same sequence: ``batch_size``
    bounds the span the learner can learn to remember across, as in ``RecurrentPPO``. ``predict(observation, state,
    episode_start)`` has ``RecurrentPPO``'s signature; ``save_trainee`` writes an sb3-contrib recurrent policy that
    runs on the deployable keys alone.

    :param policy: The policy model to use (``"MultiInputLstmPolicy"``, i.e.
        :class:`~sb3_a2d.common.recurrent.policies.RecurrentA2DPolicy`); the LSTM's arguments (``lstm_hidden_size``,
        ...) go in ``policy_kwargs["trainee_kwargs"]``
    :param env: The environment to learn from (if registered in Gym, can be str); its observations must be a Dict
    :param kwargs: The arguments of :class:`~sb3_a2d.GPO` (``variant``, ``inner_clip_range``, ``learner_rl_coef``,
        ...) and those of :class:`~sb3_a2d.A2D` and :class:`~sb3_a2d.A2DAlgorithm` that GPO takes
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputLstmPolicy": MultiInputLstmPolicy}
    refused_arguments: ClassVar[dict[str, str]] = {**GPO.refused_arguments, **_REFUSED}
    policy: RecurrentA2DPolicy
    rollout_buffer: RecurrentA2DRolloutBuffer
    imitation_buffer: SequenceImitationBuffer
    trainee: RecurrentActorCriticPolicy

    # Declared for its policy type: the other arguments are GPO's (forwarded as kwargs)
    def __init__(
        self,
        policy: str | type[RecurrentA2DPolicy],
        env: GymEnv | str,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, _init_setup_model=_init_setup_model, **kwargs)

    # ----- step 2: GPO's update over the rollout's sequences -----

    def refine_expert(self) -> None:
        """Step 2: GPO's minibatch steps of the guider and the learner over the rollout's sequences
        (:meth:`update_expert`, on :meth:`rollout_minibatches`). Unlike RecurrentA2D's step 2, no value fit follows:
        the guider's value function gives the advantages, and the learner's is not fitted."""
        A2DAlgorithm.refine_expert(self)

    def rollout_minibatches(self) -> Iterator[GPOMinibatch]:
        """One pass over the rollout in minibatches of ``batch_size`` consecutive transitions (of a random rotation
        of the rollout's rows, env after env), cut into sequences at episode starts and where the env changes, as
        ``RecurrentPPO`` samples them; each becomes GPO's minibatch of its real steps (:meth:`sequence_minibatch`),
        the learner run when the minibatch is reached."""
        for batch in self.rollout_buffer.get_sequences(self.batch_size):
            yield self.sequence_minibatch(batch)

    def sequence_minibatch(self, batch: RolloutSequenceSamples) -> GPOMinibatch:
        """GPO's minibatch from a minibatch of the rollout's sequences: the learner's LSTM runs along each sequence
        from the state stored at its first step (zero at an episode's first step, so it needs no reset), then the
        padding is left out, so that every mean of GPO's losses is over the real steps. The LSTM's pass is
        sb3-contrib's ``RecurrentActorCriticPolicy.get_distribution`` (MIT), stopping at the distribution's
        parameters, which the losses take.

        :param batch: Padded sequences, from ``rollout_buffer.get_sequences``
        :return: The real steps, the learner's distribution parameters on them differentiable in its actor
        """
        trainee = self.trainee
        features = BaseModel.extract_features(
            trainee, self.policy.trainee_observation(batch.observations), trainee.pi_features_extractor
        )
        no_resets = th.zeros(len(batch.mask), device=self.device)  # each sequence lies within one episode
        states = (batch.lstm_states.pi[0], batch.lstm_states.pi[1])
        latent_pi, _ = trainee._process_sequence(features, states, no_resets, trainee.lstm_actor)
        learner_params = action_distribution_params(trainee, trainee.mlp_extractor.forward_actor(latent_pi))
        real = batch.mask > 0
        actions = batch.actions[real]
        if isinstance(self.action_space, spaces.Discrete):
            actions = actions.long().flatten()
        return GPOMinibatch(
            observations={key: obs[real] for key, obs in batch.observations.items()},
            learner_params=learner_params[real],
            actions=actions,
            behavior_log_prob=batch.expert_log_prob[real],
            advantages=batch.advantages[real],
            returns=batch.returns[real],
        )

    def expert_policy_loss(self, batch: A2DRolloutBufferSamples, log_prob: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """Not defined for single steps: the learner's probability of an action, which GPO-Clip's ratio reads, depends
        on its LSTM state. The guider's surrogate on a minibatch of sequences is
        ``minibatch_losses(sequence_minibatch(batch))[0].guider_surrogate``.

        :raises NotImplementedError: always
        """
        raise NotImplementedError(
            "RecurrentGPO.expert_policy_loss: the learner's log-probability at a single step depends on its LSTM "
            "state, which shuffled steps do not carry. Take a minibatch of sequences from "
            "model.rollout_buffer.get_sequences(batch_size) and read "
            "model.minibatch_losses(model.sequence_minibatch(batch))[0].guider_surrogate."
        )

    # ----- distributions -----

    def learner_distribution(
        self,
        observation: PyTorchObs,
        lstm_states: tuple[th.Tensor, th.Tensor] | None = None,
        episode_starts: th.Tensor | None = None,
    ) -> Distribution:
        """pi(. | b) at one step of each of ``n`` timelines, on a (full or learner-only) tensor observation of ``n``
        rows.

        :param observation: The observations, ``n`` rows of each key
        :param lstm_states: The learner's actor LSTM state before the step, ``(hidden, cell)``, each
            ``(n_lstm_layers, n, lstm_hidden_size)``; None: zero, as at an episode's first step
        :param episode_starts: ``(n,)``, 1 where the step starts an episode (the state is then reset); None: no reset
        """
        learner_obs = self.policy.trainee_observation(observation)
        n_rows = len(next(iter(learner_obs.values())))
        lstm = self.trainee.lstm_actor
        if lstm_states is None:
            zeros = th.zeros(lstm.num_layers, n_rows, lstm.hidden_size, device=self.device)
            lstm_states = (zeros, zeros.clone())
        if episode_starts is None:
            episode_starts = th.zeros(n_rows, device=self.device)
        distribution, _ = self.trainee.get_distribution(learner_obs, lstm_states, episode_starts)  # type: ignore[arg-type]
        return distribution
