"""Tests of the A2D algorithms (A2D, the PPO expert update, and A2DTRPO, the TRPO one): the estimator, the buffers,
the schedule, the API, save/load and bad input."""

from operator import attrgetter

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.distributions import kl_divergence
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.utils import obs_as_tensor
from stable_baselines3.common.vec_env import VecNormalize

import a2d_envs  # noqa: F401
from sb3_a2d import A2D, A2DTRPO
from sb3_a2d.common.a2d_algorithm import mixture_log_prob
from sb3_a2d.common.asymmetric.buffers import ImitationBuffer
from sb3_a2d.common.asymmetric.policies import actor_parameters
from tests.dict_envs import SparseCorridorEnv, TargetReachEnv

COMPACT = dict(trainee_keys=("compact",), n_steps=64, batch_size=32, n_epochs=2, imitation_buffer_size=256)
#: The same small settings for each class (A2DTRPO fits its value functions for n_critic_updates epochs)
SMALL = {
    A2D: COMPACT,
    A2DTRPO: dict(trainee_keys=("compact",), n_steps=64, batch_size=32, n_critic_updates=2, imitation_buffer_size=256),
}
ALGOS = pytest.mark.parametrize("algo", [A2D, A2DTRPO], ids=["ppo", "trpo"])


def tiger_door(keys=("state", "compact")):
    return gym.make("a2d_envs/TigerDoor-v0", observation_keys=keys)


def sharpen(policy, seed: int = 0) -> None:
    """Give a freshly initialised (near-uniform) policy confident, state-dependent action probabilities."""
    generator = th.Generator().manual_seed(seed)
    with th.no_grad():
        policy.action_net.weight.copy_(th.randn(policy.action_net.weight.shape, generator=generator) * 3)


def fresh_rollout(model) -> None:
    """Fill the rollout buffer and D with one iteration's data, without training."""
    _, callback = model._setup_learn(model.n_steps * model.n_envs, None)
    assert model.collect_rollouts(model.env, callback, model.rollout_buffer, model.n_steps)
    model.update_return_scale()  # as refine_expert does first


# ----- the estimator -----


@pytest.mark.parametrize("beta", [0.0, 0.3, 1.0])
def test_mixture_log_prob(beta):
    expert = th.log(th.tensor([0.7, 0.1, 0.25]))
    trainee = th.log(th.tensor([0.2, 0.6, 0.25]))
    expected = np.log(beta * np.exp(expert.numpy()) + (1 - beta) * np.exp(trainee.numpy()))
    np.testing.assert_allclose(mixture_log_prob(expert, trainee, beta).numpy(), expected, rtol=1e-6)


@ALGOS
def test_gradient_identity(algo):
    """At theta = theta_old the expert's loss gradient is the A2D estimator, computed here by hand."""
    model = algo("MultiInputPolicy", tiger_door(), beta=0.3, max_importance_weight=None, seed=0, **SMALL[algo])
    sharpen(model.expert)
    fresh_rollout(model)
    buffer = model.rollout_buffer
    # By hand, from the stored numpy arrays: w = pi_theta_old / pi_beta, and A
    weights = np.exp(buffer.expert_log_probs - buffer.log_probs).flatten()
    advantages = buffer.advantages.flatten()
    assert weights.std() > 0.05, "beta = 0.3 should give non-trivial importance weights"

    batch = next(buffer.get(batch_size=None))
    params = actor_parameters(model.expert)
    obs = model.policy.expert_observation(batch.observations)
    log_prob = model.expert.get_distribution(obs).log_prob(batch.actions.long().flatten())
    loss, _ = model.expert_policy_loss(batch, log_prob)
    autograd = th.autograd.grad(loss, params, retain_graph=True)

    # Per-sample grad log pi_theta(a_i | s_i), weighted with the hand-made coefficients
    batch_weights = np.exp(batch.expert_log_prob.numpy() - batch.old_log_prob.numpy())
    np.testing.assert_allclose(np.sort(batch_weights), np.sort(weights), rtol=1e-5)
    raw = batch.advantages.numpy().astype(np.float64)
    normalized = (raw - raw.mean()) / (max(raw.std(ddof=1), model.advantage_std_floor()) + 1e-8)
    coefficients = th.as_tensor(batch_weights * normalized, dtype=th.float32)
    n = len(coefficients)
    by_hand = [th.zeros_like(param) for param in params]
    for i in range(n):
        grads = th.autograd.grad(log_prob[i], params, retain_graph=True)
        for total, grad in zip(by_hand, grads):
            total -= coefficients[i] * grad / n
    for auto, hand in zip(autograd, by_hand):
        assert auto.abs().max() > 1e-3  # a real gradient, not zeros (compared to 1e-5 below)
        np.testing.assert_allclose(auto.numpy(), hand.numpy(), atol=1e-5)
    # and the advantages in the batch are the buffer's
    np.testing.assert_allclose(np.sort(batch.advantages.numpy()), np.sort(advantages), rtol=1e-6)


def test_divergence_on_rollout_is_the_mean_kl():
    model = A2D("MultiInputPolicy", tiger_door(), beta=0.0, seed=0, **COMPACT)
    sharpen(model.expert)
    fresh_rollout(model)
    batch = next(model.rollout_buffer.get(batch_size=None))
    distribution = model.expert.get_distribution(model.policy.expert_observation(batch.observations))
    divergence = model.divergence_on_rollout(batch, distribution)
    # By hand: sum_a p log(p / q) with p the expert's and q the trainee's action probabilities
    p = distribution.distribution.probs.detach().numpy()
    with th.no_grad():
        q = model.trainee.get_distribution(
            model.policy.trainee_observation(batch.observations)
        ).distribution.probs.numpy()
    assert divergence.item() == pytest.approx(float(np.mean(np.sum(p * np.log(p / q), axis=1))), rel=1e-4)
    assert divergence.item() > 0.3  # the sharpened expert is far from the near-uniform trainee
    # Differentiable in the expert only
    divergence.backward()
    assert all(param.grad is None for param in model.trainee.parameters())
    assert any(param.grad is not None and param.grad.abs().max() > 0 for param in actor_parameters(model.expert))


@ALGOS
@pytest.mark.parametrize("action_type", ["discrete", "box"])
def test_stored_trainee_distribution_is_the_trainees_at_the_update(algo, action_type):
    """The rollout stores the trainee's action distribution, and the expert's update reads F's trainee side from it:
    when the update starts (inside ``train``, after the learning rates are updated) it is the distribution the
    trainee gives now on the rollout's observations, sample by sample in the buffer's order."""
    env = make_vec_env(lambda: TargetReachEnv(action_type), n_envs=2, seed=0)
    epochs = {"n_epochs": 2} if algo is A2D else {"n_critic_updates": 2}
    model = algo("MultiInputPolicy", env, trainee_keys=("obs",), beta=0.5, n_steps=32, batch_size=16, seed=0, **epochs)
    sharpen(model.trainee)
    fresh_rollout(model)
    checked = []

    def check_then_refine():
        for batch in model.rollout_buffer.get(batch_size=16):
            with th.no_grad():
                fresh = model.trainee.get_distribution(model.policy.trainee_observation(batch.observations))
            params = batch.trainee_distribution_params
            if action_type == "discrete":
                th.testing.assert_close(th.softmax(params, dim=1), fresh.distribution.probs)
            else:
                mean, log_std = th.chunk(params, 2, dim=1)
                th.testing.assert_close(mean, fresh.distribution.mean)
                th.testing.assert_close(log_std.exp(), fresh.distribution.stddev)
            checked.append(len(params))
        refine_expert()

    refine_expert, model.refine_expert = model.refine_expert, check_then_refine
    model.train()
    assert sum(checked) == 64


@ALGOS
def test_expert_divergence_coef_pulls_the_expert_to_the_trainee(algo):
    """With the advantages zeroed and no entropy bonus, only the divergence term moves the expert's actor (PPO's
    value loss is off too: it would move the actor through the expert's shared features extractor)."""
    # TRPO's value fits keep off the actor's parameters; PPO takes its default 10 epochs of steps
    no_value_loss = {"vf_coef": 0.0, "n_epochs": 10} if algo is A2D else {}

    def divergence_after_refine(coef: float) -> tuple[float, float]:
        model = algo(
            "MultiInputPolicy", tiger_door(), beta=0.0, ent_coef=0.0, expert_divergence_coef=coef, seed=0,
            **{**SMALL[algo], **no_value_loss},
        )  # fmt: skip
        sharpen(model.expert)
        fresh_rollout(model)
        model.rollout_buffer.advantages[:] = 0.0
        before = model.divergence_on_buffer()
        model.refine_expert()
        return before, model.divergence_on_buffer()

    before, unchanged = divergence_after_refine(0.0)
    assert unchanged == pytest.approx(before, rel=1e-4)
    before, pulled = divergence_after_refine(5.0)
    # PPO takes n_epochs of minibatch steps; TRPO one step inside its KL trust region of 0.01
    assert pulled < (0.95 if algo is A2D else 0.99) * before


def test_the_adaptive_divergence_weight_follows_ppos_rule(tmp_path):
    """expert_divergence_coef="auto": doubled while F > 1.5 x target, halved while F < target / 1.5, unchanged in
    between, within [0.01, 10]; the expert's next update uses it; a saved model keeps the weight it had."""
    model = A2D("MultiInputPolicy", tiger_door(), beta=0.0, target_divergence=0.05, seed=0, **COMPACT)
    assert model.expert_divergence_coef == "auto" and model.divergence_coef == 0.1

    def adapt(divergence: float) -> float:
        model.divergence = divergence
        model._adapt_divergence_coef()
        return model.divergence_coef

    assert adapt(0.08) == pytest.approx(0.2)
    assert adapt(0.05) == pytest.approx(0.2)  # within [target / 1.5, 1.5 x target]
    assert adapt(0.07) == pytest.approx(0.2)
    assert adapt(0.02) == pytest.approx(0.1)
    assert adapt(float("nan")) == pytest.approx(0.1)  # no measurement yet
    for _ in range(20):
        adapt(1.0)
    assert model.divergence_coef == 10.0
    for _ in range(20):
        adapt(0.0)
    assert model.divergence_coef == 0.01
    adapt(1.0)
    model.save(tmp_path / "model.zip")
    loaded = A2D.load(tmp_path / "model.zip", env=tiger_door())
    assert loaded.divergence_coef == pytest.approx(0.02) and loaded.expert_divergence_coef == "auto"

    # The adapted weight is the one the expert's loss uses: at the upper bound the term pulls the expert to the
    # trainee as a fixed weight of 10 does
    def divergence_after_refine(**kwargs) -> float:
        model = A2D("MultiInputPolicy", tiger_door(), beta=0.0, ent_coef=0.0, seed=0, **kwargs, **SMALL[A2D])
        sharpen(model.expert)
        fresh_rollout(model)
        model.rollout_buffer.advantages[:] = 0.0
        model.refine_expert()
        return model.divergence_on_buffer()

    assert divergence_after_refine(expert_divergence_coef="auto_10") == pytest.approx(
        divergence_after_refine(expert_divergence_coef=10.0), rel=1e-5
    )
    assert divergence_after_refine(expert_divergence_coef="auto_0.01") < divergence_after_refine(
        expert_divergence_coef=0.0
    )

    # A fixed weight, and AIL's frozen expert, never adapt
    fixed = A2D("MultiInputPolicy", tiger_door(), expert_divergence_coef=0.5, seed=0, **COMPACT)
    fixed.divergence = 1.0
    fixed._adapt_divergence_coef()
    assert fixed.divergence_coef == 0.5
    ail = A2D("MultiInputPolicy", tiger_door(), train_expert=False, expert=fixed.expert, seed=0, **COMPACT)
    ail.divergence = 1.0
    ail._adapt_divergence_coef()
    assert ail.divergence_coef == 0.1


def test_ppo_at_beta_one_is_ppo():
    """With beta = 1 the importance weights are exactly 1 and the expert's loss is PPO's clipped surrogate,
    also away from theta_old (where clipping is active)."""
    model = A2D(
        "MultiInputPolicy",
        tiger_door(),
        beta=1.0,
        beta_decay=1.0,
        relative_advantage_std_floor=0.0,
        seed=0,
        **COMPACT,
    )
    sharpen(model.expert)
    fresh_rollout(model)
    np.testing.assert_allclose(model.rollout_buffer.log_probs, model.rollout_buffer.expert_log_probs)
    batch = next(model.rollout_buffer.get(batch_size=None))
    np.testing.assert_allclose(model.importance_weights(batch).numpy(), 1.0, rtol=1e-6)
    sharpen(model.expert, seed=1)  # move theta away from theta_old
    obs = model.policy.expert_observation(batch.observations)
    with th.no_grad():
        log_prob = model.expert.get_distribution(obs).log_prob(batch.actions.long().flatten())
        loss, ratio = model.expert_policy_loss(batch, log_prob)
    # SB3 PPO's loss, written out
    advantages = (batch.advantages - batch.advantages.mean()) / (batch.advantages.std() + 1e-8)
    ppo_ratio = th.exp(log_prob - batch.old_log_prob)
    ppo_loss = -th.min(advantages * ppo_ratio, advantages * th.clamp(ppo_ratio, 0.8, 1.2)).mean()
    assert (th.abs(ppo_ratio - 1) > 0.2).float().mean() > 0.1  # clipping matters here
    th.testing.assert_close(ratio, ppo_ratio)
    assert loss.item() == pytest.approx(ppo_loss.item(), rel=1e-5)


@pytest.mark.parametrize("target_kl", [0.002, 0.02])
def test_trpo_trust_region_is_target_kl(target_kl):
    """A2DTRPO's target_kl is sb3-contrib TRPO's: the KL between the expert before and after its step is at most
    target_kl, and, without the divergence term's shorter step, a sizeable part of it (the line search may shorten
    the step: the two regions tested are 10x apart, so each step is larger than the other region allows)."""
    model = A2DTRPO(
        "MultiInputPolicy",
        tiger_door(),
        beta=0.5,
        target_kl=target_kl,
        expert_divergence_coef=0.0,
        seed=0,
        **SMALL[A2DTRPO],
    )
    sharpen(model.expert)
    fresh_rollout(model)
    batch = next(model.rollout_buffer.get(batch_size=None))
    obs = model.policy.expert_observation(batch.observations)
    with th.no_grad():
        before = model.expert.get_distribution(obs).distribution.probs.clone()
    model.train()
    with th.no_grad():
        after = model.expert.get_distribution(obs).distribution.probs
    # KL(new || old), sb3-contrib TRPO's measure of the step
    kl = (after * (after.log() - before.log())).sum(-1).mean().item()
    assert 0.25 * target_kl < kl < target_kl
    # SB3's logger reads a missing key as 0.0: check it is there before checking its value
    assert {"train/is_line_search_success", "train/kl_divergence_loss"} <= model.logger.name_to_value.keys()
    assert model.logger.name_to_value["train/is_line_search_success"] == 1.0
    assert model.logger.name_to_value["train/kl_divergence_loss"] == pytest.approx(kl, rel=1e-3)


def test_ppo_stops_early_on_target_kl():
    """A2D's target_kl is SB3 PPO's early stop: past 1.5 x target_kl the expert's epochs end, and the critics'
    steps with them (none of the second minibatch's: its KL is measured before its step)."""

    def updates(target_kl):
        model = A2D("MultiInputPolicy", tiger_door(), target_kl=target_kl, seed=0, **{**COMPACT, "n_epochs": 5})
        sharpen(model.expert)
        fresh_rollout(model)
        model.train()
        assert "train/approx_kl" in model.logger.name_to_value
        return (
            model._n_updates,
            len(model.trainee_value_fit.value_losses),
            model.logger.name_to_value["train/approx_kl"],
        )

    assert updates(None)[:2] == (5, 5 * 2)  # 5 epochs of 2 minibatches
    n_updates, critic_steps, approx_kl = updates(1e-6)
    assert (n_updates, critic_steps) == (1, 1)  # one step at theta_old, then the KL of the next minibatch is too large
    assert approx_kl < 1.5e-6  # the KL of the minibatch that was stepped on


class ScaledReward(gym.RewardWrapper):
    def __init__(self, env, scale: float) -> None:
        super().__init__(env)
        self.scale = scale

    def reward(self, reward: float) -> float:
        return self.scale * reward


@pytest.mark.parametrize("scale", [0.01, 100.0])
def test_advantage_floor_is_scale_free(scale):
    """The expert's loss is the same whatever the reward's scale, with the floor binding: it is relative."""

    def loss_with(reward_scale: float) -> tuple[float, float, float]:
        model = A2D(
            "MultiInputPolicy",
            ScaledReward(tiger_door(), reward_scale),
            relative_advantage_std_floor=10.0,
            beta=0.3,  # importance weights != 1, so that the loss is not the mean of centred advantages, 0
            seed=0,
            **COMPACT,
        )
        sharpen(model.expert)
        with th.no_grad():  # V = 0 exactly, so that advantages and returns scale with the reward
            for policy in (model.expert, model.trainee):
                policy.value_net.weight.zero_()
                policy.value_net.bias.zero_()
        fresh_rollout(model)
        batch = next(model.rollout_buffer.get(batch_size=None))
        with th.no_grad():
            log_prob = model.expert.get_distribution(model.policy.expert_observation(batch.observations)).log_prob(
                batch.actions.long().flatten()
            )
            loss, _ = model.expert_policy_loss(batch, log_prob)
        return loss.item(), batch.advantages.std().item(), model.advantage_std_floor()

    loss, std, floor = loss_with(1.0)
    assert floor > std > 0  # the floor binds
    scaled_loss, scaled_std, scaled_floor = loss_with(scale)
    assert scaled_std == pytest.approx(scale * std, rel=1e-4) and scaled_floor == pytest.approx(scale * floor, rel=1e-4)
    assert scaled_loss == pytest.approx(loss, rel=1e-4) and abs(loss) > 1e-4


def test_trpo_step_with_divergence_is_accepted():
    """With the divergence in the objective, a weak advantage signal still gives an accepted TRPO step: the step is
    no longer than the quadratic model's maximum, so the divergence it loses never outweighs the gain."""
    model = A2DTRPO(
        "MultiInputPolicy",
        tiger_door(),
        expert_divergence_coef=5.0,
        normalize_advantage=False,
        ent_coef=0.0,
        beta=0.0,
        seed=0,
        **SMALL[A2DTRPO],
    )
    fresh_rollout(model)  # expert and trainee both near uniform: F ~ 0, as at the start of training
    model.rollout_buffer.advantages *= 1e-5 / np.abs(model.rollout_buffer.advantages).max()
    model.refine_expert()
    assert {"train/is_line_search_success", "train/kl_divergence_loss"} <= model.logger.name_to_value.keys()
    assert model.logger.name_to_value["train/is_line_search_success"] == 1.0
    assert model.logger.name_to_value["train/kl_divergence_loss"] > 0.0


def test_learns_a_sparse_unit_reward_like_ppo():
    """On a [0, 1] sparse reward that PPO on the trainee's view learns in a few thousand steps, so does A2D with its
    defaults (reward-scale-dependent defaults, or a TRPO step along noise, made its expert stall or collapse)."""

    class ViewOnly(gym.ObservationWrapper):
        def __init__(self, env) -> None:
            super().__init__(env)
            self.observation_space = gym.spaces.Dict({"view": env.observation_space["view"]})

        def observation(self, observation):
            return {"view": observation["view"]}

    def mean_return(model, n_episodes: int = 50) -> float:
        env, returns = SparseCorridorEnv(), []
        for episode in range(n_episodes):
            observation, _ = env.reset(seed=episode)
            done, total = False, 0.0
            while not done:
                action, _ = model.predict({"view": observation["view"]}, deterministic=False)
                observation, reward, terminated, truncated, _ = env.step(action)
                total, done = total + reward, terminated or truncated
            returns.append(total)
        return float(np.mean(returns))

    ppo = PPO(
        "MultiInputPolicy", make_vec_env(lambda: ViewOnly(SparseCorridorEnv()), n_envs=4, seed=0), n_steps=128, seed=0
    )
    a2d = A2D(
        "MultiInputPolicy",
        make_vec_env(SparseCorridorEnv, n_envs=4, seed=0),
        trainee_keys=("view",),
        n_steps=128,
        seed=0,
    )
    ppo_return = mean_return(ppo.learn(4096))
    assert ppo_return > 0.7  # optimal: 1 - 0.9 * 7 / 30 = 0.79
    assert mean_return(a2d.learn(4096)) >= ppo_return - 0.1  # within 10 % of the reward's range


def test_importance_weights_are_truncated():
    model = A2D("MultiInputPolicy", tiger_door(), beta=0.5, max_importance_weight=1.2, seed=0, **COMPACT)
    sharpen(model.expert)
    fresh_rollout(model)
    batch = next(model.rollout_buffer.get(batch_size=None))
    raw = th.exp(batch.expert_log_prob - batch.old_log_prob)
    assert raw.max() > 1.2  # the expert's favourite actions are under-sampled by the mixture
    weights = model.importance_weights(batch)
    assert weights.max().item() == pytest.approx(1.2)
    np.testing.assert_allclose(weights.numpy(), np.minimum(raw.numpy(), 1.2), rtol=1e-6)


# ----- buffers -----


def test_rollout_buffer_contents():
    beta = 0.3
    model = A2D("MultiInputPolicy", tiger_door(), beta=beta, seed=1, **COMPACT)
    sharpen(model.expert)
    fresh_rollout(model)
    buffer = model.rollout_buffer
    np.testing.assert_allclose(
        buffer.log_probs,
        mixture_log_prob(th.as_tensor(buffer.expert_log_probs), th.as_tensor(buffer.trainee_log_probs), beta).numpy(),
        rtol=1e-5,
    )
    np.testing.assert_allclose(
        buffer.values, beta * buffer.expert_values + (1 - beta) * buffer.trainee_values, rtol=1e-5, atol=1e-6
    )
    # Stored log-probs and values are those of the policies on the stored observations and actions
    obs = obs_as_tensor({key: value[:, 0] for key, value in buffer.observations.items()}, model.device)
    actions = th.as_tensor(buffer.actions[:, 0, 0]).long()
    with th.no_grad():
        values, log_prob, _ = model.expert.evaluate_actions(model.policy.expert_observation(obs), actions)
        trainee_log_prob = model.policy.trainee_distribution(obs).log_prob(actions)
    np.testing.assert_allclose(log_prob.numpy(), buffer.expert_log_probs[:, 0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(values.flatten().numpy(), buffer.expert_values[:, 0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(trainee_log_prob.numpy(), buffer.trainee_log_probs[:, 0], rtol=1e-5, atol=1e-6)
    # Only the keys some network reads are stored, and D received the observations
    assert set(buffer.observations) == {"state", "compact"}
    assert model.imitation_buffer.size() == 64
    np.testing.assert_array_equal(model.imitation_buffer.observations["state"][:64], buffer.observations["state"][:, 0])
    # Both actors are sampled: with beta = 0.3 the expert's and trainee's log-probs differ on some steps
    assert np.abs(buffer.expert_log_probs - buffer.trainee_log_probs).max() > 1e-3


def test_imitation_buffer_is_fifo():
    space = gym.spaces.Dict({"x": gym.spaces.Box(0, 100, (1,), dtype=np.float32)})
    buffer = ImitationBuffer(5, space)
    buffer.add({"x": np.arange(3, dtype=np.float32)[:, None]})
    assert buffer.size() == 3
    buffer.add({"x": np.arange(3, 6, dtype=np.float32)[:, None]})
    assert buffer.size() == 5
    assert sorted(buffer.observations["x"].flatten()) == [1, 2, 3, 4, 5]
    buffer.add({"x": np.arange(10, 17, dtype=np.float32)[:, None]})  # larger than the buffer
    assert sorted(buffer.observations["x"].flatten()) == [12, 13, 14, 15, 16]
    batches = list(buffer.get(batch_size=2))
    assert [len(batch["x"]) for batch in batches] == [2, 2, 1]
    newest = th.cat([batch["x"] for batch in buffer.get(batch_size=2, newest=3)]).flatten().tolist()
    assert sorted(newest) == [14, 15, 16]  # the newest slots wrap around the end of the storage
    assert len(next(buffer.get(newest=99))["x"]) == 5
    with pytest.raises(ValueError, match="positive"):
        ImitationBuffer(0, space)


# ----- beta schedule -----


def test_beta_schedule():
    model = A2D("MultiInputPolicy", tiger_door(), beta=1.0, beta_decay=0.8, seed=0, **COMPACT)
    betas = []
    for _ in range(35):
        betas.append(model.beta)
        model.beta = model._next_beta()
        model._n_iterations += 1
    np.testing.assert_allclose(betas[:31], 0.8 ** np.arange(31), rtol=1e-9)
    assert 0.8**30 > 1e-3 > 0.8**31
    assert betas[31:] == [0.0] * 4
    fixed = A2D("MultiInputPolicy", tiger_door(), beta=1.0, beta_decay=1.0, **COMPACT)
    assert fixed._next_beta() == 1.0
    scheduled = A2D("MultiInputPolicy", tiger_door(), beta=lambda n: 0.5 if n < 2 else 0.0, **COMPACT)
    assert scheduled.beta == 0.5
    scheduled.learn(3 * 64)
    assert scheduled.beta == 0.0 and scheduled._n_iterations == 3


def test_beta_logged_per_iteration():
    model = A2D(
        "MultiInputPolicy", tiger_door(), beta=1.0, beta_decay=0.5, expert_divergence_coef=1.0, seed=0, **COMPACT
    )
    model.learn(2 * 64)
    assert model.beta == 0.25
    logged = model.logger.name_to_value
    assert "train/beta" in logged
    assert logged["train/beta"] == 0.5  # the beta of the last iteration
    for key in (
        "train/divergence",
        "train/importance_weight_mean",
        "train/importance_weight_max",
        "train/loss",
        "train/expert_value_loss",
        "train/trainee_value_loss",
        "train/imitation_loss",
        "train/entropy_loss",
        "train/approx_kl",
        "train/clip_fraction",
    ):
        assert key in logged and np.isfinite(logged[key]), key
    assert logged["train/divergence"] == pytest.approx(model.divergence_on_buffer(), rel=1e-6)
    # F on the rollout, in the expert's loss
    assert "train/expert_divergence" in logged and logged["train/expert_divergence"] > 0


def test_entropy_coefficient_decays():
    model = A2D("MultiInputPolicy", tiger_door(), ent_coef="lin_0.01", seed=0, **COMPACT)
    model.learn(4 * 64)
    # the last update runs once the whole budget is spent: no entropy bonus left
    assert "train/ent_coef" in model.logger.name_to_value
    assert model.logger.name_to_value["train/ent_coef"] == 0.0
    model._current_progress_remaining = 0.25
    assert model._current_ent_coef() == pytest.approx(0.0025)


# ----- the trainee never reads privileged keys -----


def test_trainee_never_reads_privileged_keys():
    model = A2D("MultiInputPolicy", tiger_door(), seed=0, **COMPACT)
    model.learn(128)
    assert list(model.trainee.observation_space.spaces) == ["compact"]
    # The expert reads the privileged state and, by default, the trainee's keys too
    assert sorted(model.expert.observation_space.spaces) == ["compact", "state"]
    paper_expert = A2D("MultiInputPolicy", tiger_door(), expert_reads_trainee_keys=False, seed=0, **COMPACT)
    assert list(paper_expert.expert.observation_space.spaces) == ["state"]
    env = tiger_door()
    obs, _ = env.reset(seed=0)
    tensor = obs_as_tensor({key: value[None] for key, value in obs.items()}, model.device)
    changed = {**tensor, "state": th.rand_like(tensor["state"]) * 10}
    with th.no_grad():
        probs = model.policy.trainee_distribution(tensor).distribution.probs
        probs_changed = model.policy.trainee_distribution(changed).distribution.probs
        value = model.trainee.predict_values(model.policy.trainee_observation(tensor))
        value_changed = model.trainee.predict_values(model.policy.trainee_observation(changed))
        expert_probs = model.policy.expert_distribution(tensor).distribution.probs
        expert_probs_changed = model.policy.expert_distribution(changed).distribution.probs
    th.testing.assert_close(probs, probs_changed)
    th.testing.assert_close(value, value_changed)
    # whereas the expert does read it (so the check above could fail)
    assert (expert_probs - expert_probs_changed).abs().max() > 1e-4
    # predict works on the trainee's key alone
    action, _ = model.predict({"compact": obs["compact"]}, deterministic=True)
    assert action == model.predict(obs, deterministic=True)[0]


# ----- save, load, deploy, determinism -----


@ALGOS
def test_save_load_round_trip(tmp_path, algo):
    model = algo("MultiInputPolicy", tiger_door(), beta=0.5, use_q=True, seed=0, **SMALL[algo])
    model.learn(128)
    obs = {key: np.stack([tiger_door().reset(seed=s)[0][key] for s in range(8)]) for key in ("state", "compact")}
    path = tmp_path / "a2d.zip"
    model.save(path)
    loaded = algo.load(path, env=tiger_door())
    assert type(loaded) is algo
    for (name, param), (_, loaded_param) in zip(model.policy.state_dict().items(), loaded.policy.state_dict().items()):
        th.testing.assert_close(param, loaded_param, msg=name)
    for name in ("expert.optimizer", "trainee.optimizer", "imitation_optimizer", "q_optimizer"):
        original = attrgetter(name)(model).state_dict()["state"]
        restored = attrgetter(name)(loaded).state_dict()["state"]
        assert len(original) > 0 and original.keys() == restored.keys(), name
        for key in original:
            th.testing.assert_close(original[key]["exp_avg"], restored[key]["exp_avg"])
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0])
    np.testing.assert_array_equal(
        model.predict_expert(obs, deterministic=True)[0], loaded.predict_expert(obs, deterministic=True)[0]
    )
    assert loaded.beta == model.beta == 0.5 * 0.8**2
    assert loaded.trainee_keys == ("compact",) and loaded.use_q
    assert loaded.policy.keys == model.policy.keys
    # The expert update's own arguments come back too
    if algo is A2D:
        assert (loaded.n_epochs, loaded.clip_range(1.0), loaded.target_kl) == (2, 0.2, None)
    else:
        assert (loaded.n_critic_updates, loaded.target_kl, loaded.cg_damping) == (2, 0.015, 0.1)
    # D is not saved: it refills from the next rollouts
    assert loaded.imitation_buffer.size() == 0
    loaded.learn(64, reset_num_timesteps=False)
    assert loaded.imitation_buffer.size() == 64 and loaded.num_timesteps == 192


def test_save_trainee_deploys_on_image_only(tmp_path):
    env = gym.make("a2d_envs/TigerDoor-v0", observation_keys=("state", "image"))
    model = A2D("MultiInputPolicy", env, trainee_keys=("image",), n_steps=32, batch_size=32, n_epochs=1, seed=0)
    model.learn(32)
    path = tmp_path / "trainee.zip"
    model.save_trainee(path)
    policy = type(model.trainee).load(path)
    assert list(policy.observation_space.spaces) == ["image"]
    for seed in range(5):
        obs, _ = env.reset(seed=seed)
        for _ in range(3):
            deployed, _ = policy.predict({"image": obs["image"]}, deterministic=True)
            assert deployed == model.predict(obs, deterministic=True)[0]
            obs, *_ = env.step(int(deployed))
    # the deployed policy's action probabilities match, not only the argmax
    obs, _ = env.reset(seed=0)
    image = policy.obs_to_tensor({"image": obs["image"]})[0]
    with th.no_grad():
        th.testing.assert_close(
            policy.get_distribution(image).distribution.probs,
            model.trainee.get_distribution(image).distribution.probs,
        )


def test_deterministic_with_seed():
    def train(seed):
        model = A2D("MultiInputPolicy", tiger_door(), beta=0.5, seed=seed, **COMPACT)
        model.learn(3 * 64)
        return th.cat([p.detach().flatten() for p in model.policy.parameters()])

    first, second, other = train(3), train(3), train(4)
    th.testing.assert_close(first, second, rtol=0, atol=0)
    assert (first - other).abs().max() > 1e-3


# ----- learn smoke tests -----


class CountingCallback(BaseCallback):
    def __init__(self):
        super().__init__()
        self.steps = 0
        self.rollouts = 0

    def _on_step(self) -> bool:
        self.steps += 1
        return True

    def _on_rollout_end(self) -> None:
        self.rollouts += 1


@ALGOS
@pytest.mark.parametrize("action_type", ["discrete", "box"])
@pytest.mark.parametrize("use_q", [False, True])
def test_learn(algo, action_type, use_q):
    env = make_vec_env(lambda: TargetReachEnv(action_type), n_envs=2, seed=0)
    epochs = {"n_epochs": 2} if algo is A2D else {"n_critic_updates": 2}
    model = algo(
        "MultiInputPolicy",
        env,
        trainee_keys=("obs",),
        use_q=use_q,
        beta=0.5,
        n_steps=32,
        batch_size=32,
        **epochs,
        # Without the divergence term every network must move; with it a TRPO step that gains less than F costs is
        # rightly rejected by the line search on these two tiny iterations (an untrained Q gives ~0 advantages)
        expert_divergence_coef=0.0,
        seed=0,
    )
    before = [p.detach().clone() for p in model.policy.parameters()]
    callback = CountingCallback()
    model.learn(128, callback=callback)
    assert model.num_timesteps == 128 and callback.steps == 64 and callback.rollouts == 2
    changed = [not th.equal(b, p.detach()) for b, p in zip(before, model.policy.parameters())]
    assert sum(changed) >= len(changed) - 2  # every network moved (log_std may not, for Discrete)
    assert np.isfinite(model.divergence)


def test_learn_with_progress_bar_and_vecnormalize():
    env = VecNormalize(make_vec_env(tiger_door, n_envs=2, seed=0), norm_obs_keys=["state"], norm_reward=False)
    model = A2D("MultiInputPolicy", env, seed=0, **COMPACT)
    model.learn(256, progress_bar=True)
    assert model.num_timesteps == 256


def test_learn_on_images_with_n_envs():
    env = make_vec_env("a2d_envs/TigerDoor-v0", n_envs=2, seed=0, env_kwargs={"observation_keys": ("state", "image")})
    model = A2D("MultiInputPolicy", env, trainee_keys=("image",), n_steps=32, batch_size=32, n_epochs=1, seed=0)
    model.learn(128)
    assert model.rollout_buffer.observations["image"].dtype == np.uint8
    assert model.imitation_buffer.observations["image"].shape == (5000, 3, 42, 42)
    assert model.imitation_buffer.size() == 128


def _trainee_extractor_and_value_head(model):
    trainee = model.trainee
    return (
        [param.detach().clone() for param in trainee.features_extractor.parameters()],
        [param.detach().clone() for param in trainee.value_net.parameters()],
    )


@pytest.mark.parametrize("trains_extractor", [False, True])
@pytest.mark.parametrize("share", [True, False])
def test_trainee_value_fit_trains_the_shared_extractor_only_if_asked(trains_extractor, share):
    """The value step moves the value head always, a shared CNN only with trainee_value_trains_extractor, and a
    CNN of the value function's own (share_features_extractor=False) always."""
    env = make_vec_env("a2d_envs/TigerDoor-v0", n_envs=2, seed=0, env_kwargs={"observation_keys": ("state", "image")})
    model = A2D(
        "MultiInputPolicy",
        env,
        trainee_keys=("image",),
        trainee_value_trains_extractor=trains_extractor,
        policy_kwargs=dict(trainee_kwargs=dict(share_features_extractor=share)),
        n_steps=32,
        batch_size=32,
        seed=0,
    )
    fresh_rollout(model)
    actor_extractor, value_head = _trainee_extractor_and_value_head(model)
    own_extractor = [param.detach().clone() for param in model.trainee.vf_features_extractor.parameters()]
    batch = next(model.rollout_buffer.get(32))
    stores = share and not trains_extractor
    assert model.rollout_buffer.trainee_features_dim == (model.trainee.features_dim if stores else 0)
    if stores:
        # The features the rollout stored are the trainee's on those observations (it has not moved since)
        with th.no_grad():
            features = model.trainee.extract_features(model.policy.trainee_observation(batch.observations))
        assert th.allclose(batch.trainee_features, features, atol=1e-5)
    model.policy.set_training_mode(True)
    model.trainee_value_fit.reset()
    trainee_value_loss = model.trainee_value_fit.backward_with(th.zeros(()), batch)  # no expert loss: V_psi alone
    model.trainee_value_fit.step(batch, trainee_value_loss)
    actor_after, value_after = _trainee_extractor_and_value_head(model)
    assert not all(th.equal(a, b) for a, b in zip(value_head, value_after))
    moved = not all(th.equal(a, b) for a, b in zip(actor_extractor, actor_after))
    if share:
        assert moved == trains_extractor
    else:
        assert not moved  # the actor's own extractor: the value loss has no path to it
        own_after = list(model.trainee.vf_features_extractor.parameters())
        assert not all(th.equal(a, b) for a, b in zip(own_extractor, own_after))


@ALGOS
@pytest.mark.parametrize("trainee_keys", [("compact",), ("image",)])
def test_one_backward_pass_gives_each_value_function_its_own_gradient(algo, trainee_keys):
    """The expert's minibatch loss and V_psi(b)'s are backpropagated together: each policy's gradient is exactly
    the one its own loss alone gives (they share no parameters)."""
    env = make_vec_env(
        "a2d_envs/TigerDoor-v0", n_envs=2, seed=0, env_kwargs={"observation_keys": ("state", "compact", "image")}
    )
    model = algo("MultiInputPolicy", env, seed=0, **{**SMALL[algo], "trainee_keys": trainee_keys})
    fresh_rollout(model)
    batch = next(model.rollout_buffer.get(32))
    model.policy.set_training_mode(True)

    def expert_loss():
        values = model.expert.predict_values(model.policy.expert_observation(batch.observations)).flatten()
        return th.nn.functional.mse_loss(batch.returns, values)

    def gradients(policy):
        return [None if param.grad is None else param.grad.clone() for param in policy.parameters()]

    model.expert.optimizer.zero_grad()
    expert_loss().backward()
    expert_alone = gradients(model.expert)
    model.trainee.optimizer.zero_grad()
    model.trainee_value_fit.loss(batch).backward()
    trainee_alone = gradients(model.trainee)

    trainee_value_loss = model.trainee_value_fit.backward_with(expert_loss(), batch)
    assert trainee_value_loss is not None and trainee_value_loss.item() > 0
    for alone, together in ((expert_alone, gradients(model.expert)), (trainee_alone, gradients(model.trainee))):
        assert sum(grad is not None for grad in together) > 0
        for grad_alone, grad_together in zip(alone, together):
            assert (grad_alone is None) == (grad_together is None)
            if grad_alone is not None:
                assert th.equal(grad_alone, grad_together)


@pytest.mark.parametrize("use_q, trains_extractor", [(False, False), (True, False), (False, True)])
def test_value_fit_samples_are_gets_minibatches(use_q, trains_extractor):
    """The value fit's sampler shuffles as get() does, from the same generator, and yields the same tensors of the
    fields it keeps; it converts only the keys the value functions read (the trainee's only where they need them)."""
    env = make_vec_env(
        "a2d_envs/TigerDoor-v0", n_envs=2, seed=0, env_kwargs={"observation_keys": ("state", "compact", "image")}
    )
    model = A2DTRPO(
        "MultiInputPolicy",
        env,
        seed=0,
        use_q=use_q,
        trainee_value_trains_extractor=trains_extractor,
        expert_reads_trainee_keys=False,
        **{**SMALL[A2DTRPO], "trainee_keys": ("image",)},
    )
    fresh_rollout(model)
    keys = model.trainee_value_fit.keys()
    assert keys == (["state", "image"] if use_q or trains_extractor else ["state"])
    np.random.seed(3)
    full = list(model.rollout_buffer.get(24))
    np.random.seed(3)
    narrow = list(model.rollout_buffer.get_value_fit_samples(24, keys))
    assert len(narrow) == len(full) > 1
    for samples, batch in zip(full, narrow):
        assert sorted(batch.observations) == sorted(keys)
        for key in keys:
            assert th.equal(batch.observations[key], samples.observations[key])
        for field in ("actions", "returns", "trainee_features"):
            assert th.equal(getattr(batch, field), getattr(samples, field))
        assert th.equal(model.trainee_value_fit.loss(batch), model.trainee_value_fit.loss(samples))


def test_gradient_clipping_is_sb3s():
    """The foreach clipping gives the numbers of torch's default clip_grad_norm_ (SB3's), bit for bit, on gradients
    above and below the bound and with parameters that have none."""
    model = A2D("MultiInputPolicy", tiger_door(), seed=0, max_grad_norm=0.5, **COMPACT)
    params = list(model.expert.parameters())

    def set_gradients(scale):
        generator = th.Generator().manual_seed(0)
        for index, param in enumerate(params):
            param.grad = None if index % 3 == 2 else th.randn(param.shape, generator=generator) * scale

    for scale in (10.0, 1e-3):
        set_gradients(scale)
        th.nn.utils.clip_grad_norm_(params, 0.5, foreach=False)
        by_torch = [None if param.grad is None else param.grad.clone() for param in params]
        set_gradients(scale)
        model._clip_gradients(params)
        for param, expected in zip(params, by_torch):
            assert (param.grad is None) == (expected is None)
            if expected is not None:
                assert th.equal(param.grad, expected)
        norm = th.linalg.vector_norm(th.stack([param.grad.norm() for param in params if param.grad is not None]))
        if scale > 1:
            assert norm.item() == pytest.approx(0.5, rel=1e-4)  # clipped to the bound
        else:
            assert norm.item() < 0.5  # left as it was


def test_gradient_clipping_of_mixed_dtypes_is_torchs():
    """Gradients of several dtypes take torch's own clip_grad_norm_, which groups them: the same numbers."""
    model = A2D("MultiInputPolicy", tiger_door(), seed=0, max_grad_norm=0.5, **COMPACT)
    generator = th.Generator().manual_seed(0)
    values = [th.randn(5, generator=generator), th.randn(3, generator=generator).double()]

    def parameters():
        params = [th.nn.Parameter(value.clone()) for value in values]
        for param in params:
            param.grad = param.detach() * 10.0
        return params

    by_torch, ours = parameters(), parameters()
    th.nn.utils.clip_grad_norm_(by_torch, 0.5)
    model._clip_gradients(ours)
    for expected, param in zip(by_torch, ours):
        assert param.grad.dtype == expected.grad.dtype and th.equal(param.grad, expected.grad)
    assert th.linalg.vector_norm(th.stack([p.grad.norm().float() for p in ours])).item() == pytest.approx(0.5, 1e-4)


@ALGOS
def test_ail_mode_with_frozen_expert(tmp_path, algo):
    # The teacher's file is read whichever expert update saved it
    teacher = algo("MultiInputPolicy", tiger_door(), beta=1.0, beta_decay=1.0, seed=0, **SMALL[algo])
    teacher.learn(128)
    teacher.save(tmp_path / "teacher.zip")
    for expert in (teacher.expert, str(tmp_path / "teacher.zip")):
        model = A2D(
            "MultiInputPolicy", tiger_door(), train_expert=False, expert=expert, imitation_epochs=5, seed=0, **COMPACT
        )
        expert_state = {k: v.clone() for k, v in model.expert.state_dict().items()}
        for key, value in teacher.expert.state_dict().items():
            th.testing.assert_close(value, expert_state[key])
        divergences = []
        for _ in range(4):
            model.learn(64, reset_num_timesteps=False)
            divergences.append(model.divergence)
        # beta = 1 in the first iteration only; the expert never moves; the trainee approaches it
        assert model.beta == 0.0
        for key, value in model.expert.state_dict().items():
            th.testing.assert_close(value, expert_state[key])
        assert divergences[-1] < divergences[0]


def test_expert_from_saved_ppo(tmp_path):
    env = gym.wrappers.FilterObservation(tiger_door(), ["state"])
    ppo = PPO("MultiInputPolicy", env, n_steps=64, batch_size=32, seed=0)
    ppo.save(tmp_path / "ppo.zip")
    model = A2D("MultiInputPolicy", tiger_door(), train_expert=False, expert=str(tmp_path / "ppo.zip"), **COMPACT)
    for key, value in ppo.policy.state_dict().items():
        th.testing.assert_close(value, model.expert.state_dict()[key])


# ----- bad input -----


def test_bad_input():
    env = tiger_door()
    with pytest.raises(ValueError, match="Dict observation space"):
        A2D("MultiInputPolicy", gym.make("CartPole-v1"))
    with pytest.raises(ValueError, match=r"available keys: \['compact', 'state'\]"):
        A2D("MultiInputPolicy", env, trainee_keys=("image",))
    with pytest.raises(ValueError, match="expert_keys"):
        A2D("MultiInputPolicy", env, expert_keys=("truth",), trainee_keys=("compact",))
    with pytest.raises(ValueError, match="privileged"):
        A2D("MultiInputPolicy", env, trainee_keys=("compact", "state"))
    with pytest.raises(ValueError, match="Discrete and Box"):
        A2D("MultiInputPolicy", TargetReachEnv("multidiscrete"), trainee_keys=("obs",))
    for beta in (1.5, -0.1):
        with pytest.raises(ValueError, match=f"beta={beta} is not accepted; pass a number in \\[0.0, 1.0\\]"):
            A2D("MultiInputPolicy", env, beta=beta, **COMPACT)
    with pytest.raises(ValueError, match="beta_decay"):
        A2D("MultiInputPolicy", env, beta_decay=1.2, **COMPACT)
    with pytest.raises(ValueError, match="gSDE"):
        A2D("MultiInputPolicy", env, use_sde=True, **COMPACT)
    with pytest.raises(ValueError, match="'lin_<value>'"):
        A2D("MultiInputPolicy", env, ent_coef="exp_0.1", **COMPACT)
    with pytest.raises(ValueError, match=r"expert_divergence_coef=-1\.0 is not accepted"):
        A2D("MultiInputPolicy", env, expert_divergence_coef=-1.0, **COMPACT)
    for bad in ("auto_x", "automatic", "auto_0", "auto_100"):
        with pytest.raises(ValueError, match=r"'auto_<initial weight>' with an initial weight in \[0\.01, 10\.0\]"):
            A2D("MultiInputPolicy", env, expert_divergence_coef=bad, **COMPACT)
    assert A2D("MultiInputPolicy", env, expert_divergence_coef="auto_0.5", **COMPACT).divergence_coef == 0.5
    with pytest.raises(ValueError, match=r"target_divergence=0 is not accepted"):
        A2D("MultiInputPolicy", env, target_divergence=0, **COMPACT)
    with pytest.warns(UserWarning, match="batch_size=48 does not divide"):
        A2D("MultiInputPolicy", env, trainee_keys=("compact",), n_steps=64, batch_size=48)
    other = A2D(
        "MultiInputPolicy", gym.make("a2d_envs/FrozenLake-v0", observation_keys=("state", "compact")), **COMPACT
    )
    with pytest.raises(ValueError, match="does not match the space of the keys the expert reads"):
        A2D("MultiInputPolicy", env, train_expert=False, expert=other.expert, **COMPACT)
    model = A2D("MultiInputPolicy", env, **COMPACT)
    with pytest.raises(ValueError, match="missing from the observation"):
        model.predict({"state": env.observation_space["state"].sample()})
    scheduled = A2D("MultiInputPolicy", env, beta=lambda n: 2.0 if n > 0 else 1.0, **COMPACT)
    with pytest.raises(ValueError, match=r"beta schedule returned 2\.0"):
        scheduled.learn(64)


@pytest.mark.parametrize(
    "algo, name, value, fix",
    [
        (A2D, "cg_damping", 0.1, r"argument of A2DTRPO.*A2DTRPO\(\.\.\., cg_damping=\.\.\.\)"),
        (A2D, "n_critic_updates", 5, "argument of A2DTRPO"),
        (A2D, "line_search_max_iter", 5, "argument of A2DTRPO"),
        (A2D, "trust_region_kl", 0.01, r"A2DTRPO\(target_kl=\.\.\.\); A2D's target_kl is PPO's early stop"),
        (A2D, "expert_update", "trpo", "sb3_a2d.A2DTRPO"),
        (A2DTRPO, "n_epochs", 5, r"A2DTRPO\(\.\.\., n_critic_updates=\.\.\.\)"),
        (A2DTRPO, "clip_range", 0.2, "argument of A2D .*target_kl"),
        (A2DTRPO, "vf_coef", 0.5, "argument of A2D "),
        (A2DTRPO, "trust_region_kl", 0.01, r"A2DTRPO\(target_kl=\.\.\.\)"),
        (A2DTRPO, "expert_update", "ppo", "sb3_a2d.A2D "),
    ],
)
def test_each_class_refuses_the_others_arguments(algo, name, value, fix):
    with pytest.raises(TypeError, match=f"{algo.__name__} does not take {name}: .*{fix}"):
        algo("MultiInputPolicy", tiger_door(), **{name: value})


def test_trpo_bad_input():
    with pytest.raises(ValueError, match=r"target_kl=0\.0 is not accepted.*trust region"):
        A2DTRPO("MultiInputPolicy", tiger_door(), target_kl=0.0, **SMALL[A2DTRPO])


def test_divergence_is_measured_on_the_newest_rollout():
    """F(psi) after the projection is the mean KL over the observations of the latest rollout, not all of D."""
    model = A2D("MultiInputPolicy", tiger_door(), **COMPACT, seed=0)
    fresh_rollout(model)
    fresh_rollout(model)
    assert model.imitation_buffer.size() == 2 * model.n_steps
    storage = model.imitation_buffer.observations
    newest = {key: th.as_tensor(value[model.n_steps : 2 * model.n_steps]) for key, value in storage.items()}
    everything = {key: th.as_tensor(value[: 2 * model.n_steps]) for key, value in storage.items()}
    with th.no_grad():
        kl_newest, kl_all = (
            kl_divergence(model.policy.expert_distribution(obs), model.policy.trainee_distribution(obs)).mean().item()
            for obs in (newest, everything)
        )
    assert model.divergence_on_buffer() == pytest.approx(kl_newest, rel=1e-5)
    assert kl_newest != pytest.approx(kl_all, rel=1e-3)


@pytest.mark.parametrize("env_id", ["discrete", "box"])
def test_rollout_at_beta_zero_computes_the_experts_quantities_after_it(env_id):
    """At beta = 0 the expert's log probabilities and values are computed for the whole rollout after it, batched:
    they equal SB3's own evaluation of the expert on each step's observation and action."""
    env, keys = (tiger_door(), ("compact",)) if env_id == "discrete" else (TargetReachEnv("box"), ("obs",))
    model = A2D("MultiInputPolicy", env, **{**COMPACT, "trainee_keys": keys}, beta=0.0, seed=0)
    sharpen(model.expert)
    fresh_rollout(model)
    buffer = model.rollout_buffer
    expert_keys = model.policy.keys["expert"]
    for step in range(0, model.n_steps, 7):
        obs = {key: th.as_tensor(buffer.observations[key][step]) for key in expert_keys}
        actions = th.as_tensor(buffer.actions[step])
        actions = actions.squeeze(-1) if env_id == "discrete" else actions
        with th.no_grad():
            values, log_prob, _ = model.expert.evaluate_actions(obs, actions)
        np.testing.assert_allclose(buffer.expert_log_probs[step], log_prob.numpy(), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(buffer.expert_values[step], values.flatten().numpy(), rtol=1e-5, atol=1e-6)
    assert np.ptp(buffer.expert_log_probs) > 0 and np.ptp(buffer.expert_values) > 0  # not the placeholders
    # At beta = 0 the mixture is the trainee
    np.testing.assert_array_equal(buffer.log_probs, buffer.trainee_log_probs)
    np.testing.assert_array_equal(buffer.values, buffer.trainee_values)


def test_projection_reads_the_experts_labels_computed_once():
    """The labels computed once for the projection are the expert's labels of each minibatch, and F(psi) from them
    is F(psi) computed afresh."""
    model = A2D("MultiInputPolicy", tiger_door(), **COMPACT, seed=0)
    sharpen(model.expert)
    fresh_rollout(model)
    fresh_rollout(model)
    labels = model.expert_labels(batch_size=50)  # batches that do not divide D
    assert labels.shape == (model.imitation_buffer.size(), 4)
    for batch in model._imitation_batches(labels):
        with th.no_grad():
            expected = model.policy.expert_distribution(batch.observations).distribution.logits
        actual = th.log_softmax(batch.expert_params, dim=-1)
        assert th.allclose(actual, expected, atol=1e-6)
    assert model.divergence_on_buffer(expert_labels=labels) == pytest.approx(model.divergence_on_buffer(), rel=1e-6)
    # Labels are the expert's now: after the expert moves, those computed before are stale
    model.train()
    assert not th.allclose(model.expert_labels(), labels)


def test_kl_projection_reduces_divergence():
    """The projection step alone (expert frozen) drives F(psi) to ~0 on a fixed D when the trainee sees enough."""
    model = A2D(
        "MultiInputPolicy",
        tiger_door(),
        expert_keys=("compact",),
        trainee_keys=("state",),  # sees everything the expert sees: the projection can be exact
        privileged_keys=(),
        beta=1.0,
        imitation_learning_rate=3e-3,
        seed=0,
        n_steps=64,
        batch_size=32,
    )
    sharpen(model.expert)
    fresh_rollout(model)
    start = model.divergence_on_buffer()
    for _ in range(50):
        model.project_trainee()
    assert start > 0.5 and model.divergence < 0.05 * start
    obs = next(model.imitation_buffer.get(None))
    with th.no_grad():
        kl = kl_divergence(model.policy.expert_distribution(obs), model.policy.trainee_distribution(obs)).mean().item()
    assert kl == pytest.approx(model.divergence, rel=1e-5)


# ----- evaluation callback -----


def test_eval_callback_logs_both_and_warns(tmp_path):
    from sb3_a2d import A2DEvalCallback

    model = A2D("MultiInputPolicy", tiger_door(), seed=0, **COMPACT)
    eval_env = make_vec_env(tiger_door, n_envs=2, seed=5)
    callback = A2DEvalCallback(
        eval_env,
        n_eval_episodes=4,
        eval_freq=64,
        divergence_threshold=-1.0,  # every evaluation counts as suspicious
        return_gap_threshold=-1e9,
        patience=2,
        best_model_save_path=str(tmp_path),
        verbose=0,
    )
    with pytest.warns(UserWarning, match="use_q=True or a lower gae_lambda"):
        model.learn(3 * 64, callback=callback)
    # the first evaluation comes before any projection (F(psi) is still NaN), so it does not count
    assert callback.suspicious_evaluations == 2 and callback.warned
    assert np.isfinite(callback.last_expert_return) and np.isfinite(callback.last_mean_reward)
    assert callback.deterministic is False
    assert (tmp_path / "best_model.zip").exists()
    quiet = A2DEvalCallback(eval_env, n_eval_episodes=2, eval_freq=64, divergence_threshold=1e9, verbose=0)
    model.learn(2 * 64, callback=quiet)
    assert quiet.suspicious_evaluations == 0 and not quiet.warned


def test_eval_callback_records_before_dump(tmp_path):
    from stable_baselines3.common.logger import configure

    from sb3_a2d import A2DEvalCallback

    model = A2D("MultiInputPolicy", tiger_door(), seed=0, **COMPACT)
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = A2DEvalCallback(make_vec_env(tiger_door, n_envs=1, seed=5), n_eval_episodes=3, eval_freq=64, verbose=0)
    model.learn(2 * 64, callback=callback)
    import pandas as pd

    log = pd.read_csv(tmp_path / "progress.csv")
    rows = log.dropna(subset=["eval/expert_return"])
    assert len(rows) == 2
    np.testing.assert_allclose(rows["eval/trainee_return"], rows["eval/mean_reward"], rtol=1e-6)
    # each row's gap is that evaluation's own: expert minus trainee of the same row
    assert rows["eval/return_gap"].notna().all()
    np.testing.assert_allclose(
        rows["eval/return_gap"], rows["eval/expert_return"] - rows["eval/mean_reward"], rtol=1e-5, atol=1e-6
    )


def test_policy_kwargs_shared_and_per_policy():
    model = A2D(
        "MultiInputPolicy",
        tiger_door(),
        policy_kwargs=dict(
            net_arch=[32],
            expert_kwargs=dict(activation_fn="torch.nn.ReLU"),  # dotted paths, as rl-zoo YAML files give them
            trainee_kwargs=dict(net_arch=[16, 16]),
        ),
        **COMPACT,
    )
    assert model.expert.activation_fn is th.nn.ReLU and model.trainee.activation_fn is th.nn.Tanh
    assert [
        layer.out_features for layer in model.expert.mlp_extractor.policy_net if hasattr(layer, "out_features")
    ] == [32]
    assert [
        layer.out_features for layer in model.trainee.mlp_extractor.policy_net if hasattr(layer, "out_features")
    ] == [
        16,
        16,
    ]
    with pytest.raises(ValueError, match="dotted path"):
        A2D("MultiInputPolicy", tiger_door(), policy_kwargs=dict(activation_fn="ReLU"), **COMPACT)


@ALGOS
def test_default_adam_is_fused_with_sb3s_eps(tmp_path, algo):
    model = algo("MultiInputPolicy", tiger_door(), seed=0, **SMALL[algo])
    optimizers = [model.expert.optimizer, model.trainee.optimizer, model.imitation_optimizer]
    for optimizer in optimizers:
        assert isinstance(optimizer, th.optim.Adam)
        assert [(group["eps"], group["fused"]) for group in optimizer.param_groups] == [(1e-5, True)]
    # The fused kernel changes rounding, not the update: a step of SB3's unfused Adam on the same gradients lands
    # on the same parameters
    unfused = algo(
        "MultiInputPolicy", tiger_door(), seed=0, policy_kwargs=dict(optimizer_kwargs=dict(eps=1e-5)), **SMALL[algo]
    )
    assert not unfused.trainee.optimizer.param_groups[0]["fused"]
    unfused.policy.load_state_dict(model.policy.state_dict())
    before = [param.detach().clone() for param in model.trainee.parameters()]
    generator = th.Generator().manual_seed(0)
    for _ in range(3):
        for fused_param, param in zip(model.trainee.parameters(), unfused.trainee.parameters()):
            fused_param.grad = th.randn(param.shape, generator=generator)
            param.grad = fused_param.grad.clone()
        model.trainee.optimizer.step()
        unfused.trainee.optimizer.step()
    moved = [
        (fused_param, param) for fused_param, param in zip(model.trainee.parameters(), unfused.trainee.parameters())
    ]
    assert all(th.allclose(fused_param, param, rtol=0, atol=1e-6) for fused_param, param in moved)
    assert all(not th.allclose(fused_param, start) for (fused_param, _), start in zip(moved, before))  # they moved
    model.learn(model.n_steps)
    model.save(tmp_path / "model.zip")
    loaded = algo.load(tmp_path / "model.zip")
    assert loaded.trainee.optimizer.param_groups[0]["fused"] and loaded.imitation_optimizer.param_groups[0]["fused"]
    # Other optimizers are left as given
    sgd = algo("MultiInputPolicy", tiger_door(), policy_kwargs=dict(optimizer_class=th.optim.SGD), **SMALL[algo])
    assert isinstance(sgd.trainee.optimizer, th.optim.SGD) and not sgd.trainee.optimizer.defaults["fused"]


# ----- the expert's trust region around the trainee (expert_trust_region) -----

#: Five samples of a 4-action space: the probability of the action taken (action 0) under the expert now (theta),
#: the trainee at the rollout (psi), the expert at the rollout (theta_old) and the mixture (beta), and the advantage
#: (not normalized). w = theta_old / beta. With delta = 0.1 and epsilon = 0.2:
#:
#: =====  ===  =========  ====  ==  ===  ====  ====================================  =====================  ====
#: theta  psi  theta_old  beta  A   w    r     clip(theta/psi, .9, 1.1) psi/theta_old  min(w A r, w A rho)     mask
#: =====  ===  =========  ====  ==  ===  ====  ====================================  =====================  ====
#: 0.52   0.5  0.5        0.5   +1  1    1.04  1.04                                  min(1.04, 1.04) = 1.04  0
#: 0.58   0.5  0.5        0.25  +1  2    1.16  1.1                                   min(2.32, 2.2) = 2.2    1
#: 0.58   0.5  0.5        0.5   -1  1    1.16  1.1                                   min(-1.16, -1.1) = -1.16 1
#: 0.3    0.4  0.3        0.6   +2  0.5  1.0   0.9 x 4/3 = 1.2                       min(1.0, 1.2) = 1.0     1
#: 0.2    0.4  0.2        0.2   -1  1    1.0   0.9 x 2 = 1.8 -> 1.2                  min(-1.0, -1.2) = -1.2  1
#: =====  ===  =========  ====  ==  ===  ====  ====================================  =====================  ====
#:
#: The surrogate is -(1.04 + 2.2 - 1.16 + 1.0 - 1.2) / 5 = -0.376; PPO's single clip gives
#: -(1.04 + 2.32 - 1.16 + 1.0 - 1.0) / 5 = -0.44. Samples 2 and 5 are where the trust region binds the way the
#: advantage pushes (the expert away from the trainee): their terms are constant in theta.
TR_THETA = [0.52, 0.58, 0.58, 0.3, 0.2]
TR_PSI = [0.5, 0.5, 0.5, 0.4, 0.4]
TR_THETA_OLD = [0.5, 0.5, 0.5, 0.3, 0.2]
TR_BETA = [0.5, 0.25, 0.5, 0.6, 0.2]
TR_ADVANTAGES = [1.0, 1.0, -1.0, 2.0, -1.0]
TR_SURROGATE = -0.376
TR_PPO_SURROGATE = -0.44
TR_MASK = [0.0, 1.0, 1.0, 1.0, 1.0]
#: d min(w A r, w A rho) / d log theta per sample: w A r where the r term is the minimum, 0 where the constant is
TR_SLOPE = [1.04, 0.0, -1.16, 1.0, 0.0]


def _action_0_distributions(taken: list[float]) -> np.ndarray:
    """4-action distributions whose action 0 has the given probabilities, the rest spread unevenly."""
    rest = np.array([0.5, 0.3, 0.2])
    return np.array([[p, *((1 - p) * rest)] for p in taken])


def _trust_region_batch(model):
    """The table's samples as a rollout batch of ``model`` (TigerDoor's observations: they are not read) and the
    expert's logits now, differentiable."""
    from sb3_a2d.common.asymmetric.type_aliases import A2DRolloutBufferSamples

    fresh_rollout(model)
    real = next(model.rollout_buffer.get(batch_size=5))
    log = lambda values: th.log(th.tensor(values, dtype=th.float32))  # noqa: E731
    trainee = _action_0_distributions(TR_PSI)
    batch = A2DRolloutBufferSamples(
        observations=real.observations,
        actions=th.zeros((5, 1)),
        old_values=th.zeros(5),
        old_log_prob=log(TR_BETA),
        advantages=th.tensor(TR_ADVANTAGES),
        returns=th.zeros(5),
        expert_log_prob=log(TR_THETA_OLD),
        trainee_log_prob=log(TR_PSI),
        expert_values=th.zeros(5),
        trainee_values=th.zeros(5),
        trainee_distribution_params=th.tensor(np.log(trainee), dtype=th.float32),
        trainee_features=real.trainee_features,
    )
    logits = th.tensor(np.log(_action_0_distributions(TR_THETA)), dtype=th.float32, requires_grad=True)
    return batch, logits


def _trust_region_model(**kwargs):
    return A2D(
        "MultiInputPolicy",
        tiger_door(),
        normalize_advantage=False,
        max_importance_weight=None,
        expert_trust_region=0.1,
        seed=0,
        **{**COMPACT, **kwargs},
    )


def test_expert_trust_region_loss_by_hand():
    """With expert_trust_region=delta the surrogate is GPO-Clip's doubly clipped one on the expert/trainee ratio,
    times the importance weights, and the backtracking term is the mean KL(expert || trainee) on the samples
    outside the region: the table's values, worked out by hand."""
    model = _trust_region_model()
    batch, logits = _trust_region_batch(model)
    distribution = model.expert.action_dist.proba_distribution(action_logits=logits)
    log_prob = distribution.log_prob(model._actions(batch))
    np.testing.assert_allclose(
        model.importance_weights(batch).numpy(), np.array(TR_THETA_OLD) / np.array(TR_BETA), rtol=1e-6
    )
    loss, ratio = model.expert_policy_loss(batch, log_prob)
    assert loss.item() == pytest.approx(TR_SURROGATE, abs=1e-5)
    np.testing.assert_allclose(ratio.detach().numpy(), np.array(TR_THETA) / np.array(TR_THETA_OLD), rtol=1e-5)
    # The surrogate's gradient in the expert's logits, sample by sample: -(slope / n) (one_hot(a) - theta)
    (grad,) = th.autograd.grad(loss, logits, retain_graph=True)
    theta = _action_0_distributions(TR_THETA)
    expected = -(np.array(TR_SLOPE)[:, None] / 5) * (np.eye(4)[[0] * 5] - theta)
    np.testing.assert_allclose(grad.numpy(), expected, atol=1e-6)

    backtrack, fraction = model.trust_region_backtrack(batch, distribution, log_prob, 0.1)
    psi = _action_0_distributions(TR_PSI)
    divergence = np.sum(theta * np.log(theta / psi), axis=1)
    assert backtrack.item() == pytest.approx(np.mean(np.array(TR_MASK) * divergence), rel=1e-4)
    assert fraction.item() == pytest.approx(0.8)
    # The backtracking term moves the expert only, towards the trainee: its gradient is the masked KL's
    (grad,) = th.autograd.grad(backtrack, logits)
    assert np.abs(grad.numpy()[0]).max() == 0.0  # sample 1 is inside the region
    assert np.abs(grad.numpy()[1:]).min() > 0.0

    # Without the trust region the same batch gives PPO's single clip
    model.expert_trust_region = None
    loss, _ = model.expert_policy_loss(batch, log_prob)
    assert loss.item() == pytest.approx(TR_PPO_SURROGATE, abs=1e-5)


def _paper_expert_policy_loss(model, batch, log_prob):
    """A2D's expert loss as it was before expert_trust_region: -min(w A r, w A clip(r, 1 - eps, 1 + eps))."""
    weighted_advantages = model.weighted_advantages(batch)
    ratio = th.exp(log_prob - batch.expert_log_prob)
    clip_range = model.clip_range(model._current_progress_remaining)
    surrogate = th.min(
        weighted_advantages * ratio, weighted_advantages * th.clamp(ratio, 1 - clip_range, 1 + clip_range)
    )
    return -surrogate.mean(), ratio


def test_no_expert_trust_region_leaves_the_update_as_it_was(monkeypatch):
    """expert_trust_region=None (the default) is the update without the trust region, bit for bit: the same
    parameters after learning as with the loss written as it was, and no backtracking logged."""

    def learned(paper: bool):
        model = A2D("MultiInputPolicy", tiger_door(), beta=0.5, seed=0, **COMPACT)
        assert model.expert_trust_region is None
        if paper:
            monkeypatch.setattr(model, "expert_policy_loss", lambda b, lp: _paper_expert_policy_loss(model, b, lp))
        model.learn(3 * COMPACT["n_steps"])
        assert "train/trust_region_backtrack_fraction" not in model.logger.name_to_value
        return model.policy.state_dict()

    ours, paper = learned(False), learned(True)
    for name, value in ours.items():
        assert th.equal(value, paper[name]), name


def test_expert_trust_region_changes_the_update_and_logs_its_fraction():
    """With an expert that disagrees with the trainee (sharpened), the trust region binds: the update differs and
    the fraction of samples outside the region is logged."""

    def learned(**kwargs):
        model = A2D("MultiInputPolicy", tiger_door(), beta=0.5, seed=0, **COMPACT, **kwargs)
        sharpen(model.expert)
        model.learn(3 * COMPACT["n_steps"])
        return model

    with_region = learned(expert_trust_region=0.1)
    fraction = with_region.logger.name_to_value["train/trust_region_backtrack_fraction"]
    assert 0.05 < fraction <= 1.0
    without = learned()
    assert any(
        not th.equal(value, without.policy.state_dict()[name])
        for name, value in with_region.policy.state_dict().items()
    )


@pytest.mark.parametrize("value", [0.0, -0.1, "0.1"])
def test_expert_trust_region_bad_values(value):
    with pytest.raises((ValueError, TypeError), match=rf"expert_trust_region={value!r} is not accepted"):
        A2D("MultiInputPolicy", tiger_door(), expert_trust_region=value, **COMPACT)


def test_gpo_refuses_expert_trust_region():
    """GPO replaces A2D's expert update (it has its own trust region, inner_clip_range): the argument would be
    ignored, so it is refused."""
    from sb3_a2d import GPO

    with pytest.raises(TypeError, match=r"GPO does not take expert_trust_region: .*inner_clip_range"):
        GPO("MultiInputPolicy", tiger_door(), expert_trust_region=0.1, trainee_keys=("compact",), n_steps=64)
