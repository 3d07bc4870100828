"""Tests of the rl-zoo3 glue: ``python -m sb3_a2d.train``/``enjoy``, the loader API, the YAML entries, the A2D
samplers and the shared Optuna storage.

rl-zoo's entry points parse ``sys.argv`` and create run folders, so training, resuming, replaying and tuning run in
subprocesses inside a temporary folder, on tiny budgets (episodes truncated at 10 steps, 64 steps per iteration).
"""

import os
import re
import signal
import subprocess
import sys
import time
import zipfile
from importlib.util import find_spec
from pathlib import Path

import numpy as np
import optuna
import pytest
import rl_zoo3
import torch as th
import yaml
from optuna.trial import TrialState
from rl_zoo3.utils import SimpleLinearSchedule
from sb3_contrib.common.recurrent.policies import RecurrentActorCriticPolicy
from stable_baselines3.common.utils import ConstantSchedule
from stable_baselines3.common.vec_env import VecNormalize

import a2d_envs
from a2d_experiments.families import CONTROL, MEMORY, MEMORY_DRIVING, POPGYM
from sb3_a2d import A2D, A2DTRPO, GPO, AsymmetricPPO, RecurrentA2D, RecurrentGPO
from sb3_a2d.common.torch_layers import SmallCNNCombinedExtractor
from sb3_a2d.zoo import (
    ZOO_ALGORITHMS,
    config_folder,
    convert_a2d_params,
    default_config_file,
    load_hyperparameters,
    load_zoo_config,
    register_zoo_algorithms,
    sample_a2d_params,
    sample_a2d_trpo_params,
)
from sb3_a2d.zoo.cli import enjoy, enjoy_arguments, train, train_arguments

REPO = Path(__file__).resolve().parent.parent
TIGER_DOOR = "a2d_envs/TigerDoor-v0"
CARTPOLE = "a2d_envs/CartPole-HiddenVelocity-v0"
#: A run of a few seconds: 2 iterations of 64 steps in one env, episodes cut at 10 steps, one torch thread
TINY_RUN = [
    "--env", TIGER_DOOR, "-n", "128", "--seed", "0", "--num-threads", "1", "--env-kwargs", "max_steps:10",
    "-params", "n_envs:1", "n_steps:64", "batch_size:32", "n_critic_updates:1", "imitation_buffer_size:128",
]  # fmt: skip
STUDY = "a2d-tiger-door"


def run_module(module: str, *args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    """``python -m module args`` in ``cwd``; fails the test with the process's output if it fails."""
    result = subprocess.run(
        [sys.executable, "-m", module, *args], cwd=cwd, capture_output=True, text=True, timeout=timeout, env=_env()
    )
    assert result.returncode == 0, (
        f"{module} {' '.join(args)} failed:\n{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    )
    return result


def _env() -> dict:
    # One thread per process: the suite shares a few cores
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def optimize_args(storage: Path, n_trials: int, n_timesteps: int = 128) -> list[str]:
    return [
        "--algo", "a2d_trpo", "--env", TIGER_DOOR, "-optimize", "--n-trials", str(n_trials), "-n", str(n_timesteps),
        "--n-evaluations", "1", "--eval-episodes", "2", "--sampler", "random", "--pruner", "none", "--no-optim-plots",
        "--num-threads", "1", "--storage", str(storage), "--study-name", STUDY, "--env-kwargs", "max_steps:10",
        "-params", "n_envs:1", "batch_size:32", "n_critic_updates:1",
    ]  # fmt: skip


def load_study(storage: Path) -> optuna.Study:
    backend = optuna.storages.journal.JournalFileBackend(str(storage))
    return optuna.load_study(study_name=STUDY, storage=optuna.storages.JournalStorage(backend))


def yaml_entries() -> list[tuple[str, str]]:
    entries = []
    for path in sorted(config_folder().glob("*.yml")):
        with open(path) as file:
            entries += [(path.stem, env_id) for env_id in yaml.safe_load(file)]
    return entries


# ----- the loader API -----


def test_loader_applies_rl_zoo_conversions():
    config = load_zoo_config("a2d_trpo", TIGER_DOOR)
    assert config.config_file == default_config_file("a2d_trpo", TIGER_DOOR)
    assert config.n_timesteps == 125_000 and config.n_envs == 8 and config.hyperparams["n_steps"] == 256
    assert config.hyperparams["trainee_keys"] == ["image"]
    # The policy_kwargs string is evaluated as rl-zoo does; A2DPolicy resolves the dotted class path itself
    trainee_kwargs = config.hyperparams["policy_kwargs"]["trainee_kwargs"]
    assert trainee_kwargs["features_extractor_class"] == "sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor"
    for key in ("n_timesteps", "n_envs", "env_kwargs", "normalize"):
        assert key not in config.hyperparams
    assert config.saved_hyperparams["n_timesteps"] == 125_000
    assert not config.deterministic_eval  # the gridworlds are evaluated stochastically

    # Overrides as -params gives them, converted the same way: schedules, constants
    kwargs = load_hyperparameters("a2d_trpo", TIGER_DOOR, hyperparams={"learning_rate": "lin_1e-3", "target_kl": 0.02})
    assert isinstance(kwargs["learning_rate"], SimpleLinearSchedule)
    assert kwargs["learning_rate"](0.5) == pytest.approx(5e-4)
    assert kwargs["target_kl"] == 0.02
    kwargs = load_hyperparameters("a2d", CARTPOLE, hyperparams={"clip_range": 0.1})
    assert isinstance(kwargs["clip_range"], ConstantSchedule) and kwargs["clip_range"](0.3) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="Did you mean a2d_envs/TigerDoor-v0"):
        load_hyperparameters("a2d_trpo", "a2d_envs/TigerDor-v0")
    with pytest.raises(ValueError, match="Hyperparameters not found for a2d-CartPole-v1"):
        load_hyperparameters("a2d", "CartPole-v1")
    # The gridworlds' entries are A2DTRPO's
    with pytest.raises(ValueError, match="Hyperparameters not found for a2d-a2d_envs/TigerDoor-v0"):
        load_hyperparameters("a2d", TIGER_DOOR)


def test_loader_env_kwargs_reach_training_and_evaluation_envs():
    config = load_zoo_config("ppo", TIGER_DOOR)
    assert config.env_kwargs == {"observation_keys": ["image"]}
    for eval_env in (False, True):
        env = config.make_vec_env(n_envs=2, eval_env=eval_env)
        assert list(env.observation_space.spaces) == ["image"] and env.num_envs == 2
        assert env.observation_space["image"].shape == (3, 42, 42)  # channel-first, as rl-zoo transposes it
    # --env-kwargs replaces the entry's env_kwargs as a whole (rl-zoo's rule)
    config = load_zoo_config("ppo", TIGER_DOOR, env_kwargs={"observation_keys": ["state"], "max_steps": 5})
    assert config.env_kwargs == {"observation_keys": ["state"], "max_steps": 5}
    env = config.make_vec_env(eval_env=True)
    assert list(env.observation_space.spaces) == ["state"]


def test_default_config_file():
    assert default_config_file("a2d", TIGER_DOOR) == str(config_folder() / "a2d.yml")
    assert default_config_file("a2d_trpo", TIGER_DOOR) == str(config_folder() / "a2d_trpo.yml")
    assert default_config_file("ppo", TIGER_DOOR) == str(config_folder() / "ppo.yml")
    assert default_config_file("ppo", "CartPole-v1") is None  # rl-zoo's own hyperparams/ppo.yml
    # The package's folder is the repository's zoo_configs/ (through the symlink in a checkout)
    assert sorted(path.name for path in config_folder().glob("*.yml")) == sorted(
        path.name for path in (REPO / "zoo_configs").glob("*.yml")
    )
    assert (config_folder() / "a2d.yml").read_text() == (REPO / "zoo_configs" / "a2d.yml").read_text()


@pytest.mark.parametrize("algo,env_id", yaml_entries())
def test_every_yaml_entry_builds(algo, env_id):
    register_zoo_algorithms()
    if env_id in a2d_envs.EXTERNAL_IDS:
        pytest.importorskip("minigrid") if "MiniGrid" in env_id else None
    config = load_zoo_config(algo, env_id)
    env = config.make_vec_env(n_envs=1)
    model = rl_zoo3.ALGOS[algo](env=env, seed=0, device="cpu", **config.hyperparams)
    obs = env.reset()
    action, _ = model.predict(obs)
    assert env.action_space.contains(action[0])
    trainee_key = "image" if "image" in env.observation_space.spaces else "view"
    if trainee_key == "image":
        assert obs["image"].dtype == np.uint8  # never normalised
    if algo in ("gpo", "recurrent_gpo"):
        # GPO's guider reads the privileged state, its learner what A2D's trainee reads, through the same networks;
        # RecurrentGPO's learner through an LSTM, as RecurrentA2D's trainee
        memory_view = "image" if "OccludedPedestrian" in env_id else "compact"
        view = memory_view if env_id in a2d_envs.MEMORY_IDS else trainee_key
        assert type(model) is (GPO if algo == "gpo" else RecurrentGPO)
        assert list(model.trainee.observation_space.spaces) == [view]
        assert isinstance(model.trainee, RecurrentActorCriticPolicy) == (algo == "recurrent_gpo")
        assert "state" in model.expert.observation_space.spaces
        if view == "image":
            assert isinstance(model.trainee.features_extractor, SmallCNNCombinedExtractor)
        return
    if env_id in a2d_envs.EXTERNAL_IDS:
        # Only what is specific to the env: A2D's own settings are the constructor's defaults
        if algo in ("a2d", "recurrent_a2d"):
            assert list(model.trainee.observation_space.spaces) == [trainee_key]
            assert sorted(model.expert.observation_space.spaces) == sorted(["state", trainee_key])
            # The divergence weight adapts to the env
            assert type(model) is (A2D if algo == "a2d" else RecurrentA2D) and model.expert_divergence_coef == "auto"
        elif algo == "asym_ppo":
            assert model.actor_keys == (trainee_key,) and model.critic_keys == ("state",)
        else:
            assert list(model.observation_space.spaces) == [trainee_key]
        if trainee_key == "image":
            extractor = model.trainee.features_extractor if algo == "a2d" else model.policy.pi_features_extractor
            assert isinstance(extractor, SmallCNNCombinedExtractor)
        return
    if env_id in a2d_envs.CONTROL_IDS or env_id in a2d_envs.POPGYM_IDS:
        # The control and popgym suites: every policy that is deployed reads the view; on MuJoCo the feed-forward
        # ones read its last 4 frames (velocities can be estimated from them), the recurrent ones one frame, and
        # every method normalises observations and rewards there
        control = env_id in a2d_envs.CONTROL_IDS
        assert config.env_kwargs.get("n_stack", 1) == (
            4 if control and algo not in ("recurrent_a2d", "ppo_lstm") else 1
        )
        assert config.normalize == control
        if algo in ("a2d", "recurrent_a2d"):
            assert list(model.trainee.observation_space.spaces) == ["view"]
            assert sorted(model.expert.observation_space.spaces) == ["state", "view"]
            assert isinstance(model.trainee, RecurrentActorCriticPolicy) == (algo == "recurrent_a2d")
        elif algo == "asym_ppo":
            assert model.actor_keys == ("view",) and model.critic_keys == ("state",)
        else:
            assert list(model.observation_space.spaces) == ["view"]
            assert isinstance(model.policy, RecurrentActorCriticPolicy) == (algo == "ppo_lstm")
        return
    if env_id in a2d_envs.MEMORY_IDS:
        # The trainee reads the view (compact, or the driving image); the recurrent ones through an LSTM
        view = "image" if "OccludedPedestrian" in env_id else "compact"
        if algo in ("a2d", "recurrent_a2d"):
            assert list(model.trainee.observation_space.spaces) == [view]
            assert list(model.expert.observation_space.spaces) == ["state"]
            assert isinstance(model.trainee, RecurrentActorCriticPolicy) == (algo == "recurrent_a2d")
        elif algo == "ppo_lstm":
            assert list(model.observation_space.spaces) == [view]
            assert isinstance(model.policy, RecurrentActorCriticPolicy)
        return
    # Every policy that reads the image does so through the small CNN
    if algo in ("a2d", "a2d_trpo"):
        assert list(model.trainee.observation_space.spaces) == ["image"]
        # The state shows everything the image does: the expert reads it alone
        assert list(model.expert.observation_space.spaces) == ["state"]
        assert isinstance(model.trainee.features_extractor, SmallCNNCombinedExtractor)
        assert not model.use_q  # with the divergence term Tiger Door 1 needs no Q function
        # Keeps the expert where the trainee can follow it: A2DTRPO's default, the driving entries' own setting
        assert model.expert_divergence_coef == 1.0
        # TRPO, the paper's update, for the gridworlds (a2d_trpo.yml); PPO for driving (a2d.yml)
        assert type(model) is (A2D if "OccludedPedestrian" in env_id else A2DTRPO)
    elif algo == "asym_ppo":
        assert model.actor_keys == ("image",) and model.critic_keys == ("state",)
        assert isinstance(model.policy.pi_features_extractor, SmallCNNCombinedExtractor)
    else:
        assert list(model.observation_space.spaces) == ["image"]
        assert isinstance(model.policy.features_extractor, SmallCNNCombinedExtractor)


def test_every_env_has_an_entry_for_every_algorithm():
    every_id = set(a2d_envs.GRIDWORLD_IDS) | set(a2d_envs.DRIVING_IDS) | set(a2d_envs.EXTERNAL_IDS)
    # The memory suite's envs have the entries of its methods (RL (MDP), A2D, RecurrentA2D, RecurrentPPO)
    memory_ids = {config.env_id for family in (MEMORY, MEMORY_DRIVING) for config in family.envs.values()}
    # The control and popgym suites' envs have an entry for every method of theirs, feed-forward and recurrent
    suite_ids = {config.env_id for family in (CONTROL, POPGYM) for config in family.envs.values()}

    def ids(algo: str) -> set[str]:
        return {env_id for name, env_id in yaml_entries() if name == algo}

    assert ids("ppo") == every_id | memory_ids | suite_ids
    assert ids("asym_ppo") == every_id | suite_ids
    # A2D's: the gridworlds with the TRPO expert update, the other envs with the PPO one
    assert ids("a2d_trpo") == set(a2d_envs.GRIDWORLD_IDS)
    assert ids("a2d") == (every_id - ids("a2d_trpo")) | memory_ids | suite_ids
    assert ids("recurrent_a2d") == ids("ppo_lstm") == memory_ids | suite_ids
    assert suite_ids <= ids("gpo")
    assert ids("recurrent_gpo") == ids("recurrent_a2d")  # the recurrent methods compare on the same envs


def test_normalization_never_touches_images():
    config = load_zoo_config(
        "a2d_trpo", TIGER_DOOR, hyperparams={"normalize": "dict(norm_obs=True, norm_reward=False)"}
    )
    env = config.make_vec_env()
    normalizer = env.venv  # VecTransposeImage(VecNormalize(...)), as rl-zoo stacks them
    assert isinstance(normalizer, VecNormalize)
    assert sorted(normalizer.norm_obs_keys) == ["compact", "state"]
    assert env.reset()["image"].dtype == np.uint8
    config = load_zoo_config(
        "a2d_trpo", TIGER_DOOR, hyperparams={"normalize": "dict(norm_obs_keys=['state', 'image'])"}
    )
    with pytest.raises(ValueError, match=r"image key\(s\) \['image'\]"):
        config.make_vec_env()


# ----- the sampler -----


def test_sampler_and_converter_agree_and_build():
    params = {
        "beta_decay": 0.7,
        "one_minus_gae_lambda": 0.05,
        "ent_coef": 0.003,
        "learning_rate": 1e-3,
        "imitation_learning_rate": 5e-4,
        "imitation_epochs": 3,
        "imitation_buffer_size_pow": 11,
        "n_steps_pow": 8,
    }
    for algo, sampler, extra in (
        (A2D, sample_a2d_params, {"target_divergence": 0.02}),
        (A2DTRPO, sample_a2d_trpo_params, {"expert_divergence_coef": 2.0, "target_kl": 0.02}),
    ):
        trial = optuna.trial.FixedTrial({**params, **extra})
        sampled = sampler(trial, n_actions=0, n_envs=1, additional_args={})
        assert sampled == convert_a2d_params({**params, **extra})  # --trial-id reloads a trial through the converter
        assert sampled["gae_lambda"] == pytest.approx(0.95)
        assert sampled["n_steps"] == 256 and sampled["imitation_buffer_size"] == 2048
        name = "a2d" if algo is A2D else "a2d_trpo"
        env_id = CARTPOLE if algo is A2D else TIGER_DOOR
        model = algo(env=env_id, **{**load_hyperparameters(name, env_id), **sampled})
        assert (model.n_steps, model.imitation_buffer.buffer_size, model.beta_decay) == (256, 2048, 0.7)
        if algo is A2D:
            assert model.expert_divergence_coef == "auto" and model.target_divergence == 0.02
        else:
            assert model.expert_divergence_coef == 2.0
        assert model.gae_lambda == pytest.approx(0.95)
    assert model.target_kl == 0.02  # A2DTRPO's trust region


def test_registration():
    register_zoo_algorithms()
    for name in ZOO_ALGORITHMS:
        assert name in rl_zoo3.ALGOS
        assert name in rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER
    assert (rl_zoo3.ALGOS["a2d"], rl_zoo3.ALGOS["a2d_trpo"], rl_zoo3.ALGOS["asym_ppo"]) == (A2D, A2DTRPO, AsymmetricPPO)


# ----- command lines -----


def test_train_and_enjoy_defaults():
    arguments = train_arguments(["--algo", "a2d", "--env", TIGER_DOOR, "-f", "runs/"])
    assert arguments[:2] == ["--conf-file", default_config_file("a2d", TIGER_DOOR)]
    assert "--progress" in arguments
    assert arguments[arguments.index("--tensorboard-log") + 1] == "runs/tensorboard"
    # Explicit flags win and the package's own flags do not reach rl-zoo
    arguments = train_arguments(["--algo", "a2d", "-conf", "my.yml", "--no-progress", "--no-tensorboard"])
    assert "--conf-file" not in arguments and "--progress" not in arguments and "--tensorboard-log" not in arguments
    assert "--no-progress" not in arguments and "--no-tensorboard" not in arguments
    arguments = train_arguments(["--algo", "a2d", "--env", TIGER_DOOR, "-optimize"])
    assert "--progress" not in arguments and "--tensorboard-log" not in arguments
    # rl-zoo's default algorithm and env use rl-zoo's own hyperparameters
    assert "--conf-file" not in train_arguments([])
    arguments = enjoy_arguments(["--algo", "a2d", "--env", TIGER_DOOR])
    # The gridworlds render rgb_array only: Gymnasium shows it in a window (HumanRendering) where pygame is there
    assert arguments[:2] == ["--folder", "logs"] and ("--no-render" in arguments) == (find_spec("pygame") is None)
    assert "--folder" not in enjoy_arguments(["--algo", "a2d", "-f", "elsewhere", "--no-render"])


def test_unknown_algorithm_or_env_gives_rl_zoo_error(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as error:
        train(["--algo", "a2dd", "--env", TIGER_DOOR])
    assert error.value.code == 2
    assert "invalid choice: 'a2dd'" in capsys.readouterr().err
    with pytest.raises(
        ValueError, match="a2d_envs/TigerDor-v0 not found in gym registry, you maybe meant a2d_envs/TigerDoor-v0"
    ):
        train(["--algo", "a2d", "--env", "a2d_envs/TigerDor-v0"])
    assert not (tmp_path / "logs").exists()
    # rl-zoo's parser is left as it was
    import rl_zoo3.train
    from rl_zoo3.exp_manager import ExperimentManager

    assert rl_zoo3.train.ExperimentManager is ExperimentManager


def test_train_load_export_resume_enjoy(tmp_path, monkeypatch, capsys):
    result = run_module(
        "sb3_a2d.train", "--algo", "a2d_trpo", *TINY_RUN, "--eval-freq", "64", "--eval-episodes", "2", cwd=tmp_path
    )
    run_folder = tmp_path / "logs" / "a2d_trpo" / "a2d_envs-TigerDoor-v0_1"
    model_path = run_folder / "a2d_envs-TigerDoor-v0.zip"
    assert model_path.is_file() and (run_folder / "best_model.zip").is_file()
    # The evaluation logs the expert's return too (SB3's stdout table, under eval/), and the run ends with a summary
    logged = [float(match) for match in re.findall(r"\|\s+expert_return\s+\|\s+(\S+)\s+\|", result.stdout)]
    assert len(logged) == 2 and all(-20.0 <= value <= 18.0 for value in logged)
    summary = result.stdout[result.stdout.index("Final evaluation of a2d_trpo") :]
    assert "100 episodes, stochastic actions" in summary
    for name in ("trainee return:", "expert return:"):
        value = float(summary.split(name)[1].split()[0])
        assert -20.0 <= value <= 18.0  # 10-step episodes: between ten step costs and a goal
    assert str(Path("logs") / "tensorboard" / "a2d_envs-TigerDoor-v0") in summary
    assert list((tmp_path / "logs" / "tensorboard" / "a2d_envs-TigerDoor-v0").glob("A2DTRPO_1/events.out.tfevents.*"))
    assert "A2DTRPO.load(" in summary
    evaluations = np.load(run_folder / "evaluations.npz")
    assert list(evaluations["timesteps"]) == [64, 128]

    model = A2DTRPO.load(model_path, device="cpu")
    assert model.num_timesteps == 128 and model._n_iterations == 2
    assert model.beta == pytest.approx(0.8**2)
    assert model.n_critic_updates == 1 and model.trainee_keys == ("image",)
    model.save_trainee(tmp_path / "trainee")
    trainee = type(model.trainee).load(tmp_path / "trainee", device="cpu")
    obs = model.trainee.observation_space.sample()
    full_obs = {**{key: space.sample() for key, space in model.observation_space.spaces.items()}, **obs}
    assert np.array_equal(trainee.predict(obs, deterministic=True)[0], model.predict(full_obs, deterministic=True)[0])

    # -i resumes: the iterations and beta's decay go on from the saved model. Resuming and replaying run in this
    # process (rl-zoo returns normally from both), which saves two subprocess start-ups
    monkeypatch.chdir(tmp_path)
    n_threads = th.get_num_threads()
    try:
        train(["--algo", "a2d_trpo", *TINY_RUN, "--eval-freq", "-1", "--no-progress", "-i", str(model_path)])
        resumed = A2DTRPO.load(
            run_folder.parent / "a2d_envs-TigerDoor-v0_2" / "a2d_envs-TigerDoor-v0.zip", device="cpu"
        )
        assert resumed._n_iterations == 4 and resumed.beta == pytest.approx(0.8**4)
        capsys.readouterr()

        # enjoy replays the trainee: it runs on observations that hold the image alone
        enjoy(["--algo", "a2d_trpo", "--env", TIGER_DOOR, "--exp-id", "1", "-n", "40", "--no-render",
               "--env-kwargs", "observation_keys:['image']", "max_steps:10"])  # fmt: skip
    finally:
        th.set_num_threads(n_threads)
    output = capsys.readouterr().out
    rewards = [float(line.split(":")[1]) for line in output.splitlines() if line.startswith("Episode Reward")]
    assert len(rewards) >= 4 and all(-20.0 <= reward <= 18.0 for reward in rewards)
    assert "Mean reward" in output


def test_optimize_two_trials(tmp_path, monkeypatch):
    # In this process (rl-zoo's optimisation returns normally): it saves a subprocess start-up
    monkeypatch.chdir(tmp_path)
    storage = tmp_path / "study.log"
    n_threads = th.get_num_threads()
    try:
        train(optimize_args(storage, n_trials=2))
    finally:
        th.set_num_threads(n_threads)
    trials = load_study(storage).get_trials(states=(TrialState.COMPLETE,))
    assert len(trials) == 2
    for trial in trials:
        assert set(trial.params) == {
            "beta_decay", "one_minus_gae_lambda", "ent_coef", "expert_divergence_coef", "learning_rate",
            "imitation_learning_rate", "imitation_epochs", "imitation_buffer_size_pow", "n_steps_pow", "target_kl",
        }  # fmt: skip
        assert -20.0 <= trial.value <= 18.0
        assert trial.user_attrs["n_steps"] == 2 ** trial.params["n_steps_pow"]
    assert list((tmp_path / "logs" / "a2d_trpo").glob("report_a2d_envs-TigerDoor-v0_2-trials-128-random-none_*.csv"))


def test_two_workers_share_a_journal_storage_and_survive_a_killed_worker(tmp_path):
    storage = tmp_path / "shared" / "study.log"
    command = [sys.executable, "-m", "sb3_a2d.train"]
    workers = [
        subprocess.Popen(
            [*command, *optimize_args(storage, n_trials=2)],
            cwd=tmp_path,
            env=_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
        )
        for _ in range(2)
    ]
    for worker in workers:
        output, _ = worker.communicate(timeout=180)
        assert worker.returncode == 0, output[-3000:]
    completed = load_study(storage).get_trials(states=(TrialState.COMPLETE,))
    assert len(completed) == 4  # 2 from each worker, in one study
    values = {trial.number: trial.value for trial in completed}

    # A third worker is killed in the middle of a long trial
    victim = subprocess.Popen(
        [*command, *optimize_args(storage, n_trials=10, n_timesteps=100_000)], cwd=tmp_path, env=_env(),
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    deadline = time.time() + 120
    while not load_study(storage).get_trials(states=(TrialState.RUNNING,)):
        assert victim.poll() is None and time.time() < deadline, "the third worker never started a trial"
        time.sleep(0.5)
    time.sleep(1.0)
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=30)

    study = load_study(storage)
    assert {trial.number: trial.value for trial in study.get_trials(states=(TrialState.COMPLETE,))} == values
    assert len(study.get_trials(states=(TrialState.RUNNING,))) == 1  # the orphan stays RUNNING in a journal file
    # The study goes on: a new worker adds its trial next to the completed ones
    run_module("sb3_a2d.train", *optimize_args(storage, n_trials=1), cwd=tmp_path)
    assert len(load_study(storage).get_trials(states=(TrialState.COMPLETE,))) == 5


def test_wheel_ships_the_zoo_configs(tmp_path):
    from tests.test_packaging import copy_sources

    source = copy_sources(tmp_path / "source")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
            str(source),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("sb3_a2d-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for path in (REPO / "zoo_configs").glob("*.yml"):
        assert f"sb3_a2d/zoo_configs/{path.name}" in names
    for module in (
        "sb3_a2d/zoo/config.py",
        "sb3_a2d/a2d/a2d.py",
        "sb3_a2d/a2d_trpo/a2d_trpo.py",
        "sb3_a2d/common/a2d_algorithm.py",
        "sb3_a2d/common/callbacks.py",
        "sb3_a2d/train.py",
    ):
        assert module in names


def test_recurrent_a2d_trains_resumes_enjoys_and_tunes(tmp_path, monkeypatch, capsys):
    """The rl-zoo toolbox with a recurrent trainee: train, load, resume with -i, enjoy (which carries the LSTM
    state), and an optimisation trial."""
    memory = "a2d_envs/TigerDoorMemory-v0"
    tiny = [
        "--env", memory, "-n", "128", "--seed", "0", "--num-threads", "1", "--env-kwargs", "max_steps:10",
        "-params", "n_envs:2", "n_steps:32", "batch_size:32", "n_epochs:1", "imitation_buffer_size:128",
        "policy_kwargs:dict(trainee_kwargs=dict(lstm_hidden_size=8))",
    ]  # fmt: skip
    monkeypatch.chdir(tmp_path)
    n_threads = th.get_num_threads()
    try:
        train(["--algo", "recurrent_a2d", *tiny, "--eval-freq", "32", "--eval-episodes", "2", "--no-progress"])
        run_folder = tmp_path / "logs" / "recurrent_a2d" / "a2d_envs-TigerDoorMemory-v0_1"
        model = RecurrentA2D.load(run_folder / "a2d_envs-TigerDoorMemory-v0.zip", device="cpu")
        assert model.num_timesteps == 128 and model._n_iterations == 2
        assert model.trainee.lstm_actor.hidden_size == 8 and model.trainee_keys == ("compact",)
        assert list(np.load(run_folder / "evaluations.npz")["timesteps"]) == [32, 64, 96, 128]

        train(["--algo", "recurrent_a2d", *tiny, "--eval-freq", "-1", "--no-progress", "-i",
               str(run_folder / "a2d_envs-TigerDoorMemory-v0.zip")])  # fmt: skip
        resumed = RecurrentA2D.load(
            run_folder.parent / "a2d_envs-TigerDoorMemory-v0_2" / "a2d_envs-TigerDoorMemory-v0.zip", device="cpu"
        )
        assert resumed._n_iterations == 4 and resumed.beta == pytest.approx(0.8**4)
        capsys.readouterr()

        # enjoy replays the trainee on the compact view alone
        enjoy(["--algo", "recurrent_a2d", "--env", memory, "--exp-id", "1", "-n", "40", "--no-render",
               "--env-kwargs", "observation_keys:['compact']", "max_steps:10"])  # fmt: skip
        output = capsys.readouterr().out
        rewards = [float(line.split(":")[1]) for line in output.splitlines() if line.startswith("Episode Reward")]
        assert len(rewards) >= 4 and all(-120.0 <= reward <= 18.0 for reward in rewards)

        storage = tmp_path / "study.log"
        train(["--algo", "recurrent_a2d", *tiny, "-optimize", "--n-trials", "1", "--n-evaluations", "1",
               "--eval-episodes", "2", "--sampler", "random", "--pruner", "none", "--no-optim-plots",
               "--storage", str(storage), "--study-name", "recurrent"])  # fmt: skip
    finally:
        th.set_num_threads(n_threads)
    backend = optuna.storages.journal.JournalFileBackend(str(storage))
    study = optuna.load_study(study_name="recurrent", storage=optuna.storages.JournalStorage(backend))
    (trial,) = study.get_trials(states=(TrialState.COMPLETE,))
    assert -120.0 <= trial.value <= 18.0
