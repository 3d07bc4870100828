"""Running one run: its model built from its resolved hyperparameters (:func:`build_model`), trained and evaluated
in its attempt folder ``seed_<n>.partial/`` (:class:`RunEvalCallback` writes a ``progress.csv`` row per
evaluation), and committed whole with its ``result.json`` (:func:`train`), all under the run's lock
(:func:`execute`, what a backend's worker calls).

The finished check is made again under the lock, so a run that another command finished after this one planned it
is never trained twice, and a finished run found damaged there is moved aside and trained again.
"""

import time
from dataclasses import asdict, dataclass, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from a2d_experiments import storage
from a2d_experiments.backends import report_progress
from a2d_experiments.evaluation import evaluate_model, final_evaluation
from a2d_experiments.experts import expert_ready, expert_statistics, remove_stale_expert, save_expert
from a2d_experiments.hyperparams import Resolved, resolve, takes_expert_policy
from a2d_experiments.normalisation import VecFrozenNormalize
from a2d_experiments.planning import RunSpec, default_budget
from a2d_experiments.provenance import jsonable, provenance

#: Evaluation envs of a run (seeded ``10_000 + seed``, apart from the training envs)
EVAL_N_ENVS = 16


class RunEvalCallback(BaseCallback):
    """Evaluates every ``eval_freq`` interactions and appends a row to the attempt's ``progress.csv``; an
    RL (MDP) run whose family needs it commits its expert once it has spent ``expert_budget`` interactions.

    :param spec: The run
    :param eval_env: Evaluation VecEnv with the method's keys
    :param offset: Interactions spent before this run started (the expert's, for AIL and Pre-Enc)
    :param partial: The attempt's folder
    :param expert_only: Stop once the expert is saved and write no progress (a finished run's expert is
        remade). The evaluations still run, as they draw from the same random streams as training: the
        expert is then the one the full run saved.
    """

    def __init__(self, spec: RunSpec, eval_env: Any, offset: int, partial: Path, expert_only: bool = False) -> None:
        super().__init__()
        self.spec = spec
        self.eval_env = eval_env
        self.offset = offset
        self.partial = partial
        self.expert_only = expert_only
        self.next_eval = 0
        self.reported = 0
        self.start = time.perf_counter()
        #: Seconds spent in evaluations so far, which ``train_wall_clock_s`` leaves out
        self.eval_seconds = 0.0
        self.expert_due = False
        # An expert with these settings is already committed (by an earlier attempt): it is kept as it is
        self.expert_saved = not spec.saves_expert or expert_ready(spec)
        #: The progress rows so far, rewritten whole (and atomically) at each evaluation
        self.rows: list[list[Any]] = []

    def _on_training_start(self) -> None:
        if not self.expert_only:
            self.write_progress()

    def write_progress(self) -> None:
        """Write the attempt's ``progress.csv``, atomically: a kill or a full disk leaves the former one."""
        storage.write_progress(self.partial / storage.PROGRESS_FILE, self.rows)

    def _on_step(self) -> bool:
        return not (self.expert_only and self.expert_saved)

    def _on_rollout_start(self) -> None:
        # Here the policy has been updated on every interaction counted so far (at rollout end it has not)
        self._save_expert_if_due()
        if self.num_timesteps >= self.next_eval:
            self.evaluate()

    def _on_rollout_end(self) -> None:
        self.report()
        if not self.expert_saved and self.num_timesteps >= self.spec.expert_interactions:
            # The update on these interactions comes after this call: save the expert at the next rollout start
            self.expert_due = True

    def _on_training_end(self) -> None:
        if not self.expert_saved and self.num_timesteps >= self.spec.expert_interactions:
            self.expert_due = True
        self._save_expert_if_due()
        if not self.expert_only:
            self.evaluate()

    def report(self) -> None:
        report_progress(str(self.spec.folder), self.num_timesteps - self.reported)
        self.reported = self.num_timesteps

    def _save_expert_if_due(self) -> None:
        if self.expert_due and not self.expert_saved:
            save_expert(self.spec, self.model, self.num_timesteps)
            self.expert_saved = True

    def evaluate(self) -> dict[str, float]:
        """One evaluation row: the stochastic policy as the paper reports it, plus diagnostics."""
        spec = self.spec
        started = time.perf_counter()
        row = evaluate_model(
            self.model, self.eval_env, spec.eval_episodes, spec.eval_interactions, spec.family.balanced_eval
        )
        now = time.perf_counter()
        self.eval_seconds += now - started
        row.update(
            interactions=self.offset + self.num_timesteps,
            own_interactions=self.num_timesteps,
            wall_clock_s=round(now - self.start, 2),
            # Training alone: the run's time so far without its evaluations (the expert's saving stays in)
            train_wall_clock_s=round(now - self.start - self.eval_seconds, 2),
        )
        if not self.expert_only:
            self.rows.append([row[column] for column in storage.PROGRESS_COLUMNS])
            self.write_progress()
        self.next_eval = self.num_timesteps + spec.eval_freq
        return row


def _relative(path: Path, out: str) -> str:
    try:
        return str(path.relative_to(out))
    except ValueError:
        return str(path)


def build_model(
    spec: RunSpec, resolved: Resolved, partial: Path
) -> tuple[Any, Any, int, dict[str, Any], dict[str, Any]]:
    """The run's model on its training env, built with ``{**resolved.hyperparams, **run_arguments}``.

    :param spec: The run
    :param resolved: Its hyperparameters (:func:`resolve`)
    :param partial: The attempt's folder (Pre-Enc writes its encoder there)
    :return: the model, its evaluation env, the interactions spent before it started, the arguments the run
        added to the entry's (the expert, Pre-Enc's frozen encoder), and what goes into the result besides (the
        driving clone's scores)
    """
    import rl_zoo3

    from sb3_a2d.zoo import register_zoo_algorithms

    register_zoo_algorithms()
    method = spec.method_spec
    config = resolved.config
    run_arguments: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    offset = 0
    statistics = None
    if method.needs_expert:
        record = storage.read_expert(spec.expert_folder)
        if record is None:
            raise RuntimeError(f"{spec.folder}: no RL (MDP) expert at {spec.expert_folder}")
        offset = record["interactions"]
        if takes_expert_policy(method):
            run_arguments["expert"] = str(spec.expert_folder / "expert.zip")
            statistics = expert_statistics(spec)
    env = config.make_vec_env(seed=spec.seed)
    eval_env = config.make_vec_env(n_envs=EVAL_N_ENVS, seed=10_000 + spec.seed, eval_env=True)
    if statistics is not None:
        # The expert's keys scaled as in its training, fixed; the run's own VecNormalize (inside) leaves them out
        env, eval_env = VecFrozenNormalize(env, statistics), VecFrozenNormalize(eval_env, statistics)
    if spec.method == "pre_enc":
        pretrained, samples = pretrain_encoder(spec, config, env, partial)
        offset += samples
        policy_kwargs = dict(resolved.hyperparams.get("policy_kwargs") or {})
        policy_kwargs.update(
            features_extractor_class="a2d_experiments.pre_enc.PretrainedStateEncoder",
            features_extractor_kwargs={
                "encoder_path": str(pretrained),
                "state_dim": env.observation_space["state"].shape[0],
            },
            critic_features_extractor_class="stable_baselines3.common.torch_layers.CombinedExtractor",
            critic_features_extractor_kwargs={},
        )
        run_arguments["policy_kwargs"] = policy_kwargs
    if method.expert == "privileged_driver":
        from a2d_experiments.cloning import clone_privileged_driver
        from a2d_experiments.driving import evaluate_driving

        start = time.perf_counter()
        expert, accuracy, samples = clone_privileged_driver(config.env_id, spec.seed)
        extra["expert_clone"] = {
            "accuracy": accuracy,
            "samples": samples,
            "seconds": round(time.perf_counter() - start, 1),
        }
        scores = evaluate_driving(
            expert.predict,
            config.env_id,
            ("state",),
            spec.final_eval_episodes,
            True,
        )
        extra.update({f"clone_{name}": value for name, value in scores.items()})
        run_arguments["expert"] = expert
    model = rl_zoo3.ALGOS[resolved.algo](
        env=env, seed=spec.seed, device=spec.device, verbose=0, **{**resolved.hyperparams, **run_arguments}
    )
    recorded = jsonable(run_arguments)
    if method.expert == "privileged_driver":
        recorded["expert"] = "PrivilegedDriver, behaviour-cloned (expert_clone)"
    elif "expert" in recorded:
        recorded["expert"] = _relative(Path(run_arguments["expert"]), spec.out)
    if "policy_kwargs" in run_arguments:
        # The encoder is committed with the run: its path, relative to the run folder
        recorded["policy_kwargs"]["features_extractor_kwargs"]["encoder_path"] = "encoder.pt"
    return model, eval_env, offset, recorded, extra


def pretrain_encoder(spec: RunSpec, config: Any, env: Any, partial: Path) -> tuple[Path, int]:
    """Pre-Enc's encoder, fitted on ``pretrain_samples`` interactions of the RL (MDP) expert; returns its file (in
    the attempt's folder) and the interactions those rollouts cost."""
    import torch as th
    from gymnasium import spaces
    from stable_baselines3 import PPO
    from stable_baselines3.common.preprocessing import is_image_space

    from a2d_experiments.pre_enc import collect_expert_data, pretrain_state_encoder

    expert = PPO.load(spec.expert_folder / "expert.zip", device=spec.device)

    def predict(observation: dict, deterministic: bool) -> np.ndarray:
        return expert.predict({"state": observation["state"]}, deterministic=deterministic)[0]

    image_keys = tuple(key for key, space in env.observation_space.spaces.items() if is_image_space(space))
    data_env = config.make_vec_env(n_envs=8, seed=20_000 + spec.seed, eval_env=True)
    images, states = collect_expert_data(predict, data_env, image_keys, spec.pretrain_samples)
    image_space = spaces.Dict({key: env.observation_space[key] for key in image_keys})
    encoder, error = pretrain_state_encoder(images, states, image_space, epochs=spec.pretrain_epochs, seed=spec.seed)
    path = partial / "encoder.pt"
    with storage.atomic_path(path) as temporary:
        th.save(encoder.state_dict(), temporary)
    storage.write_json(
        partial / "encoder.json", {"samples": spec.pretrain_samples, "epochs": spec.pretrain_epochs, "train_mse": error}
    )
    return path, spec.pretrain_samples


def train(spec: RunSpec, expert_only: bool = False) -> dict[str, Any]:
    """Train and evaluate one run in its attempt folder and commit it; call under the run's lock.

    :param spec: The run
    :param expert_only: Train an RL (MDP) run only until its expert is committed, and leave the run's results as
        they are (a finished run's expert, which is not committed with the results, is remade)
    :return: the run's result (``{"expert_interactions": ...}`` with ``expert_only``)
    """
    import torch as th

    from a2d_experiments.provenance import git_state

    th.set_num_threads(1)
    git_state()  # the commit of the code this process imported, before a later commit can move it
    started_at = datetime.now(timezone.utc).isoformat(timespec="seconds")
    start = time.perf_counter()
    if spec.budget is None:
        spec = replace(spec, budget=default_budget(spec.suite, spec.env))
    folder = spec.folder
    partial = storage.partial_folder(folder)
    storage.clear_attempt(folder)
    if spec.saves_expert:
        remove_stale_expert(spec)
    partial.mkdir(parents=True)
    resolved = resolve(spec.suite, spec.env, spec.method, spec.overrides)
    model, eval_env, offset, run_arguments, extra = build_model(spec, resolved, partial)
    callback = RunEvalCallback(spec, eval_env, offset, partial, expert_only=expert_only)
    # The full budget even when only the expert is wanted: the learning-rate schedule depends on it
    model.learn(spec.budget, callback=callback)
    if expert_only:
        storage.remove_tree(partial)
        return {"expert_interactions": storage.read_expert(spec.expert_folder)["interactions"]}
    final, scores = final_evaluation(spec, model, eval_env, resolved.config.frame_stack)
    result = {
        **{f"final_{key}": value for key, value in final.items()},
        "interactions": offset + model.num_timesteps,
        "own_interactions": model.num_timesteps,
        "offset": offset,
        "wall_clock_s": round(time.perf_counter() - start, 1),
        **extra,
        **scores,
        "spec": asdict(spec),
        **resolved.record(),
        "run_arguments": run_arguments,
        "provenance": {
            **provenance(spec.family.envs[spec.env].requires),
            "started_at": started_at,
            "finished_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        },
    }
    storage.commit_run(partial, folder, result)
    return result


@dataclass
class Outcome:
    """What became of one call of :func:`execute`.

    :param status: ``"trained"``, ``"expert"`` (a finished run's expert remade), ``"finished"`` (found committed
        under the lock: another command finished it), ``"busy"`` (another process holds it) or ``"no_expert"``
    :param folder: The run folder
    :param result: The run's result, when trained
    """

    status: str
    folder: str
    result: dict[str, Any] | None = None


def set_aside_if_damaged(spec: RunSpec) -> bool:
    """Move the finished run of ``spec`` aside (:func:`a2d_experiments.storage.set_aside`) if its files are
    damaged, printing what is wrong and where it went, so that it is trained again. Call under the run's lock.

    :return: whether it was damaged (and is now unfinished)
    """
    problems = spec.damage()
    if not problems:
        return False
    aside = storage.set_aside(spec.folder)
    print(
        f"{spec.folder} is damaged ({'; '.join(problems)}): moved it aside to {aside.name}, to train it again",
        flush=True,
    )
    return True


def execute(spec: RunSpec, expert_only: bool = False) -> Outcome:
    """Run ``spec`` unless another process holds it or has finished it: what a backend's worker calls.

    The finished check is made again under the run's lock, so a run that another command finished after this
    one planned it is never trained twice; a finished run found damaged there is moved aside and trained.

    :param spec: The run
    :param expert_only: See :func:`train`
    :return: what became of it
    """
    try:
        with storage.locked(spec.folder):
            if expert_only and expert_ready(spec):
                return Outcome("finished", str(spec.folder))
            if not expert_only and spec.finished and not set_aside_if_damaged(spec):
                return Outcome("finished", str(spec.folder))
            if spec.needs_expert and not expert_ready(spec):
                return Outcome("no_expert", str(spec.folder))
            result = train(spec, expert_only)
            return Outcome("expert" if expert_only else "trained", str(spec.folder), result)
    except storage.RunBusy:
        return Outcome("busy", str(spec.folder))


def run(spec: RunSpec, expert_only: bool = False) -> dict[str, Any]:
    """Train one run in this process (its lock held) and return its result.

    :raises RuntimeError: if another process holds the run, or the expert it starts from is missing
    """
    outcome = execute(spec, expert_only)
    if outcome.status == "busy":
        raise RuntimeError(
            f"{spec.folder} is being run by another process (another command on the same --out): "
            "wait for it, or give this command other seeds, methods or --out"
        )
    if outcome.status == "no_expert":
        raise RuntimeError(f"{spec.folder}: no RL (MDP) expert with this run's settings at {spec.expert_folder}")
    if outcome.result is None:
        return storage.read_result(spec.folder / storage.RESULT_FILE)
    return outcome.result
