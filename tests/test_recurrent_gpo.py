"""RecurrentGPO: GPO's losses over the rollout's sequences against GPO's per-step formulas worked out by hand, the
padding, the update, F along the timelines, predict, save/load and export, foreign files, bad input, and a learning
check on a task that needs memory."""

import numpy as np
import pytest
import torch as th
from sb3_contrib.common.recurrent.policies import RecurrentMultiInputActorCriticPolicy
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import a2d_envs  # noqa: F401  (registers the a2d_envs ids)
from sb3_a2d import A2D, GPO, RecurrentA2D, RecurrentGPO, load_trainee
from sb3_a2d.common.asymmetric.policies import actor_parameters
from tests.dict_envs import CueMemoryEnv, TargetReachEnv

TRAINEE = dict(trainee_kwargs=dict(lstm_hidden_size=8, net_arch=[16]), net_arch=[16])
KEYS = dict(expert_keys=("state",), trainee_keys=("view",))


def make_model(n_envs: int = 2, seed: int = 0, **kwargs) -> RecurrentGPO:
    """On CueMemory, whose episodes last 4 steps: rollouts of 18 steps end each env's timeline with a shorter
    sequence, so the sequences of a minibatch have several lengths."""
    env = make_vec_env(CueMemoryEnv, n_envs=n_envs, seed=seed)
    arguments = dict(**KEYS, n_steps=18, batch_size=12, n_epochs=2, policy_kwargs=TRAINEE, seed=seed)
    arguments.update(kwargs)
    return RecurrentGPO("MultiInputLstmPolicy", env, **arguments)


def fresh_rollout(model: RecurrentGPO) -> None:
    """Fill the rollout buffer with one iteration's data, without training."""
    _, callback = model._setup_learn(model.n_steps * model.n_envs, None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)
    model.update_return_scale()


def sharpen(layer: th.nn.Linear, seed: int) -> None:
    """Confident, observation-dependent action probabilities from an action head."""
    generator = th.Generator().manual_seed(seed)
    with th.no_grad():
        layer.weight.copy_(th.randn(layer.weight.shape, generator=generator) * 3)


def replay_logits(model: RecurrentGPO, views: np.ndarray, starts: np.ndarray, state: tuple) -> np.ndarray:
    """The learner's logits at every step of the rollout ``(n_steps, n_envs, n_actions)``, recomputed one step at a
    time along each env's timeline from the LSTM state before its first step, reset where an episode starts."""
    trainee = model.trainee
    n_steps, n_envs = starts.shape
    logits = np.zeros((n_steps, n_envs, model.action_space.n))
    with th.no_grad():
        for env in range(n_envs):
            hidden, cell = (th.as_tensor(part[:, env : env + 1]) for part in state)
            for step in range(n_steps):
                if starts[step, env]:
                    hidden, cell = th.zeros_like(hidden), th.zeros_like(cell)
                features = trainee.pi_features_extractor({"view": th.as_tensor(views[step, env][None])})
                output, (hidden, cell) = trainee.lstm_actor(features[None], (hidden, cell))
                latent = trainee.mlp_extractor.forward_actor(output[0])
                logits[step, env] = trainee.action_net(latent)[0].numpy()
    return logits


def softmax(logits: np.ndarray) -> np.ndarray:
    exp = np.exp(logits - logits.max(axis=-1, keepdims=True))
    return exp / exp.sum(axis=-1, keepdims=True)


# ----- the losses over sequences, by hand -----


@pytest.mark.parametrize("variant", ["clip", "penalty"])
def test_losses_over_sequences_are_gpos_per_step_formulas(variant):
    """GPO's losses on a minibatch of padded sequences equal GPO's per-step formulas (paper Section 3), evaluated
    in numpy on the distributions of every step of the rollout, the learner's replayed one step at a time along
    each env's timeline: the sequences start from the right states, and the padding is left out of every mean."""
    model = make_model(variant=variant)
    model.penalty_coef = 0.5
    fresh_rollout(model)
    # The guider away from the rollout's, and the learner's head away from the guider, so that the clips and the mask
    # bind; the LSTM is untouched, so the stored states are still the learner's
    sharpen(model.expert.action_net, seed=1)
    sharpen(model.trainee.action_net, seed=2)
    buffer = model.rollout_buffer
    starts = buffer.episode_starts.astype(bool).copy()
    observations = {key: obs.copy() for key, obs in buffer.observations.items()}
    first_state = (buffer.hidden_states_pi[0].copy(), buffer.cell_states_pi[0].copy())
    actions = buffer.actions[..., 0].astype(int).flatten()
    beta = np.exp(buffer.expert_log_probs.flatten())
    advantages, returns = buffer.advantages.flatten(), buffer.returns.flatten()

    pi = softmax(replay_logits(model, observations["view"], starts, first_state)).reshape(-1, 2)
    with th.no_grad():
        flat = {key: th.as_tensor(obs.reshape(-1, obs.shape[-1])) for key, obs in observations.items()}
        mu = model.policy.expert_distribution(flat).distribution.probs.numpy()
        values = model.expert.predict_values(model.policy.expert_observation(flat)).flatten().numpy()
    rows = np.arange(len(actions))
    mu_a, pi_a = mu[rows, actions], pi[rows, actions]
    std = max(advantages.std(ddof=1), model.advantage_std_floor())
    normalized = (advantages - advantages.mean()) / (std + 1e-8)
    eps, delta = 0.2, 0.1
    ratio, learner_ratio = mu_a / beta, pi_a / beta
    kl = np.sum(mu * np.log(mu / pi), axis=1)
    learner_rl = -np.mean(np.minimum(learner_ratio * normalized, np.clip(learner_ratio, 1 - eps, 1 + eps) * normalized))
    if variant == "clip":
        clipped = np.clip(np.clip(mu_a / pi_a, 1 - delta, 1 + delta) * pi_a / beta, 1 - eps, 1 + eps)
        mask = (mu_a / pi_a >= 1 + delta) | (mu_a / pi_a <= 1 - delta)
        backtrack, coef = np.mean(mask * kl), 2.0
        assert mask.any() and not np.allclose(clipped, np.clip(ratio, 1 - eps, 1 + eps))  # both clips bind
    else:
        clipped = np.clip(ratio, 1 - eps, 1 + eps)
        backtrack, coef = 0.5 * np.mean(kl), 0.5
    surrogate = -np.mean(np.minimum(ratio * normalized, clipped * normalized))

    batch = next(buffer.get_sequences(None))  # the whole rollout in one minibatch
    assert (batch.mask == 0).any()  # sequences of several lengths, padded to the longest
    minibatch = model.sequence_minibatch(batch)
    assert len(minibatch.actions) == len(actions) == int(batch.mask.sum())
    with th.no_grad():
        losses, value_loss, entropy_loss = model.minibatch_losses(minibatch)
    assert losses.guider_surrogate.item() == pytest.approx(surrogate, abs=1e-5)
    assert losses.backtrack.item() == pytest.approx(backtrack, rel=1e-4, abs=1e-7)
    assert losses.imitation.item() == pytest.approx(np.mean(kl), rel=1e-4)
    assert losses.learner_rl.item() == pytest.approx(learner_rl, abs=1e-5)
    assert losses.guider.item() == pytest.approx(surrogate + backtrack, abs=1e-5)
    assert losses.learner.item() == pytest.approx(np.mean(kl) + coef * learner_rl, abs=1e-5)
    assert value_loss.item() == pytest.approx(np.mean((returns - values) ** 2), rel=1e-4)
    assert entropy_loss.item() == pytest.approx(np.mean(np.sum(mu * np.log(mu), axis=1)), rel=1e-4)


def padded_batch(model: RecurrentGPO):
    """A minibatch of the rollout whose sequences have several lengths (6 transitions cut at episode starts)."""
    for _ in range(10):
        for batch in model.rollout_buffer.get_sequences(6):
            if (batch.mask == 0).any():
                return batch
    raise AssertionError("no minibatch with padding")


def test_padded_steps_change_nothing():
    model = make_model()
    fresh_rollout(model)
    batch = padded_batch(model)
    pad = batch.mask == 0

    def at_padding(tensor: th.Tensor, value: float) -> th.Tensor:
        where = pad.view(-1, *[1] * (tensor.dim() - 1))
        return th.where(where, th.full_like(tensor, value), tensor)

    noisy = batch._replace(
        observations={key: at_padding(obs, 7.0) for key, obs in batch.observations.items()},
        actions=at_padding(batch.actions, 1.0 - batch.actions[0, 0].item()),
        expert_log_prob=at_padding(batch.expert_log_prob, -30.0),
        advantages=at_padding(batch.advantages, 1e3),
        returns=at_padding(batch.returns, -1e3),
    )
    minibatch, noisy_minibatch = model.sequence_minibatch(batch), model.sequence_minibatch(noisy)
    assert len(minibatch.actions) == int(batch.mask.sum()) < len(batch.mask)
    for field in ("learner_params", "actions", "behavior_log_prob", "advantages", "returns"):
        th.testing.assert_close(getattr(minibatch, field), getattr(noisy_minibatch, field), msg=field)
    with th.no_grad():
        losses, noisy_losses = model.minibatch_losses(minibatch), model.minibatch_losses(noisy_minibatch)
    for (part, value), noisy_value in zip(losses[0]._asdict().items(), noisy_losses[0], strict=True):
        if value is not None:
            th.testing.assert_close(value, noisy_value, msg=part)
    th.testing.assert_close(losses[1], noisy_losses[1])


# ----- the update and step 3 -----


def test_each_network_steps_on_its_own_loss():
    """One update moves the guider and the learner's actor (its LSTM included), not the learner's value function,
    which neither GPO's update nor RecurrentA2D's value fit (which does not run) touches."""
    model = make_model()
    fresh_rollout(model)
    expert = [param.detach().clone() for param in model.expert.parameters()]
    actor = [param.detach().clone() for param in actor_parameters(model.trainee)]
    critic_modules = (model.trainee.value_net, model.trainee.lstm_critic)
    critic = [param.detach().clone() for module in critic_modules for param in module.parameters()]
    lstm_actor = [param.detach().clone() for param in model.trainee.lstm_actor.parameters()]
    model.train()
    assert all(not th.equal(a, b) for a, b in zip(expert, model.expert.parameters(), strict=True))
    assert all(not th.equal(a, b) for a, b in zip(actor, actor_parameters(model.trainee), strict=True) if a.numel() > 1)
    assert all(not th.equal(a, b) for a, b in zip(lstm_actor, model.trainee.lstm_actor.parameters(), strict=True))
    now = [param for module in critic_modules for param in module.parameters()]
    assert all(th.equal(a, b) for a, b in zip(critic, now, strict=True))
    assert model.trainee_value_fit.value_losses == []
    logged = model.logger.name_to_value
    assert logged["train/divergence"] == model.divergence and np.isfinite(model.divergence)
    assert logged["train/n_updates"] == model._n_updates == 2  # n_epochs
    assert logged["train/learner_rl_coef"] == 2.0 and logged["train/inner_clip_range"] == 0.1
    assert 0.0 <= logged["train/backtrack_fraction"] <= 1.0 and logged["train/imitation_loss"] >= 0.0


def test_divergence_runs_along_the_rollouts_timelines():
    model = make_model()
    model.learn(36)  # one rollout of 18 steps x 2 envs, which begins with a reset of every env
    assert model.logger.name_to_value["train/divergence"] == model.divergence == model.divergence_on_buffer()
    sharpen(model.trainee.action_net, seed=5)  # a divergence well above float32's rounding of the KL
    divergence = model.divergence_on_buffer()
    observations, starts, _ = model.imitation_buffer.timelines()
    assert starts.shape == (18, 2) and bool(starts[0].all())
    views = observations["view"].numpy()
    lstm = model.trainee.lstm_actor
    zeros = np.zeros((lstm.num_layers, 2, lstm.hidden_size), dtype=np.float32)
    pi = softmax(replay_logits(model, views, starts.numpy().astype(bool), (zeros, zeros)))
    with th.no_grad():
        mu = model.policy.expert_distribution({key: obs.flatten(0, 1) for key, obs in observations.items()})
    mu = mu.distribution.probs.numpy().reshape(pi.shape)
    assert divergence == pytest.approx(float(np.mean(np.sum(mu * np.log(mu / pi), axis=-1))), rel=1e-4)
    assert divergence > 0.1


# ----- API -----


class CountingCallback(BaseCallback):
    def __init__(self):
        super().__init__()
        self.steps = 0
        self.rollouts = 0

    def _on_rollout_end(self) -> None:
        self.rollouts += 1

    def _on_step(self) -> bool:
        self.steps += 1
        return True


@pytest.mark.parametrize("variant", ["clip", "penalty"])
@pytest.mark.parametrize("action_type", ["discrete", "box"])
def test_learn(variant, action_type):
    env = make_vec_env(lambda: TargetReachEnv(action_type), n_envs=2, seed=0)
    model = RecurrentGPO(
        "MultiInputLstmPolicy", env, variant=variant, expert_keys=("state",), trainee_keys=("obs",), n_steps=16,
        batch_size=16, n_epochs=2, policy_kwargs=TRAINEE, seed=0,
    )  # fmt: skip
    callback = CountingCallback()
    model.learn(64, callback=callback)
    assert model.num_timesteps == 64 and callback.steps == 32 and callback.rollouts == 2
    assert np.isfinite(model.divergence) and model.logger.name_to_value["train/divergence"] == model.divergence
    if variant == "penalty":
        assert model.logger.name_to_value["train/learner_rl_coef"] == model.penalty_coef != 1.0
    action, state = model.predict({"obs": np.zeros((1, 1), np.float32)}, None, np.ones(1, dtype=bool))
    assert model.action_space.contains(action[0] if action_type == "box" else int(action[0]))
    assert state[0].shape == (1, 1, 8)


def test_predict_carries_and_resets_the_state():
    model = make_model()
    obs = model.env.reset()
    starts = np.ones(2, dtype=bool)
    _, state = model.predict(obs, None, starts, deterministic=True)
    _, next_state = model.predict(obs, state, np.zeros(2, dtype=bool), deterministic=True)
    assert not np.allclose(next_state[0], state[0])  # the state moves on
    _, reset_state = model.predict(obs, next_state, starts, deterministic=True)
    np.testing.assert_allclose(reset_state[0], state[0], atol=1e-6)  # an episode start forgets the past
    action, _ = model.predict({"view": obs["view"]}, state, starts, deterministic=True)  # the learner's keys suffice
    assert action.shape == (2,)


def test_learner_distribution_is_what_predict_acts_on():
    model = make_model()
    sharpen(model.trainee.action_net, seed=3)
    obs = model.env.reset()
    tensor = {key: th.as_tensor(value) for key, value in obs.items()}
    action, state = model.predict(obs, None, np.ones(2, dtype=bool), deterministic=True)
    with th.no_grad():
        # zero states: an episode's first step (SB3's distributions are one object, refilled by each call)
        first = model.learner_distribution(tensor).distribution.probs.clone()
        np.testing.assert_array_equal(first.argmax(dim=1).numpy(), action)
        later, _ = model.predict(obs, state, np.zeros(2, dtype=bool), deterministic=True)
        states = tuple(th.as_tensor(part) for part in state)
        second = model.learner_distribution(tensor, states, th.zeros(2))
    np.testing.assert_array_equal(second.get_actions(deterministic=True).numpy(), later)
    assert not th.allclose(first, second.distribution.probs)  # the state changes what the learner does


def test_save_load_round_trip(tmp_path):
    model = make_model(variant="penalty", inner_clip_range=0.15)
    model.learn(36)
    model.save(tmp_path / "model")
    loaded = RecurrentGPO.load(tmp_path / "model", env=model.env)
    assert type(loaded) is RecurrentGPO
    for name, param in model.policy.state_dict().items():
        assert th.equal(param, loaded.policy.state_dict()[name]), name
    assert (loaded.variant, loaded.inner_clip_range(1.0), loaded.penalty_coef) == ("penalty", 0.15, model.penalty_coef)
    obs = model.env.reset()
    state = loaded_state = None
    starts = np.ones(2, dtype=bool)
    for _ in range(6):
        action, state = model.predict(obs, state, starts, deterministic=True)
        loaded_action, loaded_state = loaded.predict(obs, loaded_state, starts, deterministic=True)
        np.testing.assert_array_equal(action, loaded_action)
        np.testing.assert_array_equal(state[0], loaded_state[0])
        obs, _, starts, _ = model.env.step(action)
    loaded.learn(36, reset_num_timesteps=False)  # training goes on (the LSTM states and buffers are rebuilt)
    assert loaded.num_timesteps == 72 and loaded.imitation_buffer.size() == 36


def test_save_trainee_and_export_deploy_the_learner(tmp_path):
    model = make_model()
    model.learn(36)
    sharpen(model.trainee.action_net, seed=4)  # actions that vary with the history
    model.save_trainee(str(tmp_path / "learner"))
    saved = RecurrentMultiInputActorCriticPolicy.load(str(tmp_path / "learner"))
    exported = load_trainee(model.export_trainee(tmp_path / "learner_export.zip"))
    assert type(exported) is RecurrentMultiInputActorCriticPolicy
    for policy in (saved, exported):
        assert set(policy.observation_space.spaces) == {"view"}
    obs = model.env.reset()
    states = {"model": None, "saved": None, "exported": None}
    starts, seen = np.ones(2, dtype=bool), set()
    for _ in range(8):
        action, states["model"] = model.predict(obs, states["model"], starts, deterministic=True)
        for name, policy in (("saved", saved), ("exported", exported)):
            deployed, states[name] = policy.predict({"view": obs["view"]}, states[name], starts, deterministic=True)
            np.testing.assert_array_equal(deployed, action)
            np.testing.assert_allclose(states[name][0], states["model"][0], atol=1e-6)
        seen.update(action.tolist())
        obs, _, starts, _ = model.env.step(action)
    assert seen == {0, 1}


# ----- foreign files and bad input -----


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    folder = tmp_path_factory.mktemp("saved")
    env = make_vec_env(CueMemoryEnv, n_envs=1)
    small = dict(**KEYS, n_steps=16, batch_size=8)
    models = {
        "RecurrentGPO": RecurrentGPO("MultiInputLstmPolicy", env, policy_kwargs=TRAINEE, **small),
        "GPO": GPO("MultiInputPolicy", env, **small),
        "RecurrentA2D": RecurrentA2D("MultiInputLstmPolicy", env, policy_kwargs=TRAINEE, **small),
        "A2D": A2D("MultiInputPolicy", env, **small),
    }
    paths = {}
    for name, model in models.items():
        paths[name] = folder / f"{name}.zip"
        model.save(paths[name])
    return paths


FOREIGN = [
    (GPO, "RecurrentGPO", r"saved by RecurrentGPO, not by GPO.*sb3_a2d\.RecurrentGPO\.load.*expert=<this path>"),
    (RecurrentA2D, "RecurrentGPO", r"saved by RecurrentGPO, not by RecurrentA2D.*sb3_a2d\.RecurrentGPO\.load"),
    (A2D, "RecurrentGPO", r"saved by RecurrentGPO, not by A2D.*sb3_a2d\.RecurrentGPO\.load"),
    (RecurrentGPO, "GPO", r"saved by GPO, not by RecurrentGPO.*sb3_a2d\.GPO\.load"),
    (RecurrentGPO, "RecurrentA2D", r"saved by RecurrentA2D, not by RecurrentGPO.*sb3_a2d\.RecurrentA2D\.load"),
    (RecurrentGPO, "A2D", r"saved by A2D, not by RecurrentGPO.*sb3_a2d\.A2D\.load"),
]


@pytest.mark.parametrize("algo, saver, pattern", FOREIGN, ids=[f"{s}-into-{a.__name__}" for a, s, _ in FOREIGN])
def test_file_of_another_class_refused_naming_both(algo, saver, pattern, saved):
    content = saved[saver].read_bytes()
    with pytest.raises(ValueError, match=pattern):
        algo.load(saved[saver], env=make_vec_env(CueMemoryEnv, n_envs=1))
    assert saved[saver].read_bytes() == content


def test_a_recurrentgpo_guider_starts_another_model(saved):
    started = GPO("MultiInputPolicy", make_vec_env(CueMemoryEnv, n_envs=1), expert=str(saved["RecurrentGPO"]), **KEYS)
    reference = RecurrentGPO.load(saved["RecurrentGPO"])
    for key, value in reference.expert.state_dict().items():
        th.testing.assert_close(value, started.expert.state_dict()[key])


@pytest.mark.parametrize(
    ("arguments", "error", "message"),
    [
        (dict(imitation_sequence_length=4), TypeError, r"does not take imitation_sequence_length: .*batch_size"),
        (dict(beta=0.5), TypeError, r"RecurrentGPO does not take beta: .*sb3_a2d\.A2D"),
        (dict(use_q=True), TypeError, r"RecurrentGPO does not take use_q"),
        (dict(imitation_epochs=4), TypeError, r"RecurrentGPO does not take imitation_epochs: .*n_epochs"),
        (dict(variant="Clip"), ValueError, r"variant='Clip' is not accepted"),
        (dict(inner_clip_range=0.0), ValueError, r"inner_clip_range=0\.0 is not accepted"),
        (
            dict(policy_kwargs=dict(trainee_class="stable_baselines3.common.policies.MultiInputActorCriticPolicy")),
            ValueError,
            r"trainee_class is MultiInputActorCriticPolicy.*sb3_a2d\.GPO for a feed-forward trainee",
        ),
    ],
)
def test_refuses_what_it_cannot_train(arguments, error, message):
    with pytest.raises(error, match=message):
        make_model(**arguments)


def test_gpo_points_a_recurrent_learner_here():
    with pytest.raises(ValueError, match=r"Use sb3_a2d\.RecurrentGPO \(policy 'MultiInputLstmPolicy'\)"):
        GPO(
            "MultiInputPolicy", make_vec_env(CueMemoryEnv, n_envs=1), **KEYS,
            policy_kwargs=dict(trainee_class=RecurrentMultiInputActorCriticPolicy),
        )  # fmt: skip


def test_single_step_surrogate_is_refused_with_the_sequence_route():
    model = make_model()
    fresh_rollout(model)
    batch = next(model.rollout_buffer.get(batch_size=12))
    with pytest.raises(NotImplementedError, match=r"sequence_minibatch"):
        model.expert_policy_loss(batch, batch.expert_log_prob)


# ----- learning: a task that needs memory -----

#: POPGym's Repeat Previous (Easy): each step shows the suit of the next card of a shuffled 52-card deck, and from
#: the 4th card on the action must name the suit of the oldest of the last 4 cards shown (the current one included),
#: for +1/48 (-1/48 if wrong), 48 times: the return lies in [-1, 1], and a learner that remembers the last 4 suits
#: gets 1. A policy of the current card alone gets at most -25/51: given the card shown now, that oldest one has the
#: same suit with probability 12/51 and each other suit with 13/51, at every step alike, so the best guess is right
#: 13/51 of the time, 2 x 13/51 - 1.
REPEAT_PREVIOUS_MEMORYLESS_OPTIMUM = -25 / 51


@pytest.mark.slow
def test_the_lstm_learner_remembers_the_suits_it_saw():
    """The learner, which sees only the current card (the guider reads the last 4 suits), learns to name the suit of
    the oldest of the last 4, far above what any policy of the current card can get. The zoo entry's settings
    (recurrent_gpo.yml) but the budget."""
    pytest.importorskip("popgym")
    th.set_num_threads(1)
    env_kwargs = dict(observation_keys=("state", "view"))
    env = make_vec_env("a2d_envs/PopGym-RepeatPreviousEasy-v0", n_envs=8, seed=0, env_kwargs=env_kwargs)
    model = RecurrentGPO(
        "MultiInputLstmPolicy", env, expert_keys=("state",), trainee_keys=("view",), n_steps=256, seed=0
    )
    model.learn(40_960)
    eval_env = make_vec_env("a2d_envs/PopGym-RepeatPreviousEasy-v0", n_envs=1, seed=1000, env_kwargs=env_kwargs)
    learner_return, _ = evaluate_policy(model, eval_env, n_eval_episodes=20, deterministic=True)
    # Within 0.1 of the optimum with memory, 1: 1.4 above the best return without
    assert learner_return > REPEAT_PREVIOUS_MEMORYLESS_OPTIMUM + 1.4
