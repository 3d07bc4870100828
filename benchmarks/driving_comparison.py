"""The paper's Fig. 6 comparison on the occluded-pedestrian scenario: the ``driving`` suite of the experiment
runner, under this script's former name.

    python benchmarks/driving_comparison.py --methods a2d,ail,rl_mdp,rl_image --seeds 3 --workers 2
    python benchmarks/driving_comparison.py --methods a2d --set beta=0.0     # A2D variants: overrides of its entry
    python benchmarks/driving_comparison.py --summary                        # table and curves of the runs so far

are ``python -m sb3_a2d.experiments run --suite driving ...`` and ``python -m sb3_a2d.experiments report --suite
driving ...`` (``--summary`` takes the report's options: ``--results``, ``--out``, ``--allow-stale``). Runs go to
``results/driving/<env>/<method>/seed_<n>/``; the methods and their rl-zoo entries are listed in
:data:`sb3_a2d.experiments.families.DRIVING`: ``a2d``, ``ail`` (a frozen ``PrivilegedDriver`` behaviour-cloned into
an SB3 policy, :func:`sb3_a2d.experiments.cloning.clone_privileged_driver`), ``a2d_pretrained`` (A2D whose expert
starts from that clone), ``rl_mdp`` and ``rl_image``. The rows of the former JSON-lines file are kept in
``results/driving/driving_comparison.jsonl``, their table and plot in ``results/driving/report/``.
"""

import sys
from collections.abc import Sequence

from sb3_a2d.experiments.cli import main as experiments


def main(argv: Sequence[str] | None = None) -> None:
    """Forward to ``python -m sb3_a2d.experiments run|report --suite driving``."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--summary" in argv:
        argv.remove("--summary")
        experiments(["report", "--suite", "driving", *argv])
    else:
        experiments(["run", "--suite", "driving", *argv])


if __name__ == "__main__":
    main()
