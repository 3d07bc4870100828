"""A2D with a recurrent trainee: the expert reads the Markov state, the trainee an LSTM's belief over its history."""

from collections.abc import Iterator
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from sb3_contrib.common.recurrent.type_aliases import RNNStates
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, PyTorchObs

from sb3_a2d.a2d.a2d import A2D
from sb3_a2d.common.asymmetric.buffers import A2DRolloutBuffer
from sb3_a2d.common.asymmetric.policies import action_kl
from sb3_a2d.common.data_checks import check_finite_parameters
from sb3_a2d.common.recurrent.buffers import RecurrentA2DRolloutBuffer, SequenceImitationBuffer
from sb3_a2d.common.recurrent.policies import (
    RecurrentA2DPolicy,
    actor_latents_along,
    recurrent_constructor_parameters,
    recurrent_latent_and_value,
)
from sb3_a2d.common.recurrent.type_aliases import ImitationSequenceSamples
from sb3_a2d.common.save_util import save_atomically
from sb3_a2d.common.validation import (
    Rule,
    positive_int,
)
from sb3_a2d.recurrent_a2d.policies import MultiInputLstmPolicy


class RecurrentA2D(A2D):
    """A2D (:class:`~sb3_a2d.A2D`: paper Algorithm 1, the expert updated by PPO's clipped surrogate) with a
    recurrent trainee, for POMDPs in which one observation is not enough: the trainee pi_psi(a | b) is an
    sb3-contrib LSTM policy (``RecurrentMultiInputActorCriticPolicy``), whose state is the belief b over its history;
    the expert pi_theta(a | s) stays feed-forward on the privileged state, which is Markov.

    What changes from :class:`~sb3_a2d.A2D`:

    - the rollout carries the trainee's LSTM states, reset at episode starts, as ``RecurrentPPO``'s does, and
      stores them with each step;
    - the trainee's value function V_psi(b) is recurrent too: it is fitted after the expert's update, over the
      rollout cut into sequences (``n_epochs`` passes of ``batch_size`` consecutive transitions, as
      ``RecurrentPPO`` samples);
    - the imitation buffer D keeps each env's steps in time order, with their episode starts and the trainee's LSTM
      state before each step (:class:`~sb3_a2d.common.recurrent.buffers.SequenceImitationBuffer`). The projection
      runs the LSTM through sequences of at most ``imitation_sequence_length`` steps that never cross an episode
      boundary (truncated backpropagation through time), each starting from its stored state, with the expert's
      labels at every step;
    - F(psi) is measured along D's timelines whole, which also refreshes the stored states with the current
      trainee's, so the next projection starts its sequences from them;
    - ``predict(observation, state, episode_start)`` has ``RecurrentPPO``'s signature, and ``save_trainee`` writes an
      sb3-contrib recurrent policy that runs on the deployable keys alone.

    ``use_q`` is not supported (a Q function of the belief would be recurrent too).

    :param policy: The policy model to use (``"MultiInputLstmPolicy"``, i.e.
        :class:`~sb3_a2d.common.recurrent.policies.RecurrentA2DPolicy`); the LSTM's arguments (``lstm_hidden_size``,
        ...) go in ``policy_kwargs["trainee_kwargs"]``
    :param env: The environment to learn from (if registered in Gym, can be str); its observations must be a Dict
    :param imitation_sequence_length: The longest sequence the projection backpropagates through; the trainee can
        learn to remember across at most this many steps (beyond them its stored state carries the memory, but no
        gradient reaches the step that should have stored it)
    :param imitation_batch_size: Observations per minibatch of the projection (before padding): minibatches hold
        ``imitation_batch_size // imitation_sequence_length`` sequences, so the default is larger than A2D's
    :param kwargs: The arguments of :class:`~sb3_a2d.A2D` (``use_q`` must stay False)
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputLstmPolicy": MultiInputLstmPolicy}
    argument_rules: ClassVar[tuple[Rule, ...]] = (
        *A2D.argument_rules,
        positive_int("imitation_sequence_length", "the longest sequence of the projection"),
    )
    recurrent_trainee: ClassVar[bool] = True
    policy: RecurrentA2DPolicy  # type: ignore[assignment]
    rollout_buffer: RecurrentA2DRolloutBuffer
    imitation_buffer: SequenceImitationBuffer  # type: ignore[assignment]
    trainee: RecurrentActorCriticPolicy

    def __init__(
        self,
        policy: str | type[RecurrentA2DPolicy],
        env: GymEnv | str,
        imitation_sequence_length: int = 32,
        imitation_batch_size: int = 256,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, imitation_batch_size=imitation_batch_size, _init_setup_model=False, **kwargs)
        self.imitation_sequence_length = imitation_sequence_length
        self._last_lstm_states: RNNStates | None = None
        if _init_setup_model:
            self._setup_model()

    def _validate(self) -> None:
        super()._validate()
        if self.use_q:
            raise ValueError(
                "RecurrentA2D does not support use_q=True: the trainee's Q function would have to be recurrent as "
                "its value function is. Pass use_q=False (GAE advantages), or use sb3_a2d.A2D with a feed-forward "
                "trainee (and frame stacking) for Q-based advantages."
            )

    def _setup_model(self) -> None:
        super()._setup_model()
        lstm = self.trainee.lstm_actor
        zeros = th.zeros(lstm.num_layers, self.n_envs, lstm.hidden_size, device=self.device)
        self._last_lstm_states = RNNStates((zeros, zeros.clone()), (zeros.clone(), zeros.clone()))

    def _build_buffers(self, stored_space: spaces.Dict) -> None:
        lstm = self.trainee.lstm_actor
        self.rollout_buffer = RecurrentA2DRolloutBuffer(
            self.n_steps,
            stored_space,
            self.action_space,
            (self.n_steps, lstm.num_layers, self.n_envs, lstm.hidden_size),
            self.device,
            self.gae_lambda,
            self.gamma,
            self.n_envs,
        )
        self.imitation_buffer = SequenceImitationBuffer(
            self.imitation_buffer_size, stored_space, self.n_envs, (lstm.num_layers, lstm.hidden_size), self.device
        )

    # ----- step 1: gather under the mixture, carrying the trainee's LSTM states -----

    def _act_under_mixture(self, obs: PyTorchObs) -> tuple[th.Tensor, dict[str, Any]]:
        lstm_states = self._last_lstm_states  # before the step: what the rollout buffer stores
        actions, step = super()._act_under_mixture(obs)
        step["lstm_states"] = lstm_states
        return actions, step

    def _trainee_latent_and_value(self, trainee_obs: PyTorchObs) -> tuple[th.Tensor, th.Tensor, None]:
        assert self._last_lstm_states is not None
        episode_starts = th.as_tensor(self._last_episode_starts, dtype=th.float32, device=self.device)
        latent_pi, values, self._last_lstm_states = recurrent_latent_and_value(
            self.trainee, trainee_obs, self._last_lstm_states, episode_starts
        )
        return latent_pi, values, None  # the value fit runs the LSTM again over sequences: no features stored

    def _trainee_value(
        self, trainee_obs: PyTorchObs, vf_states: tuple[th.Tensor, ...], starts: np.ndarray
    ) -> th.Tensor:
        episode_starts = th.as_tensor(starts, dtype=th.float32, device=self.device)
        return self.trainee.predict_values(trainee_obs, vf_states, episode_starts).flatten()  # type: ignore[arg-type]

    def _recurrent_mixture_value(
        self, obs: PyTorchObs, vf_states: tuple[th.Tensor, ...], starts: np.ndarray
    ) -> th.Tensor:
        """V_beta = beta V_theta(s) + (1 - beta) V_psi(b), the trainee's value from its LSTM states ``vf_states``."""
        expert_value = self.expert.predict_values(self.policy.expert_observation(obs)).flatten()
        trainee_value = self._trainee_value(self.policy.trainee_observation(obs), vf_states, starts)
        return self.beta * expert_value + (1.0 - self.beta) * trainee_value

    def _terminal_value(self, terminal_obs: PyTorchObs, env_index: int) -> float:
        # The episode goes on from the state after this step (as RecurrentPPO bootstraps a truncation)
        assert self._last_lstm_states is not None
        vf_states = tuple(state[:, env_index : env_index + 1, :].contiguous() for state in self._last_lstm_states.vf)
        return self._recurrent_mixture_value(terminal_obs, vf_states, np.zeros(1))[0].item()

    def _last_mixture_values(self, obs: PyTorchObs, dones: np.ndarray) -> th.Tensor:
        assert self._last_lstm_states is not None
        return self._recurrent_mixture_value(obs, self._last_lstm_states.vf, dones)

    def _add_to_imitation_buffer(self, rollout_buffer: A2DRolloutBuffer) -> None:
        assert isinstance(rollout_buffer, RecurrentA2DRolloutBuffer)
        self.imitation_buffer.add(
            rollout_buffer.observations,
            rollout_buffer.episode_starts,
            (rollout_buffer.hidden_states_pi, rollout_buffer.cell_states_pi),
        )

    # ----- step 2: refine the expert, then fit the recurrent value function -----

    def refine_expert(self) -> None:
        """Step 2 as :meth:`A2D.refine_expert <sb3_a2d.A2D.refine_expert>`, then :meth:`fit_trainee_value`: the
        trainee's value function needs sequences, not the expert's shuffled single steps."""
        super().refine_expert()
        self.fit_trainee_value()

    def fit_trainee_value(self) -> None:
        """``n_epochs`` passes of V_psi(b) over the rollout's sequences (minibatches of ``batch_size`` consecutive
        transitions), regressed on the same GAE returns as the expert's value function
        (:meth:`~sb3_a2d.common.value_fit.TraineeValueFit.fit_over_sequences`)."""
        self.trainee_value_fit.fit_over_sequences(self.n_epochs)

    # ----- step 3: project the trainee over sequences -----

    def expert_labels(self, batch_size: int = 256) -> None:
        """None: each minibatch of sequences labels its own steps (:meth:`imitation_loss`)."""
        return None

    def _imitation_batches(self, expert_labels: th.Tensor | None = None) -> Iterator[ImitationSequenceSamples]:
        """One pass over D's sequences of at most ``imitation_sequence_length`` steps, never across an episode start,
        ``imitation_batch_size // imitation_sequence_length`` sequences per minibatch (``expert_labels``: unused)."""
        return self.imitation_buffer.get(self.imitation_batch_size, self.imitation_sequence_length)

    def imitation_loss(self, batch: ImitationSequenceSamples) -> th.Tensor:
        """F over every step of a minibatch of sequences: the LSTM runs from each sequence's stored state, the
        expert's labels are recomputed now and detached; the padding is left out."""
        with th.no_grad():
            expert_distribution = self.policy.expert_distribution(batch.observations)
        trainee_obs = self.policy.trainee_observation(batch.observations)
        no_resets = th.zeros_like(batch.mask)  # sequences never cross an episode start
        trainee_distribution, _ = self.trainee.get_distribution(trainee_obs, batch.lstm_states, no_resets)  # type: ignore[arg-type]
        kl = action_kl(expert_distribution, trainee_distribution)
        return th.sum(batch.mask * kl) / th.sum(batch.mask)

    def divergence_on_buffer(self, batch_size: int = 256, expert_labels: th.Tensor | None = None) -> float:
        """F(psi) along D's timelines, each run whole through the trainee's LSTM from its oldest stored state (reset
        at episode starts); the LSTM states met on the way replace the stored ones.

        :param batch_size: Unused: each timeline runs in one pass
        :param expert_labels: Unused: the expert labels the timelines now
        """
        if self.imitation_buffer.size() == 0:
            return float("nan")
        self.policy.set_training_mode(False)
        observations, episode_starts, lstm_states = self.imitation_buffer.timelines()
        with th.no_grad():
            latent_pi, states = actor_latents_along(
                self.trainee, self.policy.trainee_observation(observations), episode_starts, lstm_states
            )
            trainee_distribution = self.trainee._get_action_dist_from_latent(latent_pi)
            flat = {key: obs.flatten(0, 1) for key, obs in observations.items()}
            kl = action_kl(self.policy.expert_distribution(flat), trainee_distribution)
        self.imitation_buffer.set_lstm_states(*states)
        return kl.mean().item()

    def save_trainee(self, path: str) -> None:
        """Write the trainee as a plain sb3-contrib recurrent policy file, to deploy on the trainee's keys alone.

        ``type(model.trainee).load(path)`` (e.g. ``RecurrentMultiInputActorCriticPolicy.load``) returns a policy whose
        observation space holds only the trainee keys; its ``predict({"view": ...}, state, episode_start)`` equals
        ``model.predict(full_observation, state, episode_start)``. The file is what ``policy.save`` writes, with the
        LSTM's arguments added (:func:`~sb3_a2d.common.recurrent.policies.recurrent_constructor_parameters`). It is
        written beside ``path`` and renamed over it, so a failed save leaves the previous file whole.
        """
        check_finite_parameters(type(self).__name__, {"trainee": self.trainee}, "save_trainee")
        state = {"state_dict": self.trainee.state_dict(), "data": recurrent_constructor_parameters(self.trainee)}
        save_atomically(lambda target: th.save(state, target), path)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_last_lstm_states"]
