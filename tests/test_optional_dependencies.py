"""Missing optional packages are named, with the ``pip install "sb3-a2d[<extra>]"`` that brings them, before a command
starts its work.

A missing package is simulated with ``sys.modules[name] = None`` (which makes ``import name`` raise ImportError): with
pytest's ``monkeypatch`` in this process, or before anything is imported in a fresh one where the code under test
imports at module level. Where a check that is missing would let the work start, the work is replaced by a stand-in
that records it was reached, so that no test trains anything.
"""

import json
import subprocess
import sys

import gymnasium as gym
import pytest

import a2d_envs

#: Runs ``python -m <module> <args>`` (``sys.argv[2:]``) with the comma-separated modules of ``sys.argv[1]`` missing
WITHOUT = """
import runpy, sys
for name in sys.argv[1].split(","):
    sys.modules[name] = None
sys.argv = sys.argv[2:]
runpy.run_module(sys.argv[0], run_name="__main__", alter_sys=True)
"""


def _without(monkeypatch, *modules):
    for module in modules:
        monkeypatch.setitem(sys.modules, module, None)


def _run_without(modules, *args, cwd):
    command = [sys.executable, "-c", WITHOUT, ",".join(modules), *args]
    return subprocess.run(command, capture_output=True, text=True, cwd=cwd, timeout=300)


# ----- the helper -----


def test_require_names_the_package_and_its_extra(monkeypatch):
    from a2d_envs.optional import install_command, require

    assert require("json", "zoo", "this test") is json
    assert install_command("driving") == 'pip install "sb3-a2d[driving]"'
    _without(monkeypatch, "minigrid")
    with pytest.raises(ImportError, match="needs minigrid, which is not installed") as caught:
        require("minigrid", "external", "The test", otherwise="do without it")
    assert str(caught.value) == (
        'The test needs minigrid, which is not installed. Install it with: pip install "sb3-a2d[external]", or do '
        "without it."
    )
    assert caught.value.name == "minigrid" and isinstance(caught.value.__cause__, ImportError)
    # The pip name where it is not the import name
    _without(monkeypatch, "rl_zoo3")
    with pytest.raises(ImportError, match=r'needs rl-zoo3, .* pip install "sb3-a2d\[zoo\]"'):
        require("rl_zoo3.train", "zoo", "The test")


def test_require_tells_a_broken_install_from_a_missing_one(monkeypatch, tmp_path):
    from a2d_envs.optional import require

    (tmp_path / "half_installed.py").write_text("import not_there_at_all\n")
    monkeypatch.syspath_prepend(tmp_path)
    with pytest.raises(ImportError, match="half_installed, which is installed but does not import") as caught:
        require("half_installed", "plots", "The test")
    assert "not_there_at_all" in str(caught.value) and 'pip install "sb3-a2d[plots]"' in str(caught.value)


# ----- a2d_envs: highway-env and MiniGrid -----


@pytest.fixture
def without_highway_env(monkeypatch):
    """highway-env missing, and a2d_envs.driving not imported yet (which imports it at the top)."""
    _without(monkeypatch, "highway_env")
    monkeypatch.delitem(sys.modules, "a2d_envs.driving", raising=False)


def test_the_driving_ids_name_the_driving_extra(without_highway_env):
    message = r'highway-env, which is not installed\. Install it with: pip install "sb3-a2d\[driving\]"'
    with pytest.raises(ImportError, match=message):
        gym.make("a2d_envs/OccludedPedestrian-v0")
    with pytest.raises(ImportError, match=message):
        a2d_envs.require_env_packages("a2d_envs/OccludedPedestrianDiscrete-v0")
    a2d_envs.require_env_packages("a2d_envs/TigerDoor-v0")  # the gridworlds need nothing
    a2d_envs.require_env_packages("CartPole-v1")
    a2d_envs.require_env_packages("not/registered-v0")


def test_the_minigrid_ids_name_the_external_extra(monkeypatch):
    _without(monkeypatch, "minigrid")
    message = r'minigrid, which is not installed\. Install it with: pip install "sb3-a2d\[external\]"'
    with pytest.raises(ImportError, match=message):
        gym.make("a2d_envs/MiniGrid-LavaGapS7-View3-v0")
    with pytest.raises(ImportError, match=message):
        a2d_envs.require_env_packages("a2d_envs/MiniGrid-LavaGapS7-View3-v0")
    a2d_envs.require_env_packages("a2d_envs/CartPole-HiddenVelocity-v0")


# ----- the zoo commands -----

TRAIN = ["--algo", "a2d_trpo", "--env", "a2d_envs/TigerDoor-v0"]


@pytest.fixture
def zoo_train(monkeypatch):
    """rl-zoo's train replaced by a stand-in that records its command line (nothing trains)."""
    pytest.importorskip("rl_zoo3")
    import rl_zoo3.train

    started = []
    monkeypatch.setattr(rl_zoo3.train, "train", lambda: started.append(list(sys.argv)))
    return started


def test_train_without_tensorboard_says_so_before_rl_zoo_starts(monkeypatch, tmp_path, zoo_train):
    from sb3_a2d.zoo.cli import train

    _without(monkeypatch, "tensorboard")
    logs = tmp_path / "logs"
    with pytest.raises(ImportError, match=r"needs tensorboard, which is not installed") as caught:
        train([*TRAIN, "-f", str(logs)])
    assert 'pip install "sb3-a2d[zoo]"' in str(caught.value) and "--no-tensorboard" in str(caught.value)
    assert not zoo_train and not logs.exists()
    # The flag it names does without TensorBoard; so does an explicit empty -tb (rl-zoo's own default)
    train([*TRAIN, "-f", str(logs), "--no-tensorboard"])
    train([*TRAIN, "-f", str(logs), "-tb", ""])
    assert len(zoo_train) == 2


def test_train_without_rich_names_the_progress_bar_flag(monkeypatch, tmp_path, zoo_train):
    from sb3_a2d.zoo.cli import train

    _without(monkeypatch, "rich")
    with pytest.raises(ImportError, match=r'needs rich, .* pip install "sb3-a2d\[zoo\]", or .* --no-progress'):
        train([*TRAIN, "-f", str(tmp_path)])
    assert not zoo_train
    train([*TRAIN, "-f", str(tmp_path), "--no-progress"])
    assert len(zoo_train) == 1


def test_zoo_commands_name_the_package_of_their_env(without_highway_env, tmp_path, zoo_train, monkeypatch):
    import rl_zoo3.enjoy

    from sb3_a2d.zoo.cli import enjoy, train

    monkeypatch.setattr(rl_zoo3.enjoy, "enjoy", lambda: zoo_train.append(list(sys.argv)))
    driving = ["--algo", "a2d", "--env", "a2d_envs/OccludedPedestrianDiscrete-v0", "-f", str(tmp_path)]
    with pytest.raises(ImportError, match=r'needs highway-env, .* pip install "sb3-a2d\[driving\]"'):
        train(driving)
    with pytest.raises(ImportError, match=r'needs highway-env, .* pip install "sb3-a2d\[driving\]"'):
        enjoy([*driving, "--no-render"])
    assert not zoo_train


def test_push_to_hub_names_the_zoo_extra(monkeypatch):
    pytest.importorskip("rl_zoo3")
    from sb3_a2d.zoo.cli import _supply_generate_metadata

    _without(monkeypatch, "huggingface_sb3", "huggingface_sb3.push_to_hub")
    with pytest.raises(ImportError, match=r'needs sb3-team-hf-integration, .* pip install "sb3-a2d\[zoo\]"'):
        _supply_generate_metadata()


def test_the_reported_train_command_without_tensorboard(tmp_path):
    """The command of the README, without TensorBoard: one ImportError that says what to do, before rl-zoo makes its
    log folder (rl-zoo's own error used to end in ``AttributeError: 'ProgressBarCallback' object has no attribute
    'pbar'``, after the model was built)."""
    pytest.importorskip("rl_zoo3")
    result = _run_without(["tensorboard"], "sb3_a2d.train", *TRAIN, "-f", "logs", cwd=tmp_path)
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: ") and "tensorboard" in last, result.stderr
    assert 'pip install "sb3-a2d[zoo]"' in last and "--no-tensorboard" in last
    assert "pbar" not in result.stderr and "Log path" not in result.stdout
    assert not (tmp_path / "logs").exists()


def test_the_zoo_without_rl_zoo3_names_the_zoo_extra(tmp_path):
    result = _run_without(["rl_zoo3"], "sb3_a2d.train", *TRAIN, cwd=tmp_path)
    assert result.returncode != 0
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith("ImportError: ") and "needs rl-zoo3, which is not installed" in last, result.stderr
    assert 'pip install "sb3-a2d[zoo]"' in last


# ----- the experiment runner and its report -----

TINY = ["--env", "TigerDoor", "--methods", "rl_compact", "--budget", "2048"]


@pytest.fixture
def experiments(monkeypatch):
    """The runner's main with its work (``run_all``) replaced by a stand-in that fails the test."""
    pytest.importorskip("filelock")
    from a2d_experiments import runner
    from a2d_experiments.cli import main

    def run_all(*args):
        raise AssertionError("the runs started")

    monkeypatch.setattr(runner, "run_all", run_all)
    return main


@pytest.mark.parametrize(
    ("missing", "extra"), [("filelock", "experiments"), ("tqdm", "experiments"), ("rl_zoo3", "experiments")]
)
def test_run_names_the_experiments_extra(monkeypatch, tmp_path, experiments, missing, extra):
    main = experiments
    _without(monkeypatch, missing)
    with pytest.raises(ImportError, match=rf'python -m a2d_experiments run needs .*pip install "sb3-a2d\[{extra}\]"'):
        main(["run", *TINY, "--out", str(tmp_path)])
    assert not list(tmp_path.iterdir())


def test_run_names_the_packages_of_its_suite_and_backend(monkeypatch, without_highway_env, tmp_path, experiments):
    main = experiments
    with pytest.raises(ImportError, match=r'needs highway-env, .* pip install "sb3-a2d\[driving\]"'):
        main(["run", "--suite", "driving", "--env", "OccludedPedestrianDiscrete", "--out", str(tmp_path)])
    _without(monkeypatch, "minigrid")
    with pytest.raises(ImportError, match=r'needs minigrid, .* pip install "sb3-a2d\[external\]"'):
        main(["run", "--suite", "external", "--env", "LavaGapS7-View3", "--out", str(tmp_path)])
    _without(monkeypatch, "submitit")
    with pytest.raises(
        ImportError, match=r'--backend submitit needs submitit, .* pip install "sb3-a2d\[experiments\]"'
    ):
        main(["run", *TINY, "--out", str(tmp_path), "--backend", "submitit"])
    assert not list(tmp_path.iterdir())


def test_the_submitit_backend_names_the_experiments_extra(monkeypatch, tmp_path):
    from a2d_experiments.backends import SubmititBackend

    _without(monkeypatch, "submitit")
    with pytest.raises(ImportError, match=r'needs submitit, which is not installed\. .* "sb3-a2d\[experiments\]"'):
        SubmititBackend(tmp_path, 1, cluster="debug")


def test_report_names_the_plots_extra(monkeypatch, tmp_path):
    pytest.importorskip("filelock")
    from a2d_experiments.cli import main

    _without(monkeypatch, "matplotlib")
    with pytest.raises(ImportError, match=r'report needs matplotlib, .* pip install "sb3-a2d\[plots\]"'):
        main(["report", "--suite", "gridworld", "--results", str(tmp_path)])
