"""Planning runs: which (env, method, seed) runs a command asks for, and every setting each one uses.

A :class:`RunSpec` is one run: its env, method, seed, budget, evaluation settings and results root, from which
follow its folder (:mod:`a2d_experiments.storage`), whether it is finished, and the settings a finished run
must have been made with to count as this one. :func:`plan_runs` turns the ``run`` command's arguments into the
list of runs, in the order they are handed out (seed outermost), with the RL (MDP) runs that AIL and Pre-Enc start
from; :func:`default_budget` is the interactions of every method of an env when ``--budget`` is not given.
"""

import argparse
import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from a2d_experiments import storage
from a2d_experiments.families import FAMILIES, Family, Method
from a2d_experiments.hyperparams import check_expert_normalisation, check_overrides

#: The PyTorch devices a run may ask for
DEVICE = re.compile(r"cpu|cuda(:\d+)?|mps|auto")


@dataclass(frozen=True)
class RunSpec:
    """One (env, method, seed) run and every setting it uses.

    :param env: Short env name of the family (``--env``)
    :param method: Method name of the family
    :param seed: Seed of the run (the evaluation envs use ``10_000 + seed``)
    :param budget: Interactions of the run's own training (``None``: :func:`default_budget`)
    :param out: Results root
    :param overrides: ``--set`` overrides of the entry, as ``(key, value)`` pairs
    :param eval_freq: Interactions between evaluations
    :param eval_interactions: Env steps an evaluation stops after (``None``: it waits for its episodes)
    :param eval_episodes: Episodes of an evaluation
    :param final_eval_episodes: Episodes of the final evaluation
    :param expert_budget: RL (MDP) interactions at which its expert is saved (``None``: the whole budget)
    :param pretrain_samples: Pre-Enc's interactions of the expert for its encoder's data
    :param pretrain_epochs: Pre-Enc's encoder epochs
    :param suite: The family (``--suite``)
    :param device: PyTorch device the run trains on (``--device``: ``cpu``, ``cuda``, ``cuda:<n>``, ``auto``);
        recorded in the run's spec, not among the settings a finished run must match
    """

    env: str
    method: str
    seed: int
    budget: int | None
    out: str
    overrides: tuple[tuple[str, Any], ...] = ()
    eval_freq: int = 20_000
    eval_interactions: int | None = 2000
    eval_episodes: int = 500
    final_eval_episodes: int = 2000
    expert_budget: int | None = 122_880
    pretrain_samples: int = 10_000
    pretrain_epochs: int = 100
    suite: str = "gridworld"
    device: str = "cpu"

    def __post_init__(self) -> None:
        # A run with no interactions or no evaluation would be committed as a finished run that means nothing
        positive = {
            "eval_freq": self.eval_freq,
            "eval_episodes": self.eval_episodes,
            "final_eval_episodes": self.final_eval_episodes,
            "pretrain_samples": self.pretrain_samples,
            "pretrain_epochs": self.pretrain_epochs,
        }
        for name in ("budget", "eval_interactions", "expert_budget"):
            if getattr(self, name) is not None:
                positive[name] = getattr(self, name)
        refused = {name: value for name, value in positive.items() if not isinstance(value, int) or value < 1}
        if self.seed < 0:
            refused["seed"] = self.seed
        if not DEVICE.fullmatch(self.device):
            raise ValueError(f"RunSpec: device {self.device!r} is not cpu, cuda, cuda:<n>, mps or auto")
        if refused:
            listed = ", ".join(f"{name}={value!r}" for name, value in refused.items())
            raise ValueError(f"RunSpec needs positive integers (a seed of at least 0), got {listed}")
        family = FAMILIES.get(self.suite)
        if family is None or self.method not in family.methods or self.env not in family.envs:
            raise ValueError(f"RunSpec: no method {self.method!r} or env {self.env!r} in the suite {self.suite!r}")

    @property
    def family(self) -> Family:
        return FAMILIES[self.suite]

    @property
    def method_spec(self) -> Method:
        return self.family.methods[self.method]

    @property
    def needs_expert(self) -> bool:
        return self.method_spec.needs_expert

    @property
    def method_folder(self) -> str:
        return self.method + "".join(f"@{key}={value}" for key, value in self.overrides)

    @property
    def folder(self) -> Path:
        return Path(self.out) / self.env / self.method_folder / f"seed_{self.seed}"

    @property
    def finished(self) -> bool:
        """Whether the run is committed (its files may still be damaged: :meth:`damage`)."""
        return storage.is_finished(self.folder)

    def damage(self) -> list[str]:
        """What is wrong with the files of this finished run (:func:`a2d_experiments.storage.check_run`;
        empty for a sound run, or one that is not finished)."""
        return storage.check_run(self.folder)[2] if self.finished else []

    @property
    def sound(self) -> bool:
        """Whether the run is finished and its files are sound."""
        return self.finished and not self.damage()

    @property
    def saves_expert(self) -> bool:
        """Whether this is an RL (MDP) run whose policy other methods of its family start from."""
        return self.method == "rl_mdp" and any(method.needs_expert for method in self.family.methods.values())

    def expert_spec(self) -> "RunSpec":
        """The RL (MDP) run of this env and seed, whose expert this run starts from."""
        return replace(self, method="rl_mdp", overrides=())

    @property
    def expert_folder(self) -> Path:
        """Where the RL (MDP) run of this env and seed commits its expert."""
        return storage.expert_folder(self.expert_spec().folder)

    @property
    def expert_interactions(self) -> int:
        """Interactions after which the RL (MDP) run saves its expert."""
        return int(self.expert_budget if self.expert_budget is not None else self.budget or 0)

    def settings(self) -> dict[str, Any]:
        """The settings this run's numbers depend on (the expert's budget only where an expert is involved)."""
        names = ["budget", "overrides", "eval_freq", "eval_interactions", "eval_episodes", "final_eval_episodes"]
        if self.saves_expert or self.needs_expert:
            names.append("expert_budget")
        if self.method == "pre_enc":
            names += ["pretrain_samples", "pretrain_epochs"]
        # Through JSON, as result.json stores them (tuples become lists)
        return json.loads(json.dumps({name: getattr(self, name) for name in names}))

    def check_recorded_settings(self) -> None:
        """Refuse to count a finished run made with other settings than this command's as one of its runs.

        :raises SystemExit: naming the differing settings and the ways out
        """
        recorded = storage.read_result(self.folder / storage.RESULT_FILE).get("spec") or {}
        differing = {
            name: (recorded.get(name), value) for name, value in self.settings().items() if recorded.get(name) != value
        }
        if differing:
            listed = ", ".join(f"{name} {old!r} there, {new!r} asked" for name, (old, new) in differing.items())
            raise SystemExit(
                f"{self.folder} was run with other settings ({listed}): pass the same settings, choose another --out, "
                "or delete that folder to rerun it"
            )


def default_budget(suite: str, env: str) -> int:
    """The interactions every method of a config trains for by default: the largest ``n_timesteps`` of the
    entries the suite's methods use on ``env`` (the same for all of them, whichever a command asks for, so that
    RL (MDP) also reaches the expert's budget)."""
    import a2d_envs  # noqa: F401
    from sb3_a2d.zoo import load_zoo_config

    family = FAMILIES[suite]
    algos = sorted({method.algo for method in family.methods.values()})
    return max(int(load_zoo_config(algo, family.envs[env].env_id).n_timesteps) for algo in algos)


def parse_overrides(pairs: Sequence[str]) -> tuple[tuple[str, Any], ...]:
    """``["gae_lambda=0.5", ...]`` → ``(("gae_lambda", 0.5), ...)`` with YAML-typed values."""
    overrides = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects key=value (e.g. --set gae_lambda=0.5), got {pair!r}")
        overrides.append((key, yaml.safe_load(value)))
    return tuple(overrides)


def plan_runs(args: argparse.Namespace) -> list[RunSpec]:
    """The requested runs, with the RL (MDP) runs that AIL / Pre-Enc start from added where needed; seed
    outermost, then method, then env, so that a command cut short leaves whole seeds finished."""
    family = FAMILIES[args.suite]
    envs = list(args.env) if args.env else list(family.envs)
    unknown_envs = [env for env in envs if env not in family.envs]
    if unknown_envs:
        raise SystemExit(f"Unknown env {unknown_envs} in the {family.name} suite: choose from {list(family.envs)}")
    try:
        methods = family.expand_methods(args.methods or family.default_methods)
    except ValueError as error:
        raise SystemExit(str(error)) from None
    if any(family.methods[method].needs_expert for method in methods) and "rl_mdp" not in methods:
        methods.insert(0, "rl_mdp")  # AIL and Pre-Enc start from its expert
    budgets = {env: args.budget if args.budget is not None else default_budget(family.name, env) for env in envs}
    expert_budget = args.expert_budget if args.expert_budget is not None else family.expert_budget
    if expert_budget is not None and "rl_mdp" in methods and any(family.methods[m].needs_expert for m in methods):
        short = [env for env, budget in budgets.items() if budget < expert_budget]
        if short:
            raise SystemExit(
                f"--budget {budgets[short[0]]} is below --expert-budget {expert_budget}: RL (MDP) would not reach it "
                f"(pass a larger --budget or a smaller --expert-budget)"
            )
    overrides = parse_overrides(args.set)
    check_overrides(family.name, overrides, methods, envs)
    check_expert_normalisation(family.name, methods, envs, overrides)
    settings = dict(
        out=str(args.out if args.out is not None else Path("results") / family.name),
        eval_freq=args.eval_freq if args.eval_freq is not None else family.eval_freq,
        eval_interactions=args.eval_interactions if args.eval_interactions is not None else family.eval_interactions,
        final_eval_episodes=args.final_eval_episodes
        if args.final_eval_episodes is not None
        else family.final_eval_episodes,
        expert_budget=expert_budget,
        pretrain_samples=args.pretrain_samples,
        pretrain_epochs=args.pretrain_epochs,
        suite=family.name,
        device=args.device,
    )
    return [
        RunSpec(
            env,
            method,
            seed,
            budgets[env],
            overrides=overrides if method != "rl_mdp" else (),
            eval_episodes=args.eval_episodes if args.eval_episodes is not None else family.env_eval_episodes(env),
            **settings,
        )
        for seed in range(args.first_seed, args.first_seed + args.seeds)
        for method in methods
        for env in envs
    ]
