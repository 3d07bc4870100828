"""Fault injection across every algorithm class, one entry point a test: non-finite numbers by every route
(arguments, schedules, terminal observations, overflowing rewards, diverging parameters, ``learn``'s budget),
misspelt keys, foreign, damaged and half-written files, and observations that do not fit their spaces."""

import inspect
import math
import os
import pathlib
import zipfile

import gymnasium as gym
import numpy as np
import pytest
import stable_baselines3.common.save_util as sb3_save_util
import torch as th
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import DummyVecEnv

import a2d_envs  # noqa: F401
from sb3_a2d import A2D, A2DTRPO, GPO, AsymmetricPPO, RecurrentA2D
from sb3_a2d.common.validation import (
    Rule,
)
from tests.dict_envs import TargetReachEnv

KEYS = dict(expert_keys=("state",), trainee_keys=("obs",))
ASYM_KEYS = dict(actor_keys=("obs",), critic_keys=("state",))
LSTM = dict(trainee_kwargs=dict(lstm_hidden_size=8, net_arch=[16]), net_arch=[16])
SMALL = {
    A2D: dict(n_steps=32, batch_size=16, n_epochs=1, imitation_buffer_size=64, **KEYS),
    A2DTRPO: dict(n_steps=32, batch_size=16, n_critic_updates=1, imitation_buffer_size=64, **KEYS),
    RecurrentA2D: dict(
        n_steps=32,
        batch_size=16,
        n_epochs=1,
        imitation_buffer_size=64,
        imitation_sequence_length=4,
        imitation_batch_size=16,
        policy_kwargs=LSTM,
        **KEYS,
    ),
    AsymmetricPPO: dict(n_steps=32, batch_size=16, n_epochs=1, **ASYM_KEYS),
}
POLICY = {A2D: "MultiInputPolicy", A2DTRPO: "MultiInputPolicy", RecurrentA2D: "MultiInputLstmPolicy"}
POLICY[AsymmetricPPO] = "MultiInputPolicy"
CLASSES = [A2D, A2DTRPO, RecurrentA2D, AsymmetricPPO]
EVERY_CLASS = pytest.mark.parametrize("algo", CLASSES, ids=[algo.__name__ for algo in CLASSES])


def make(algo, env=None, **kwargs):
    env = env if env is not None else TargetReachEnv("discrete")
    return algo(POLICY[algo], env, seed=0, **{**SMALL[algo], **kwargs})


def parameters(model) -> list[th.Tensor]:
    return [param.detach().clone() for param in model.policy.parameters()]


def all_finite(model) -> bool:
    return all(bool(param.isfinite().all()) for param in model.policy.parameters())


# ----- 1. non-finite numbers: every float argument of every class, at the constructor -----


def float_rules(algo) -> list[Rule]:
    rules = algo.argument_rules if hasattr(algo, "argument_rules") else ()
    if algo is AsymmetricPPO:
        from sb3_a2d.common.validation import (
            PPO_RULES,
        )

        rules = PPO_RULES
    refused = getattr(algo, "refused_arguments", {})  # another class's arguments, refused by name
    return [rule for rule in rules if rule.kind == "float" and rule.name not in refused]


FLOAT_CASES = [
    (algo, rule.name, value)
    for algo in CLASSES
    for rule in float_rules(algo)
    for value in (math.nan, math.inf, -math.inf)
    # The rule of use_q's learning rate is checked even when Q is not used; gSDE is refused separately
]


@pytest.mark.parametrize(
    "algo, name, value", FLOAT_CASES, ids=[f"{algo.__name__}-{name}={value}" for algo, name, value in FLOAT_CASES]
)
def test_every_float_argument_refuses_non_finite_values(algo, name, value):
    with pytest.raises((ValueError, TypeError), match=rf"{name}={value!r} is not accepted"):
        make(algo, **{name: value})


NAMED_CASES = [
    (AsymmetricPPO, dict(vf_coef=math.nan), r"vf_coef=nan is not accepted"),
    (AsymmetricPPO, dict(gamma=1.5), r"gamma=1\.5 is not accepted; pass a number in \(0\.0, 1\.0\]"),
    (AsymmetricPPO, dict(gamma=0.0), r"gamma=0\.0 is not accepted"),
    (AsymmetricPPO, dict(gae_lambda=2), r"gae_lambda=2 is not accepted"),
    (AsymmetricPPO, dict(clip_range=-0.2), r"clip_range=-0\.2 is not accepted"),
    (AsymmetricPPO, dict(ent_coef=-0.1), r"ent_coef=-0\.1 is not accepted"),
    (AsymmetricPPO, dict(n_epochs=0), r"n_epochs=0 is not accepted"),
    (AsymmetricPPO, dict(max_grad_norm=math.inf), r"max_grad_norm=inf is not accepted"),
    (A2DTRPO, dict(cg_damping=math.inf), r"cg_damping=inf is not accepted"),
    (A2D, dict(relative_advantage_std_floor=math.inf), r"relative_advantage_std_floor=inf is not accepted"),
    (A2D, dict(target_divergence=math.inf), r"target_divergence=inf is not accepted"),
    (A2D, dict(ent_coef="lin_abc"), r"ent_coef='lin_abc' is not accepted; a string must be 'lin_<value>'"),
    (A2D, dict(ent_coef="exp_0.1"), r"ent_coef='exp_0\.1' is not accepted"),
    (A2D, dict(ent_coef="lin_-0.1"), r"ent_coef=-0\.1 is not accepted"),
    (A2D, dict(ent_coef=-0.01), r"ent_coef=-0\.01 is not accepted"),
    (RecurrentA2D, dict(ent_coef=math.nan), r"ent_coef=nan is not accepted"),
    (A2D, dict(stats_window_size=0), r"stats_window_size=0 is not accepted"),
    (A2D, dict(sde_sample_freq=math.nan), r"sde_sample_freq=nan is not accepted; pass an integer >= -1"),
    (AsymmetricPPO, dict(sde_sample_freq="abc"), r"sde_sample_freq='abc' is not accepted"),
    (A2DTRPO, dict(use_sde=[]), r"use_sde=\[\] is not accepted; pass True or False"),
]


@pytest.mark.parametrize("algo, kwargs, pattern", NAMED_CASES, ids=lambda case: repr(case))
def test_argument_named_in_its_error(algo, kwargs, pattern):
    with pytest.raises((ValueError, TypeError), match=pattern):
        make(algo, **kwargs)


# ----- schedules, checked at every value -----


def bad_after_first_iteration(value):
    """A schedule that is fine at the start of training and returns ``value`` from 90 % progress remaining on."""
    return lambda progress: 1e-3 if progress > 0.9 else value


SCHEDULE_CASES = [
    (algo, name, value) for algo in CLASSES for name, value in (("learning_rate", -1e-3), ("learning_rate", math.nan))
] + [(A2D, "clip_range", math.nan), (AsymmetricPPO, "clip_range", -0.1), (A2D, "ent_coef", math.inf)]


@pytest.mark.parametrize(
    "algo, name, value", SCHEDULE_CASES, ids=[f"{a.__name__}-{n}={v}" for a, n, v in SCHEDULE_CASES]
)
def test_schedule_checked_at_every_value(algo, name, value):
    model = make(algo, **{name: bad_after_first_iteration(value)})
    with pytest.raises(ValueError, match=rf"the {name} schedule returned {value!r} at progress_remaining="):
        model.learn(32 * 4)
    assert all_finite(model)
    assert model.num_timesteps >= 32  # the first iterations ran: the value was refused when it came


# ----- data routes around the per-step check -----


class NaNOnTruncation(gym.Wrapper):
    """The last observation of a truncated episode (which SB3 bootstraps from) holds NaN in ``obs``."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        if truncated and not terminated:
            obs = {**obs, "obs": np.full_like(obs["obs"], np.nan)}
        return obs, reward, terminated, truncated, info


class ConstantReward(gym.Wrapper):
    """Every reward is ``value`` (and episodes run to the time limit)."""

    def __init__(self, env, value):
        super().__init__(env)
        self.value = value

    def step(self, action):
        obs, _, _, truncated, info = self.env.step(action)
        return obs, self.value, False, truncated, info


@EVERY_CLASS
def test_non_finite_terminal_observation_caught(algo):
    env = DummyVecEnv([lambda: NaNOnTruncation(TargetReachEnv("discrete", max_steps=5))])
    model = make(algo, env)
    before = parameters(model)
    with pytest.raises(ValueError, match=r"the terminal observation key 'obs' of env 0 holds a non-finite value"):
        model.learn(64)
    assert all(th.equal(a, b) for a, b in zip(before, parameters(model)))


REWARDS = [
    # Finite in float64, infinite in the float32 buffer: caught at the step
    (1e39, r"the reward of env 0 holds a non-finite value .*beyond float32"),
    # Finite rewards whose returns (or their squared errors) overflow float32
    (3e37, r"rollout's (returns|advantages) hold a non-finite value|gradient .*holds NaN or infinity"),
    (1e30, r"rollout's returns reach .*, whose square \(the value loss\) overflows float32"),
]


@EVERY_CLASS
@pytest.mark.parametrize("reward, pattern", REWARDS, ids=["beyond-float32", "return-overflow", "loss-overflow"])
def test_overflowing_rewards_stop_training_before_the_parameters(algo, reward, pattern):
    env = DummyVecEnv([lambda: ConstantReward(TargetReachEnv("discrete", max_steps=100), reward)])
    model = make(algo, env)
    with pytest.raises(ValueError, match=pattern):
        model.learn(32 * 4)
    assert all_finite(model)


@pytest.mark.parametrize("algo", [A2D, A2DTRPO], ids=["A2D", "A2DTRPO"])
def test_diverging_parameters_named_before_an_action_is_sampled(algo):
    model = make(algo, learning_rate=1e30, imitation_learning_rate=1e30)
    pattern = r"action distribution holds NaN or infinity|parameters .* hold NaN|gradient of the .* holds NaN"
    with pytest.raises(ValueError, match=pattern):
        model.learn(32 * 6)


# ----- learn's budget -----

BUDGETS = [(-100, ValueError), (0, ValueError), (math.nan, ValueError), (10.5, ValueError), ("100", TypeError)]


@EVERY_CLASS
@pytest.mark.parametrize("budget, error", BUDGETS, ids=[repr(b) for b, _ in BUDGETS])
def test_learn_refuses_a_budget_that_trains_on_nothing(algo, budget, error):
    model = make(algo)
    with pytest.raises(error, match=rf"learn: total_timesteps={budget!r} is not accepted"):
        model.learn(budget)
    assert model.num_timesteps == 0


def test_learn_takes_an_integral_float():
    model = make(A2D)
    model.learn(32.0)
    assert model.num_timesteps == 32


# ----- 3. keys: a typo cannot switch the leak check off -----


@pytest.mark.parametrize("algo", [A2D, A2DTRPO, RecurrentA2D], ids=["A2D", "A2DTRPO", "RecurrentA2D"])
def test_misspelt_privileged_key_refused(algo):
    with pytest.raises(
        ValueError,
        match=r"privileged_keys \[.stat.\] name \[.stat.\], which the observation space does not have "
        r"\(available keys: ",
    ):
        make(algo, privileged_keys=("stat",), expert_keys=("state", "obs"), trainee_keys=("obs",))


def test_trainee_given_the_privileged_key_through_a_typo_is_refused():
    # Before: privileged_keys=("stat",) disabled the leak check and the trainee read the state
    with pytest.raises(ValueError, match=r"a misspelt privileged key would leave the real one unguarded"):
        make(A2D, privileged_keys=("stat",), trainee_keys=("state",))


def test_default_keys_said_in_the_error_and_the_log(capsys):
    with pytest.raises(ValueError, match=r"trainee_keys=\['image'\] is the default: none was given"):
        A2D("MultiInputPolicy", TargetReachEnv("discrete"), expert_keys=("state",), n_steps=32, batch_size=16)
    A2D("MultiInputPolicy", TargetReachEnv("discrete"), verbose=1, **SMALL[A2D])
    printed = capsys.readouterr().out
    assert "the expert reads ['state', 'obs'], the trainee ['obs']; the trainee never reads ['state']" in printed


# ----- 4. foreign, damaged and half-written files -----


@pytest.fixture(scope="module")
def saved(tmp_path_factory) -> dict[str, pathlib.Path]:
    folder = tmp_path_factory.mktemp("saved")
    paths = {}
    for algo in CLASSES:
        paths[algo.__name__] = folder / f"{algo.__name__}.zip"
        make(algo).save(paths[algo.__name__])
    paths["GPO"] = folder / "GPO.zip"
    GPO("MultiInputPolicy", TargetReachEnv("discrete"), n_steps=32, batch_size=16, **KEYS).save(paths["GPO"])
    paths["PPO"] = folder / "PPO.zip"
    PPO("MultiInputPolicy", TargetReachEnv("discrete"), n_steps=32, batch_size=16).save(paths["PPO"])
    return paths


FOREIGN = [
    (A2D, "A2DTRPO", r"saved by A2DTRPO, not by A2D.*sb3_a2d\.A2DTRPO\.load"),
    (A2DTRPO, "A2D", r"saved by A2D, not by A2DTRPO.*sb3_a2d\.A2D\.load.*expert=<this path>"),
    (A2D, "RecurrentA2D", r"saved by RecurrentA2D, not by A2D.*sb3_a2d\.RecurrentA2D\.load"),
    (RecurrentA2D, "A2D", r"saved by A2D, not by RecurrentA2D"),
    (A2D, "PPO", r"saved by stable_baselines3\.PPO, not by A2D.*stable_baselines3\.PPO\.load"),
    (A2D, "AsymmetricPPO", r"saved by AsymmetricPPO, not by A2D"),
    (AsymmetricPPO, "A2D", r"saved by A2D, not by AsymmetricPPO"),
    (AsymmetricPPO, "PPO", r"saved by stable_baselines3\.PPO, not by AsymmetricPPO"),
    (A2D, "GPO", r"saved by GPO, not by A2D.*sb3_a2d\.GPO\.load"),
    (GPO, "A2D", r"saved by A2D, not by GPO.*sb3_a2d\.A2D\.load"),
]


@pytest.mark.parametrize("algo, saver, pattern", FOREIGN, ids=[f"{s}-into-{a.__name__}" for a, s, _ in FOREIGN])
def test_file_of_another_class_refused_naming_both(algo, saver, pattern, saved):
    content = saved[saver].read_bytes()
    with pytest.raises(ValueError, match=pattern):
        algo.load(saved[saver], env=TargetReachEnv("discrete"))
    assert saved[saver].read_bytes() == content


def without_member(source: pathlib.Path, target: pathlib.Path, member: str) -> None:
    with zipfile.ZipFile(source) as archive, zipfile.ZipFile(target, "w") as copy:
        for name in archive.namelist():
            if name != member:
                copy.writestr(name, archive.read(name))


MISSING = [(A2D, "trainee.optimizer.pth"), (A2DTRPO, "policy.pth"), (AsymmetricPPO, "policy.optimizer.pth")]


@pytest.mark.parametrize("algo, member", MISSING, ids=[f"{a.__name__}-{m}" for a, m in MISSING])
def test_missing_member_named(algo, member, saved, tmp_path):
    path = tmp_path / "cut.zip"
    without_member(saved[algo.__name__], path, member)
    with pytest.raises(ValueError, match=rf"missing members \['{member}'\]"):
        algo.load(path, env=TargetReachEnv("discrete"))
    os.remove(path)  # closed: a Windows-style lock would refuse this


def failing_torch_save(*args, **kwargs):
    raise OSError(28, "No space left on device")


@EVERY_CLASS
def test_interrupted_save_leaves_the_previous_file_whole(algo, tmp_path, monkeypatch):
    model = make(algo)
    path = tmp_path / "model.zip"
    model.save(path)
    content = path.read_bytes()
    model.learn(32)
    monkeypatch.setattr(sb3_save_util.th, "save", failing_torch_save)  # fails once the data member is written
    with pytest.raises(OSError, match="No space left"):
        model.save(path)
    monkeypatch.undo()
    assert path.read_bytes() == content
    assert os.listdir(tmp_path) == ["model.zip"]  # no temporary file left behind
    assert algo.load(path, env=TargetReachEnv("discrete")).num_timesteps == 0


@pytest.mark.parametrize("algo", [A2D, RecurrentA2D], ids=["A2D", "RecurrentA2D"])
def test_interrupted_save_trainee_leaves_the_previous_file_whole(algo, tmp_path, monkeypatch):
    model = make(algo)
    path = tmp_path / "trainee.pth"
    model.save_trainee(path)
    content = path.read_bytes()
    monkeypatch.setattr(th, "save", failing_torch_save)
    with pytest.raises(OSError, match="No space left"):
        model.save_trainee(path)
    monkeypatch.undo()
    assert path.read_bytes() == content
    assert os.listdir(tmp_path) == ["trainee.pth"]


def test_save_keeps_sb3s_suffix_and_permissions(tmp_path):
    make(A2D).save(tmp_path / "model")
    assert os.listdir(tmp_path) == ["model.zip"]
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "model.zip").stat().st_mode & 0o777 == 0o666 & ~mask


@EVERY_CLASS
def test_non_finite_parameters_never_saved_or_loaded_silently(algo, tmp_path):
    model = make(algo)
    path = tmp_path / "model.zip"
    model.save(path)
    with th.no_grad():
        next(model.policy.parameters())[0] = math.nan
    with pytest.raises(ValueError, match=r"parameters .* hold NaN or infinity \(save\).*nothing was written"):
        model.save(path)
    # A file with NaN parameters (written by SB3's save, around the check) is refused when loaded
    BaseAlgorithm.save(model, path)
    with pytest.raises(ValueError, match=r"hold NaN or infinity \(as loaded from"):
        algo.load(path, env=TargetReachEnv("discrete"))


# ----- 5. spaces and observations -----


class SpaceEnv(TargetReachEnv):
    """TargetReachEnv with one more key, ``extra``, of the given space."""

    def __init__(self, space: spaces.Space) -> None:
        super().__init__("discrete")
        self.observation_space = spaces.Dict({**self.observation_space.spaces, "extra": space})

    def _obs(self):
        return {**super()._obs(), "extra": self.observation_space["extra"].sample()}


BAD_SPACES = [
    (spaces.Text(5), r"'extra' has the space Text.*Box, Discrete, MultiDiscrete and MultiBinary sub-spaces"),
    (spaces.Box(-1.0, 1.0, shape=(), dtype=np.float32), r"'extra' has the space Box.*no dimension or no element"),
    (spaces.Box(-1.0, 1.0, shape=(0,), dtype=np.float32), r"'extra' has the space Box.*no dimension or no element"),
    (spaces.Box(0, 255, shape=(20, 20, 3), dtype=np.uint8), r"'extra' is a 20×20 image, smaller than .*NatureCNN"),
]


@EVERY_CLASS
@pytest.mark.parametrize("space, pattern", BAD_SPACES, ids=["text", "0-dim", "empty", "small-image"])
def test_unusable_sub_space_refused_at_construction(algo, space, pattern):
    keys = dict(actor_keys=("obs", "extra")) if algo is AsymmetricPPO else dict(trainee_keys=("obs", "extra"))
    with pytest.raises(ValueError, match=pattern):
        make(algo, SpaceEnv(space), **keys)


IMAGE = spaces.Box(0, 255, shape=(36, 36, 1), dtype=np.uint8)


@pytest.fixture(scope="module")
def image_models():
    models = {}
    for algo in CLASSES:
        keys = dict(actor_keys=("obs", "extra")) if algo is AsymmetricPPO else dict(trainee_keys=("obs", "extra"))
        models[algo] = make(algo, SpaceEnv(IMAGE), **keys)
    return models


WRONG_OBSERVATIONS = [
    ("float image", dict(obs=np.zeros(1, np.float32), extra=np.full((36, 36, 1), 0.5)), r"'extra' holds dtype float64"),
    (
        "wrong shape",
        dict(obs=np.zeros(3, np.float32), extra=np.zeros((36, 36, 1), np.uint8)),
        r"'obs' holds shape \(3,\)",
    ),
    ("strings", dict(obs=np.array(["a"]), extra=np.zeros((36, 36, 1), np.uint8)), r"'obs' holds dtype <U1"),
]


@EVERY_CLASS
@pytest.mark.parametrize(
    "observation, pattern", [row[1:] for row in WRONG_OBSERVATIONS], ids=[r[0] for r in WRONG_OBSERVATIONS]
)
def test_observation_that_does_not_fit_named_at_predict(algo, observation, pattern, image_models):
    model = image_models[algo]
    state = None
    with pytest.raises(ValueError, match=pattern + r".*must fit the space"):
        model.predict(observation, state=state, episode_start=np.ones(1, bool))
    good = dict(obs=np.zeros(1, np.float32), extra=np.zeros((36, 36, 1), np.uint8))
    action, _ = model.predict(good, episode_start=np.ones(1, bool))
    assert model.action_space.contains(int(action))


# ----- the divergence of a Box action: the joint distribution's KL -----


class TwoDimensionalActions(gym.Wrapper):
    """TargetReachEnv with a 2-D Box action (the second dimension is ignored)."""

    def __init__(self, env):
        super().__init__(env)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)

    def step(self, action):
        return self.env.step(np.asarray(action)[:1])


@pytest.mark.parametrize("algo", [A2D, RecurrentA2D], ids=["A2D", "RecurrentA2D"])
def test_divergence_of_a_box_action_sums_over_its_dimensions(algo):
    """F is the KL of the joint action distributions, the sum of the per-dimension KLs SB3 returns; a recurrent
    trainee's imitation loss masks the padding per step (a 2-D Box action used to fail in its projection)."""
    model = make(algo, DummyVecEnv([lambda: TwoDimensionalActions(TargetReachEnv("box"))]))
    model.learn(64)  # two iterations: rollouts, projections and F on D
    assert math.isfinite(model.divergence) and model.divergence > 0
    if algo is A2D:
        batch = next(model._imitation_batches())
        expert = model.policy.expert_distribution(batch.observations).distribution
        trainee = model.policy.trainee_distribution(batch.observations).distribution
        per_dimension = th.distributions.kl_divergence(expert, trainee)
        assert per_dimension.shape == (len(batch.expert_params), 2)
        with th.no_grad():
            assert th.allclose(model.imitation_loss(batch), per_dimension.sum(dim=1).mean())


def test_recurrent_trainee_reads_a_multi_discrete_key():
    """SB3 sizes a MultiDiscrete key with a NumPy integer, which the LSTM refuses as its input size: the recurrent
    trainee's default extractor gives it a Python int."""
    env = SpaceEnv(spaces.MultiDiscrete([2, 3]))
    model = make(RecurrentA2D, env, trainee_keys=("obs", "extra"))
    model.learn(64)
    assert type(model.trainee.features_dim) is int and model.trainee.features_dim == 1 + 2 + 3
    action, _ = model.predict(
        {"obs": np.zeros(1, np.float32), "extra": np.array([1, 2])}, episode_start=np.ones(1, bool)
    )
    assert model.action_space.contains(int(action))


# ----- a log folder's YAML files, replayed -----


def test_log_folder_yaml_is_read_without_running_code(tmp_path):
    """rl-zoo reads a run's config.yml and args.yml with PyYAML's unsafe loader; the package's enjoy, record_video and
    push_to_hub swap in a safe one that builds only what rl-zoo writes there (an OrderedDict, tuples)."""
    import collections

    import yaml

    from sb3_a2d.zoo.config import LogFolderLoader, safe_log_folder_yaml

    written = collections.OrderedDict(
        [("env_kwargs", {"observation_keys": ("state", "compact")}), ("n_envs", 8), ("policy", "MultiInputPolicy")]
    )
    config = tmp_path / "config.yml"
    config.write_text(yaml.dump(written))
    assert "!!python/object/apply:collections.OrderedDict" in config.read_text()  # what rl-zoo writes
    with open(config) as file:
        assert yaml.load(file, Loader=LogFolderLoader) == yaml.load(config.read_text(), Loader=yaml.UnsafeLoader)

    marker = tmp_path / "ran"
    hostile = tmp_path / "hostile.yml"
    hostile.write_text(f"!!python/object/apply:os.system ['touch {marker}']\n")
    with safe_log_folder_yaml(), open(hostile) as file, pytest.raises(yaml.constructor.ConstructorError):
        yaml.load(file, Loader=yaml.UnsafeLoader)  # as rl_zoo3.utils.get_saved_hyperparams reads it
    assert not marker.exists()
    assert yaml.UnsafeLoader is not LogFolderLoader  # restored after the command


# ----- one constructor convention -----


@EVERY_CLASS
def test_the_full_signature_is_every_argument_the_class_takes(algo):
    """A class declares only its own arguments and forwards the others; its signature spells them all out, with
    the defaults that hold, and leaves out those it refuses."""
    parameters = inspect.signature(algo).parameters
    assert "kwargs" not in parameters and "self" not in parameters
    refused = set(getattr(algo, "refused_arguments", {}))
    assert not refused & set(parameters)
    for name in ("learning_rate", "n_steps", "gamma", "seed", "device"):
        assert name in parameters, name
    model = make(algo)
    for name, parameter in parameters.items():
        if name in ("policy", "env", "_init_setup_model") or name in SMALL[algo] or parameter.default is None:
            continue
        stored = getattr(model, name, getattr(model, f"_{name}", None))
        if isinstance(stored, (int, float, str, bool, tuple)) and not callable(stored):
            assert stored == parameter.default or name in ("expert_divergence_coef", "target_kl"), (name, stored)


@pytest.mark.parametrize("algo", [A2D, RecurrentA2D], ids=["A2D", "RecurrentA2D"])
def test_saved_trainee_with_its_own_value_extractor_loads_as_it_was(algo, tmp_path):
    """SB3's constructor parameters leave out share_features_extractor: a trainee whose actor and critic have
    extractors of their own was loaded with one shared extractor, the actor's replaced by the critic's."""
    from sb3_contrib.common.recurrent.policies import RecurrentMultiInputActorCriticPolicy
    from stable_baselines3.common.policies import MultiInputActorCriticPolicy

    env = gym.make("a2d_envs/TigerDoor-v0")
    kwargs = dict(share_features_extractor=False)
    if algo is RecurrentA2D:
        kwargs.update(LSTM["trainee_kwargs"])
    model = make(
        algo, env, trainee_keys=("image",), policy_kwargs=dict(trainee_kwargs=kwargs), expert_reads_trainee_keys=False
    )
    assert not model.trainee.share_features_extractor
    with th.no_grad():  # actor and critic extractors that differ, as after training
        for param in model.trainee.vf_features_extractor.parameters():
            param.add_(0.5)
    model.save_trainee(tmp_path / "trainee.pth")
    policy_class = RecurrentMultiInputActorCriticPolicy if algo is RecurrentA2D else MultiInputActorCriticPolicy
    loaded = policy_class.load(tmp_path / "trainee.pth")
    assert not loaded.share_features_extractor
    saved, restored = model.trainee.state_dict(), loaded.state_dict()
    assert saved.keys() == restored.keys() and all(th.equal(saved[name], restored[name]) for name in saved)
