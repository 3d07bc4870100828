"""The hyperparameters a run is built with: a method's rl-zoo entry on an env, converted, with the method's and
the command's overrides (:func:`resolve`), what ``result.json`` records of them (:meth:`Resolved.record`), and how a
recorded result compares with today's entries (:func:`comparable`, :func:`differing_hyperparams`: the report's
staleness check).
"""

import inspect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from a2d_experiments.families import FAMILIES, Method
from a2d_experiments.provenance import jsonable


@dataclass
class Resolved:
    """A method's rl-zoo entry on an env, converted, with the method's and the command's overrides.

    :param algo: rl-zoo algorithm name
    :param config: The :class:`sb3_a2d.zoo.ZooConfig` (it makes the envs)
    :param hyperparams: Constructor keyword arguments (before what a run adds: see
        :func:`a2d_experiments.training.build_model`)
    """

    algo: str
    config: Any
    hyperparams: dict[str, Any]

    def record(self) -> dict[str, Any]:
        """What ``result.json`` records of them, JSON-safe: ``algo``, ``hyperparams`` (the entry's),
        ``defaults`` (the constructor's defaults of every other argument, so that a changed default shows as a
        changed setting), ``policy_defaults`` (the same of the policy class, :func:`policy_defaults`),
        ``env_settings`` and ``env_registration`` (:func:`env_registration`)."""
        config = self.config
        return {
            "algo": self.algo,
            "hyperparams": jsonable(self.hyperparams),
            "defaults": jsonable(
                {key: value for key, value in constructor_defaults(self.algo).items() if key not in self.hyperparams}
            ),
            "policy_defaults": jsonable(policy_defaults(self.algo, self.hyperparams.get("policy"))),
            "env_settings": jsonable(
                {
                    "n_envs": config.n_envs,
                    "env_kwargs": config.env_kwargs,
                    "normalize": config.normalize,
                    "normalize_kwargs": effective_normalize_kwargs(config),
                    "frame_stack": config.frame_stack,
                    "env_wrapper": config.env_wrapper,
                    "vec_env_wrapper": config.vec_env_wrapper,
                }
            ),
            "env_registration": env_registration(config.env_id),
        }


def effective_normalize_kwargs(config: Any) -> dict[str, Any]:
    """``VecNormalize``'s arguments as the run's env gets them: where the entry names no ``norm_obs_keys``, the zoo
    fills in the observation's non-image keys when it makes the env (:func:`sb3_a2d.zoo.default_norm_obs_keys`),
    which only the env's observation space can tell; a record made before or after the env was made is the same.

    :param config: A :class:`sb3_a2d.zoo.ZooConfig`
    """
    kwargs = dict(config.normalize_kwargs)
    if not config.normalize or "norm_obs_keys" in kwargs:
        return kwargs
    import gymnasium as gym
    from gymnasium import spaces

    from sb3_a2d.zoo import default_norm_obs_keys

    env = gym.make(config.env_id, **config.env_kwargs)
    try:
        if isinstance(env.observation_space, spaces.Dict):
            kwargs["norm_obs_keys"] = default_norm_obs_keys(env.observation_space)
    finally:
        env.close()
    return kwargs


def env_registration(env_id: str) -> dict[str, Any]:
    """How Gymnasium makes ``env_id`` today, JSON-safe: its entry point, the keyword arguments its registration
    passes and its time limit. The package's ids configure their wrappers there (e.g. what the privileged state
    holds), so a run made under another registration was made on another env.

    :param env_id: A registered Gymnasium id
    :return: ``entry_point``, ``kwargs`` and ``max_episode_steps``
    """
    import gymnasium as gym

    spec = gym.spec(env_id)
    return jsonable(
        {"entry_point": spec.entry_point, "kwargs": spec.kwargs, "max_episode_steps": spec.max_episode_steps}
    )


def resolve(suite: str, env: str, method: str, overrides: Sequence[tuple[str, Any]] = ()) -> Resolved:
    """The hyperparameters ``method`` of ``suite`` is built with on ``env``, as today's zoo entries give them.

    :param suite: Family name
    :param env: Short env name
    :param method: Method name
    :param overrides: ``--set`` overrides
    :return: the algorithm, its zoo config and its constructor arguments
    """
    import a2d_envs  # noqa: F401  (registers the ids)
    from sb3_a2d.zoo import load_zoo_config

    family = FAMILIES[suite]
    spec = family.methods[method]
    keys, method_hyperparams = family.method_settings(method, env)
    hyperparams = {**method_hyperparams, **dict(overrides)}
    env_id = family.envs[env].env_id
    # The method's keys replace the entry's; the entry's other env arguments (e.g. a view's frame count) are kept
    entry_env_kwargs = load_zoo_config(spec.algo, env_id, hyperparams=hyperparams).env_kwargs
    env_kwargs = {**entry_env_kwargs, "observation_keys": list(keys)}
    config = load_zoo_config(spec.algo, env_id, hyperparams=hyperparams, env_kwargs=env_kwargs)
    if spec.needs_expert and config.normalize:
        # The expert reads its keys as it was trained on them (a2d_experiments.normalisation), never scaled by this
        # run's running statistics: they are left out of this run's VecNormalize
        normalize = effective_normalize_kwargs(config)
        expert_keys = family.method_settings("rl_mdp", env)[0]
        normalised = normalize.get("norm_obs_keys")
        if normalised is not None and set(normalised) & set(expert_keys):
            kept = [key for key in normalised if key not in expert_keys]
            hyperparams = {**hyperparams, "normalize": {**normalize, "norm_obs_keys": kept}}
            config = load_zoo_config(spec.algo, env_id, hyperparams=hyperparams, env_kwargs=env_kwargs)
    return Resolved(spec.algo, config, dict(config.hyperparams))


#: Arguments of ``A2D(expert_update="trpo")`` that the TRPO step did not read (PPO's early stop, clip range and
#: value coefficient), and the renamed ones of that step, as ``A2DTRPO`` names them
_UNREAD_BY_TRPO = ("target_kl", "clip_range", "vf_coef")
_RENAMED_FOR_TRPO = {"trust_region_kl": "target_kl", "n_epochs": "n_critic_updates"}


def current_names(algo: str | None, hyperparams: dict[str, Any]) -> tuple[str | None, dict[str, Any]]:
    """A recorded algorithm and its hyperparameters under today's names: ``a2d`` with ``expert_update: trpo``, as
    results recorded the TRPO expert update before it was its own class, is ``a2d_trpo`` with A2DTRPO's
    arguments; ``expert_update: ppo`` is plain ``a2d``.

    :param algo: The recorded rl-zoo algorithm name
    :param hyperparams: Its recorded hyperparameters
    :return: the algorithm and the hyperparameters, as today's entries would record them
    """
    if algo != "a2d" or "expert_update" not in hyperparams:
        return algo, hyperparams
    hyperparams = dict(hyperparams)
    if hyperparams.pop("expert_update") != "trpo":
        return algo, hyperparams
    hyperparams = {key: value for key, value in hyperparams.items() if key not in _UNREAD_BY_TRPO}
    return "a2d_trpo", {_RENAMED_FOR_TRPO.get(key, key): value for key, value in hyperparams.items()}


def comparable(
    record: dict[str, Any], with_defaults: bool = True, with_registration: bool = True, with_policy: bool = True
) -> dict[str, Any]:
    """A result's recorded hyperparameters as one flat dict (env settings as ``env.<key>``, the env's registration
    as ``env.registration.<key>``, the policy class's defaults as ``policy.<key>``), for comparisons; names that
    have changed since it was recorded are today's (:func:`current_names`).

    :param record: What :meth:`Resolved.record` gave (a ``result.json``)
    :param with_defaults: Whether to include the constructor's defaults it recorded (results made before they were
        recorded have none: compare them without)
    :param with_registration: Whether to include the env's registration it recorded (the same for results made
        before registrations were recorded)
    :param with_policy: Whether to include the policy class's defaults it recorded (the same)
    """
    algo, hyperparams = current_names(record.get("algo"), record.get("hyperparams", {}))
    defaults = record.get("defaults", {}) if with_defaults else {}
    registration = record.get("env_registration", {}) if with_registration else {}
    return {
        "algo": algo,
        **{key: value for key, value in defaults.items() if key not in hyperparams},
        **hyperparams,
        **{f"env.{key}": value for key, value in record.get("env_settings", {}).items()},
        **{f"env.registration.{key}": value for key, value in registration.items()},
        **{f"policy.{key}": value for key, value in (record.get("policy_defaults", {}) if with_policy else {}).items()},
    }


def differing_hyperparams(recorded: dict[str, Any], today: dict[str, Any]) -> list[str]:
    """Keys whose values differ between two :func:`comparable` dicts (either side may lack a key)."""
    return sorted(key for key in set(recorded) | set(today) if recorded.get(key) != today.get(key))


def constructor_parameters(algo: type) -> list[inspect.Parameter]:
    """The keyword parameters of ``algo(...)``, following ``**kwargs`` up its base classes (a subclass's first)."""
    found: list[inspect.Parameter] = []
    for cls in algo.__mro__:
        if "__init__" not in vars(cls):
            continue
        parameters = list(inspect.signature(cls.__init__).parameters.values())
        keyword = (inspect.Parameter.POSITIONAL_OR_KEYWORD, inspect.Parameter.KEYWORD_ONLY)
        found += [parameter for parameter in parameters if parameter.kind in keyword and parameter.name != "self"]
        if not any(parameter.kind is parameter.VAR_KEYWORD for parameter in parameters):
            break
    return found


def constructor_arguments(algo: type) -> set[str]:
    """The keyword arguments ``algo(...)`` accepts, following ``**kwargs`` up its base classes."""
    return {parameter.name for parameter in constructor_parameters(algo)}


def zoo_algorithm(algo_name: str) -> type:
    """rl-zoo's algorithm class ``algo_name``, with the package's algorithms registered."""
    import rl_zoo3

    from sb3_a2d.zoo import register_zoo_algorithms

    register_zoo_algorithms()
    return rl_zoo3.ALGOS[algo_name]


def _defaults_of(cls: type) -> dict[str, Any]:
    """The default of every keyword argument of ``cls(...)`` that has one (a subclass's default wins over its base
    class's)."""
    defaults: dict[str, Any] = {}
    for parameter in constructor_parameters(cls):
        if parameter.default is not parameter.empty:
            defaults.setdefault(parameter.name, parameter.default)
    return defaults


def constructor_defaults(algo_name: str) -> dict[str, Any]:
    """The default of every keyword argument of rl-zoo's algorithm ``algo_name`` that has one (a subclass's
    default wins over its base class's)."""
    return _defaults_of(zoo_algorithm(algo_name))


def policy_defaults(algo_name: str, policy: Any) -> dict[str, Any]:
    """The same of the policy class that rl-zoo's algorithm ``algo_name`` builds from ``policy`` (an alias such as
    ``"MultiInputPolicy"``, or a class): a network's architecture is set there (e.g. ``A2DPolicy``'s
    ``expert_trunk_dim``). Empty if ``policy`` names no class."""
    policy_class = zoo_algorithm(algo_name).policy_aliases.get(policy, policy) if isinstance(policy, str) else policy
    return _defaults_of(policy_class) if isinstance(policy_class, type) else {}


def check_overrides(
    suite: str, overrides: tuple[tuple[str, Any], ...], methods: Sequence[str], envs: Sequence[str]
) -> None:
    """Fail before any run starts if a ``--set`` key is not an argument of some method's algorithm (rl-zoo's own
    entry keys, such as ``n_envs`` or ``normalize``, are taken by every method)."""
    if not overrides:
        return
    refused: dict[str, list[str]] = {}
    for method in methods:
        if method == "rl_mdp":  # --set does not apply to it
            continue
        resolved = resolve(suite, envs[0], method, overrides)
        accepted = constructor_arguments(zoo_algorithm(resolved.algo))
        for key in dict(overrides):
            if key in resolved.config.hyperparams and key not in accepted:
                refused.setdefault(key, []).append(method)
    if refused:
        listed = "; ".join(f"{key} to {', '.join(refusing)}" for key, refusing in refused.items())
        refusing_any = {method for refusing in refused.values() for method in refusing}
        takers = [method for method in methods if method != "rl_mdp" and method not in refusing_any]
        fix = (
            f"leave those methods out of this command (e.g. --methods {','.join(takers)}) and run them in one "
            "without it"
            if takers
            else "no method asked for takes it: check the name against the algorithm's arguments"
        )
        raise SystemExit(f"--set gives an argument their algorithm does not have ({listed}): {fix}")


def takes_expert_policy(method: Method) -> bool:
    """Whether ``method`` starts from the RL (MDP) expert as its algorithm's ``expert=`` (A2D's family: AIL): the
    expert then reads the run's env as it comes, its keys scaled with the statistics it was trained under
    (:class:`a2d_experiments.normalisation.VecFrozenNormalize`, which :func:`a2d_experiments.training.build_model`
    puts on the run's envs)."""
    from sb3_a2d import A2DAlgorithm

    return method.needs_expert and issubclass(zoo_algorithm(method.algo), A2DAlgorithm)


def check_expert_normalisation(
    suite: str, methods: Sequence[str], envs: Sequence[str], overrides: tuple[tuple[str, Any], ...] = ()
) -> None:
    """Fail before any run starts if a method that uses the RL (MDP) expert otherwise than as its algorithm's
    ``expert=`` (Pre-Enc, which pretrains its encoder on the expert's rollouts) would run on an entry that
    normalises observations: the runner scales the expert's keys with the statistics it was trained under only on
    the envs of a method that :func:`takes_expert_policy`."""
    family = FAMILIES[suite]
    refused = [
        f"{method} on {env}"
        for method in methods
        if family.methods[method].needs_expert and not takes_expert_policy(family.methods[method])
        for env in envs
        if resolve(suite, env, method, overrides).config.normalize
    ]
    if refused:
        raise SystemExit(
            f"{', '.join(refused)}: these methods use the RL (MDP) expert outside their algorithm's expert= argument, "
            "where the runner does not give it observations scaled with the VecNormalize statistics it was trained "
            "under (only AIL's envs do), on entries that normalise observations: leave the methods out (--methods) "
            "or run them on an entry without normalize"
        )
