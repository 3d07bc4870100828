"""The package as PyPI would hold it, and the maintainer's commands.

- pyproject.toml's ``[build-system]`` builds: its backend, called as ``python -m build`` calls it (an sdist, then
  the wheel from the unpacked sdist), with the setuptools of this environment, which must satisfy its
  ``requires`` (nothing is downloaded);
- the wheel's metadata: the console scripts (each naming a function of the package that runs with no argument),
  the Python versions, the licence, the project URLs;
- the Python version that setup.py requires is the one the docs, ruff and mypy assume;
- the Makefile, .ci/run, the README, CONTRIBUTING.md and .pre-commit-config.yaml run the same commands.

    python -m pytest tests/test_packaging.py -q
"""

import configparser
import importlib
import importlib.metadata
import inspect
import re
import shutil
import subprocess
import sys
import tarfile
import zipfile
from email.parser import Parser
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: tomllib is 3.11's
    tomllib = pytest.importorskip("tomli")

ROOT = Path(__file__).resolve().parent.parent
#: The commands the package installs, and the function each runs
CONSOLE_SCRIPTS = {
    "sb3-a2d-train": "sb3_a2d.zoo.cli:train",
    "sb3-a2d-enjoy": "sb3_a2d.zoo.cli:enjoy",
    "sb3-a2d-record-video": "sb3_a2d.zoo.cli:record_video",
    "sb3-a2d-push-to-hub": "sb3_a2d.zoo.cli:push_to_hub",
    "sb3-a2d-load-from-hub": "sb3_a2d.zoo.cli:load_from_hub",
    "sb3-a2d-experiments": "a2d_experiments.cli:console_main",
}
#: The sources the build reads (the rest of the repository is not packaged)
SOURCES = ("sb3_a2d", "envs", "a2d_experiments", "zoo_configs", "setup.py", "pyproject.toml", "README.md", "LICENSE")


def copy_sources(source: Path) -> Path:
    """A copy of :data:`SOURCES` in ``source`` (so that a build writes none of its folders into the repository)."""
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, source / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(ROOT / name, source / name)
    return source


#: Called in a fresh interpreter from the copy of the sources, as a PEP 517 frontend does: the sdist, then the
#: wheel built from the unpacked sdist (what pip does with a package that has no wheel)
_BUILD = """
import importlib, os, pathlib, sys, tarfile
backend = importlib.import_module(sys.argv[1])
out = pathlib.Path(sys.argv[2])
sdist = out / backend.build_sdist(str(out / "sdist"))
with tarfile.open(out / "sdist" / sdist.name) as archive:
    # The safe extraction filter where this Python has it (3.12, and the late 3.10 and 3.11 releases)
    archive.extractall(out / "unpacked", **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
(unpacked,) = (out / "unpacked").iterdir()
os.chdir(unpacked)
wheel = out / "wheel" / backend.build_wheel(str(out / "wheel"))
# The backend prints as it works: the paths go to a file
(out / "built.txt").write_text(" ".join(map(str, (out / "sdist" / sdist.name, wheel))))
"""


def pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def setup_py() -> str:
    return (ROOT / "setup.py").read_text()


def test_build_system_is_declared_and_installed():
    """``[build-system]`` names setuptools' PEP 517 backend, and this environment has a setuptools it accepts (so
    the build below is the one pip's isolated build makes)."""
    from packaging.requirements import Requirement

    build_system = pyproject()["build-system"]
    assert build_system["build-backend"] == "setuptools.build_meta"
    for requirement in map(Requirement, build_system["requires"]):
        installed = importlib.metadata.version(requirement.name)
        assert requirement.specifier.contains(installed), f"{requirement} is required to build, {installed} installed"


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, Path]:
    """The sdist and the wheel (built from the sdist) of a copy of the sources, by pyproject.toml's backend."""
    root = tmp_path_factory.mktemp("build")
    source = copy_sources(root / "source")
    out = root / "out"
    out.mkdir()
    completed = subprocess.run(
        [sys.executable, "-c", _BUILD, pyproject()["build-system"]["build-backend"], str(out)],
        cwd=source,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert completed.returncode == 0, completed.stdout[-3000:] + completed.stderr[-3000:]
    sdist, wheel = (out / "built.txt").read_text().split()
    return Path(sdist), Path(wheel)


def wheel_file(wheel: Path, name: str) -> str:
    with zipfile.ZipFile(wheel) as archive:
        (path,) = [path for path in archive.namelist() if path.endswith(f".dist-info/{name}")]
        return archive.read(path).decode()


def test_the_wheel_has_the_console_scripts(built):
    _, wheel = built
    entry_points = configparser.ConfigParser(delimiters="=")
    entry_points.optionxform = str  # the names keep their case
    entry_points.read_string(wheel_file(wheel, "entry_points.txt"))
    scripts = {name: value.strip() for name, value in entry_points["console_scripts"].items()}
    assert scripts == CONSOLE_SCRIPTS
    for name, target in scripts.items():
        module, function = target.split(":")
        run = getattr(importlib.import_module(module), function)
        # A console script calls it with no argument (and hands what it returns to sys.exit): it reads sys.argv
        inspect.signature(run).bind()
        assert inspect.signature(run).return_annotation in (None, "None"), f"{name}: {target} returns something"


def test_the_wheel_metadata(built):
    sdist, wheel = built
    metadata = Parser().parsestr(wheel_file(wheel, "METADATA"))
    python_requires = re.search(r'python_requires="([^"]+)"', setup_py())[1]
    assert metadata["Requires-Python"] == python_requires
    assert metadata["License-Expression"] == "MIT"
    # The deprecated licence classifiers are gone (setuptools warns about them and will refuse them)
    assert not [classifier for classifier in metadata.get_all("Classifier") if classifier.startswith("License ::")]
    assert metadata.get_all("Project-URL") == ["Paper, https://arxiv.org/abs/2012.15566"]
    assert metadata["Version"] == (ROOT / "sb3_a2d" / "version.txt").read_text().strip()
    # The wheel built from the sdist has the files the wheel of the checkout has: the zoo configs and the marker of
    # a typed package included
    with zipfile.ZipFile(wheel) as archive:
        names = set(archive.namelist())
    assert {"sb3_a2d/py.typed", "sb3_a2d/version.txt", "a2d_envs/__init__.py"} <= names
    assert {f"sb3_a2d/zoo_configs/{path.name}" for path in (ROOT / "zoo_configs").glob("*.yml")} <= names
    with tarfile.open(sdist) as archive:
        assert any(name.endswith("/LICENSE") for name in archive.getnames())


def minimum_python() -> str:
    """The lowest Python version setup.py accepts, as ``3.10``."""
    (version,) = re.findall(r'python_requires=">=(\d+\.\d+)"', setup_py())
    return version


def test_every_place_that_names_the_python_version_names_setup_py_s():
    version = minimum_python()
    assert f"needs Python {version} or later" in (ROOT / "docs" / "guide" / "install.md").read_text()
    for page in ("README.md", "CONTRIBUTING.md"):
        assert f"(Python ≥ {version})" in (ROOT / page).read_text(), page
    config = pyproject()["tool"]
    assert config["ruff"]["target-version"] == "py" + version.replace(".", "")
    assert config["mypy"]["python_version"] == version
    assert sys.version_info >= tuple(map(int, version.split(".")))


def makefile() -> dict[str, tuple[list[str], list[str]]]:
    """The Makefile's targets: ``{target: (prerequisites, recipe lines)}``."""
    targets: dict[str, tuple[list[str], list[str]]] = {}
    current = None
    for line in (ROOT / "Makefile").read_text().splitlines():
        rule = re.match(r"^(?P<target>[\w-]+):(?P<prerequisites>[^=]*)$", line)
        if rule is not None:
            current = rule["target"]
            targets[current] = (rule["prerequisites"].split(), [])
        elif line.startswith("\t") and current is not None:
            targets[current][1].append(line.strip())
        elif not line.startswith("#") and line.strip() and not line.startswith("."):
            current = None
    return targets


def ci_lines() -> list[str]:
    return [line.strip() for line in (ROOT / ".ci" / "run").read_text().splitlines()]


def readme_test_command() -> str:
    """The command of README.md's "Test" section."""
    section = (ROOT / "README.md").read_text().split("\n## Test\n", 1)[1]
    return re.search(r"```bash\n(?P<command>[^\n]+)\n```", section)["command"].strip()


def test_makefile_runs_what_ci_runs():
    targets = makefile()
    assert set(targets) >= {"test", "lint", "format", "check-codestyle", "type", "doc", "commit-checks"}
    one_command = {target: recipe for target, (_, recipe) in targets.items() if target != "commit-checks"}
    assert all(len(recipe) == 1 for recipe in one_command.values()), one_command
    lines = ci_lines()
    for target in ("lint", "check-codestyle", "type", "doc"):
        (command,) = targets[target][1]
        assert command in lines, f"make {target} runs {command!r}, which .ci/run does not"
    # The tests: README's command, which CI runs (with more options after it)
    (test,) = targets["test"][1]
    assert test == readme_test_command()
    assert [line for line in lines if line == test or line.startswith(test + " ")], f".ci/run does not run {test!r}"
    assert targets["commit-checks"] == (["check-codestyle", "lint", "type"], [])
    (format_command,) = targets["format"][1]
    (check_command,) = targets["check-codestyle"][1]
    assert check_command == format_command.replace("ruff format", "ruff format --check")


def test_contributing_lists_the_makefile_s_commands():
    targets = makefile()
    rows = re.findall(
        r"^\| `make (?P<target>[\w-]+)` \| (?P<runs>[^|]+) \|", (ROOT / "CONTRIBUTING.md").read_text(), re.M
    )
    assert {target for target, _ in rows} == set(targets)
    for target, runs in rows:
        if target != "commit-checks":
            assert runs.strip() == f"`{targets[target][1][0]}`", target


def test_pre_commit_runs_the_pinned_ruff_and_the_project_s_mypy():
    yaml = pytest.importorskip("yaml")
    config = yaml.safe_load((ROOT / ".pre-commit-config.yaml").read_text())
    repos = {repo["repo"]: repo for repo in config["repos"]}
    ruff = repos["https://github.com/astral-sh/ruff-pre-commit"]
    # The minor version the tests extra pins: ruff's formatting changes between minor versions
    low = re.search(r'"ruff>=(\d+\.\d+),<\d+\.\d+"', setup_py())[1]
    assert re.fullmatch(rf"v{re.escape(low)}\.\d+", ruff["rev"]), (ruff["rev"], low)
    assert [hook["id"] for hook in ruff["hooks"]] == ["ruff-check", "ruff-format"]
    # The hooks' ruff is the one installed here (the same minor), so a hook and CI never disagree on the format
    installed = importlib.metadata.version("ruff")
    assert installed.startswith(low + "."), (installed, low)
    (mypy,) = repos["local"]["hooks"]
    (type_command,) = makefile()["type"][1]
    # The environment's mypy, on pyproject.toml's files (not the files of the commit), as `make type` runs it
    assert (mypy["id"], mypy["entry"], mypy["language"], mypy["pass_filenames"]) == (
        "mypy",
        type_command,
        "system",
        False,
    )
