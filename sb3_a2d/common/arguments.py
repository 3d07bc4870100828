"""How an A2D algorithm takes its arguments: the checks and conversions between the constructor (or ``load``) and
the networks being built, applied by :class:`A2DArguments`.

The rules themselves (which values each argument accepts, and why) are tables in
:mod:`sb3_a2d.common.validation`; the keys each network reads are :mod:`sb3_a2d.common.asymmetric.keys`'. Both the
constructor and SB3's ``load`` (after its keyword arguments are set) reach ``_setup_model``, which calls
:meth:`A2DArguments._resolve_arguments` and :meth:`A2DArguments._validate`: a value is refused the same way
wherever it enters.
"""

import copy
import inspect
import warnings
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
from gymnasium import spaces
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from stable_baselines3.common.policies import ActorCriticPolicy

from sb3_a2d.common.asymmetric.keys import (
    DEFAULT_EXPERT_KEYS,
    DEFAULT_TRAINEE_KEYS,
    AsymmetricKeys,
    a2d_network_keys,
    sub_space,
)
from sb3_a2d.common.data_checks import (
    check_observation_spaces,
)
from sb3_a2d.common.mixin import AlgorithmMixin
from sb3_a2d.common.save_util import expert_from_file
from sb3_a2d.common.validation import (
    ENT_COEF_RULE,
    Rule,
    as_schedule,
    check_arguments,
    checked_beta,
    checked_total_timesteps,
    divergence_coefficient,
    key_tuple,
    optional_key_tuple,
)

if TYPE_CHECKING:
    from sb3_a2d.common.asymmetric.policies import A2DPolicy

SelfA2DArguments = TypeVar("SelfA2DArguments", bound="A2DArguments")


def full_signature(cls: type) -> inspect.Signature:
    """The signature of ``cls(...)`` with its ``**kwargs`` spelt out: each argument is declared once, by the class
    that uses it, and a subclass that forwards the others as ``**kwargs`` declares only its own (and the defaults it
    changes). The forwarded arguments of the base classes follow as keyword-only ones, less those ``cls`` refuses
    (``refused_arguments``); :func:`inspect.signature`, IDEs and the API docs read this signature.

    :param cls: A class whose ``__init__`` may end in ``**kwargs``
    """
    own = inspect.signature(vars(cls)["__init__"])
    variadic = [parameter for parameter in own.parameters.values() if parameter.kind is parameter.VAR_KEYWORD]
    if not variadic:
        return own
    base = next(base for base in cls.__mro__[1:] if "__init__" in vars(base))
    declared = [parameter for parameter in own.parameters.values() if parameter.kind is not parameter.VAR_KEYWORD]
    last = [parameter for parameter in declared if parameter.name == "_init_setup_model"]
    declared = [parameter for parameter in declared if parameter.name != "_init_setup_model"]
    names = {parameter.name for parameter in own.parameters.values()} | set(getattr(cls, "refused_arguments", {}))
    forwarded = [
        parameter.replace(kind=inspect.Parameter.KEYWORD_ONLY)
        for parameter in full_signature(base).parameters.values()
        if parameter.name not in names and parameter.kind is not parameter.VAR_POSITIONAL
    ]
    # A keyword-only argument may not come before a positional-or-keyword one
    tail = [parameter.replace(kind=inspect.Parameter.KEYWORD_ONLY) for parameter in last]
    return own.replace(parameters=[*declared, *forwarded, *tail])


class A2DArguments(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """The argument handling of the A2D algorithms (a mixin of :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`):
    arguments refused with a hint, the keys' checks, the rules' application, the checks of the policy classes,
    the pretrained expert's loading, and the check of ``learn``'s ``total_timesteps``."""

    #: Arguments this class refuses with a hint, because another class takes them or they were renamed:
    #: name -> the sentence that says what to pass instead
    refused_arguments: ClassVar[dict[str, str]] = {}
    #: The rules of the arguments (:mod:`sb3_a2d.common.validation`), applied by ``_setup_model``
    argument_rules: ClassVar[tuple[Rule, ...]] = ()
    #: Whether the trainee is recurrent (an sb3-contrib ``RecurrentActorCriticPolicy``)
    recurrent_trainee: ClassVar[bool] = False
    #: The algorithm's classes with a feed-forward and with a recurrent trainee, which the policy classes' checks
    #: point to
    feed_forward_class: ClassVar[str] = "A2D"
    recurrent_class: ClassVar[str] = "RecurrentA2D"
    expert_keys: tuple[str, ...]
    trainee_keys: tuple[str, ...]
    privileged_keys: tuple[str, ...] | None
    expert_reads_trainee_keys: bool
    beta: Any
    beta_schedule: Any
    expert_divergence_coef: float | str
    divergence_coef: float
    _divergence_coef_adapts: bool
    _n_iterations: int
    if TYPE_CHECKING:
        policy: A2DPolicy
        expert: ActorCriticPolicy
        trainee: ActorCriticPolicy

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "__init__" in vars(cls):
            signature = full_signature(cls)
            cls.__init__.__signature__ = signature  # type: ignore[attr-defined]
            # The class's own, which inspect and Sphinx read before __new__'s (*args, **kwargs)
            parameters = [parameter for name, parameter in signature.parameters.items() if name != "self"]
            cls.__signature__ = signature.replace(parameters=parameters)

    def __new__(cls: type[SelfA2DArguments], *args: Any, **kwargs: Any) -> SelfA2DArguments:
        # Python's own TypeError would only say "unexpected keyword argument": say which class takes it
        for name in kwargs:
            if name in cls.refused_arguments:
                raise TypeError(f"{cls.__name__} does not take {name}: {cls.refused_arguments[name]}")
        return super().__new__(cls)

    def _check_keys(self) -> None:
        """The observation space holds the keys of both networks (and every privileged key), and the trainee reads no
        privileged key."""
        owner = type(self).__name__
        AsymmetricKeys(expert=self.expert_keys, trainee=self.trainee_keys).check(
            self.observation_space,
            fix=f"Set expert_keys and trainee_keys to keys of the env's observation, e.g. expert_keys=('state',), "
            f"trainee_keys=('image',).{self._default_keys_note()}",
        )
        assert isinstance(self.observation_space, spaces.Dict)
        unknown = [key for key in self.privileged_keys or () if key not in self.observation_space.spaces]
        if unknown:
            raise ValueError(
                f"{owner}: privileged_keys {list(self.privileged_keys or ())} name {unknown}, which the observation "
                f"space does not have (available keys: {list(self.observation_space.spaces)}): a misspelt privileged "
                "key would leave the real one unguarded, and the trainee could be given it. Name keys of the env's "
                "observation, or pass privileged_keys=() if no key is privileged."
            )
        privileged = self.expert_keys if self.privileged_keys is None else self.privileged_keys
        leaked = [key for key in self.trainee_keys if key in privileged]
        if leaked:
            raise ValueError(
                f"{owner}: trainee_keys {list(self.trainee_keys)} include the privileged key(s) {leaked}: the trainee "
                "must run on deployable observations only. Remove them from trainee_keys, or, if the expert should "
                "also read them, pass privileged_keys listing only the truly privileged keys."
            )

    def _default_keys_note(self) -> str:
        """What the error or the log adds where the keys are the constructor's defaults, not the user's."""
        defaulted = [
            f"{name}={list(value)}"
            for name, value, default in (
                ("expert_keys", self.expert_keys, DEFAULT_EXPERT_KEYS),
                ("trainee_keys", self.trainee_keys, DEFAULT_TRAINEE_KEYS),
            )
            if value is default
        ]
        return (
            f" ({', '.join(defaulted)} {'is' if len(defaulted) == 1 else 'are'} the default: none was given.)"
            if defaulted
            else ""
        )

    def _log_keys(self) -> None:
        """Say, at ``verbose >= 1``, which keys each network reads and which the trainee must never read."""
        if self.verbose < 1:
            return
        privileged = self.expert_keys if self.privileged_keys is None else self.privileged_keys
        source = (
            "privileged_keys" if self.privileged_keys is not None else "the expert_keys, as privileged_keys=None says"
        )
        print(
            f"{type(self).__name__}: the expert reads {list(self.network_keys['expert'])}, the trainee "
            f"{list(self.trainee_keys)}; the trainee never reads {list(privileged)} ({source})."
            f"{self._default_keys_note()}"
        )

    def _validate(self) -> None:
        """Check the arguments before the networks are built (subclasses add the checks of their own)."""
        self._check_keys()
        if not isinstance(self.action_space, (spaces.Discrete, spaces.Box)):
            raise ValueError(f"{type(self).__name__} supports Discrete and Box action spaces, got {self.action_space}.")
        assert isinstance(self.observation_space, spaces.Dict)
        check_observation_spaces(
            self.observation_space, self.network_keys.all_keys, type(self).__name__, self.policy_kwargs
        )

    def _warn_batch_size(self) -> None:
        buffer_size = self.env.num_envs * self.n_steps
        if buffer_size % self.batch_size > 0:
            warnings.warn(
                f"batch_size={self.batch_size} does not divide n_steps * n_envs = {buffer_size}: every epoch ends with "
                f"a truncated minibatch of {buffer_size % self.batch_size} samples. Pick a batch_size that is a "
                f"factor of n_steps * n_envs (n_steps={self.n_steps}, n_envs={self.env.num_envs})."
            )

    def _resolve_arguments(self) -> None:
        """Check every argument against :attr:`argument_rules` and bring it to the form the update uses.

        The constructor and ``load`` (after setting its keyword arguments) both come here through
        ``_setup_model``, so a value is checked the same way wherever it enters.
        """
        owner = type(self).__name__
        # A saved model stores its tuples as lists; a string is refused, not split into letters
        self.expert_keys = key_tuple("expert_keys", self.expert_keys, owner)
        self.trainee_keys = key_tuple("trainee_keys", self.trainee_keys, owner)
        self.privileged_keys = optional_key_tuple("privileged_keys", self.privileged_keys, owner)
        if callable(self.beta):
            # beta(n) of the next iteration, checked now: the first rollout must not run with a bad value
            self.beta_schedule = self.beta
            self.beta = checked_beta(self.beta_schedule(self._n_iterations), self._n_iterations, owner)
        check_arguments(self, self.argument_rules)
        self.beta = float(self.beta)
        self.ent_coef_schedule = as_schedule(self.ent_coef, ENT_COEF_RULE, owner)
        initial, self._divergence_coef_adapts = divergence_coefficient(self.expert_divergence_coef, owner)
        if not self._divergence_coef_adapts or not np.isfinite(self.divergence_coef):
            self.divergence_coef = initial

    def _rule(self, name: str) -> Rule:
        """The rule of the argument ``name`` in :attr:`argument_rules`."""
        return next(rule for rule in self.argument_rules if rule.name == name)

    def _check_policy_classes(self) -> None:
        """The expert is feed-forward (it reads the Markov state); the trainee is recurrent exactly when this class
        runs it over sequences."""
        owner = type(self).__name__
        if isinstance(self.expert, RecurrentActorCriticPolicy):
            raise ValueError(
                f"{owner}: the expert is a recurrent policy ({type(self.expert).__name__}), but it reads the "
                "privileged state, which is Markov, and is trained on shuffled single steps. Use a feed-forward "
                "expert_class (the default MultiInputActorCriticPolicy)."
            )
        if isinstance(self.trainee, RecurrentActorCriticPolicy) and not self.recurrent_trainee:
            raise ValueError(
                f"{owner}: the trainee is a recurrent policy ({type(self.trainee).__name__}), which needs its hidden "
                f"states carried through the rollout and the projection; {owner} trains feed-forward trainees. Use "
                f"sb3_a2d.{self.recurrent_class} (policy 'MultiInputLstmPolicy') for a recurrent trainee."
            )
        if self.recurrent_trainee and not isinstance(self.trainee, RecurrentActorCriticPolicy):
            raise ValueError(
                f"{owner} trains a recurrent trainee, but trainee_class is {type(self.trainee).__name__}: pass an "
                "sb3-contrib RecurrentActorCriticPolicy subclass (the default RecurrentMultiInputActorCriticPolicy), "
                f"or use sb3_a2d.{self.feed_forward_class} for a feed-forward trainee."
            )

    def _load_expert(self, expert: str | ActorCriticPolicy) -> ActorCriticPolicy:
        """Resolve the ``expert`` argument to a policy whose observation space is the expert keys' sub-Dict."""
        if isinstance(expert, str):
            expert = expert_from_file(expert, self.device)
        if not isinstance(expert, ActorCriticPolicy):
            raise ValueError(f"expert must be an ActorCriticPolicy or the path of a saved model, got {type(expert)}.")
        assert isinstance(self.observation_space, spaces.Dict)
        if self.expert_reads_trainee_keys and expert.observation_space == sub_space(
            self.observation_space, self.expert_keys
        ):
            # An expert trained on the privileged keys alone (e.g. RL in the MDP) reads only those
            self.expert_reads_trainee_keys = False
        expected = self.network_keys.space(self.observation_space, "expert")
        if expert.observation_space != expected:
            raise ValueError(
                f"The expert's observation space {expert.observation_space} does not match the space of the keys the "
                f"expert reads, {expected}. Pass an expert trained on exactly the keys {list(self.expert_keys)} or "
                f"{list(self.network_keys['expert'])} (e.g. the expert of another A2D model), or set expert_keys to "
                "the keys it was trained on."
            )
        if expert.action_space != self.action_space:
            raise ValueError(
                f"The expert's action space {expert.action_space} differs from the env's {self.action_space}."
            )
        return copy.deepcopy(expert).to(self.device)

    @property
    def network_keys(self) -> AsymmetricKeys:
        """The keys each network reads (:func:`~sb3_a2d.common.asymmetric.keys.a2d_network_keys`); the policy is
        built with them and holds them (``policy.keys``)."""
        return a2d_network_keys(self.expert_keys, self.trainee_keys, self.expert_reads_trainee_keys)

    def learn(
        self: SelfA2DArguments,
        total_timesteps: int,
        callback: Any = None,
        log_interval: int = 1,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfA2DArguments:
        """SB3's ``learn``, after checking ``total_timesteps`` (a whole number >= 1); TensorBoard runs are named
        after the class (``A2D_1``, ``A2DTRPO_1``, ...) unless ``tb_log_name`` says otherwise."""
        return super().learn(
            total_timesteps=checked_total_timesteps(total_timesteps, type(self).__name__),
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
