"""The command line of the experiment runner.

    python -m a2d_experiments run --suite gridworld|driving|external --env ... --methods ... --seeds N \\
        --budget ... --workers W --out results/<suite>
    python -m a2d_experiments report --suite ... --results results/<suite> --out results/<suite>/report
    python -m a2d_experiments zoo-view --results results/<suite> --out <folder>

``run --help``, ``report --help`` and ``zoo-view --help`` list every option.

Before a command starts its work, it checks that the optional packages it needs are there
(:data:`COMMAND_PACKAGES`; for ``run``, also those of its envs and of ``--backend submitit``), and otherwise names
the ``pip install "sb3-a2d[<extra>]"`` that brings them.

The ``run`` command's options are here (:func:`run_parser`); those of ``report`` and ``zoo-view`` are in
:mod:`a2d_experiments.report` and :mod:`a2d_experiments.zoo_view`.
"""

import argparse
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from a2d_envs.optional import require

if TYPE_CHECKING:
    from a2d_experiments.backends import Backend

#: What ``run --help`` says first
RUN_DESCRIPTION = (
    "The experiment runner: every (env, method, seed) run of a comparison, resumable, in parallel, crash-safe.\n"
    """
    python -m a2d_experiments run --suite gridworld --env TigerDoor FrozenLake --methods main --seeds 5 \\
        --budget 400000 --workers 2 --out results/gridworld

Each run trains in ``<out>/<env>/<method>/seed_<n>.partial/`` and is committed, progress and result together,
by renaming that folder to ``seed_<n>/`` (see :mod:`a2d_experiments.storage`). A run holds a lock while it
trains, and checks again under the lock that no other command has finished it, so two commands on one ``--out``
share its runs: each run is trained once, and each command returns once all of its runs are finished. A killed
command leaves no process behind (:mod:`a2d_experiments.backends`) and its unfinished runs are redone from
scratch by the next one. A finished run whose files are damaged (:func:`a2d_experiments.storage.check_run`)
counts as unfinished: the next command moves it aside, says so, and trains it again.

Hyperparameters come from the package's rl-zoo files (``zoo_configs/<algo>.yml``, the entries
``python -m sb3_a2d.train`` uses), with what makes each method that method (:mod:`a2d_experiments.families`)
and the ``--set key=value`` overrides on top (which also name the run folder). Every ``result.json`` records the
hyperparameters the model was built with, the code's commit and the package versions.
"""
)

#: The optional packages each command imports (module, extra that brings it)
COMMAND_PACKAGES: dict[str, tuple[tuple[str, str], ...]] = {
    # Run folders are locked with filelock; the progress bar is tqdm's; methods are built from rl-zoo entries
    "run": tuple((module, "experiments") for module in ("filelock", "tqdm", "yaml", "rl_zoo3", "optuna")),
    "report": (("filelock", "experiments"), ("matplotlib", "plots"), ("rliable", "plots")),
    "zoo-view": (("filelock", "experiments"),),
}

USAGE = (
    "usage: python -m a2d_experiments {run,report,zoo-view} [options]\n"
    "  run       train every (env, method, seed) run of a suite that is not finished yet\n"
    "  report    tables and curves of a suite's finished runs\n"
    "  zoo-view  the finished runs as rl-zoo log folders, for rl_zoo3.plots\n"
    "Options: python -m a2d_experiments run --help (or report --help, zoo-view --help)"
)


def main(argv: Sequence[str] | None = None) -> Any:
    """Dispatch ``run``, ``report`` and ``zoo-view``.

    :param argv: The arguments (default: ``sys.argv[1:]``)
    :return: what the command returns: ``run`` the counts of :func:`a2d_experiments.scheduler.run_all`,
        ``report`` the files it wrote, ``zoo-view`` the run folders it laid out
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("run", "report", "zoo-view"):
        if argv and argv[0] in ("-h", "--help"):
            print(USAGE)
            return None
        raise SystemExit(f"{USAGE}\nexpected run, report or zoo-view, got {argv[0] if argv else 'nothing'}")
    require_packages(argv[0], argv[1:])
    if argv[0] == "run":
        return run_main(argv[1:])
    if argv[0] == "zoo-view":
        from a2d_experiments.zoo_view import main as zoo_view_main

        return zoo_view_main(argv[1:])
    from a2d_experiments.report import main as report_main

    return report_main(argv[1:])


def console_main() -> None:
    """The ``sb3-a2d-experiments`` console script: :func:`main` on ``sys.argv[1:]``, its return value left out
    (a console script hands what its function returns to ``sys.exit``, which reads anything but ``None`` or 0 as
    a failure); a failed command still exits non-zero through ``SystemExit``."""
    main()


def require_packages(command: str, argv: Sequence[str]) -> None:
    """Check that the optional packages ``command`` needs with ``argv`` are there, before it starts its work.

    ``run`` also needs the packages of its envs (highway-env for the driving suites, MiniGrid for the external
    suite's MiniGrid ids: :func:`a2d_envs.require_env_packages`) and, with ``--backend submitit``, submitit.

    :param command: ``"run"``, ``"report"`` or ``"zoo-view"``
    :param argv: Its arguments
    :raises ImportError: naming the missing package and the ``pip install "sb3-a2d[<extra>]"`` that brings it
    """
    if "-h" in argv or "--help" in argv:
        return  # the help needs none of them
    for module, extra in COMMAND_PACKAGES[command]:
        require(module, extra, f"python -m a2d_experiments {command}")
    if command != "run":
        return
    import a2d_envs
    from a2d_experiments.backends import SUBMITIT_PURPOSE
    from a2d_experiments.families import FAMILIES

    args = run_parser().parse_args(list(argv))
    family = FAMILIES[args.suite]
    for env in args.env or family.envs:
        if env in family.envs:  # an unknown one is the runner's to report
            a2d_envs.require_env_packages(family.envs[env].env_id)
    if args.backend == "submitit":
        require("submitit", "experiments", SUBMITIT_PURPOSE)


# ----- the run command -----


def _bounded_int(minimum: int, fix: str) -> Any:
    """An argparse ``type`` that refuses integers below ``minimum``; argparse names the option, the message the
    fix."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"takes an integer, got {text!r}: {fix}") from None
        if value < minimum:
            kind = "a positive integer" if minimum == 1 else f"an integer of at least {minimum}"
            raise argparse.ArgumentTypeError(f"must be {kind}, got {value}: {fix}")
        return value

    return parse


def run_parser() -> argparse.ArgumentParser:
    """The ``run`` command's arguments (defaults of ``None`` are the family's)."""
    from a2d_experiments.families import FAMILIES

    parser = argparse.ArgumentParser(
        prog="python -m a2d_experiments run",
        description=RUN_DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--suite", default="gridworld", choices=list(FAMILIES), help="the env family")
    parser.add_argument("--env", nargs="+", default=None, help="short env names of the suite (default: all of them)")
    parser.add_argument("--methods", default=None, help="comma-separated methods or groups (default: the suite's)")
    parser.add_argument("--seeds", type=_bounded_int(1, "pass the number of seeds, e.g. --seeds 3"), default=1)
    parser.add_argument(
        "--first-seed", type=_bounded_int(0, "seeds are counted from 0, e.g. --first-seed 3"), default=0
    )
    parser.add_argument(
        "--budget",
        type=_bounded_int(
            1, "pass the interactions per run, e.g. --budget 200000, or leave it out for the entries' n_timesteps"
        ),
        default=None,
        help="interactions per run, the same for every method (default: the largest n_timesteps of the env's entries)",
    )
    parser.add_argument(
        "--workers",
        type=_bounded_int(1, "pass the number of runs at once, e.g. --workers 2 (1 runs them in this process)"),
        default=1,
        help="parallel runs (one process and one torch thread each; 1: in this process)",
    )
    parser.add_argument("--out", type=Path, default=None, help="results root (default: results/<suite>)")
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides")
    parser.add_argument(
        "--eval-freq", type=_bounded_int(1, "pass the interactions between evaluations, e.g. --eval-freq 20000")
    )
    parser.add_argument(
        "--eval-interactions",
        type=_bounded_int(1, "pass env steps per evaluation, e.g. --eval-interactions 2000"),
        help="env steps an evaluation stops after (gridworld: the paper's 2000)",
    )
    parser.add_argument(
        "--eval-episodes",
        type=_bounded_int(1, "pass episodes per evaluation, e.g. --eval-episodes 100"),
        help="episodes of an evaluation during training, on every env (default: the suite's, or an env's own)",
    )
    parser.add_argument(
        "--final-eval-episodes",
        type=_bounded_int(1, "pass episodes of the final evaluation, e.g. --final-eval-episodes 200"),
    )
    parser.add_argument(
        "--expert-budget",
        type=_bounded_int(1, "pass the RL (MDP) interactions AIL/Pre-Enc start from, e.g. --expert-budget 122880"),
        help="RL (MDP) interactions AIL and Pre-Enc start from (gridworld: 122,880, 60 iterations; else the budget)",
    )
    parser.add_argument(
        "--pretrain-samples",
        type=_bounded_int(1, "pass Pre-Enc's expert interactions, e.g. --pretrain-samples 10000"),
        default=10_000,
        help="Pre-Enc's expert interactions",
    )
    parser.add_argument(
        "--pretrain-epochs",
        type=_bounded_int(1, "pass Pre-Enc's encoder epochs, e.g. --pretrain-epochs 100"),
        default=100,
    )
    parser.add_argument(
        "--device",
        default="cpu",
        help="PyTorch device of every run: cpu (default: these networks are small), cuda, cuda:<n> or auto",
    )
    execution = parser.add_argument_group(
        "where runs execute",
        "--backend submitit hands each run to submitit as a job: SLURM where sbatch exists, else local subprocesses. "
        "--out and --submitit-folder must then be on a filesystem the jobs share; --workers is the jobs at once.",
    )
    execution.add_argument("--backend", choices=["local", "submitit"], default="local", help="default: local")
    execution.add_argument("--submitit-folder", type=Path, default=None, help="job files (default: <out>/.submitit)")
    execution.add_argument(
        "--submitit-cluster", choices=["slurm", "local", "debug"], default=None, help="default: SLURM if available"
    )
    execution.add_argument("--slurm-partition", default=None)
    execution.add_argument("--timeout-min", type=_bounded_int(1, "pass minutes, e.g. --timeout-min 600"), default=None)
    execution.add_argument("--cpus-per-task", type=_bounded_int(1, "e.g. --cpus-per-task 2"), default=None)
    execution.add_argument("--gpus-per-node", type=_bounded_int(0, "e.g. --gpus-per-node 1"), default=None)
    execution.add_argument("--mem-gb", type=_bounded_int(1, "e.g. --mem-gb 8"), default=None)
    execution.add_argument(
        "--slurm-additional",
        nargs="*",
        default=[],
        metavar="KEY=VALUE",
        help="more sbatch options, e.g. account=myproject qos=normal",
    )
    return parser


def backend_of(args: argparse.Namespace, out: str) -> "Backend":
    """The backend ``--backend`` and its options ask for."""
    from a2d_experiments.backends import make_backend

    if args.backend == "local":
        return make_backend(args.workers)
    parameters: dict[str, Any] = {
        name: getattr(args, name)
        for name in ("timeout_min", "cpus_per_task", "gpus_per_node", "mem_gb", "slurm_partition")
        if getattr(args, name) is not None
    }
    extra = dict(pair.split("=", 1) for pair in args.slurm_additional if "=" in pair)
    if len(extra) != len(args.slurm_additional):
        raise SystemExit(f"--slurm-additional expects key=value pairs, got {args.slurm_additional}")
    if extra:
        parameters["slurm_additional_parameters"] = extra
    folder = args.submitit_folder if args.submitit_folder is not None else Path(out) / ".submitit"
    return make_backend(args.workers, "submitit", folder, cluster=args.submitit_cluster, **parameters)


def run_main(argv: Sequence[str] | None = None) -> Counter:
    """``python -m a2d_experiments run ...``: plan the runs and run them."""
    from a2d_experiments import scheduler
    from a2d_experiments.planning import plan_runs

    args = run_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    specs = plan_runs(args)
    # The local backend is made by run_all, only when a run is left to train (it starts processes)
    backend = backend_of(args, specs[0].out) if specs and args.backend != "local" else None
    counts = scheduler.run_all(specs, args.workers, backend)
    out = specs[0].out if specs else args.out
    damaged = f", {counts['damaged']} damaged finished run(s) moved aside first" if counts["damaged"] else ""
    print(
        f"{len(specs)} run(s) in {out}: trained {counts['trained']}, {counts['skipped']} finished before, "
        f"{counts['finished_elsewhere']} finished by another command meanwhile{damaged}; "
        f"this command took {counts['seconds'] / 60:.1f} min"
    )
    return counts
