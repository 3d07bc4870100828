import warnings
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.vec_env import VecEnv


class A2DEvalCallback(EvalCallback):
    """``EvalCallback`` for A2D: evaluates the trainee (as ``EvalCallback`` does, saving the best trainee) and the
    expert, and watches the paper's two diagnostics of a biased expert gradient.

    Logs ``eval/trainee_return`` (also ``eval/mean_reward``), ``eval/expert_return`` and ``eval/return_gap``. When,
    for ``patience`` evaluations in a row, the divergence F(psi) stays above ``divergence_threshold`` while the
    expert outperforms the trainee by more than ``return_gap_threshold``, it warns: the expert exploits what the
    trainee cannot see, so try ``use_q=True`` or a lower ``gae_lambda`` (paper, appendix "Estimating the Q
    Function").

    Evaluation is stochastic by default: partially observed optima can be stochastic policies.

    :param eval_env: The environment used for evaluation (it must provide the expert's and the trainee's keys)
    :param n_eval_episodes: Episodes per evaluation, for each of trainee and expert
    :param eval_freq: Evaluate every ``eval_freq`` calls of the callback (steps of the vectorized env)
    :param deterministic: Whether to evaluate deterministic actions
    :param divergence_threshold: F(psi) (nats) above which the divergence counts as high
    :param return_gap_threshold: Expert-minus-trainee return (reward units) above which the gap counts as large
    :param patience: Consecutive suspicious evaluations before warning
    :param kwargs: Other ``EvalCallback`` arguments (``best_model_save_path``, ``log_path``,
        ``callback_on_new_best``...)
    """

    def __init__(
        self,
        eval_env: gym.Env | VecEnv,
        n_eval_episodes: int = 100,
        eval_freq: int = 10000,
        deterministic: bool = False,
        divergence_threshold: float = 0.1,
        return_gap_threshold: float = 1.0,
        patience: int = 5,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            eval_env,
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            deterministic=deterministic,
            **kwargs,
        )
        self.divergence_threshold = divergence_threshold
        self.return_gap_threshold = return_gap_threshold
        self.patience = patience
        self.last_expert_return = float("nan")
        self.suspicious_evaluations = 0
        self.warned = False

    def _log_success_callback(self, locals_: dict[str, Any], globals_: dict[str, Any]) -> None:
        super()._log_success_callback(locals_, globals_)
        # evaluate_policy calls this before it books a finished episode: book it the same way here and keep the
        # running mean (and the gap to the expert's return) recorded, so that they are in place when EvalCallback
        # dumps the logs
        i = locals_["i"]
        if locals_["dones"][i]:
            if locals_["is_monitor_wrapped"]:
                if "episode" in locals_["info"]:
                    self._trainee_returns.append(float(locals_["info"]["episode"]["r"]))
            else:
                self._trainee_returns.append(float(locals_["current_rewards"][i]))
            trainee_return = float(np.mean(self._trainee_returns))
            self.logger.record("eval/trainee_return", trainee_return)
            # The gap too, so that each dump shows the gap of its own evaluation, not the previous one's
            self.logger.record("eval/return_gap", self.last_expert_return - trainee_return)

    def _on_step(self) -> bool:
        evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
        if evaluating:
            expert_return, _ = evaluate_policy(
                self.model.expert_predictor(),  # type: ignore[attr-defined]
                self.eval_env,
                n_eval_episodes=self.n_eval_episodes,
                deterministic=self.deterministic,
                warn=self.warn,
            )
            self.last_expert_return = float(np.mean(expert_return))
            self.logger.record("eval/expert_return", self.last_expert_return)
            self._trainee_returns: list[float] = []
        continue_training = super()._on_step()
        if evaluating:
            self._check_diagnostics()
        return continue_training

    def _check_diagnostics(self) -> None:
        gap = self.last_expert_return - self.last_mean_reward
        divergence = float(getattr(self.model, "divergence", float("nan")))
        if divergence > self.divergence_threshold and gap > self.return_gap_threshold:
            self.suspicious_evaluations += 1
        else:
            self.suspicious_evaluations = 0
        if self.suspicious_evaluations >= self.patience and not self.warned:
            self.warned = True
            warnings.warn(
                f"For {self.patience} evaluations the policy divergence F(psi) = {divergence:.3f} stayed above "
                f"{self.divergence_threshold} while the expert ({self.last_expert_return:.2f}) outperformed the "
                f"trainee ({self.last_mean_reward:.2f}) by {gap:.2f}: the expert is exploiting information the trainee "
                "cannot see, a sign of a biased expert gradient. Try use_q=True or a lower gae_lambda (paper, appendix "
                "'Estimating the Q Function').",
                UserWarning,
                stacklevel=2,
            )
