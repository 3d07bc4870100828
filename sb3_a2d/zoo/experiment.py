"""rl-zoo3's ``ExperimentManager``, adapted to A2D and the paper's gridworlds."""

import os
from typing import Any

from gymnasium import spaces
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.utils import ALGOS
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.vec_env import VecEnv

from sb3_a2d import A2DAlgorithm, A2DEvalCallback

#: Gymnasium entry points whose policies are evaluated stochastically (as rl-zoo does for MiniGrid and Atari):
#: partially observed optima can be stochastic policies, and the paper evaluates the stochastic trainee
STOCHASTIC_EVAL_ENTRY_POINTS = ("a2d_envs.gridworlds:",)

#: Episodes of the evaluation printed at the end of training (at least; more if ``--eval-episodes`` asks for more)
FINAL_EVAL_EPISODES = 100


def default_norm_obs_keys(observation_space: spaces.Dict) -> list[str]:
    """The keys ``VecNormalize`` normalises where an entry's ``normalize`` names none: every key but the images,
    which a CNN reads as ``uint8``."""
    return [key for key, space in observation_space.spaces.items() if not is_image_space(space)]


def evaluates_stochastically(env_id: str) -> bool:
    """Whether the zoo evaluates policies on ``env_id`` with stochastic actions (the gridworlds: yes)."""
    entry_point = ExperimentManager.entry_point(env_id)
    return any(entry_point.startswith(prefix) for prefix in STOCHASTIC_EVAL_ENTRY_POINTS)


class A2DExperimentManager(ExperimentManager):
    """rl-zoo3's ``ExperimentManager`` (same arguments) with five changes:

    - on the gridworlds, evaluation during training and the ``--optimize`` objective use stochastic actions;
    - for A2D models, the evaluation callback is :class:`sb3_a2d.A2DEvalCallback`: it also logs the expert's return
      (``eval/expert_return``, ``eval/return_gap``) and watches the biased-gradient diagnostics;
    - ``VecNormalize`` never normalises image keys: without ``norm_obs_keys``, only the non-image keys of a Dict
      observation are normalised, and naming an image key there is an error;
    - ``env_kwargs`` from the YAML entry also reach the evaluation env unless ``--eval-env-kwargs`` is given (rl-zoo3
      2.9.2 passes them only to the training env, so a YAML ``observation_keys`` would not reach evaluation);
    - after saving, it evaluates the final model (trainee and expert) and prints where the model and logs are.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        if evaluates_stochastically(self.env_name.gym_id):
            self.deterministic_eval = False

    def _preprocess_hyperparams(self, hyperparams: dict[str, Any]):  # type: ignore[override]
        processed = super()._preprocess_hyperparams(hyperparams)
        if self._eval_env_kwargs_args is None:
            self.eval_env_kwargs = self.env_kwargs
        return processed

    @property
    def is_a2d(self) -> bool:
        """Whether the algorithm is an A2D one (either expert update): then the trainee and the expert are both
        evaluated."""
        return issubclass(ALGOS[self.algo], A2DAlgorithm)

    def create_callbacks(self) -> None:
        super().create_callbacks()
        if not self.is_a2d:
            return
        for index, callback in enumerate(self.callbacks):
            if type(callback) is EvalCallback:
                # Same settings as rl-zoo's EvalCallback (log_path is stored with "evaluations" appended)
                self.callbacks[index] = A2DEvalCallback(
                    callback.eval_env,
                    callback_on_new_best=callback.callback_on_new_best,
                    n_eval_episodes=callback.n_eval_episodes,
                    eval_freq=callback.eval_freq,
                    log_path=self.save_path,
                    best_model_save_path=callback.best_model_save_path,
                    deterministic=callback.deterministic,
                )

    def _maybe_normalize(self, env: VecEnv, eval_env: bool) -> VecEnv:
        if self.normalize and isinstance(env.observation_space, spaces.Dict):
            image_keys = [key for key, space in env.observation_space.spaces.items() if is_image_space(space)]
            norm_obs_keys = self.normalize_kwargs.get("norm_obs_keys")
            if norm_obs_keys is None:
                self.normalize_kwargs["norm_obs_keys"] = default_norm_obs_keys(env.observation_space)
            elif any(key in image_keys for key in norm_obs_keys):
                raise ValueError(
                    f"normalize names the image key(s) {[key for key in norm_obs_keys if key in image_keys]} in "
                    f"norm_obs_keys={list(norm_obs_keys)}: VecNormalize would turn the images into floats that no CNN "
                    "reads. List only non-image keys in norm_obs_keys (leaving it out normalises all non-image keys)."
                )
        return super()._maybe_normalize(env, eval_env)

    def save_trained_model(self, model: BaseAlgorithm) -> None:
        super().save_trained_model(model)
        self.print_summary(model)

    def evaluate(self, model: BaseAlgorithm, n_eval_episodes: int) -> dict[str, tuple[float, float]]:
        """Mean and standard deviation of the return of the model's ``predict`` (for A2D: the trainee) and, for A2D,
        of the expert, on a fresh evaluation env, with the zoo's evaluation determinism.

        :param model: The trained model
        :param n_eval_episodes: Episodes for each policy
        :return: ``{"trainee": (mean, std), "expert": (mean, std)}`` (just ``"policy"`` if the model is not A2D)
        """
        eval_env = self.create_envs(self.n_eval_envs, eval_env=True)
        try:
            actors: dict[str, Any] = (
                {"trainee": model, "expert": model.expert_predictor()} if self.is_a2d else {"policy": model}
            )
            returns = {}
            for name, actor in actors.items():
                mean, std = evaluate_policy(
                    actor, eval_env, n_eval_episodes=n_eval_episodes, deterministic=self.deterministic_eval, warn=False
                )
                returns[name] = (float(mean), float(std))
        finally:
            eval_env.close()
        return returns

    def print_summary(self, model: BaseAlgorithm) -> None:
        """Evaluate the final model and print its returns and where the model and the logs are."""
        n_episodes = max(self.n_eval_episodes, FINAL_EVAL_EPISODES)
        mode = "deterministic" if self.deterministic_eval else "stochastic"
        returns = self.evaluate(model, n_episodes)
        model_path = f"{self.save_path}/{self.env_name}.zip"
        lines = [f"Final evaluation of {self.algo} on {self.env_name.gym_id} ({n_episodes} episodes, {mode} actions):"]
        for name, (mean, std) in returns.items():
            keys = getattr(model, f"{name}_keys", None)
            reads = f"  (reads {list(keys)})" if keys is not None else ""
            lines.append(f"  {name + ' return:':<16} {mean:8.2f} +/- {std:.2f}{reads}")
        lines.append(f"  {'model:':<16} {model_path}")
        best_model = os.path.join(self.save_path, "best_model.zip")
        if os.path.isfile(best_model):
            lines.append(f"  {'best model:':<16} {best_model}  (best evaluation during training)")
        if self.tensorboard_log is not None:
            lines.append(f"  {'TensorBoard:':<16} tensorboard --logdir {self.tensorboard_log}")
        evaluations = os.path.join(self.save_path, "evaluations.npz")
        if os.path.isfile(evaluations):
            lines.append(f"  {'evaluations:':<16} {evaluations}")
        exp_id = self.save_path.rstrip("/").rsplit("_", 1)[-1]
        exp_id_flag = f" --exp-id {exp_id}" if exp_id.isdigit() else ""
        lines.append(
            f"  {'replay:':<16} python -m sb3_a2d.enjoy --algo {self.algo} --env {self.env_name.gym_id} "
            f"-f {self.log_folder}{exp_id_flag} --no-render"
        )
        if self.is_a2d:
            kind = f"a {type(model.trainee).__name__}"
            lines.append(
                f"  {'deploy:':<16} {type(model).__name__}.load({model_path!r}).save_trainee('trainee')  # {kind} "
                "on the trainee's keys"
            )
        print("\n".join(lines))
