"""AIL on entries that normalise observations: the RL (MDP) expert is committed with the ``VecNormalize`` statistics
it was trained under (:mod:`a2d_experiments.normalisation`), and AIL's expert reads its keys scaled with them,
fixed, while AIL's own ``VecNormalize`` scales the trainee's keys alone."""

import copy
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize, sync_envs_normalization, unwrap_vec_normalize
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from a2d_experiments import storage
from a2d_experiments.cli import main
from a2d_experiments.evaluation import evaluate_returns, evaluation_seed
from a2d_experiments.experts import expert_ready, save_expert
from a2d_experiments.normalisation import (
    ObservationStatistics,
    VecFrozenNormalize,
    load_statistics,
    save_statistics,
    statistics_of,
)
from a2d_experiments.runner import RunSpec, build_model, plan_runs, resolve, run_parser

# The runner trains with one torch thread; a test that changes the count gets it back
pytestmark = pytest.mark.usefixtures("one_torch_thread")


class DriftEnv(gym.Env):
    """A Dict env whose ``state`` and ``view`` drift far from 0 and 1 (so that normalising them matters) and whose
    episodes end after a random number of steps (so that terminal observations come up)."""

    observation_space = spaces.Dict(
        {"state": spaces.Box(-np.inf, np.inf, (3,), np.float64), "view": spaces.Box(-np.inf, np.inf, (2,), np.float64)}
    )
    action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)

    def _observation(self) -> dict[str, np.ndarray]:
        return {"state": self.position * np.array([1.0, -3.0, 0.5]) + 40.0, "view": self.position[:2] * 7.0 - 5.0}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.position = self.np_random.normal(size=3)
        self.left = int(self.np_random.integers(2, 8))
        return self._observation(), {}

    def step(self, action):
        self.position = self.position + self.np_random.normal(size=3) + float(action[0])
        self.left -= 1
        return self._observation(), float(self.position[0]), self.left == 0, False, {}


def drift_envs(n_envs: int = 3, seed: int = 0) -> VecEnv:
    env = DummyVecEnv([DriftEnv for _ in range(n_envs)])
    env.seed(seed)
    return env


def trained_vec_normalize(steps: int = 40, **kwargs) -> VecNormalize:
    """A VecNormalize of the state alone whose statistics have been updated on ``steps`` steps."""
    env = VecNormalize(drift_envs(), norm_obs_keys=["state"], **kwargs)
    env.reset()
    generator = np.random.default_rng(1)
    for _ in range(steps):
        env.step(generator.uniform(-1, 1, (env.num_envs, 1)).astype(np.float32))
    return env


def test_statistics_are_saved_and_loaded_exactly(tmp_path):
    vec_normalize = trained_vec_normalize(clip_obs=3.0, epsilon=1e-4)
    statistics = statistics_of(vec_normalize)
    path = tmp_path / storage.EXPERT_NORMALISATION_FILE
    save_statistics(statistics, path)
    assert [item.name for item in tmp_path.iterdir()] == [path.name]  # written atomically: no temporary left
    assert json.loads(path.read_text())["keys"]["state"]["shape"] == [3]  # JSON, nothing pickled
    loaded = load_statistics(path)
    assert list(loaded.keys) == ["state"] and (loaded.clip_obs, loaded.epsilon) == (3.0, 1e-4)
    rms = vec_normalize.obs_rms["state"]
    stats = loaded.keys["state"]
    # Bit for bit: the float64 values read back from their decimal form are the ones that were written
    assert stats.mean.dtype == stats.var.dtype == np.float64
    assert np.array_equal(stats.mean, rms.mean) and np.array_equal(stats.var, rms.var) and stats.count == rms.count
    # Copies: the VecNormalize's later updates do not reach the statistics taken before them
    vec_normalize.step(np.zeros((vec_normalize.num_envs, 1), dtype=np.float32))
    assert not np.array_equal(statistics.keys["state"].mean, vec_normalize.obs_rms["state"].mean)


def test_a_malformed_statistics_file_is_refused_naming_it(tmp_path):
    path = tmp_path / "vecnormalize.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match=r"vecnormalize\.json is not JSON"):
        load_statistics(path)
    path.write_text(json.dumps({"format": 1, "clip_obs": 10.0, "epsilon": 1e-8, "keys": {"state": {"shape": [3]}}}))
    with pytest.raises(ValueError, match=r"vecnormalize\.json is malformed"):
        load_statistics(path)
    with pytest.raises(FileNotFoundError):
        load_statistics(tmp_path / "missing.json")


def test_the_frozen_normaliser_normalises_as_vecnormalize_and_never_updates():
    trained = trained_vec_normalize()
    statistics = statistics_of(trained)
    # What VecNormalize with these statistics, not training, returns
    reference = VecNormalize(drift_envs(seed=5), training=False, norm_reward=False, norm_obs_keys=["state"])
    reference.obs_rms = copy.deepcopy(trained.obs_rms)
    frozen = VecFrozenNormalize(drift_envs(seed=5), statistics)
    raw = drift_envs(seed=5)
    assert frozen.observation_space == raw.observation_space == reference.observation_space
    before = copy.deepcopy(statistics)
    observations = [(reference.reset(), frozen.reset(), raw.reset())]
    generator = np.random.default_rng(2)
    terminal = 0
    for _ in range(30):
        action = generator.uniform(-1, 1, (3, 1)).astype(np.float32)
        expected, frozen_step, raw_step = reference.step(action), frozen.step(action), raw.step(action)
        observations.append((expected[0], frozen_step[0], raw_step[0]))
        assert np.array_equal(frozen_step[1], raw_step[1])  # rewards pass through
        for index in np.flatnonzero(raw_step[2]):
            terminal += 1
            got, want = frozen_step[3][index]["terminal_observation"], expected[3][index]["terminal_observation"]
            assert got["state"].dtype == np.float32 and np.array_equal(got["state"], want["state"])
            assert np.array_equal(got["view"], raw_step[3][index]["terminal_observation"]["view"])
    assert terminal > 0
    for expected, got, unscaled in observations:
        assert got["state"].dtype == np.float32 and np.array_equal(got["state"], expected["state"])
        assert np.array_equal(got["view"], unscaled["view"])  # the other keys pass through
        assert np.abs(got["state"]).max() < 5 < np.abs(unscaled["state"]).min()  # it does scale
    # Fixed: as they were, and read-only where the wrapper keeps them
    assert all(
        np.array_equal(getattr(statistics.keys["state"], name), getattr(before.keys["state"], name))
        for name in ("mean", "var")
    )
    assert all(not array.flags.writeable for pair in frozen._scales.values() for array in pair)


def test_sb3_finds_the_runs_own_vecnormalize_never_the_frozen_one():
    statistics = statistics_of(trained_vec_normalize())
    training = VecFrozenNormalize(VecNormalize(drift_envs(), norm_obs_keys=["view"]), statistics)
    evaluation = VecFrozenNormalize(VecNormalize(drift_envs(), training=False, norm_obs_keys=["view"]), statistics)
    training.reset()
    training.step(np.zeros((3, 1), dtype=np.float32))
    assert unwrap_vec_normalize(training) is training.venv  # what the model saves and syncs: the running one
    sync_envs_normalization(training, evaluation)
    assert np.array_equal(evaluation.venv.obs_rms["view"].mean, training.venv.obs_rms["view"].mean)
    assert evaluation.statistics is statistics and "state" not in training.venv.obs_rms


def test_the_frozen_normaliser_refuses_statistics_of_another_env():
    statistics = statistics_of(trained_vec_normalize())
    other = ObservationStatistics({"view": statistics.keys["state"]}, statistics.clip_obs, statistics.epsilon)
    with pytest.raises(ValueError, match=r"do not fit the env's observations .*: \{'view': \(\(3,\), \(2,\)\)\}"):
        VecFrozenNormalize(drift_envs(), other)


def control_specs(tmp_path: Path) -> tuple[RunSpec, RunSpec]:
    settings = dict(budget=2048, out=str(tmp_path), suite="control", expert_budget=None, final_eval_episodes=16)
    return RunSpec("HopperP", "rl_mdp", 0, **settings), RunSpec("HopperP", "ail", 0, **settings)


def test_ails_expert_reads_the_state_as_it_was_trained_on_it(tmp_path):
    """On the control suite (VecNormalize on every entry), the RL (MDP) expert is saved with its statistics, and the
    expert in AIL's envs, training and evaluation, gets the state as its training's VecNormalize scaled it, and acts
    as it did there; AIL's own VecNormalize normalises the view alone. Without the statistics the run is refused."""
    pytest.importorskip("mujoco")
    rl_spec, ail_spec = control_specs(tmp_path)
    expert_resolved = resolve("control", "HopperP", "rl_mdp")
    expert_env = expert_resolved.config.make_vec_env(n_envs=2, seed=0)
    from rl_zoo3 import ALGOS

    expert = ALGOS["ppo"](env=expert_env, seed=0, device="cpu", **expert_resolved.hyperparams)
    expert_env.reset()
    generator = np.random.default_rng(0)
    for _ in range(30):  # statistics far from the initial ones
        expert_env.step(generator.uniform(-1, 1, (2, *expert_env.action_space.shape)).astype(np.float32))
    trained = expert.get_vec_normalize_env()  # what the expert reads its states through (not stepped again)
    trained_rms = copy.deepcopy(trained.obs_rms)
    save_expert(rl_spec, expert, 2048)
    assert expert_ready(ail_spec)

    model, eval_env, offset, recorded, _ = build_model(ail_spec, resolve("control", "HopperP", "ail"), tmp_path)
    assert offset == 2048 and recorded["expert"].endswith("seed_0.expert/expert.zip")
    own = model.get_vec_normalize_env()
    assert own.norm_obs_keys == ["view"] and set(own.obs_rms) == {"view"}
    for env in (model.get_env(), eval_env):
        observation = env.reset()
        for _ in range(3):
            raw = unwrap_vec_normalize(env).get_original_obs()  # the env's own state, before any scaling
            seen = trained.normalize_obs({"state": raw["state"]})["state"]
            assert np.array_equal(observation["state"], seen)
            assert np.array_equal(
                model.predict_expert(observation, deterministic=True)[0],
                expert.predict({"state": seen}, deterministic=True)[0],
            )
            action = generator.uniform(-1, 1, (env.num_envs, *env.action_space.shape)).astype(np.float32)
            observation = env.step(action)[0]
        assert isinstance(env, VecFrozenNormalize)
    # The statistics stayed those of the file, while AIL's own ones moved with the view
    saved = load_statistics(storage.expert_folder(rl_spec.folder) / storage.EXPERT_NORMALISATION_FILE)
    frozen = model.get_env().statistics.keys["state"]
    assert np.array_equal(frozen.mean, saved.keys["state"].mean) and np.array_equal(frozen.var, saved.keys["state"].var)
    assert np.array_equal(saved.keys["state"].mean, trained_rms["state"].mean) and own.obs_rms["view"].count > 1
    assert np.array_equal(trained.obs_rms["state"].var, trained_rms["state"].var)  # the reference did not move

    # An expert committed without its statistics is not ready (the runner remakes it), and no run starts from it
    (storage.expert_folder(rl_spec.folder) / storage.EXPERT_NORMALISATION_FILE).unlink()
    assert not expert_ready(ail_spec)
    with pytest.raises(
        RuntimeError, match=r"has no vecnormalize\.json, the VecNormalize statistics .* run this command"
    ):
        build_model(ail_spec, resolve("control", "HopperP", "ail"), tmp_path)


def test_ail_is_planned_on_the_control_suite_after_its_expert(tmp_path):
    pytest.importorskip("mujoco")
    args = ["--suite", "control", "--env", "HopperP", "--methods", "ail", "--out", str(tmp_path)]
    assert [spec.method for spec in plan_runs(run_parser().parse_args(args))] == ["rl_mdp", "ail"]
    assert resolve("control", "HopperP", "ail").record()["env_settings"]["normalize_kwargs"] == {
        "norm_obs_keys": ["view"]
    }
    # An expert trained without normalisation reads the state raw: AIL normalising (--set) leaves it out too
    external = resolve("external", "LavaGapS7-View3", "ail", (("normalize", True),))
    assert external.config.normalize_kwargs == {"norm_obs_keys": ["view"]}


@pytest.mark.slow
def test_the_frozen_expert_scores_in_ails_env_what_rl_mdp_scored(tmp_path):
    """End to end on HopperP: the AIL run's frozen expert, evaluated in AIL's own evaluation env with the seed of the
    RL (MDP) run's final evaluation, gets exactly the returns that evaluation recorded (same network, same scaled
    states, same episodes and action draws)."""
    pytest.importorskip("mujoco")
    out = tmp_path / "results"
    main(["run", "--suite", "control", "--env", "HopperP", "--methods", "ail", "--budget", "2048",
          "--final-eval-episodes", "16", "--out", str(out)])  # fmt: skip
    rl_spec, _ = control_specs(out)
    assert (storage.expert_folder(rl_spec.folder) / storage.EXPERT_NORMALISATION_FILE).is_file()
    recorded = json.loads((rl_spec.folder / "result.json").read_text())
    ail = json.loads((out / "HopperP" / "ail" / "seed_0" / "result.json").read_text())
    spec = RunSpec(**{**ail["spec"], "overrides": ()})
    model, eval_env, _, _, _ = build_model(spec, resolve("control", "HopperP", "ail"), tmp_path)
    seed = evaluation_seed(0, recorded["own_interactions"])
    eval_env.seed(seed)
    with th.random.fork_rng():
        th.manual_seed(seed)
        stochastic = evaluate_returns(model.predict_expert, eval_env, False, spec.final_eval_episodes, None, True)
        deterministic = evaluate_returns(model.predict_expert, eval_env, True, spec.final_eval_episodes, None, True)
    assert (stochastic.mean, deterministic.mean) == (
        recorded["final_trainee_return"],
        recorded["final_deterministic_return"],
    )
