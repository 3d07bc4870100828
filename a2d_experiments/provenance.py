"""What a result was made with: the code's commit, the package versions, the machine, and hyperparameters in a
form JSON can hold and a later reader can compare."""

import functools
import importlib.metadata
import inspect
import os
import platform
import subprocess
from collections.abc import Sequence
from enum import Enum
from pathlib import Path
from typing import Any

#: Distributions whose versions every result records (``None`` where one is not installed)
DISTRIBUTIONS = ("torch", "stable-baselines3", "sb3-contrib", "rl-zoo3", "gymnasium", "numpy", "sb3-a2d")
#: Paths of a checkout whose changes make its code differ from the commit (the results root is left out: runs
#: write into it)
CODE_PATHS = ("sb3_a2d", "envs", "a2d_experiments", "zoo_configs", "setup.py")


def _git(root: Path, *arguments: str) -> str | None:
    try:
        completed = subprocess.run(
            ["git", "-C", str(root), *arguments], capture_output=True, text=True, timeout=30, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return completed.stdout if completed.returncode == 0 else None


@functools.lru_cache(maxsize=1)
def git_state() -> dict[str, Any]:
    """The commit of the checkout this package is imported from, and whether its code differs from it.

    Cached per process: a process runs the code it imported when it started.

    :return: ``{"git_commit": sha or None, "git_dirty": bool or None}``; both ``None`` where the package is not
        imported from a git checkout (an installed wheel, say): the package version then tells the code apart
    """
    import sb3_a2d

    package = Path(sb3_a2d.__file__).resolve().parent
    top = _git(package, "rev-parse", "--show-toplevel")
    if top is None:
        return {"git_commit": None, "git_dirty": None}
    root = Path(top.strip())
    if root.resolve() != package.parent.resolve():
        # Some other repository that happens to contain an installed copy: not this package's history
        return {"git_commit": None, "git_dirty": None}
    commit = _git(root, "rev-parse", "HEAD")
    status = _git(root, "status", "--porcelain", "--", *CODE_PATHS)
    return {
        "git_commit": commit.strip() if commit else None,
        "git_dirty": bool(status.strip()) if status is not None else None,
    }


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def package_versions(extra: Sequence[str] = ()) -> dict[str, str | None]:
    """Python's version and those of the libraries a result depends on.

    :param extra: Further distributions to record (the simulator of the run's env, e.g. ``"minigrid"``)
    """
    versions: dict[str, str | None] = {"python": platform.python_version()}
    versions.update({name: _version(name) for name in (*DISTRIBUTIONS, *extra)})
    return versions


def cpu_model() -> str | None:
    """The processor's model name (Linux's ``/proc/cpuinfo``; elsewhere what :func:`platform.processor` says, or
    ``None``)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or None


def provenance(extra: Sequence[str] = ()) -> dict[str, Any]:
    """Everything a result records about the code and the machine that made it.

    :param extra: Further distributions whose versions to record (see :func:`package_versions`)
    :return: ``git_commit``, ``git_dirty``, ``package_version``, ``versions`` (see :func:`package_versions`),
        ``cpu_count``, ``cpu`` (:func:`cpu_model`), ``torch_cpu_capability`` (the instruction set of torch's CPU
        kernels: the same code and seed give the same numbers only on the same kernels, so a rerun on another
        processor may differ), ``platform``
    """
    import torch

    from sb3_a2d import __version__

    return {
        **git_state(),
        "package_version": __version__,
        "versions": package_versions(extra),
        "cpu_count": os.cpu_count(),
        "cpu": cpu_model(),
        "torch_cpu_capability": torch.backends.cpu.get_cpu_capability(),
        "platform": platform.platform(),
    }


def dotted_name(value: Any) -> str:
    """``module.QualifiedName`` of a class or function."""
    return f"{value.__module__}.{value.__qualname__}"


def jsonable(value: Any) -> Any:
    """``value`` in a form JSON holds and equality compares: classes and functions by dotted name, schedules and
    other objects by their ``repr`` (by class name where the repr only names a memory address), tuples as lists,
    NumPy scalars and arrays as numbers and lists, paths as strings.

    :param value: A hyperparameter value, e.g. ``policy_kwargs``
    :return: the JSON-safe value
    """
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, Enum):
        return value.name
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, dict):
        return {str(key): jsonable(item) for key, item in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        items = sorted(value, key=repr) if isinstance(value, (set, frozenset)) else value
        return [jsonable(item) for item in items]
    if inspect.isclass(value) or inspect.isfunction(value) or inspect.isbuiltin(value):
        return dotted_name(value)
    if hasattr(value, "item") and hasattr(value, "dtype"):  # NumPy and torch scalars and arrays
        return jsonable(value.tolist())
    text = repr(value)
    if " at 0x" in text or text.startswith("<") or "\n" in text:
        # An address differs from process to process, and a module's repr lists its layers: the class is what can
        # be compared
        return f"<{dotted_name(type(value))}>"
    return text
