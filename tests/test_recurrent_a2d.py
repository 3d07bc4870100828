"""RecurrentA2D: the trainee's LSTM states through the rollout, the imitation sequences, the projection, predict,
save/load and export, and a learning test on a task that needs memory."""

import copy

import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from sb3_contrib.common.recurrent.policies import RecurrentMultiInputActorCriticPolicy
from stable_baselines3.common.distributions import kl_divergence
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_a2d import A2D, RecurrentA2D
from sb3_a2d.common.recurrent.buffers import SequenceImitationBuffer
from sb3_a2d.common.recurrent.policies import actor_latents_along, recurrent_values
from tests.dict_envs import CueMemoryEnv

TRAINEE = dict(trainee_kwargs=dict(lstm_hidden_size=8, net_arch=[16]), net_arch=[16])


def make_model(n_envs: int = 2, seed: int = 0, **kwargs) -> RecurrentA2D:
    env = make_vec_env(CueMemoryEnv, n_envs=n_envs, seed=seed)
    arguments = dict(
        expert_keys=("state",),
        trainee_keys=("view",),
        n_steps=16,
        batch_size=8,
        n_epochs=2,
        imitation_buffer_size=64,
        imitation_sequence_length=3,
        imitation_batch_size=6,
        policy_kwargs=TRAINEE,
        seed=seed,
    )
    arguments.update(kwargs)
    return RecurrentA2D("MultiInputLstmPolicy", env, **arguments)


def replay_actor(model: RecurrentA2D, views: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The trainee actor's LSTM hidden state before each step of one env's timeline, and the logits at each step,
    recomputed step by step from a zero state, reset where an episode starts."""
    trainee = model.trainee
    lstm = trainee.lstm_actor
    hidden = th.zeros(lstm.num_layers, 1, lstm.hidden_size)
    cell = th.zeros_like(hidden)
    before, logits = [], []
    with th.no_grad():
        for view, start in zip(views, starts, strict=True):
            if start:
                hidden, cell = th.zeros_like(hidden), th.zeros_like(cell)
            before.append(hidden[:, 0].numpy().copy())
            features = trainee.pi_features_extractor({"view": th.as_tensor(view[None])})
            output, (hidden, cell) = lstm(features[None], (hidden, cell))
            logits.append(trainee.action_net(trainee.mlp_extractor.forward_actor(output[0]))[0].numpy())
    return np.array(before), np.array(logits)


def test_rollout_carries_and_resets_the_trainee_state() -> None:
    model = make_model(n_envs=2, beta=0.5)
    model.learn(32)  # two rollouts: the second starts from the first's last states
    buffer = model.rollout_buffer
    # The states are compared before the expert's update moved anything but the expert: gather a fresh rollout
    model.gather_under_mixture(model.env, _NoCallback(), buffer, model.n_steps)
    assert buffer.episode_starts.sum() > 2  # episodes end inside the rollout (CueMemory lasts 4 steps)
    for env_index in range(2):
        views = buffer.observations["view"][:, env_index]
        starts = buffer.episode_starts[:, env_index].astype(bool)
        first = int(np.flatnonzero(starts)[0])  # from the first episode start the replay knows the whole history
        before, logits = replay_actor(model, views[first:], starts[first:])
        stored = buffer.hidden_states_pi[first:, :, env_index]
        reset = starts[first:]
        np.testing.assert_allclose(stored[~reset], before[~reset], atol=1e-5)
        stored_logits = buffer.trainee_distribution_params[first:, env_index]
        np.testing.assert_allclose(stored_logits, logits, atol=1e-5)
        # The state does change within an episode: the test would not pass with a state that stays zero
        assert np.abs(before[~reset]).max() > 1e-3


class _NoCallback:
    def on_rollout_start(self) -> None: ...

    def on_rollout_end(self) -> None: ...

    def update_locals(self, _: dict) -> None: ...

    def on_step(self) -> bool:
        return True


def _timeline_buffer(n_rows: int = 10, n_envs: int = 2) -> SequenceImitationBuffer:
    space = spaces.Dict({"t": spaces.Box(-1.0, 1e3, (2,), dtype=np.float32)})
    buffer = SequenceImitationBuffer(n_rows * n_envs, space, n_envs, (1, 3))
    return buffer


def _add_steps(buffer: SequenceImitationBuffer, t0: int, n_steps: int, starts: np.ndarray) -> None:
    n_envs = buffer.n_envs
    times = np.arange(t0, t0 + n_steps, dtype=np.float32)
    observation = np.stack([np.repeat(times[:, None], n_envs, 1), np.repeat(np.arange(n_envs)[None], n_steps, 0)], -1)
    hidden = np.broadcast_to(observation[:, None, :, :1], (n_steps, 1, n_envs, 3)).astype(np.float32) + 0.5
    buffer.add({"t": observation.astype(np.float32)}, starts.astype(np.float32), (hidden, -hidden))


def test_imitation_sequences_never_cross_an_episode_start() -> None:
    buffer = _timeline_buffer(n_rows=10, n_envs=2)
    rng = np.random.default_rng(0)
    starts = rng.random((16, 2)) < 0.3
    _add_steps(buffer, 0, 16, starts)  # 16 steps into 10 rows: the FIFO keeps steps 6..15
    held_starts = starts[6:]
    n_seen = 0
    for batch in buffer.get(batch_size=8, sequence_length=4):
        n_seq = batch.lstm_states[0].shape[1]
        t = batch.observations["t"].numpy().reshape(n_seq, -1, 2)
        mask = batch.mask.numpy().reshape(t.shape[:2]) > 0
        for sequence, valid, h0 in zip(t, mask, batch.lstm_states[0][0].numpy(), strict=True):
            steps = sequence[valid, 0].astype(int)
            env = int(sequence[0, 1])
            assert (sequence[valid, 1] == env).all()  # one env
            assert (np.diff(steps) == 1).all() and len(steps) <= 4  # consecutive, at most the sequence length
            assert not held_starts[steps[1:] - 6, env].any()  # only the first step may start an episode
            # The stored state of its first step, or zero where that step starts an episode
            expected = 0.0 if held_starts[steps[0] - 6, env] else steps[0] + 0.5
            np.testing.assert_allclose(h0, expected)
            n_seen += len(steps)
    assert n_seen == 20  # every held step, once


def _per_step_divergence(model: RecurrentA2D) -> np.ndarray:
    """KL(expert || trainee) at each step of D, ``(n_steps_held, n_envs)`` in time order, along the timelines."""
    observations, episode_starts, states = model.imitation_buffer.timelines()
    with th.no_grad():
        latent, _ = actor_latents_along(model.trainee, {"view": observations["view"]}, episode_starts, states)
        trainee = model.trainee._get_action_dist_from_latent(latent)
        expert = model.policy.expert_distribution({key: obs.flatten(0, 1) for key, obs in observations.items()})
        return kl_divergence(expert, trainee).numpy().reshape(episode_starts.shape)


def test_divergence_runs_the_timelines_and_refreshes_the_states() -> None:
    model = make_model(n_envs=2)
    model.learn(48)
    buffer = model.imitation_buffer
    order = buffer._time_order()
    divergence = model.divergence_on_buffer()
    per_step = _per_step_divergence(model)
    assert divergence == pytest.approx(float(per_step.mean()), rel=1e-5)  # F is the mean over every step of D
    for env_index in range(2):
        views = buffer.observations["view"][order, env_index]
        starts = buffer.episode_starts[order, env_index].astype(bool)
        first = int(np.flatnonzero(starts)[0])  # from here on, the step-by-step replay knows the whole history
        before, logits = replay_actor(model, views[first:], starts[first:])
        refreshed = buffer.hidden_states[order[first:], env_index]
        np.testing.assert_allclose(refreshed[~starts[first:]], before[~starts[first:]], atol=1e-5)
        held = {key: th.as_tensor(obs[order[first:], env_index]) for key, obs in buffer.observations.items()}
        expert = model.policy.expert_distribution(held)
        trainee = copy.copy(model.trainee.action_dist).proba_distribution(action_logits=th.as_tensor(logits))
        expected = kl_divergence(expert, trainee).detach().numpy()
        np.testing.assert_allclose(per_step[first:, env_index], expected, atol=1e-5)
    assert model.divergence_on_buffer() == pytest.approx(divergence, rel=1e-5)  # again, from the refreshed states


def test_projection_lowers_the_divergence_over_sequences() -> None:
    model = make_model(n_envs=2, imitation_epochs=1)
    model.learn(32)
    before = model.divergence_on_buffer()
    model.imitation_epochs = 30
    model.project_trainee()
    assert model.divergence < 0.5 * before


@pytest.mark.parametrize("share", [True, False])
@pytest.mark.parametrize("enable_critic_lstm", [True, False])
def test_value_fit_values_are_the_policys_values(enable_critic_lstm, share) -> None:
    """recurrent_values, which the value fit calls, computes RecurrentActorCriticPolicy.predict_values, with or
    without the extractor's gradient (the critic's own LSTM, or a feed-forward critic beside the actor's LSTM; a
    shared features extractor or one per network)."""
    trainee_kwargs = {
        **TRAINEE["trainee_kwargs"],
        "enable_critic_lstm": enable_critic_lstm,
        "share_features_extractor": share,
    }
    model = make_model(policy_kwargs={**TRAINEE, "trainee_kwargs": trainee_kwargs})
    trainee = model.trainee
    obs = {"view": th.rand(5, *model.observation_space["view"].shape)}
    lstm = trainee.lstm_critic if enable_critic_lstm else trainee.lstm_actor
    states = (th.rand(lstm.num_layers, 5, lstm.hidden_size), th.rand(lstm.num_layers, 5, lstm.hidden_size))
    starts = th.tensor([0.0, 1.0, 0.0, 0.0, 1.0])
    with th.no_grad():
        expected = trainee.predict_values(obs, states, starts).flatten()
    for train_extractor in (True, False):
        values = recurrent_values(trainee, obs, states, starts, train_extractor=train_extractor)
        assert th.allclose(values, expected)
        assert values.requires_grad


def test_predict_carries_and_resets_the_state() -> None:
    model = make_model(n_envs=2)
    env = model.env
    obs = env.reset()
    starts = np.ones(2, dtype=bool)
    _, state = model.predict(obs, None, starts, deterministic=True)
    assert state[0].shape == (1, 2, 8)
    _, next_state = model.predict(obs, state, np.zeros(2, dtype=bool), deterministic=True)
    assert not np.allclose(next_state[0], state[0])  # the state moves on
    _, reset_state = model.predict(obs, next_state, starts, deterministic=True)
    np.testing.assert_allclose(reset_state[0], state[0], atol=1e-6)  # an episode start forgets the past
    # The trainee's keys alone are enough
    action, _ = model.predict({"view": obs["view"]}, state, starts, deterministic=True)
    assert action.shape == (2,)


def test_save_load_round_trip_is_bit_identical(tmp_path) -> None:
    model = make_model(n_envs=2)
    model.learn(32)
    model.save(tmp_path / "model")
    loaded = RecurrentA2D.load(tmp_path / "model", env=model.env)
    for name, param in model.policy.state_dict().items():
        assert th.equal(param, loaded.policy.state_dict()[name]), name
    obs = model.env.reset()
    state, starts = None, np.ones(2, dtype=bool)
    loaded_state = None
    for _ in range(4):
        action, state = model.predict(obs, state, starts, deterministic=True)
        loaded_action, loaded_state = loaded.predict(obs, loaded_state, starts, deterministic=True)
        np.testing.assert_array_equal(action, loaded_action)
        np.testing.assert_array_equal(state[0], loaded_state[0])
        obs, _, dones, _ = model.env.step(action)
        starts = dones
    loaded.learn(32)  # training goes on after load (the LSTM states and the imitation buffer are rebuilt)
    assert loaded.imitation_buffer.size() == 32


def test_exported_trainee_acts_like_the_model(tmp_path) -> None:
    model = make_model(n_envs=2)
    model.learn(32)
    model.save_trainee(str(tmp_path / "trainee"))
    trainee = RecurrentMultiInputActorCriticPolicy.load(str(tmp_path / "trainee"))
    assert set(trainee.observation_space.spaces) == {"view"}
    obs = model.env.reset()
    state, trainee_state, starts = None, None, np.ones(2, dtype=bool)
    for _ in range(6):
        action, state = model.predict(obs, state, starts, deterministic=True)
        exported, trainee_state = trainee.predict({"view": obs["view"]}, trainee_state, starts, deterministic=True)
        np.testing.assert_array_equal(action, exported)
        np.testing.assert_allclose(state[0], trainee_state[0], atol=1e-6)
        obs, _, starts, _ = model.env.step(action)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (
            lambda env: A2D(
                "MultiInputPolicy",
                env,
                expert_keys=("state",),
                trainee_keys=("view",),
                policy_kwargs=dict(trainee_class=RecurrentMultiInputActorCriticPolicy),
            ),
            "RecurrentA2D",
        ),
        (
            lambda env: RecurrentA2D(
                "MultiInputLstmPolicy",
                env,
                expert_keys=("state",),
                trainee_keys=("view",),
                policy_kwargs=dict(trainee_class="stable_baselines3.common.policies.MultiInputActorCriticPolicy"),
            ),
            "trainee_class",
        ),
        (
            lambda env: RecurrentA2D(
                "MultiInputLstmPolicy", env, expert_keys=("state",), trainee_keys=("view",), use_q=True
            ),
            "use_q",
        ),
        (
            lambda env: RecurrentA2D(
                "MultiInputLstmPolicy", env, expert_keys=("state",), trainee_keys=("view",), imitation_sequence_length=0
            ),
            "imitation_sequence_length",
        ),
    ],
)
def test_refuses_what_it_cannot_train(make, message) -> None:
    env = make_vec_env(CueMemoryEnv, n_envs=1)
    with pytest.raises(ValueError, match=message):
        make(env)


def test_a_recurrent_trainee_learns_what_a_feed_forward_one_cannot() -> None:
    """On CueMemory the best memoryless return is 0.5; a trainee that remembers the cue gets 1."""
    settings = dict(n_steps=64, batch_size=64, n_epochs=4, imitation_epochs=4, learning_rate=1e-3, seed=1)
    env = make_vec_env(CueMemoryEnv, n_envs=4, seed=1)
    model = RecurrentA2D(
        "MultiInputLstmPolicy",
        env,
        expert_keys=("state",),
        trainee_keys=("view",),
        imitation_buffer_size=1024,
        imitation_sequence_length=4,
        imitation_batch_size=64,
        imitation_learning_rate=3e-3,
        policy_kwargs=dict(trainee_kwargs=dict(lstm_hidden_size=16)),
        **settings,
    )
    model.learn(4096)
    eval_env = make_vec_env(CueMemoryEnv, n_envs=1, seed=100)
    recurrent_return, _ = evaluate_policy(model, eval_env, n_eval_episodes=200, deterministic=True)
    feed_forward = A2D("MultiInputPolicy", env, expert_keys=("state",), trainee_keys=("view",), **settings)
    feed_forward.learn(4096)
    feed_forward_return, _ = evaluate_policy(feed_forward, eval_env, n_eval_episodes=200, deterministic=True)
    assert recurrent_return > 0.95
    assert feed_forward_return < 0.7
