import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, CombinedExtractor

from sb3_a2d import A2D
from sb3_a2d.common.torch_layers import KeywiseExtractor, SmallCNN, SmallCNNCombinedExtractor


def test_small_cnn_shapes_and_patch_embedding():
    space = spaces.Box(0, 255, (3, 42, 42), dtype=np.uint8)
    cnn = SmallCNN(space, features_dim=64)
    assert cnn(th.zeros(5, 3, 42, 42)).shape == (5, 64)
    first = cnn.cnn[0]
    assert first.kernel_size == (6, 6) and first.stride == (6, 6)  # one gridworld cell per output position
    # 42 / 6 = 7 cells, then a 3x3 valid convolution: 5x5x32 features into the linear layer
    assert cnn.linear[0].in_features == 5 * 5 * 32


def test_small_cnn_rejects_what_it_cannot_read():
    with pytest.raises(ValueError, match="smaller patch_size"):
        SmallCNN(spaces.Box(0, 255, (3, 7, 7), dtype=np.uint8))
    with pytest.raises(ValueError, match="vector observations"):
        SmallCNN(spaces.Box(-1, 1, (10,), dtype=np.float32))


def test_combined_extractor_concatenates_image_and_vector_keys():
    space = spaces.Dict(
        {"image": spaces.Box(0, 255, (3, 42, 42), dtype=np.uint8), "state": spaces.Box(-1, 1, (7,), dtype=np.float32)}
    )
    extractor = SmallCNNCombinedExtractor(space, cnn_output_dim=32)
    assert extractor.features_dim == 32 + 7
    out = extractor({"image": th.zeros(2, 3, 42, 42), "state": th.ones(2, 7)})
    assert out.shape == (2, 39)
    assert th.equal(out[:, 32:], th.ones(2, 7))  # vector keys pass through unchanged


def test_a2d_trainee_uses_the_small_cnn_by_dotted_path():
    import gymnasium as gym

    import a2d_envs  # noqa: F401

    env = gym.make("a2d_envs/TigerDoor-v0", observation_keys=("state", "image"))
    path = "sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor"
    model = A2D(
        "MultiInputPolicy", env, n_steps=64, policy_kwargs=dict(trainee_kwargs=dict(features_extractor_class=path))
    )
    assert isinstance(model.trainee.features_extractor, SmallCNNCombinedExtractor)
    assert not isinstance(model.expert.features_extractor, SmallCNNCombinedExtractor)
    obs, _ = env.reset(seed=0)
    action, _ = model.predict(obs)
    assert env.action_space.contains(int(action))


def _image_and_vector_space() -> spaces.Dict:
    return spaces.Dict(
        {
            "image": spaces.Box(0, 255, (3, 42, 42), dtype=np.uint8),
            "state": spaces.Box(-1, 1, (300,), dtype=np.float32),
            "view": spaces.Discrete(5),
        }
    )


def test_keywise_extractor_gives_each_key_its_own_units():
    space = _image_and_vector_space()
    extractor = KeywiseExtractor(space, trunk_dim=16, combined_extractor_class=SmallCNNCombinedExtractor)
    assert extractor.features_dim == 3 * 16
    assert [trunk[0].in_features for trunk in extractor.trunks.values()] == [128, 300, 5]  # the CNN's, flat, one-hot
    rng = np.random.default_rng(0)
    observation = {
        "image": th.as_tensor(rng.random((4, 3, 42, 42)), dtype=th.float32),
        "state": th.as_tensor(rng.random((4, 300)), dtype=th.float32),
        "view": th.eye(5)[:4],
    }
    before = extractor(observation)
    assert before.shape == (4, 48)
    observation["state"] = observation["state"] + 1.0
    after = extractor(observation)
    # Keys in the space's order (image, state, view): only the state's block moves with the state
    assert th.equal(after[:, :16], before[:, :16]) and th.equal(after[:, 32:], before[:, 32:])
    assert not th.allclose(after[:, 16:32], before[:, 16:32])


def test_keywise_extractor_refuses_an_extractor_without_per_key_modules():
    class Flat(BaseFeaturesExtractor):
        def __init__(self, observation_space: spaces.Dict) -> None:
            super().__init__(observation_space, 8)

    with pytest.raises(TypeError, match=r"one module per key.*got Flat"):
        KeywiseExtractor(_image_and_vector_space(), combined_extractor_class=Flat)


class _FlatDict(BaseFeaturesExtractor):
    """A user's own Dict extractor, without a module per key: every key flattened into one vector."""

    def __init__(self, observation_space: spaces.Dict) -> None:
        super().__init__(observation_space, sum(int(np.prod(space.shape)) for space in observation_space.values()))

    def forward(self, observations: dict) -> th.Tensor:
        return th.cat([observations[key].flatten(1) for key in sorted(observations)], dim=1)


def _tiger_door(keys):
    import gymnasium as gym

    import a2d_envs  # noqa: F401

    return gym.make("a2d_envs/TigerDoor-v0", observation_keys=keys)


def test_a2d_expert_reads_its_keys_through_their_own_layers(tmp_path):
    """By default an expert that reads the trainee's keys beside privileged ones has a KeywiseExtractor around the
    extractor it is given; one on privileged keys alone, a trainee, an extractor without per-key modules, or
    expert_trunk_dim=None keep the extractor as given."""
    path = "sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor"
    small = dict(n_steps=64, batch_size=64, imitation_buffer_size=128)
    model = A2D(
        "MultiInputPolicy",
        _tiger_door(("state", "image")),
        policy_kwargs=dict(
            features_extractor_class=path, features_extractor_kwargs=dict(cnn_output_dim=32), expert_trunk_dim=64
        ),
        **small,
    )
    extractor = model.expert.features_extractor
    assert isinstance(extractor, KeywiseExtractor) and isinstance(extractor.extractors["image"], SmallCNN)
    assert extractor.trunks["image"][0].in_features == 32 and isinstance(extractor.trunks["image"][1], th.nn.Tanh)
    assert isinstance(model.trainee.features_extractor, SmallCNNCombinedExtractor)
    model.learn(64)
    model.save(tmp_path / "model.zip")
    loaded = A2D.load(tmp_path / "model.zip")
    assert isinstance(loaded.expert.features_extractor, KeywiseExtractor)
    assert all(th.equal(a, b) for a, b in zip(loaded.expert.parameters(), model.expert.parameters()))

    state_only = A2D(
        "MultiInputPolicy", _tiger_door(("state", "image")), expert_reads_trainee_keys=False,
        policy_kwargs=dict(expert_trunk_dim=64), **small,
    )  # fmt: skip
    assert type(state_only.expert.features_extractor) is CombinedExtractor
    default = A2D("MultiInputPolicy", _tiger_door(("state", "compact")), trainee_keys=("compact",), **small)
    assert [trunk[0].out_features for trunk in default.expert.features_extractor.trunks.values()] == [64, 64]
    assert type(default.trainee.features_extractor) is CombinedExtractor
    as_given = A2D(
        "MultiInputPolicy", _tiger_door(("state", "compact")), trainee_keys=("compact",),
        policy_kwargs=dict(expert_trunk_dim=None), **small,
    )  # fmt: skip
    assert type(as_given.expert.features_extractor) is CombinedExtractor
    own = A2D(
        "MultiInputPolicy", _tiger_door(("state", "compact")), trainee_keys=("compact",),
        policy_kwargs=dict(features_extractor_class=_FlatDict), **small,
    )  # fmt: skip
    assert type(own.expert.features_extractor) is _FlatDict
    wide = A2D(
        "MultiInputPolicy", _tiger_door(("state", "compact")), trainee_keys=("compact",),
        policy_kwargs=dict(expert_trunk_dim=8, activation_fn="torch.nn.ReLU"), **small,
    )  # fmt: skip
    assert [trunk[0].out_features for trunk in wide.expert.features_extractor.trunks.values()] == [8, 8]
    assert isinstance(wide.expert.features_extractor.trunks["state"][1], th.nn.ReLU)
    with pytest.raises(ValueError, match="expert_trunk_dim must be a positive int"):
        A2D("MultiInputPolicy", _tiger_door(("state", "image")), policy_kwargs=dict(expert_trunk_dim=0), **small)


def test_a_model_saved_with_one_first_layer_loads_as_the_error_says(tmp_path):
    """A model whose expert read all its keys through one first layer, saved without expert_trunk_dim in its
    policy_kwargs (as every model was before the per-key layer), does not fit the default expert: the error
    says how to load it, and that way loads it with the saved parameters."""
    small = dict(n_steps=64, batch_size=64, imitation_buffer_size=128)
    env = _tiger_door(("state", "compact"))
    model = A2D("MultiInputPolicy", env, trainee_keys=("compact",), policy_kwargs=dict(expert_trunk_dim=None), **small)
    model.policy_kwargs = {}  # as saved before the argument existed
    model.save(tmp_path / "model.zip")
    with pytest.raises(
        ValueError, match=r"custom_objects=\{'policy_kwargs': \{<its policy_kwargs>, 'expert_trunk_dim'"
    ):
        A2D.load(tmp_path / "model.zip", env=env)
    loaded = A2D.load(tmp_path / "model.zip", env=env, custom_objects={"policy_kwargs": {"expert_trunk_dim": None}})
    assert type(loaded.expert.features_extractor) is CombinedExtractor
    for saved, read in zip(model.policy.parameters(), loaded.policy.parameters(), strict=True):
        assert th.equal(saved, read)
