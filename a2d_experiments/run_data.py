"""What a run's files hold, and the checks that they are what the runner writes.

A run folder (:mod:`a2d_experiments.storage`) holds ``progress.csv``, one row per evaluation
(:data:`PROGRESS_COLUMNS`), and ``result.json``, which records the row count and SHA-256 of that progress
(:func:`file_digest`). A finished run is read back only after :func:`check_run` has found its files to be what the
runner writes: ``result.json`` a JSON object, ``progress.csv`` present, the one ``result.json`` records, parseable
and with values a run can produce (returns within the env's bounds, interaction counts that never drop, no
infinities). A run that is not is *damaged*: the report lists it instead of drawing it, and the runner moves it
aside and trains it again.

This module reads files and imports no other module of the runner but the families' data.
"""

import csv
import hashlib
import io
import json
import math
from pathlib import Path
from typing import Any

PROGRESS_FILE = "progress.csv"
RESULT_FILE = "result.json"
#: Columns of ``progress.csv``, one row per evaluation
PROGRESS_COLUMNS = (
    "interactions",
    "own_interactions",
    "trainee_return",
    "trainee_return_se",
    "trainee_episodes",
    "deterministic_return",
    "expert_return",
    "divergence",
    "beta",
    "wall_clock_s",
    "train_wall_clock_s",
)

#: Progress columns that count (interactions, episodes, seconds): finite, never negative
COUNT_COLUMNS = ("interactions", "own_interactions", "trainee_episodes", "wall_clock_s", "train_wall_clock_s")
#: Counts that are whole numbers
WHOLE_COLUMNS = ("interactions", "own_interactions", "trainee_episodes")
#: Counts that never drop from one evaluation to the next (a run's interactions and its clocks)
GROWING_COLUMNS = ("interactions", "own_interactions", "wall_clock_s", "train_wall_clock_s")
#: Progress columns that are mean episode returns (NaN where an evaluation completed no episode)
RETURN_COLUMNS = ("trainee_return", "deterministic_return", "expert_return")
#: Problems listed per file of a damaged run (the rest are counted)
LISTED_PROBLEMS = 5
#: A KL divergence computed in floating point may come out this far below 0
DIVERGENCE_SLACK = 1e-6


class DamagedFile(ValueError):
    """A file of a run that cannot be what the runner wrote.

    :param path: The file
    :param what: What is wrong with it (with the line, for a CSV file)
    """

    def __init__(self, path: Path, what: str) -> None:
        super().__init__(f"{path}: {what}")
        self.path = Path(path)
        self.what = what


def _digest(data: bytes, name: str) -> dict[str, Any]:
    rows = max(len(data.decode(errors="replace").splitlines()) - 1, 0)
    return {"file": name, "rows": rows, "sha256": hashlib.sha256(data).hexdigest()}


def file_digest(path: Path) -> dict[str, Any]:
    """The row count (header excluded) and SHA-256 of a progress file, as ``result.json`` records them."""
    return _digest(path.read_bytes(), path.name)


def read_result(path: Path) -> dict[str, Any]:
    """A ``result.json``.

    :raises DamagedFile: if it is not a JSON object
    """
    try:
        result = json.loads(Path(path).read_bytes())
    except UnicodeDecodeError as error:
        raise DamagedFile(path, f"not UTF-8 text ({error.reason} at byte {error.start})") from None
    except ValueError as error:
        raise DamagedFile(path, f"not JSON ({error})") from None
    if not isinstance(result, dict):
        raise DamagedFile(path, f"not a JSON object but a {type(result).__name__}")
    return result


def _progress_lines(path: Path, data: bytes | None = None) -> list[tuple[int, dict[str, float]]]:
    """The rows of a progress file as numbers, each with its line in the file (the header is line 1).

    :param data: The file's bytes, if already read
    :raises DamagedFile: naming the line, for a file that is not a CSV table of numbers
    """
    data = Path(path).read_bytes() if data is None else data
    try:
        text = data.decode()
    except UnicodeDecodeError as error:
        line = data[: error.start].count(b"\n") + 1
        raise DamagedFile(path, f"line {line}: not UTF-8 text ({error.reason})") from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if not header:
            raise DamagedFile(path, "line 1: no header (the file is empty)")
        if len(set(header)) != len(header) or not all(header):
            raise DamagedFile(path, f"line 1: the header {','.join(header)!r} has an empty or repeated column")
        lines = []
        for values in reader:
            if not values:
                continue  # a blank line
            line = reader.line_num
            if len(values) != len(header):
                raise DamagedFile(path, f"line {line}: {len(values)} values, but the header names {len(header)}")
            row = {}
            for name, value in zip(header, values, strict=True):
                try:
                    row[name] = float(value)
                except ValueError:
                    raise DamagedFile(path, f"line {line}, column {name}: {value!r} is not a number") from None
            lines.append((line, row))
    except csv.Error as error:
        raise DamagedFile(path, f"line {reader.line_num}: not CSV ({error})") from None
    return lines


def progress_rows(path: Path) -> list[dict[str, float]]:
    """The rows of a progress file, as numbers.

    :raises DamagedFile: naming the file and the line, for a file that is not a CSV table of numbers
    """
    return [row for _, row in _progress_lines(path)]


def _listed(problems: list[str]) -> list[str]:
    if len(problems) <= LISTED_PROBLEMS:
        return problems
    return [*problems[:LISTED_PROBLEMS], f"and {len(problems) - LISTED_PROBLEMS} more"]


def _out_of_bounds(value: float, bounds: tuple[float, float] | None, env: str) -> str | None:
    """Why a mean episode return cannot be one of ``env``'s, or ``None`` if it can be."""
    if bounds is None or math.isnan(value):
        return None
    low, high = bounds
    slack = 1e-6 * max(1.0, high - low)  # sums of float32 rewards
    if value > high + slack:
        return f"{value:g} is above {high:g}, the highest return an episode of {env} can have"
    if value < low - slack:
        return f"{value:g} is below {low:g}, the lowest return an episode of {env} can have"
    return None


def check_rows(
    lines: list[tuple[int, dict[str, float]]], bounds: tuple[float, float] | None, env: str = "the env"
) -> list[str]:
    """What a run cannot have written in its progress: infinities, counts that are negative, not whole, NaN or
    dropping from one evaluation to the next, returns outside the env's ``bounds``, a return without episodes (or
    episodes without a return), a negative standard error or divergence, a β outside [0, 1].

    :param lines: ``(line, row)`` pairs, as the file holds them
    :param bounds: The lowest and highest return an episode can have (``None``: unknown, not checked)
    :param env: The env's name, for the messages
    :return: one problem per bad value, naming its line and column
    """
    problems = []
    previous: dict[str, tuple[float, int]] = {}
    for line, row in lines:
        where = f"line {line}, column"
        for column, value in row.items():
            if math.isinf(value):
                problems.append(f"{where} {column}: {value} is not a finite number")
                continue
            if column in COUNT_COLUMNS:
                if math.isnan(value):
                    problems.append(f"{where} {column}: nan is not a count")
                    continue
                if value < 0:
                    problems.append(f"{where} {column}: {value:g} is negative")
                elif column in WHOLE_COLUMNS and value != int(value):
                    problems.append(f"{where} {column}: {value:g} is not a whole number")
            if column in GROWING_COLUMNS:
                if column in previous and value < previous[column][0]:
                    before, before_line = previous[column]
                    problems.append(
                        f"{where} {column}: {value:g} is below {before:g} on line {before_line} (it only grows)"
                    )
                previous[column] = (value, line)
            if column in RETURN_COLUMNS:
                reason = _out_of_bounds(value, bounds, env)
                if reason:
                    problems.append(f"{where} {column}: {reason}")
        episodes, mean = row.get("trainee_episodes"), row.get("trainee_return")
        if episodes is not None and mean is not None and math.isfinite(episodes):
            if episodes > 0 and math.isnan(mean):
                problems.append(f"{where} trainee_return: nan over {episodes:g} episodes")
            elif episodes == 0 and not math.isnan(mean):
                problems.append(f"{where} trainee_return: {mean:g} over no episode")
        if row.get("trainee_return_se", 0.0) < 0:
            problems.append(f"{where} trainee_return_se: {row['trainee_return_se']:g} is negative")
        if row.get("divergence", 0.0) < -DIVERGENCE_SLACK:
            problems.append(f"{where} divergence: {row['divergence']:g} is negative (a KL divergence cannot be)")
        beta = row.get("beta", 0.0)
        if not (math.isnan(beta) or 0.0 <= beta <= 1.0):
            problems.append(f"{where} beta: {beta:g} is outside [0, 1]")
    return problems


def check_result(result: dict[str, Any], bounds: tuple[float, float] | None, env: str = "the env") -> list[str]:
    """What a run cannot have written in its ``result.json``: counts and seconds that are not finite numbers of
    at least 0, final returns that are infinite or outside the env's ``bounds`` (the final evaluation completes
    its episodes, so its trainee return is a number), driving percentages outside [0, 100], a β outside [0, 1].

    :param result: The parsed ``result.json``
    :param bounds: The lowest and highest return an episode can have (``None``: unknown, not checked)
    :param env: The env's name, for the messages
    """
    problems = []

    def number(key: str, value: Any, nan: bool = False) -> float | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            problems.append(f"{key} is {value!r}, not a number")
            return None
        value = float(value)
        if math.isinf(value) or (math.isnan(value) and not nan):
            problems.append(f"{key} is {value}, not a finite number")
            return None
        return value

    for key in ("interactions", "own_interactions", "offset", "wall_clock_s", "final_trainee_episodes"):
        if key in result and (value := number(key, result[key])) is not None and value < 0:
            problems.append(f"{key} is {value:g}, negative")
    returns = {f"final_{column}": column != "trainee_return" for column in RETURN_COLUMNS}
    returns["clone_return"] = False
    for key, nan in returns.items():
        if key in result and (value := number(key, result[key], nan)) is not None:
            reason = _out_of_bounds(value, bounds, env)
            if reason:
                problems.append(f"{key}: {reason}")
    if "final_trainee_return_se" in result:
        value = number("final_trainee_return_se", result["final_trainee_return_se"], nan=True)
        if value is not None and value < 0:
            problems.append(f"final_trainee_return_se is {value:g}, negative")
    if "final_beta" in result:
        value = number("final_beta", result["final_beta"], nan=True)
        if value is not None and not (math.isnan(value) or 0.0 <= value <= 1.0):
            problems.append(f"final_beta is {value:g}, outside [0, 1]")
    if "final_divergence" in result:
        value = number("final_divergence", result["final_divergence"], nan=True)
        if value is not None and value < -DIVERGENCE_SLACK:
            problems.append(f"final_divergence is {value:g}, negative (a KL divergence cannot be)")
    scores = {key: value for key, value in result.items() if key.startswith("clone_") and key != "clone_return"}
    driving = result.get("driving", {})
    if not isinstance(driving, dict):
        problems.append(f"driving is {driving!r}, not an object")
        driving = {}
    for mode, metrics in driving.items():
        if not isinstance(metrics, dict):
            problems.append(f"driving.{mode} is {metrics!r}, not an object")
            continue
        if "return" in metrics and (value := number(f"driving.{mode}.return", metrics["return"])) is not None:
            reason = _out_of_bounds(value, bounds, env)
            if reason:
                problems.append(f"driving.{mode}.return: {reason}")
        scores.update({f"driving.{mode}.{key}": value for key, value in metrics.items() if key != "return"})
    for key, value in scores.items():
        # NaN where it does not apply (the child collisions of evaluations without a child)
        if (value := number(key, value, nan=True)) is None or math.isnan(value):
            continue
        if key.endswith("_pct") and not 0.0 <= value <= 100.0:
            problems.append(f"{key} is {value:g}, outside [0, 100]")
        elif value < 0 and key.endswith("_episodes"):
            problems.append(f"{key} is {value:g}, negative")
    return problems


def _bounds(folder: Path, result: dict[str, Any] | None) -> tuple[str, tuple[float, float] | None]:
    """The env of a run folder (``<env>/<method>/seed_<n>``) and the returns its episodes can have."""
    from a2d_experiments.families import possible_returns

    env = folder.parent.parent.name
    spec = result.get("spec") if result else None
    suite = spec.get("suite") if isinstance(spec, dict) else None
    return env, possible_returns(env, suite if isinstance(suite, str) else None)


def check_run(folder: Path, attempt: bool = False) -> tuple[dict[str, Any] | None, list[dict[str, float]], list[str]]:
    """Read a run folder and check that its files are what the runner writes.

    A finished run's ``result.json`` must be a JSON object and its ``progress.csv`` present, the one
    ``result.json`` records (row count and SHA-256), a CSV table of numbers with at least one row; the values of
    both must be ones a run can produce (:func:`check_rows`, :func:`check_result`). An attempt in progress has no
    ``result.json`` yet: only its progress is checked.

    :param folder: The run folder (``<env>/<method>/seed_<n>``, or its ``.partial`` attempt)
    :param attempt: Whether it is an attempt in progress
    :return: its result (``None`` for an attempt, or a ``result.json`` that cannot be read), its progress rows (as
        many as could be read) and the problems found, each naming the file (empty: the run is sound)
    """
    problems: list[str] = []
    result = None
    if not attempt:
        try:
            result = read_result(folder / RESULT_FILE)
        except DamagedFile as error:
            problems.append(f"{RESULT_FILE}: {error.what}")
        except OSError as error:
            problems.append(f"{RESULT_FILE}: cannot be read ({error.strerror or error})")
    env, bounds = _bounds(folder, result)
    recorded = result.get("progress") if result is not None else None
    if recorded is not None and not (isinstance(recorded, dict) and isinstance(recorded.get("sha256"), str)):
        problems.append(f"{RESULT_FILE}: progress is {recorded!r}, not the digest of a progress file")
        recorded = None
    rows: list[dict[str, float]] = []
    progress = folder / PROGRESS_FILE
    try:
        data = progress.read_bytes()
    except FileNotFoundError:
        counted = f" (result.json records {recorded.get('rows')} rows)" if recorded else ""
        problems.append(f"{PROGRESS_FILE} is missing{counted}")
        data = None
    except OSError as error:
        problems.append(f"{PROGRESS_FILE}: cannot be read ({error.strerror or error})")
        data = None
    if data is not None:
        if recorded is not None:
            actual = _digest(data, PROGRESS_FILE)
            if actual["sha256"] != recorded["sha256"]:
                problems.append(
                    f"{PROGRESS_FILE} is not the one result.json records ({recorded.get('rows')} rows, SHA-256 "
                    f"{recorded['sha256'][:12]}… there; {actual['rows']} rows, {actual['sha256'][:12]}… here): "
                    "it changed after the run was committed"
                )
        try:
            lines = _progress_lines(progress, data)
        except DamagedFile as error:
            problems.append(f"{PROGRESS_FILE}: {error.what}")
        else:
            rows = [row for _, row in lines]
            if not lines and not attempt:
                problems.append(f"{PROGRESS_FILE} has no rows (a run writes at least its last evaluation)")
            problems += [f"{PROGRESS_FILE}: {problem}" for problem in _listed(check_rows(lines, bounds, env))]
    if result is not None:
        problems += [f"{RESULT_FILE}: {problem}" for problem in _listed(check_result(result, bounds, env))]
    return result, rows, problems
