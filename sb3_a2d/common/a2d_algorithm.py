"""The part of A2D that does not depend on how the expert is updated (Warrington et al., "Robust Asymmetric
Learning in POMDPs", ICML 2021), read as the paper's Algorithm 1: the arguments, the set-up, the three steps of an
iteration and the loop.

What the steps are made of lives beside it, a mixin a job: the rollout under the mixture pi_beta, its buffers and
beta's schedule (:mod:`sb3_a2d.common.mixture_rollout`), the terms of the expert's update
(:mod:`sb3_a2d.common.expert_gradient`), the projection's loss and divergence (:mod:`sb3_a2d.common.projection`) and
the logs (:mod:`sb3_a2d.common.logs`); so does what is not the algorithm: the arguments' handling
(:mod:`sb3_a2d.common.arguments`), saving, loading and deployment (:mod:`sb3_a2d.common.save_load`), the trainee's
value fit (:mod:`sb3_a2d.common.value_fit`) and the checks of the data the networks read
(:mod:`sb3_a2d.common.data_checks`).

:class:`sb3_a2d.A2D` updates the expert with PPO's clipped surrogate, :class:`sb3_a2d.A2DTRPO` with a TRPO step;
:class:`sb3_a2d.RecurrentA2D` is ``A2D`` with an LSTM trainee, through the rollout's named steps that it overrides.
"""

from collections import deque
from collections.abc import Callable, Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from stable_baselines3.common.policies import ActorCriticPolicy, BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecEnv

from sb3_a2d.common.arguments import A2DArguments
from sb3_a2d.common.asymmetric.buffers import A2DRolloutBuffer, ImitationBuffer
from sb3_a2d.common.asymmetric.keys import DEFAULT_EXPERT_KEYS, DEFAULT_TRAINEE_KEYS, sub_space
from sb3_a2d.common.asymmetric.policies import A2DPolicy, actor_parameters
from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples
from sb3_a2d.common.data_checks import (
    check_env_sub_spaces,
    check_finite_parameters,
    check_finite_rollout,
    check_finite_terminal_observations,
)
from sb3_a2d.common.expert_gradient import ExpertGradient
from sb3_a2d.common.logs import A2DLogs

# Importable from here as well: callers and tests import BETA_EPSILON and mixture_log_prob from this module
from sb3_a2d.common.mixture_rollout import BETA_EPSILON, MixtureRollout, mixture_log_prob  # noqa: F401
from sb3_a2d.common.projection import TraineeProjection
from sb3_a2d.common.save_load import A2DSaveLoad, constructor_kwargs
from sb3_a2d.common.validation import (
    A2D_RULES,
    Rule,
    checked_schedule,
    flag,
    key_tuple,
    optional_key_tuple,
)
from sb3_a2d.common.value_fit import TraineeValueFit


class A2DAlgorithm(
    MixtureRollout, ExpertGradient, TraineeProjection, A2DLogs, A2DArguments, A2DSaveLoad, OnPolicyAlgorithm
):
    """Adaptive Asymmetric DAgger (A2D), paper Algorithm 1, without its expert update (base class of
    :class:`~sb3_a2d.A2D`, the PPO update, and :class:`~sb3_a2d.A2DTRPO`, the TRPO update).

    An expert pi_theta(a | s) that reads privileged keys of a Dict observation (``expert_keys``, e.g. the true
    state) is trained, with an importance-weighted policy gradient, to maximise the return of a trainee
    pi_psi(a | b) that reads only deployable keys (``trainee_keys``, e.g. an image), while the trainee imitates it.
    Each iteration (:meth:`train`) runs three steps:

    1. :meth:`gather_under_mixture`: ``n_steps`` steps per env under pi_beta = beta pi_theta + (1 - beta) pi_psi;
       GAE on V_beta = beta V_theta(s) + (1 - beta) V_psi(b); observations join the imitation buffer D;
    2. :meth:`refine_expert`: the A2D gradient, eq. ``a2d_update``,
       E[pi_theta(a|s) / pi_beta(a|s,b) * A * grad log pi_theta(a|s)], through the subclass's
       :meth:`update_expert`; both value functions regress on the same returns, each on its own keys;
    3. :meth:`project_trainee`: minimise the divergence F = KL(pi_theta(.|s) || pi_psi(.|b)) over D (the AIL step).

    Then beta is multiplied by ``beta_decay`` (and set to 0 below 1e-3).
    ``beta=1.0, beta_decay=1.0, expert_divergence_coef=0.0, expert_reads_trainee_keys=False`` is plain RL of the
    expert in the MDP (the paper's RL (MDP)): importance weights of exactly 1 and GAE on V_theta, so that
    :class:`~sb3_a2d.A2D`'s update on a rollout is SB3's PPO update on the same batch, up to the advantages' std
    floor (``relative_advantage_std_floor``, which binds only once the returns are nearly constant; 0 is PPO's
    normalization). With ``expert_reads_trainee_keys=True`` (the default) the expert also reads the trainee's keys,
    through per-key layers that its actor and value function share: not PPO's network on the privileged keys.
    With ``expert_divergence_coef`` > 0 the expert is also pulled to the trainee.
    ``train_expert=False, expert=...`` is the AIL baseline: asymmetric DAgger with a frozen expert, beta = 1 for
    the first iteration and 0 after.

    Acting (``predict``) uses the trainee, which needs only the trainee's keys; ``save_trainee`` exports it as a
    plain SB3 policy. The imitation buffer D is not saved: after ``load`` it refills from new rollouts.

    :param policy: The policy model to use (``"MultiInputPolicy"``, i.e. :class:`A2DPolicy`)
    :param env: The environment to learn from (if registered in Gym, can be str); its observations must be a Dict
    :param expert_keys: Privileged observation keys the expert reads (e.g. the simulator's state)
    :param trainee_keys: Observation keys the trainee reads (what is available at deployment)
    :param privileged_keys: Keys the trainee must never read; defaults to the expert keys
    :param expert_reads_trainee_keys: Whether the expert also reads the trainee's keys, pi_theta(a | s, b). Then
        every policy the trainee can represent is one the expert can represent, and the expert learns on the
        trainee's view of the world (an egocentric view, say) as well as on the privileged state: an expert on the
        privileged keys alone learns no faster than RL on those keys, which can be far slower than RL on the
        deployable view. ``False`` is the paper's expert pi_theta(a | s); it saves the expert a features extractor
        for the trainee's keys where the state already holds everything they show
    :param beta: Initial mixing coefficient: the probability that the expert acts at each step; or a callable
        ``iteration -> beta`` (iteration counted from 0; each value is checked to lie in [0, 1], the first one
        before the first rollout)
    :param beta_decay: beta is multiplied by this after every iteration (ignored for a callable ``beta``)
    :param train_expert: Whether to refine the expert (``False``: AIL with a frozen expert, which needs ``expert``)
    :param expert: A pretrained expert: an ``ActorCriticPolicy`` on the expert keys, or the path of a saved model
        (A2D, A2DTRPO, or an SB3 on-policy model on a Dict space of the expert keys)
    :param use_q: Also learn the trainee's Q(b, a) and use Q(b, a) - V(b) as the expert's advantage
    :param imitation_buffer_size: Capacity of the imitation buffer D (FIFO of observations)
    :param imitation_epochs: Passes over D per iteration in the projection step
    :param imitation_batch_size: Minibatch size of the projection step
    :param imitation_learning_rate: Learning rate of the trainee's imitation optimizer
    :param trainee_value_trains_extractor: Whether the trainee's value loss also trains the features extractor
        that its actor shares (SB3's ``share_features_extractor=True``). ``False``: the extractor is the actor's,
        shaped by the projection alone, and the value head reads its features, stored by the rollout. The value
        fit then does not run the extractor (with a CNN, most of its cost), and its gradients cannot pull the
        features away from what imitating the expert needs. Where the extractor has no parameters (vector observations)
        or the value function has its own (``share_features_extractor=False``), it changes nothing
    :param learning_rate: Learning rate of the expert (policy and value) and of the trainee's value function
    :param n_steps: Number of steps per environment per iteration
    :param batch_size: Minibatch size of the value function updates (and, for A2D, of the PPO update)
    :param gamma: Discount factor
    :param gae_lambda: GAE lambda; lower values reduce the bias of the asymmetric gradient (paper appendix)
    :param normalize_advantage: Whether to normalize the advantages (before importance weighting)
    :param relative_advantage_std_floor: Lower bound of the standard deviation used to normalize advantages, as a
        fraction of the largest standard deviation of the returns seen in a rollout so far: once the returns are
        nearly constant, normalizing by a tiny std blows noise up into full-size policy steps. Relative, so that
        it means the same whatever the scale of the reward (until the first non-constant returns it is 0, and
        advantages are normalized as PPO normalizes them)
    :param max_importance_weight: If set, truncate the importance weights pi_theta_old / pi_beta at this value
    :param expert_divergence_coef: Weight of the divergence F = KL(pi_theta(.|s) || pi_psi(.|b)) on the rollout in
        the expert's loss; 0 is the paper's update. GAE advantages carry what the expert knows of the hidden state
        (paper appendix, "Estimating the Q Function"), so the expert can drift to behaviour that the trainee cannot
        represent, and the trainee's average of it fails (Frozen Lake: crossing the ice where the expert knows it
        holds). This term keeps the expert where the trainee can follow it. F is in nats and the advantages are
        normalized, so its weight does not depend on the reward's scale. ``"auto"`` (or ``"auto_<initial>"``, as
        SAC's ``ent_coef``) adapts the weight after every projection with PPO's adaptive KL penalty rule
        (Schulman et al. 2017): doubled while F is above 1.5 x ``target_divergence``, halved while it is below
        ``target_divergence`` / 1.5, within [0.01, 10]. How much weight an env needs is not known in advance: where
        the trainee can follow the expert, F stays small and the term fades, so it does not hold back an expert
        that the trainee is about to catch up with; where the expert learns what the trainee cannot copy, F grows
        and the term with it
    :param target_divergence: The F, in nats, that ``expert_divergence_coef="auto"`` keeps the pair near (unused
        with a fixed weight)
    :param ent_coef: Entropy coefficient of the expert: a float, a schedule of the remaining progress (1 to 0),
        or ``"lin_<value>"`` for a linear decay from ``<value>`` to 0 over the ``learn`` call (exploration early,
        a sharp policy at the end: the stochastic trainee is what gets evaluated)
    :param vf_coef: Value function coefficient in the expert's loss (the subclass says whether it has one)
    :param max_grad_norm: Maximum gradient norm of every gradient step
    :param q_learning_rate: Learning rate of the trainee's Q function (``use_q=True``)
    :param check_finite: Check every observation and reward as it arrives from the env, and raise at the first
        NaN or infinity, naming the key (or the reward), the env index and the step: unchecked, a non-finite input
        crashes deep in torch or turns the parameters into NaN. ``False`` skips the check (a little faster)
    :param use_sde: Not supported; must be False
    :param sde_sample_freq: Unused (gSDE is not supported)
    :param stats_window_size: Window size for the rollout logging
    :param tensorboard_log: The log location for tensorboard (if None, no logging)
    :param policy_kwargs: Arguments of :class:`A2DPolicy`: ``expert_kwargs`` and ``trainee_kwargs`` for each
        policy, other keys (``net_arch``, ...) shared by both
    :param verbose: Verbosity level: 0 no output, 1 info, 2 debug
    :param seed: Seed for the pseudo random generators
    :param device: Device (cpu, cuda, ...) on which the code should be run
    :param _init_setup_model: Whether or not to build the network at the creation of the instance
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": A2DPolicy}
    #: The rules of the arguments (:mod:`sb3_a2d.common.validation`), applied by ``_setup_model``; subclasses add
    #: those of their own arguments
    argument_rules: ClassVar[tuple[Rule, ...]] = A2D_RULES
    #: Whether the trainee is recurrent (an sb3-contrib ``RecurrentActorCriticPolicy``): its rollout, value fit and
    #: projection then run over sequences, which :class:`~sb3_a2d.RecurrentA2D` implements
    recurrent_trainee: ClassVar[bool] = False
    # Not an ActorCriticPolicy, as OnPolicyAlgorithm types it: two of them, one per set of keys
    policy: A2DPolicy  # type: ignore[assignment]
    rollout_buffer: A2DRolloutBuffer
    imitation_buffer: ImitationBuffer
    expert: ActorCriticPolicy
    trainee: ActorCriticPolicy

    def __init__(
        self,
        policy: str | type[A2DPolicy],
        env: GymEnv | str,
        expert_keys: Sequence[str] = DEFAULT_EXPERT_KEYS,
        trainee_keys: Sequence[str] = DEFAULT_TRAINEE_KEYS,
        privileged_keys: Sequence[str] | None = None,
        expert_reads_trainee_keys: bool = True,
        beta: float | Callable[[int], float] = 1.0,
        beta_decay: float = 0.8,
        train_expert: bool = True,
        expert: str | ActorCriticPolicy | None = None,
        use_q: bool = False,
        imitation_buffer_size: int = 5000,
        imitation_epochs: int = 2,
        imitation_batch_size: int = 64,
        imitation_learning_rate: float = 3e-4,
        trainee_value_trains_extractor: bool = False,
        learning_rate: float | Schedule = 3e-4,
        n_steps: int = 2048,
        batch_size: int = 64,
        gamma: float = 0.99,
        gae_lambda: float = 0.95,
        normalize_advantage: bool = True,
        relative_advantage_std_floor: float = 0.02,
        max_importance_weight: float | None = 10.0,
        expert_divergence_coef: float | str = 0.0,
        target_divergence: float = 0.05,
        ent_coef: float | str | Schedule = 0.0,
        vf_coef: float = 0.5,
        max_grad_norm: float = 0.5,
        q_learning_rate: float = 3e-4,
        check_finite: bool = True,
        use_sde: bool = False,
        sde_sample_freq: int = -1,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        flag("use_sde").check(use_sde, type(self).__name__)
        if use_sde:
            raise ValueError(f"{type(self).__name__} does not support gSDE (use_sde=True): pass use_sde=False.")
        check_env_sub_spaces(env, type(self).__name__)
        super().__init__(
            policy,  # type: ignore[arg-type]
            env,
            learning_rate=learning_rate,
            n_steps=n_steps,
            gamma=gamma,
            gae_lambda=gae_lambda,
            ent_coef=ent_coef,  # type: ignore[arg-type]
            vf_coef=vf_coef,
            max_grad_norm=max_grad_norm,
            use_sde=False,
            sde_sample_freq=sde_sample_freq,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            device=device,
            seed=seed,
            _init_setup_model=False,
        )
        owner = type(self).__name__
        self.expert_keys = key_tuple("expert_keys", expert_keys, owner)
        self.trainee_keys = key_tuple("trainee_keys", trainee_keys, owner)
        self.privileged_keys = optional_key_tuple("privileged_keys", privileged_keys, owner)
        self.expert_reads_trainee_keys = expert_reads_trainee_keys
        # A callable beta becomes beta_schedule in _setup_model, which checks its first value before any rollout
        self.beta_schedule: Callable[[int], float] | None = None
        self.beta: float = beta  # type: ignore[assignment]
        self.beta_decay = beta_decay
        self.train_expert = train_expert
        self.use_q = use_q
        self.imitation_buffer_size = imitation_buffer_size
        self.imitation_epochs = imitation_epochs
        self.imitation_batch_size = imitation_batch_size
        self.imitation_learning_rate = imitation_learning_rate
        self.trainee_value_trains_extractor = trainee_value_trains_extractor
        self.batch_size = batch_size
        self.normalize_advantage = normalize_advantage
        self.relative_advantage_std_floor = relative_advantage_std_floor
        #: The largest standard deviation of the returns of a rollout so far (the scale of the advantage floor)
        self.return_scale = 0.0
        self.max_importance_weight = max_importance_weight
        self.expert_divergence_coef = expert_divergence_coef
        self.target_divergence = target_divergence
        #: The divergence term's weight now: ``expert_divergence_coef``, or its adapted value when that is "auto"
        #: (set by ``_setup_model``, NaN until then; a loaded model keeps the value it was saved with)
        self.divergence_coef = float("nan")
        self.q_learning_rate = q_learning_rate
        self.check_finite = check_finite
        #: F(psi), the divergence over the imitation buffer D after the last projection (NaN before the first)
        self.divergence = float("nan")
        self._n_iterations = 0
        #: The episodes (SB3's Monitor infos) that the trainee acted in alone, the last ``stats_window_size``
        self.trainee_ep_info_buffer: deque[dict[str, Any]] = deque(maxlen=stats_window_size)
        self._episode_max_beta = np.ones(0)

        #: Loaded into the expert by ``_setup_model`` (the subclass calls it once its own arguments are set)
        self._pretrained_expert: ActorCriticPolicy | None = None
        if not train_expert and expert is None:
            # The expert would be the random initial one, frozen: the trainee would imitate noise
            raise ValueError(
                f"{owner}: train_expert=False needs expert=...: without it the expert is a random, frozen network "
                "and the trainee imitates noise. Pass expert=<a policy or the path of a saved model> (the AIL "
                "baseline), or train_expert=True."
            )
        if expert is not None:
            self._check_keys()  # the expert keys must exist before the expert's space can be checked
            self._pretrained_expert = self._load_expert(expert)
            self.policy_kwargs = {
                **self.policy_kwargs,
                "expert_class": type(self._pretrained_expert),
                "expert_kwargs": constructor_kwargs(self._pretrained_expert),
            }

    # ----- set-up -----

    def _setup_model(self) -> None:
        self._resolve_arguments()
        self._validate()
        if self.env is not None:
            self._warn_batch_size()  # after the checks: batch_size is a positive integer now
        self._log_keys()
        # Every value of a learning-rate schedule is checked when it is read, not only the first
        self.lr_schedule = checked_schedule(self.learning_rate, self._rule("learning_rate"), type(self).__name__)
        self.set_random_seed(self.seed)
        assert isinstance(self.observation_space, spaces.Dict)

        keys = self.network_keys
        self.policy = self.policy_class(  # type: ignore[assignment]
            self.observation_space,
            self.action_space,
            self.lr_schedule,
            keys=keys,
            use_q=self.use_q,
            **self.policy_kwargs,
        )
        self.policy = self.policy.to(self.device)
        self.expert = self.policy.expert
        self.trainee = self.policy.trainee

        self._check_policy_classes()
        self.trainee_value_fit = TraineeValueFit(self)
        # Only the keys that some network reads are stored
        self._build_buffers(sub_space(self.observation_space, keys.all_keys))
        # The projection step has its own optimizer: it moves only the parameters of the trainee's actor
        self.imitation_optimizer = self.trainee.optimizer_class(  # type: ignore[call-arg]
            actor_parameters(self.trainee), lr=self.imitation_learning_rate, **self.trainee.optimizer_kwargs
        )
        if self.use_q:
            assert self.policy.trainee_q is not None
            self.q_optimizer = th.optim.Adam(self.policy.trainee_q.parameters(), lr=self.q_learning_rate)
        if self._pretrained_expert is not None:
            self.expert.load_state_dict(self._pretrained_expert.state_dict())
            self._pretrained_expert = None

    # ----- step 1: gather under the mixture -----

    def gather_under_mixture(
        self, env: VecEnv, callback: BaseCallback, rollout_buffer: A2DRolloutBuffer, n_rollout_steps: int
    ) -> bool:
        """Step 1 (Algorithm 1, lines 7-10): roll out pi_beta, run GAE on V_beta, and append the observations to D.

        Per env and per step the expert acts with probability beta, the trainee otherwise; both policies' log
        probabilities and values, and the trainee's action distribution, are stored. Timeouts bootstrap with
        V_beta of the terminal observation.

        :return: False if a callback stopped the rollout
        """
        assert self._last_obs is not None, "No previous observation was provided"
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        used_keys = self.policy.keys.all_keys
        if self.check_finite:
            # The first observation of the rollout (the reset's, the first time) has not been checked yet
            self._check_finite(self._last_obs, None)  # type: ignore[arg-type]

        for _ in range(n_rollout_steps):
            with th.no_grad():
                # Keys that no network reads (e.g. an unused image) are not converted
                obs_tensor = obs_as_tensor({key: self._last_obs[key] for key in used_keys}, self.device)  # type: ignore[index]
                action_tensor, step = self._act_under_mixture(obs_tensor)
            actions = action_tensor.cpu().numpy()
            clipped_actions = actions
            if isinstance(self.action_space, spaces.Box):
                clipped_actions = np.clip(actions, self.action_space.low, self.action_space.high)

            new_obs, rewards, dones, infos = env.step(clipped_actions)
            self.num_timesteps += env.num_envs
            if self.check_finite:
                self._check_finite(new_obs, rewards)  # type: ignore[arg-type]

            callback.update_locals(locals())
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            self._update_trainee_episodes(infos, dones)
            if self.check_finite:
                # SB3 bootstraps truncated episodes from their last observation, which the step's check never sees
                check_finite_terminal_observations(type(self).__name__, infos, dones, used_keys, self.num_timesteps)

            for idx, done in enumerate(dones):
                if (
                    done
                    and infos[idx].get("terminal_observation") is not None
                    and infos[idx].get("TimeLimit.truncated", False)
                ):
                    terminal_obs = self.policy.obs_to_tensor(infos[idx]["terminal_observation"])[0]
                    with th.no_grad():
                        rewards[idx] += self.gamma * self._terminal_value(terminal_obs, idx)

            # The step's other quantities are the buffer's keyword arguments
            value, log_prob = step.pop("mixture_value"), step.pop("mixture_log_prob")
            rollout_buffer.add(self._last_obs, actions, rewards, self._last_episode_starts, value, log_prob, **step)
            self._last_obs = new_obs  # type: ignore[assignment]
            self._last_episode_starts = dones

        assert isinstance(new_obs, dict)
        if self.beta <= 0.0:  # the expert did not act: its quantities, for the whole rollout at once
            self._complete_expert_quantities(rollout_buffer)
        with th.no_grad():
            last_obs = {key: new_obs[key] for key in used_keys}
            last_values = self._last_mixture_values(obs_as_tensor(last_obs, self.device), dones)
        rollout_buffer.compute_returns_and_advantage(last_values=last_values, dones=dones)
        if self.check_finite:
            check_finite_rollout(type(self).__name__, rollout_buffer)
        # D <- UpdateBuffer(D, T): observations only, labels come from the expert whenever D is used
        self._add_to_imitation_buffer(rollout_buffer)

        callback.update_locals(locals())
        callback.on_rollout_end()
        return True

    # ----- step 2: refine the expert -----

    def refine_expert(self) -> None:
        """Step 2 (Algorithm 1, line 11): the importance-weighted policy gradient of eq. ``a2d_update``.

        With ``use_q``, the advantage is Q(b, a) - V(b) of the trainee instead of GAE on V_beta. Then
        :meth:`update_expert` moves the expert (with a divergence weight > 0, the divergence F on the rollout
        joins its loss) and fits both value functions (and Q) on the same GAE returns, each on its own keys.
        """
        self.update_return_scale()
        if self.use_q:
            self.trainee_value_fit.replace_advantages_with_q()
        self.update_expert()

    def update_expert(self) -> None:
        """The expert's update on the rollout, with :meth:`expert_policy_loss`, and the value functions' fits (the
        trainee's through :attr:`trainee_value_fit`, a :class:`~sb3_a2d.common.value_fit.TraineeValueFit`); each
        subclass implements its own."""
        raise NotImplementedError

    def expert_policy_loss(self, batch: A2DRolloutBufferSamples, log_prob: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """The expert's surrogate loss on a batch, given log pi_theta(a | s) under the current parameters; at
        theta = theta_old its gradient is -E[w A grad log pi_theta], the A2D estimator (subclasses implement it
        from :meth:`~sb3_a2d.common.expert_gradient.ExpertGradient.weighted_advantages`).

        :return: the loss and the ratio r = pi_theta / pi_theta_old
        """
        raise NotImplementedError

    # ----- step 3: project the trainee -----

    def project_trainee(self) -> None:
        """Step 3 (Algorithm 1, line 12): the AIL step, eq. ``variational:gradient``.

        Minimise F(psi) = E_D[KL(pi_theta(.|s) || pi_psi(.|b))] over the imitation buffer for ``imitation_epochs``
        passes, the expert's labels computed once and detached; then measure F(psi) over D into ``divergence``.
        """
        self.policy.set_training_mode(True)
        losses = []
        params = actor_parameters(self.trainee)
        expert_labels = self.expert_labels()  # the expert does not move in this step
        for _ in range(self.imitation_epochs):
            for batch in self._imitation_batches(expert_labels):
                loss = self.imitation_loss(batch)
                self.imitation_optimizer.zero_grad()
                loss.backward()
                self._clip_gradients(params)
                self.imitation_optimizer.step()
                losses.append(loss.item())
        self.logger.record("train/imitation_loss", np.mean(losses) if losses else np.nan)
        self.divergence = self.divergence_on_buffer(expert_labels=expert_labels)

    # ----- the loop -----

    def train(self) -> None:
        """One A2D update after :meth:`gather_under_mixture`: refine the expert, project the trainee, anneal beta."""
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.expert.optimizer, self.trainee.optimizer])
        self.trainee_value_fit.reset()
        if self.train_expert:
            self.refine_expert()
        self.project_trainee()
        self._adapt_divergence_coef()
        if self.check_finite:
            check_finite_parameters(
                type(self).__name__, self._networks(), f"after the update at step {self.num_timesteps}"
            )
        self._log_iteration()
        self._n_iterations += 1
        self.beta = self._next_beta()

    # ----- deployment and saving -----

    def _networks(self) -> dict[str, th.nn.Module]:
        """The networks whose parameters training moves, by name."""
        networks: dict[str, th.nn.Module] = {"expert": self.expert, "trainee": self.trainee}
        if self.policy.trainee_q is not None:
            networks["trainee's Q function"] = self.policy.trainee_q
        return networks
