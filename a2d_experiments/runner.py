"""The experiment runner's names in one place: every (env, method, seed) run of a comparison, resumable, in
parallel, crash-safe (``python -m a2d_experiments run``: :mod:`a2d_experiments.cli`).

Each job has its module:

- :mod:`~a2d_experiments.planning`: what runs exist (:class:`RunSpec`, :func:`plan_runs`), their settings and
  budgets (:func:`default_budget`);
- :mod:`~a2d_experiments.hyperparams`: the hyperparameters a run is built with (:func:`resolve`) and how a
  recorded result compares with today's (:func:`comparable`);
- :mod:`~a2d_experiments.experts`: the RL (MDP) expert that AIL and Pre-Enc start from, with the observation
  normalisation it was trained under (:mod:`~a2d_experiments.normalisation`);
- :mod:`~a2d_experiments.training`: running one run in its attempt folder and committing it (:func:`train`,
  :func:`execute`, :func:`run`);
- :mod:`~a2d_experiments.evaluation`: the evaluation loop, each progress row and the final evaluation;
- :mod:`~a2d_experiments.scheduler`: running many (:func:`run_all`), with the progress bar of
  :mod:`~a2d_experiments.progress`, on a backend of :mod:`~a2d_experiments.backends`;
- :mod:`~a2d_experiments.storage` and :mod:`~a2d_experiments.run_data`: run folders, locks, atomic files,
  and the checks that a run's files are what the runner writes;
- :mod:`~a2d_experiments.cli`: the command line (:func:`run_parser`, :func:`main`).

This module was the whole runner once; scripts and tests import its names from here and assign them (a monkeypatch
of ``runner.train``, say). An assignment to one of its names here is made in every module above that holds the
same object under that name, so it reaches the code that uses it, as it did when that code was here.
"""

import sys
import types
from typing import Any

from a2d_experiments import cli, evaluation, experts, hyperparams, planning, scheduler, storage, training
from a2d_experiments.backends import Backend, make_backend, report_progress
from a2d_experiments.cli import backend_of, run_parser
from a2d_experiments.cli import run_main as main
from a2d_experiments.evaluation import evaluate_model, final_evaluation
from a2d_experiments.experts import expert_fingerprint, expert_ready, remove_stale_expert
from a2d_experiments.hyperparams import (
    Resolved,
    check_overrides,
    comparable,
    constructor_arguments,
    constructor_defaults,
    constructor_parameters,
    current_names,
    differing_hyperparams,
    env_registration,
    policy_defaults,
    resolve,
)
from a2d_experiments.planning import DEVICE, RunSpec, default_budget, parse_overrides, plan_runs
from a2d_experiments.run_data import PROGRESS_COLUMNS
from a2d_experiments.scheduler import BUSY_RETRY_SECONDS, POLL_SECONDS, run_all
from a2d_experiments.training import (
    EVAL_N_ENVS,
    Outcome,
    RunEvalCallback,
    build_model,
    execute,
    pretrain_encoder,
    run,
    set_aside_if_damaged,
    train,
)

__all__ = [
    "BUSY_RETRY_SECONDS",
    "DEVICE",
    "EVAL_N_ENVS",
    "POLL_SECONDS",
    "PROGRESS_COLUMNS",
    "Backend",
    "Outcome",
    "Resolved",
    "RunEvalCallback",
    "RunSpec",
    "backend_of",
    "build_model",
    "check_overrides",
    "comparable",
    "constructor_arguments",
    "constructor_defaults",
    "constructor_parameters",
    "current_names",
    "default_budget",
    "differing_hyperparams",
    "env_registration",
    "evaluate_model",
    "execute",
    "expert_fingerprint",
    "expert_ready",
    "final_evaluation",
    "main",
    "make_backend",
    "parse_overrides",
    "plan_runs",
    "policy_defaults",
    "pretrain_encoder",
    "remove_stale_expert",
    "report_progress",
    "resolve",
    "run",
    "run_all",
    "run_parser",
    "set_aside_if_damaged",
    "storage",
    "train",
]

#: The modules the runner's code lives in, where an assignment here is made too
_MODULES = (planning, hyperparams, experts, training, evaluation, scheduler, cli)
_MISSING = object()


class _Runner(types.ModuleType):
    """This module, whose assignments reach the modules that use the name (see the module's docstring)."""

    def __setattr__(self, name: str, value: Any) -> None:
        current = self.__dict__.get(name, _MISSING)
        if current is not _MISSING:
            for module in _MODULES:
                if vars(module).get(name, _MISSING) is current:
                    setattr(module, name, value)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Runner
