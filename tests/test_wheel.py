"""The wheel, installed where the repository is not: ``pip wheel . --no-deps``, installed into a fresh virtual
environment that reuses this one's dependencies (a ``.pth`` line naming this environment's ``site-packages``, so
nothing is downloaded), and every command run from a folder outside the repository."""

import os
import site
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from tests.test_docs import README, examples, shrink
from tests.test_packaging import copy_sources

REPO = Path(__file__).resolve().parent.parent
#: Every command of the package, with --help (``experiments`` prints its own usage)
COMMANDS = [
    ["sb3_a2d.train", "--help"],
    ["sb3_a2d.enjoy", "--help"],
    ["sb3_a2d.record_video", "--help"],
    ["sb3_a2d.push_to_hub", "--help"],
    ["sb3_a2d.load_from_hub", "--help"],
    ["a2d_experiments", "--help"],
    ["a2d_experiments", "run", "--help"],
    ["a2d_experiments", "report", "--help"],
    ["a2d_experiments", "zoo-view", "--help"],
]


def _run(command: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess:
    # No PYTHONPATH and a folder outside the repository: only the installed wheel can be imported
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "VIRTUAL_ENV")}
    result = subprocess.run(
        command, cwd=cwd, capture_output=True, text=True, timeout=timeout, env={**env, "OMP_NUM_THREADS": "1"}
    )
    assert result.returncode == 0, f"{' '.join(command)}:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return result


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """The python of a fresh venv with the wheel installed (dependencies from this environment)."""
    root = tmp_path_factory.mktemp("wheel")
    # A copy of the sources pip packs (so that the build's own folders are not written into the repository)
    source = copy_sources(root / "source")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(root),
          str(source)], cwd=root)  # fmt: skip
    (wheel,) = root.glob("sb3_a2d-*.whl")
    _run([sys.executable, "-m", "venv", "--without-pip", str(root / "venv")], cwd=root)
    python = root / "venv" / "bin" / "python"
    _run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "--no-index", "-q",
          str(wheel)], cwd=root)  # fmt: skip
    # This environment's packages, after the venv's own: its editable install of sb3_a2d is a .pth file there,
    # which a path listed in a .pth file does not run, so the wheel's copy is the only one importable
    venv_site = _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=root)
    dependencies = {sysconfig.get_paths()["purelib"], *site.getsitepackages()}
    Path(venv_site.stdout.strip(), "dependencies.pth").write_text("\n".join(sorted(dependencies)) + "\n")
    return python


@pytest.mark.slow
def test_the_wheel_has_every_package_and_imports_from_itself(installed, tmp_path):
    code = "import sb3_a2d, a2d_envs, a2d_experiments, sb3_a2d.zoo; print(sb3_a2d.__file__, a2d_envs.__file__)"
    printed = _run([str(installed), "-c", code], cwd=tmp_path).stdout.split()
    venv = installed.parent.parent
    assert all(Path(path).is_relative_to(venv) for path in printed), printed
    # The zoo configs are files in the wheel, not the repository's symlink
    config = _run([str(installed), "-c", "from sb3_a2d.zoo import config_folder; print(config_folder())"], cwd=tmp_path)
    assert Path(config.stdout.strip()).is_relative_to(venv)


@pytest.mark.slow
def test_the_quick_start_runs_from_the_wheel(installed, tmp_path):
    (example,) = [example for example in examples() if example.page == README][:1]
    (tmp_path / "quick_start.py").write_text(shrink(example.code))
    _run([str(installed), "quick_start.py"], cwd=tmp_path)
    assert (tmp_path / "trainee").is_file()  # save_trainee("trainee"): the trainee policy, saved where asked


#: Runs each command as ``python -m`` does (``runpy``), in one process that pays the imports once, and prints
#: a line per command; argparse's ``--help`` ends with ``SystemExit(0)``
_HELP_DRIVER = """
import contextlib, io, json, runpy, sys
for command in json.loads(sys.argv[1]):
    sys.argv = [command[0], *command[1:]]
    printed = io.StringIO()
    code = 0
    with contextlib.redirect_stdout(printed):
        try:
            runpy.run_module(command[0], run_name="__main__", alter_sys=True)
        except SystemExit as error:
            code = error.code or 0
    print(json.dumps({"command": " ".join(command), "code": code, "usage": "usage:" in printed.getvalue()}))
"""


@pytest.mark.slow
def test_every_command_helps_from_the_wheel(installed, tmp_path):
    import json

    printed = _run([str(installed), "-c", _HELP_DRIVER, json.dumps(COMMANDS)], cwd=tmp_path).stdout
    outcomes = [json.loads(line) for line in printed.splitlines() if line.startswith('{"command"')]
    assert [outcome["command"] for outcome in outcomes] == [" ".join(command) for command in COMMANDS]
    assert [outcome for outcome in outcomes if outcome["code"] != 0 or not outcome["usage"]] == []


#: Runs each console entry point of the installed wheel as its script does (``sys.exit(function())``), in one
#: process that pays the imports once, and prints a line per entry point
_ENTRY_POINT_DRIVER = """
import contextlib, io, json, sys
from importlib.metadata import entry_points
for name in json.loads(sys.argv[1]):
    (entry_point,) = entry_points(group="console_scripts", name=name)
    sys.argv = [name, "--help"]
    printed = io.StringIO()
    code = 0
    with contextlib.redirect_stdout(printed):
        try:
            sys.exit(entry_point.load()())
        except SystemExit as error:
            code = error.code or 0
    print(json.dumps({"name": name, "value": entry_point.value, "code": code, "usage": "usage:" in printed.getvalue()}))
"""


@pytest.mark.slow
def test_every_console_script_helps_from_the_wheel(installed, tmp_path):
    """pip wrote a script for each console entry point of the wheel; each entry point prints its usage with
    ``--help``, and one script, run as a person runs it, does."""
    import json

    from tests.test_packaging import CONSOLE_SCRIPTS

    assert [name for name in CONSOLE_SCRIPTS if not (installed.parent / name).is_file()] == []
    printed = _run([str(installed), "-c", _ENTRY_POINT_DRIVER, json.dumps(list(CONSOLE_SCRIPTS))], cwd=tmp_path).stdout
    outcomes = [json.loads(line) for line in printed.splitlines() if line.startswith('{"name"')]
    assert {outcome["name"]: outcome["value"] for outcome in outcomes} == CONSOLE_SCRIPTS
    assert [outcome for outcome in outcomes if outcome["code"] != 0 or not outcome["usage"]] == []
    assert "usage:" in _run([str(installed.parent / "sb3-a2d-train"), "--help"], cwd=tmp_path).stdout
