"""rl-zoo's other tools with A2D registered: ``python -m sb3_a2d.record_video``, ``push_to_hub``, ``load_from_hub``,
and ``enjoy``'s rendering for people.

No network: the Hub's upload (``huggingface_hub.HfApi``) and download (``huggingface_sb3.load_from_hub``) are
replaced by fakes that work on local folders, so each tool runs everything up to the network call. Windows and
video frames are drawn with SDL's ``offscreen`` driver (``dummy`` would give black frames).
"""

import contextlib
import os
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import ClassVar

import pytest
import torch as th

pytest.importorskip("rl_zoo3")

from sb3_a2d.zoo.cli import enjoy, enjoy_arguments, load_from_hub, push_to_hub, record_video, train

TIGER_DOOR = "a2d_envs/TigerDoor-v0"
ENV_FOLDER = "a2d_envs-TigerDoor-v0"
#: One iteration of 64 steps in one env, episodes cut at 10 steps
TINY_RUN = [
    "--algo", "a2d_trpo", "--env", TIGER_DOOR, "-n", "64", "--seed", "0", "--env-kwargs", "max_steps:10",
    "--eval-freq", "-1", "--no-progress", "--no-tensorboard",
    "-params", "n_envs:1", "n_steps:64", "batch_size:32", "n_critic_updates:1", "imitation_buffer_size:64",
]  # fmt: skip


@contextlib.contextmanager
def _in(folder: Path) -> Iterator[None]:
    saved, n_threads = Path.cwd(), th.get_num_threads()
    os.chdir(folder)
    try:
        yield
    finally:
        os.chdir(saved)
        th.set_num_threads(n_threads)  # rl-zoo sets the thread count of this process


@pytest.fixture(scope="module")
def trained(tmp_path_factory) -> Path:
    """A folder with ``logs/a2d_trpo/a2d_envs-TigerDoor-v0_1``: a model trained for one iteration."""
    folder = tmp_path_factory.mktemp("zoo_tools")
    with _in(folder):
        train(TINY_RUN)
    assert (folder / "logs" / "a2d_trpo" / f"{ENV_FOLDER}_1" / f"{ENV_FOLDER}.zip").is_file()
    return folder


@pytest.fixture
def offscreen(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "offscreen")


def test_record_video_writes_a_video(trained, offscreen, tmp_path):
    with _in(trained):
        record_video(["--algo", "a2d_trpo", "--env", TIGER_DOOR, "-f", "logs", "--exp-id", "1", "-n", "20",
                      "--env-kwargs", "max_steps:10", "-o", str(tmp_path / "videos")])  # fmt: skip
    videos = list((tmp_path / "videos").glob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000, videos


class FakeHfApi:
    """``huggingface_hub.HfApi`` without a network: records the upload instead of doing it."""

    uploads: ClassVar[list[dict]] = []

    def __init__(self, *args, **kwargs):
        pass

    def create_repo(self, repo_id: str, **kwargs) -> str:
        return f"https://huggingface.co/{repo_id}"

    def snapshot_download(self, repo_id: str, local_dir: Path, **kwargs) -> str:
        Path(local_dir).mkdir(parents=True, exist_ok=True)  # a new, empty repository
        return str(local_dir)

    def upload_folder(self, repo_id: str, folder_path: Path, **kwargs) -> None:
        FakeHfApi.uploads.append(
            {"repo_id": repo_id, "files": sorted(path.name for path in Path(folder_path).iterdir()), **kwargs}
        )


def test_push_to_hub_runs_up_to_the_upload(trained, monkeypatch):
    import huggingface_hub

    monkeypatch.setattr(huggingface_hub, "HfApi", FakeHfApi)
    FakeHfApi.uploads = []
    with _in(trained):
        push_to_hub(["--algo", "a2d_trpo", "--env", TIGER_DOOR, "-f", "logs", "--exp-id", "1", "-orga", "someone",
                     "--no-render", "--env-kwargs", "max_steps:10", "-m", "A2D on Tiger Door"])  # fmt: skip
    [upload] = FakeHfApi.uploads
    assert upload["repo_id"] == f"someone/a2d_trpo-{ENV_FOLDER}"
    assert upload["commit_message"] == "A2D on Tiger Door"
    assert {"README.md", "config.yml", "args.yml", f"a2d_trpo-{ENV_FOLDER}.zip", "results.json"} <= set(upload["files"])
    card = (trained / "hub" / f"a2d_trpo-{ENV_FOLDER}" / "README.md").read_text()
    assert "**A2DTRPO** Agent playing **a2d_envs/TigerDoor-v0**" in card
    assert "library_name: stable-baselines3" in card and "mean_reward" in card  # the metadata rl-zoo writes


def test_load_from_hub_runs_up_to_the_download(trained, monkeypatch, tmp_path):
    import huggingface_sb3

    # The "repository": what push_to_hub uploads, from the trained run
    run = trained / "logs" / "a2d_trpo" / f"{ENV_FOLDER}_1"
    repository = {
        f"a2d_trpo-{ENV_FOLDER}.zip": run / f"{ENV_FOLDER}.zip",
        "config.yml": run / ENV_FOLDER / "config.yml",
        "args.yml": run / ENV_FOLDER / "args.yml",
    }
    (tmp_path / "env_kwargs.yml").write_text("{}\n")
    with zipfile.ZipFile(tmp_path / "train_eval_metrics.zip", "w") as archive:
        archive.writestr("evaluations.npz", b"")
    repository |= {
        "env_kwargs.yml": tmp_path / "env_kwargs.yml",
        "train_eval_metrics.zip": tmp_path / "train_eval_metrics.zip",
    }
    downloads = []

    def fake_load_from_hub(repo_id: str, filename: str) -> str:
        downloads.append((repo_id, filename))
        if filename not in repository:
            from requests.exceptions import HTTPError

            raise HTTPError(f"404: {filename}")
        return str(repository[filename])

    monkeypatch.setattr(huggingface_sb3, "load_from_hub", fake_load_from_hub)
    with _in(tmp_path):
        load_from_hub(["--algo", "a2d_trpo", "--env", TIGER_DOOR, "-orga", "someone", "-f", "downloaded"])
    assert downloads[0] == (f"someone/a2d_trpo-{ENV_FOLDER}", f"a2d_trpo-{ENV_FOLDER}.zip")
    loaded = tmp_path / "downloaded" / "a2d_trpo" / f"{ENV_FOLDER}_1"
    assert (loaded / f"{ENV_FOLDER}.zip").is_file() and (loaded / ENV_FOLDER / "config.yml").is_file()


def test_push_to_hub_supplies_generate_metadata():
    """rl-zoo3 2.9 imports a name the installed Hub integration may not have: the wrapper supplies it."""
    import importlib

    from sb3_a2d.zoo.cli import _supply_generate_metadata

    _supply_generate_metadata()
    hub = importlib.import_module("huggingface_sb3.push_to_hub")
    metadata = hub.generate_metadata("A2DTRPO", TIGER_DOOR, 1.5, 0.5)
    assert isinstance(metadata, dict) and metadata["library_name"] == "stable-baselines3"
    import rl_zoo3.push_to_hub  # noqa: F401  (imports once the name is there)


def test_enjoy_renders_for_people_when_asked(trained, offscreen, monkeypatch, capsys):
    """Without ``--no-render`` the gridworld (``rgb_array`` only) is wrapped in Gymnasium's ``HumanRendering``."""
    pytest.importorskip("pygame")
    import rl_zoo3.enjoy
    from gymnasium.wrappers import HumanRendering

    assert "--no-render" not in enjoy_arguments(["--algo", "a2d_trpo", "--env", TIGER_DOOR])
    made = []
    create_test_env = rl_zoo3.enjoy.create_test_env

    def recording_create_test_env(*args, **kwargs):
        made.append(create_test_env(*args, **kwargs))
        return made[-1]

    monkeypatch.setattr(rl_zoo3.enjoy, "create_test_env", recording_create_test_env)
    with _in(trained):
        enjoy(["--algo", "a2d_trpo", "--env", TIGER_DOOR, "--exp-id", "1", "-n", "12", "--env-kwargs", "max_steps:10"])
    [env] = made
    wrapper = env.envs[0]
    chain = []
    while hasattr(wrapper, "env"):
        chain.append(type(wrapper))
        wrapper = wrapper.env
    assert HumanRendering in chain, chain
    assert "Episode Reward" in capsys.readouterr().out
