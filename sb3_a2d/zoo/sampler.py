"""The A2D search spaces for rl-zoo3's ``--optimize`` (Optuna), in rl-zoo's sampler/converter convention.

The samplers draw Optuna parameters, the converter turns a trial's parameters (``trial.params``, also what
``--trial-id`` reloads from a storage) into constructor arguments of ``A2D`` or ``A2DTRPO``. Arguments not searched
keep the values of the YAML entry (rl-zoo updates the entry with the sampled values).
"""

from typing import Any

import optuna


def convert_a2d_params(sampled_params: dict[str, Any]) -> dict[str, Any]:
    """A2D constructor arguments from the parameters drawn by :func:`sample_a2d_params`.

    :param sampled_params: Optuna parameters (``trial.params``)
    :return: keyword arguments of :class:`sb3_a2d.A2D` (or, from :func:`sample_a2d_trpo_params`, of
        :class:`sb3_a2d.A2DTRPO`)
    """
    hyperparams = dict(sampled_params)
    if "one_minus_gae_lambda" in hyperparams:
        hyperparams["gae_lambda"] = 1.0 - hyperparams.pop("one_minus_gae_lambda")
    for name in ("n_steps", "imitation_buffer_size"):
        if f"{name}_pow" in hyperparams:
            hyperparams[name] = 2 ** hyperparams.pop(f"{name}_pow")
    return hyperparams


def sample_a2d_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Sample A2D hyperparameters: beta's decay, GAE lambda, the entropy bonus, the divergence that the adapted
    weight of the divergence term keeps the pair near (``target_divergence``), both learning rates, the imitation
    epochs and buffer size, and ``n_steps``.

    The ranges bracket the paper's gridworld settings (beta x 0.8 per iteration, lambda 0.9-0.95, 2 imitation
    epochs over a FIFO of 5000 observations, 2000 steps per iteration). ``n_steps`` is per env and a power of two,
    so that the default ``batch_size`` (64) divides ``n_steps * n_envs``.

    :param trial: The Optuna trial
    :param n_actions: Unused (rl-zoo's signature: the action dimension, for action noise)
    :param n_envs: Unused (rl-zoo's signature)
    :param additional_args: Unused (rl-zoo's signature: replay buffer details)
    :return: keyword arguments of :class:`sb3_a2d.A2D`
    """
    sampled_params = _sample_shared(trial)
    sampled_params["target_divergence"] = trial.suggest_float("target_divergence", 0.01, 0.3, log=True)
    return _sampled(trial, sampled_params)


def sample_a2d_trpo_params(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
    """Sample A2DTRPO hyperparameters: those of :func:`sample_a2d_params` but a fixed weight of the divergence term
    (``expert_divergence_coef``, the class's default being a fixed one) instead of ``target_divergence``, and the
    trust region ``target_kl`` (the range of rl-zoo's TRPO sampler).

    :param trial: The Optuna trial
    :param n_actions: Unused (rl-zoo's signature: the action dimension, for action noise)
    :param n_envs: Unused (rl-zoo's signature)
    :param additional_args: Unused (rl-zoo's signature: replay buffer details)
    :return: keyword arguments of :class:`sb3_a2d.A2DTRPO`
    """
    sampled_params = _sample_shared(trial)
    # 0, the paper's update, is excluded
    sampled_params["expert_divergence_coef"] = trial.suggest_float("expert_divergence_coef", 0.1, 10.0, log=True)
    sampled_params["target_kl"] = trial.suggest_float("target_kl", 1e-3, 0.1, log=True)
    return _sampled(trial, sampled_params)


def _sample_shared(trial: optuna.Trial) -> dict[str, Any]:
    """The parameters both A2D classes take, as Optuna draws them."""
    return {
        "beta_decay": trial.suggest_float("beta_decay", 0.5, 0.95),
        "one_minus_gae_lambda": trial.suggest_float("one_minus_gae_lambda", 0.01, 0.5, log=True),
        "ent_coef": trial.suggest_float("ent_coef", 1e-4, 0.05, log=True),
        "learning_rate": trial.suggest_float("learning_rate", 1e-4, 3e-3, log=True),
        "imitation_learning_rate": trial.suggest_float("imitation_learning_rate", 1e-4, 3e-3, log=True),
        "imitation_epochs": trial.suggest_int("imitation_epochs", 1, 8),
        # From 2**10 = 1024 to 2**14 = 16384 observations
        "imitation_buffer_size_pow": trial.suggest_int("imitation_buffer_size_pow", 10, 14),
        # From 2**7 = 128 to 2**11 = 2048 steps per env and iteration
        "n_steps_pow": trial.suggest_int("n_steps_pow", 7, 11),
    }


def _sampled(trial: optuna.Trial, sampled_params: dict[str, Any]) -> dict[str, Any]:
    """The constructor arguments of the drawn parameters, also recorded on the trial."""
    hyperparams = convert_a2d_params(sampled_params)
    # Show the values A2D receives next to Optuna's raw parameters (as rl-zoo's PPO sampler does)
    for name in ("gae_lambda", "n_steps", "imitation_buffer_size"):
        trial.set_user_attr(name, hyperparams[name])
    return hyperparams
