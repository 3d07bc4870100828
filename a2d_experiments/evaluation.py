"""Fast, batched evaluation of a policy's episode returns, as the paper measures them (stochastic policy, a fixed
budget of interactions): the evaluation loop (:func:`evaluate_returns`), one evaluation row of a model
(:func:`evaluate_model`, what every ``progress.csv`` row holds) and a run's final evaluation
(:func:`final_evaluation`, the ``final_*`` keys of its ``result.json``)."""

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import torch as th
from stable_baselines3.common.vec_env import VecEnv, sync_envs_normalization

if TYPE_CHECKING:
    from a2d_experiments.planning import RunSpec

#: SB3's ``predict(observation, state, episode_start, deterministic) -> (actions, state)`` on a batch of VecEnv
#: observations (``model.predict``, ``policy.predict``): a recurrent policy gets its state back and the episode
#: starts, a feed-forward one ignores them
Predict = Callable[[dict, Any, np.ndarray, bool], tuple[np.ndarray, Any]]


@dataclass
class EvaluationResult:
    """Returns of the episodes completed during one evaluation.

    :param returns: Undiscounted return of each completed episode
    :param interactions: Env steps taken (unfinished episodes included)
    """

    returns: np.ndarray
    interactions: int

    @property
    def mean(self) -> float:
        return float(np.mean(self.returns)) if len(self.returns) else float("nan")

    @property
    def standard_error(self) -> float:
        if len(self.returns) < 2:
            return float("nan")
        return float(np.std(self.returns, ddof=1) / np.sqrt(len(self.returns)))


def evaluate_returns(
    predict: Predict,
    env: VecEnv,
    deterministic: bool = False,
    max_episodes: int = 500,
    max_interactions: int | None = 2000,
    balanced: bool = False,
) -> EvaluationResult:
    """Run ``predict`` in ``env`` until ``max_episodes`` episodes have ended or ``max_interactions`` env steps
    have been taken, whichever comes first; only completed episodes are counted.

    Counting the first episodes to end favours short ones (the paper's protocol does so, with a budget of
    interactions). With ``balanced``, every env of ``env`` instead contributes its first
    ``ceil(max_episodes / env.num_envs)`` episodes, so that the returns are those of whole, independent episodes
    whatever their length; the result then holds that many episodes per env (up to ``num_envs - 1`` more than
    ``max_episodes``).

    The env is reset first, so consecutive evaluations on one seeded env see fresh episodes. A policy that never
    ends an episode within ``max_interactions`` yields no returns: the env's own time limit bounds every episode.

    Stable-Baselines3's ``evaluate_policy`` is not used: it has no budget of interactions, splits the episodes
    among the envs otherwise than ``balanced`` and reads Monitor's returns where the env has one, so its numbers
    differ from those of the committed runs, which this loop makes.

    :param predict: The policy's ``predict``, with SB3's signature (e.g. ``model.predict``); its state (a recurrent
        policy's) is carried from step to step and reset where an episode starts
    :param env: The evaluation VecEnv (its episodes must be bounded by a time limit)
    :param deterministic: Whether the policy acts deterministically
    :param max_episodes: Episodes after which to stop
    :param max_interactions: Env steps after which to stop (``None``: no limit, wait for ``max_episodes``)
    :param balanced: Whether every env contributes the same number of episodes
    :return: the completed episodes' returns and the steps taken
    """
    if max_episodes < 1:
        raise ValueError(f"max_episodes must be at least 1, got {max_episodes}")
    quota = -(-max_episodes // env.num_envs) if balanced else max_episodes
    wanted = quota * env.num_envs if balanced else max_episodes
    observation = env.reset()
    state, episode_starts = None, np.ones(env.num_envs, dtype=bool)
    running = np.zeros(env.num_envs)
    counts = np.zeros(env.num_envs, dtype=int)
    returns: list[float] = []
    interactions = 0
    while len(returns) < wanted and (max_interactions is None or interactions < max_interactions):
        actions, state = predict(observation, state, episode_starts, deterministic)
        observation, rewards, dones, _ = env.step(actions)
        episode_starts = dones
        interactions += env.num_envs
        running += rewards
        for index in np.flatnonzero(dones):
            if counts[index] < quota:
                returns.append(float(running[index]))
                counts[index] += 1
            running[index] = 0.0
    return EvaluationResult(np.asarray(returns[:wanted]), interactions)


def evaluate_model(
    model: Any, eval_env: VecEnv, max_episodes: int, max_interactions: int | None, balanced: bool = False
) -> dict[str, float]:
    """One evaluation row of a model: the deployed policy's stochastic and deterministic returns, and, for A2D,
    its expert's return, F(psi) and beta.

    An evaluation is a function of the model and its step count alone: ``eval_env`` is seeded, and the stochastic
    policies' actions drawn from a torch generator of the evaluation's own, with :func:`evaluation_seed`, and
    torch's global generator is left as it was. So training goes on exactly as without the evaluation, how often a
    run is evaluated changes neither its training nor its other evaluations, and the runs of other methods with
    the same seed are evaluated on the same episodes' starts at the same step count.

    :param model: An SB3 model (A2D's deployed policy is its trainee)
    :param eval_env: Evaluation VecEnv with the model's keys
    :param max_episodes: Episodes of the stochastic evaluation (the deterministic one takes at most 100)
    :param max_interactions: Env steps each evaluation stops after (``None``: no limit)
    :param balanced: See :func:`evaluate_returns`
    :return: ``trainee_return`` (stochastic), ``trainee_return_se``, ``trainee_episodes``,
        ``deterministic_return``, ``expert_return``, ``divergence``, ``beta`` (NaN where they do not apply)
    """
    if hasattr(model, "get_vec_normalize_env") and model.get_vec_normalize_env() is not None:
        sync_envs_normalization(model.get_env(), eval_env)
    seed = evaluation_seed(model.seed, model.num_timesteps)
    eval_env.seed(seed)
    # A model on a GPU samples its actions there: that device's generator is put back too
    device = th.device(model.device)
    with th.random.fork_rng(devices=[device.index or 0] if device.type == "cuda" else []):
        th.manual_seed(seed)
        return _evaluation_row(model, eval_env, max_episodes, max_interactions, balanced)


def evaluation_seed(seed: int | None, num_timesteps: int) -> int:
    """The seed of an evaluation of a model with ``seed`` after ``num_timesteps`` steps (of its env's episodes and of
    the generator of its actions): a function of both, so that each evaluation of a run, and the runs of other
    seeds, see other episodes."""
    return int(np.random.SeedSequence([0 if seed is None else seed, num_timesteps]).generate_state(1)[0])


def _evaluation_row(
    model: Any, eval_env: VecEnv, max_episodes: int, max_interactions: int | None, balanced: bool
) -> dict[str, float]:
    """:func:`evaluate_model`'s row, drawing from whatever generator is current."""
    from sb3_a2d import A2DAlgorithm

    trainee = model.predict
    stochastic = evaluate_returns(trainee, eval_env, False, max_episodes, max_interactions, balanced)
    deterministic = evaluate_returns(trainee, eval_env, True, min(100, max_episodes), max_interactions, balanced)
    row = {
        "trainee_return": stochastic.mean,
        "trainee_return_se": stochastic.standard_error,
        "trainee_episodes": len(stochastic.returns),
        "deterministic_return": deterministic.mean,
        "expert_return": float("nan"),
        "divergence": float("nan"),
        "beta": float("nan"),
    }
    if isinstance(model, A2DAlgorithm):
        row.update(
            expert_return=evaluate_returns(
                model.predict_expert, eval_env, False, max_episodes, max_interactions, balanced
            ).mean,
            divergence=model.divergence,
            beta=model.beta,
        )
    return row


def final_evaluation(
    spec: "RunSpec", model: Any, eval_env: Any, frame_stack: int | None = None
) -> tuple[dict[str, float], dict[str, Any]]:
    """The run's final scores (``final_*`` keys of ``result.json``) and, for the driving scenario, its metrics.

    :param frame_stack: The frames the run's envs stack (its zoo config's ``frame_stack``), for the driving
        scenario's own evaluation env
    :return: the final row (as :func:`a2d_experiments.evaluation.evaluate_model` gives it) and extra entries
    """
    from sb3_a2d import A2DAlgorithm

    family = spec.family
    if family.final_evaluation != "driving":
        return evaluate_model(model, eval_env, spec.final_eval_episodes, None, family.balanced_eval), {}
    from a2d_experiments.driving import evaluate_driving

    env_id = family.envs[spec.env].env_id
    keys, _ = family.method_settings(spec.method, spec.env)
    scores = {
        "deterministic": evaluate_driving(model.predict, env_id, keys, spec.final_eval_episodes, True, frame_stack),
        "stochastic": evaluate_driving(model.predict, env_id, keys, spec.final_eval_episodes, False, frame_stack),
    }
    row = {
        "trainee_return": scores["stochastic"]["return"],
        "trainee_return_se": float("nan"),
        "trainee_episodes": spec.final_eval_episodes,
        "deterministic_return": scores["deterministic"]["return"],
        "expert_return": float("nan"),
        "divergence": float("nan"),
        "beta": float("nan"),
    }
    if isinstance(model, A2DAlgorithm):
        scores["expert"] = evaluate_driving(
            model.predict_expert, env_id, keys, spec.final_eval_episodes, True, frame_stack
        )
        row.update(expert_return=scores["expert"]["return"], divergence=float(model.divergence), beta=float(model.beta))
    return row, {"driving": scores}
