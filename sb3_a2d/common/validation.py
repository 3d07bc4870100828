"""The rules that the algorithms' numeric, boolean and key arguments must satisfy, written once as tables, and the
check of the inputs that arrive from the env.

Each :class:`Rule` names an argument, the values it accepts and why; :func:`check_arguments` applies a table of
them to an algorithm's attributes. The algorithms apply their table in ``_setup_model``, which the constructor and
``load`` (after its keyword arguments are set) both go through, so a value is refused the same way wherever it
enters: a value that passes is one the update can use, so no bad value can silently change the gradient.
:func:`check_finite_inputs` is the ``check_finite`` of every algorithm: it refuses a NaN or infinity of an
observation or a reward at the step it arrives.
"""

import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class Rule:
    """The accepted values of one argument.

    :param name: The argument's name (and the attribute that holds it)
    :param kind: ``"int"``, ``"float"``, ``"bool"`` or ``"keys"`` (a sequence of key names, not a string)
    :param low: Smallest accepted value (numbers), or None
    :param high: Largest accepted value (numbers), or None
    :param low_open: Whether ``low`` itself is refused (a strict bound)
    :param optional: Whether None is accepted
    :param schedule: Whether a callable (a schedule of the remaining progress) is accepted instead of a number
    :param non_empty: Whether a ``"keys"`` argument needs at least one key
    :param why: What the argument means, said in the error
    """

    name: str
    kind: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    optional: bool = False
    schedule: bool = False
    non_empty: bool = True
    why: str = ""

    def accepted(self) -> str:
        """The accepted values, in words."""
        if self.kind == "keys":
            words = "a non-empty list or tuple" if self.non_empty else "a list or tuple"
            return f"{words} of key names, e.g. ['state'] (a bare string is not one)"
        if self.kind == "bool":
            return "True or False"
        words = "an integer" if self.kind == "int" else "a number"
        if self.low is not None and self.high is not None:
            words += f" in {'(' if self.low_open else '['}{self.low}, {self.high}]"
        elif self.low is not None:
            words += f" {'>' if self.low_open else '>='} {self.low}"
        if self.schedule:
            words += " (or a schedule returning one)"
        if self.optional:
            words += ", or None"
        return words

    def check(self, value: Any, owner: str) -> None:
        """Raise if ``value`` is not accepted.

        :param value: The argument's value
        :param owner: The class name, for the message
        :raises TypeError: for a value of the wrong type
        :raises ValueError: for a value out of range
        """
        if value is None and self.optional:
            return
        if self.schedule and callable(value):
            return
        message = f"{owner}: {self.name}={value!r} is not accepted; pass {self.accepted()}"
        message += f" ({self.why})." if self.why else "."
        if self.kind == "keys":
            if isinstance(value, str) or not isinstance(value, Sequence) or not all(isinstance(k, str) for k in value):
                raise TypeError(message)
            if self.non_empty and len(value) == 0:
                raise ValueError(message)
            return
        if self.kind == "bool":
            if not isinstance(value, (bool, numbers.Integral)) or value not in (0, 1):
                raise TypeError(message)
            return
        # bool is an Integral: True for a count is a mistake, not a 1
        number_type = numbers.Integral if self.kind == "int" else numbers.Real
        if isinstance(value, bool) or not isinstance(value, number_type):
            raise TypeError(message)
        value = float(value)
        if value != value:  # NaN passes no comparison below: refuse it outright
            raise ValueError(message)
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            raise ValueError(message)
        if self.high is not None and value > self.high:
            raise ValueError(message)


def positive_int(name: str, why: str = "") -> Rule:
    """An integer >= 1."""
    return Rule(name, "int", low=1, why=why)


def positive(name: str, why: str = "", **kwargs: Any) -> Rule:
    """A number > 0."""
    return Rule(name, "float", low=0.0, low_open=True, why=why, **kwargs)


def non_negative(name: str, why: str = "", **kwargs: Any) -> Rule:
    """A number >= 0."""
    return Rule(name, "float", low=0.0, why=why, **kwargs)


def unit_interval(name: str, why: str = "", **kwargs: Any) -> Rule:
    """A number in [0, 1]."""
    return Rule(name, "float", low=0.0, high=1.0, why=why, **kwargs)


def flag(name: str) -> Rule:
    """True or False."""
    return Rule(name, "bool")


def keys(name: str, optional: bool = False, non_empty: bool = True) -> Rule:
    """A sequence of observation key names."""
    return Rule(name, "keys", optional=optional, non_empty=non_empty)


#: The arguments of every A2D algorithm (both expert updates)
A2D_RULES: tuple[Rule, ...] = (
    keys("expert_keys"),
    keys("trainee_keys"),
    # () says that no key is privileged
    keys("privileged_keys", optional=True, non_empty=False),
    flag("expert_reads_trainee_keys"),
    flag("train_expert"),
    flag("use_q"),
    flag("normalize_advantage"),
    flag("check_finite"),
    flag("trainee_value_trains_extractor"),
    unit_interval("beta", "the probability that the expert acts; a callable beta is checked at each call"),
    unit_interval("beta_decay", "beta is multiplied by it after each iteration; 1 keeps beta fixed"),
    positive_int("imitation_buffer_size", "the number of observations the imitation buffer holds"),
    positive_int("imitation_epochs", "passes over the imitation buffer per iteration"),
    positive_int("imitation_batch_size", "the minibatch size of the projection step"),
    positive("imitation_learning_rate"),
    # 0 is how rl-zoo's enjoy (and SB3's custom_objects) load a model for acting only
    non_negative("learning_rate", "0 stops learning", schedule=True),
    positive("q_learning_rate"),
    positive_int("n_steps", "steps per env per iteration"),
    positive_int("batch_size", "the minibatch size of the expert's and the value functions' updates"),
    unit_interval("gamma", "the discount factor"),
    unit_interval("gae_lambda", "the GAE lambda"),
    non_negative("relative_advantage_std_floor", "a fraction of the largest std of the returns; 0 disables it"),
    positive(
        "max_importance_weight",
        "the importance weights are truncated at it; a value <= 0 would flip the gradient's sign; None: no truncation",
        optional=True,
    ),
    positive("target_divergence", "the divergence, in nats, that expert_divergence_coef='auto' keeps F near"),
    non_negative("vf_coef"),
    positive("max_grad_norm"),
)


#: The range of an adapted divergence weight. The advantages in the expert's loss are normalized to unit std, so
#: below the lower bound the term hardly moves the expert and above the upper one the policy term hardly does; the
#: bounds keep the weight a few doublings away from mattering in either direction.
ADAPTIVE_DIVERGENCE_COEF_RANGE = (0.01, 10.0)


def divergence_coefficient(value: Any, owner: str) -> tuple[float, bool]:
    """The initial weight of the divergence term, and whether it adapts, from ``expert_divergence_coef``: a number
    >= 0 (a fixed weight; 0 is the paper's update), ``"auto"`` (adapted, starting at 0.1) or ``"auto_<initial>"``
    (adapted, starting at ``<initial>``), as SAC's ``ent_coef``.

    :param value: The argument's value
    :param owner: The class name, for the message
    :raises TypeError: for a value of the wrong type
    :raises ValueError: for a value out of range or a string of another form
    """
    low, high = ADAPTIVE_DIVERGENCE_COEF_RANGE
    message = (
        f"{owner}: expert_divergence_coef={value!r} is not accepted; pass a number >= 0 (a fixed weight; 0 is the "
        f"paper's update), 'auto' (adapted so that F stays near target_divergence) or 'auto_<initial weight>' with "
        f"an initial weight in [{low}, {high}], e.g. 'auto_0.5'."
    )
    if isinstance(value, str):
        if value == "auto":
            return 0.1, True
        if not value.startswith("auto_"):
            raise ValueError(message)
        try:
            initial = float(value[len("auto_") :])
        except ValueError:
            raise ValueError(message) from None
        if not low <= initial <= high:
            raise ValueError(message)
        return initial, True
    Rule("expert_divergence_coef", "float", low=0.0, why="0 is the paper's update; or 'auto'").check(value, owner)
    return float(value), False


#: The arguments of ``AsymmetricPPO`` that SB3's PPO does not check (it checks its own). The keys are those of
#: ``policy_kwargs``, where ``AsymmetricPPO`` keeps them.
ASYMMETRIC_PPO_RULES: tuple[Rule, ...] = (
    keys("actor_keys"),
    keys("critic_keys"),
    flag("check_finite"),
)


def check_arguments(owner: Any, rules: Sequence[Rule]) -> None:
    """Apply ``rules`` to the attributes of ``owner`` (an algorithm) of the same names.

    :param owner: The object whose attributes hold the arguments
    :param rules: The rules to apply
    :raises TypeError: for an argument of the wrong type
    :raises ValueError: for an argument out of range
    """
    for rule in rules:
        if hasattr(owner, rule.name):
            rule.check(getattr(owner, rule.name), type(owner).__name__)


def check_arguments_given(arguments: Mapping[str, Any], rules: Sequence[Rule], owner: str) -> None:
    """Apply the ``rules`` of the names in ``arguments`` (e.g. ``load``'s keyword arguments) to their values.

    :param arguments: Argument names and values
    :param rules: The rules to apply (those of other names are skipped)
    :param owner: The class name, for the message
    """
    for rule in rules:
        if rule.name in arguments:
            rule.check(arguments[rule.name], owner)


def key_tuple(name: str, value: Sequence[str], owner: str, non_empty: bool = True) -> tuple[str, ...]:
    """``value`` as a tuple of keys, after checking it is a sequence of names and not a string (``tuple("state")``
    would be the keys ``s, t, a, t, e``)."""
    keys(name, non_empty=non_empty).check(value, owner)
    return tuple(value)


def optional_key_tuple(name: str, value: Sequence[str] | None, owner: str) -> tuple[str, ...] | None:
    """:func:`key_tuple` of a possibly empty sequence, or None for None."""
    return None if value is None else key_tuple(name, value, owner, non_empty=False)


def checked_beta(value: float, iteration: int, owner: str) -> float:
    """A value of a callable ``beta`` schedule, checked as a constant ``beta`` is.

    :param value: What the schedule returned
    :param iteration: The iteration it was called for
    :param owner: The class name, for the message
    :raises ValueError: if it is not a number in [0, 1]
    """
    rule = unit_interval("beta", f"the beta schedule returned {value!r} at iteration {iteration}")
    try:
        rule.check(value, owner)
    except TypeError as error:
        raise ValueError(str(error)) from None
    return float(value)


def check_finite_inputs(
    owner: str,
    observation: Mapping[str, np.ndarray],
    rewards: np.ndarray | None,
    keys: Iterable[str],
    num_timesteps: int,
) -> None:
    """Raise at the first NaN or infinity of an observation's ``keys`` or of a reward, naming the key (or the
    reward), the env index and the step: unchecked, it reaches torch's sampling or the parameters.

    As SB3's ``VecCheckNan``, but per key of a Dict observation, and on by default (``check_finite``).

    :param owner: The class name, for the message
    :param observation: A batch of Dict observations, one row per env
    :param rewards: The batch's rewards, one per env, or None (e.g. for the observation of a reset)
    :param keys: The keys to check (those some network reads)
    :param num_timesteps: The algorithm's step count, for the message
    :raises ValueError: at the first non-finite value
    """
    arrays = {f"observation key {key!r}": observation[key] for key in keys}
    if rewards is not None:
        arrays["reward"] = rewards
    for name, array in arrays.items():
        array = np.asarray(array)
        if np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.bool_):
            continue  # integers cannot hold NaN or infinity
        finite = np.isfinite(array).reshape(len(array), -1).all(axis=1)
        if not finite.all():
            env_index = int(np.flatnonzero(~finite)[0])
            value = array[env_index]
            raise ValueError(
                f"{owner}: the {name} of env {env_index} holds a non-finite value ({value}) at "
                f"step {num_timesteps} (num_timesteps): NaN or infinity would reach the networks' inputs "
                "or the returns, and then the parameters. Fix the env or its wrappers (a division by zero, an "
                "unbounded reward), or pass check_finite=False to skip this check."
            )


#: Signature of the schedules that ``beta`` may be
BetaSchedule = Callable[[int], float]
