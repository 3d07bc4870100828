"""The command line of the experiment runner.

    python -m sb3_a2d.experiments run --suite gridworld|driving|external --env ... --methods ... --seeds N \\
        --budget ... --workers W --out results/<suite>
    python -m sb3_a2d.experiments report --suite ... --results results/<suite> --out results/<suite>/report
    python -m sb3_a2d.experiments zoo-view --results results/<suite> --out <folder>

``run --help``, ``report --help`` and ``zoo-view --help`` list every option.
"""

import sys
from collections.abc import Sequence
from typing import Any

USAGE = (
    "usage: python -m sb3_a2d.experiments {run,report,zoo-view} [options]\n"
    "  run       train every (env, method, seed) run of a suite that is not finished yet\n"
    "  report    tables and curves of a suite's finished runs\n"
    "  zoo-view  the finished runs as rl-zoo log folders, for rl_zoo3.plots\n"
    "Options: python -m sb3_a2d.experiments run --help (or report --help, zoo-view --help)"
)


def main(argv: Sequence[str] | None = None) -> Any:
    """Dispatch ``run``, ``report`` and ``zoo-view``.

    :param argv: The arguments (default: ``sys.argv[1:]``)
    :return: what the command returns: ``run`` the counts of :func:`sb3_a2d.experiments.runner.run_all`,
        ``report`` the files it wrote, ``zoo-view`` the run folders it laid out
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("run", "report", "zoo-view"):
        if argv and argv[0] in ("-h", "--help"):
            print(USAGE)
            return None
        raise SystemExit(f"{USAGE}\nexpected run, report or zoo-view, got {argv[0] if argv else 'nothing'}")
    if argv[0] == "run":
        from sb3_a2d.experiments.runner import main as run_main

        return run_main(argv[1:])
    if argv[0] == "zoo-view":
        from sb3_a2d.experiments.zoo_logs import main as zoo_view_main

        return zoo_view_main(argv[1:])
    from sb3_a2d.experiments.report import main as report_main

    return report_main(argv[1:])
