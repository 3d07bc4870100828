import numpy as np
import pytest
import torch as th
from gymnasium import spaces

from sb3_a2d import A2D
from sb3_a2d.common.torch_layers import SmallCNN, SmallCNNCombinedExtractor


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
