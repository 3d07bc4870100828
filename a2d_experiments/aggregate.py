"""An aggregate figure of a suite's final returns with `rliable <https://github.com/google-research/rliable>`_:
the interquartile mean (IQM) of normalised scores with stratified-bootstrap confidence intervals, and performance
profiles (the share of runs scoring above each threshold), as *Deep RL at the Edge of the Statistical Precipice*
(Agarwal et al., NeurIPS 2021) recommends for few seeds.

``python -m a2d_experiments report`` writes ``<suite>_aggregate.png`` next to the per-env curves, and a table
of the same numbers into the report, whenever the suite's envs have a return range (the gridworlds and the
external suite; not the driving scenario, whose report ranks its own metrics) and ``rliable`` is installed (the
``plots`` extra). Scores are normalised per env so that envs with different reward scales can be pooled:

- gridworlds: ``(return - blind imitation) / (MDP optimum - blind imitation)``: 0 is imitating the MDP expert
  blindly (the failure A2D fixes), 1 the MDP optimum, which the trainee cannot reach; the POMDP optimum lies
  between (Tiger Door: 0.93);
- external suite: ``(return - low) / (high - low)`` with each env's return range
  (:attr:`a2d_experiments.families.EnvConfig.return_range`).
"""

from collections import defaultdict
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from a2d_envs.optional import require
from a2d_experiments.storage import atomic_path

#: Bootstrap resamples: the intervals' Monte Carlo error is well below their width at this count, in seconds
BOOTSTRAP_REPS = 2000
CONFIDENCE = 0.95
#: Thresholds of the performance profiles (normalised score)
TAUS = np.linspace(-0.5, 1.1, 33)


def score_matrices(
    runs: Sequence[dict[str, Any]], normaliser: Callable[[str], tuple[float, float] | None], metric: str
) -> dict[str, dict[str, np.ndarray]]:
    """``method folder -> {env: normalised final scores of its seeds}`` of the finished runs.

    :param runs: Runs as :func:`a2d_experiments.storage.read_runs` gives them
    :param normaliser: ``env -> (score 0, score 1)`` returns, or ``None`` for an env left out
    :param metric: The ``result.json`` key of the final return
    """
    scores: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for run in runs:
        result = run.get("result")
        bounds = normaliser(run["env"])
        if not result or bounds is None or result.get(metric) is None:
            continue
        low, high = bounds
        scores[run["method_folder"]][run["env"]].append((float(result[metric]) - low) / (high - low))
    return {method: {env: np.asarray(values) for env, values in envs.items()} for method, envs in scores.items()}


def rectangular(per_env: dict[str, np.ndarray]) -> np.ndarray:
    """The ``(runs, tasks)`` array rliable takes: every env cut to the seed count of the env with fewest."""
    n_runs = min(len(values) for values in per_env.values())
    return np.stack([per_env[env][:n_runs] for env in sorted(per_env)], axis=1)


def aggregate(
    scores: dict[str, dict[str, np.ndarray]], seed: int = 0, reps: int | None = None
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray], dict[str, np.ndarray]]:
    """IQM and its interval, and performance profiles and their bands, per method.

    :param scores: :func:`score_matrices`
    :param seed: Seeds the bootstrap, so that a report is the same each time it is written
    :param reps: Bootstrap resamples (default :data:`BOOTSTRAP_REPS`)

    :return: ``iqm`` (``method -> [IQM]``), ``iqm_ci`` (``method -> [[low], [high]]``), ``profiles``
        (``method -> share above each of``:data:`TAUS`) and ``profile_cis``
    """
    from rliable import library, metrics

    reps = BOOTSTRAP_REPS if reps is None else reps
    matrices = {method: rectangular(per_env) for method, per_env in scores.items()}
    # rliable's bootstraps draw their resamples from NumPy's global generator, so that generator is seeded before
    # each. Its random_state argument only seeds arch's own generator, unused there, and arch deprecates it
    np.random.seed(seed)
    iqm, iqm_ci = library.get_interval_estimates(
        matrices,
        lambda matrix: np.array([metrics.aggregate_iqm(matrix)]),
        reps=reps,
        confidence_interval_size=CONFIDENCE,
    )
    np.random.seed(seed)
    profiles, profile_cis = library.create_performance_profile(
        matrices, TAUS, reps=reps, confidence_interval_size=CONFIDENCE
    )
    return iqm, iqm_ci, profiles, profile_cis


def write_aggregate(
    runs: Sequence[dict[str, Any]],
    normaliser: Callable[[str], tuple[float, float] | None],
    out: Path,
    name: str,
    labels: dict[str, str] | None = None,
    metric: str = "final_trainee_return",
    normalisation: str = "",
    reps: int | None = None,
) -> tuple[list[Path], list[str]]:
    """Write ``<out>/<name>_aggregate.png`` and return its Markdown table.

    :param runs: The suite's runs
    :param normaliser: ``env -> (return scored 0, return scored 1)``, or ``None`` to leave the env out
    :param out: The report folder
    :param name: The suite's name (the figure's file name)
    :param labels: ``method folder -> label`` (default: the folder names)
    :param metric: The ``result.json`` key of the final return
    :param normalisation: One sentence on what 0 and 1 are, for the table's header
    :param reps: Bootstrap resamples (default :data:`BOOTSTRAP_REPS`, read when called)
    :return: the figure written (none where no env can be normalised or rliable is missing) and the table's lines
    """
    scores = score_matrices(runs, normaliser, metric)
    if not scores:
        return [], []
    require("rliable", "plots", "The report's aggregate figure (rliable's interval estimates)")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = labels or {}
    methods = sorted(scores, key=lambda method: labels.get(method, method))
    reps = BOOTSTRAP_REPS if reps is None else reps
    iqm, iqm_ci, profiles, profile_cis = aggregate(scores, reps=reps)
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 0.45 * len(methods) + 2.5))
    colours = plt.get_cmap("tab10")
    for index, method in enumerate(methods):
        low, high = iqm_ci[method][:, 0]
        left.barh(index, high - low, left=low, height=0.6, color=colours(index % 10), alpha=0.6)
        left.plot([iqm[method][0]] * 2, [index - 0.3, index + 0.3], color="black")
        right.plot(TAUS, profiles[method], color=colours(index % 10), label=labels.get(method, method))
        right.fill_between(TAUS, profile_cis[method][0], profile_cis[method][1], color=colours(index % 10), alpha=0.2)
    left.set_yticks(range(len(methods)), [labels.get(method, method) for method in methods])
    left.set_xlabel(f"IQM of normalised final return ({CONFIDENCE:.0%} bootstrap CI)")
    right.set_xlabel("normalised final return τ")
    right.set_ylabel("share of runs with score > τ")
    right.legend(fontsize="small")
    for axis in (left, right):
        axis.axvline(0.0, color="grey", linewidth=0.5)
        axis.axvline(1.0, color="grey", linewidth=0.5)
    figure.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    path = out / f"{name}_aggregate.png"
    with atomic_path(path) as temporary:
        figure.savefig(temporary, dpi=100)
    plt.close(figure)
    lines = [
        "## Aggregate (rliable)",
        "",
        f"Interquartile mean of the normalised final returns over every (env, seed) run of a method, with "
        f"{CONFIDENCE:.0%} stratified-bootstrap intervals ({reps} resamples); a method's envs are cut "
        f"to the seed count of its env with fewest. {normalisation}".rstrip(),
        "",
        # Markdown tables are written by hand (why: a2d_experiments.summaries)
        "| method | IQM | 95 % CI | envs | runs |",
        "|---|---|---|---|---|",
    ]
    for method in methods:
        matrix = rectangular(scores[method])
        low, high = iqm_ci[method][:, 0]
        lines.append(
            f"| {labels.get(method, method)} | {iqm[method][0]:.2f} | [{low:.2f}, {high:.2f}] | "
            f"{matrix.shape[1]} | {matrix.size} |"
        )
    lines += ["", f"![{path.stem}]({path.name})", ""]
    return [path], lines
