"""Reproduce the paper's gridworld results (Figs. 3-5, appendix B): every method, resumable, in parallel.

    python -m sb3_a2d.experiments.gridworld --env TigerDoor FrozenLake --methods main --seeds 5 \\
        --budget 400000 --workers 2 --out results/gridworld
    python -m sb3_a2d.experiments.gridworld plot --results results/gridworld --out docs/results

Each (env, method, seed) run writes ``progress.csv`` (one row per evaluation) and, when finished, ``result.json``
into ``<out>/<env>/<method>/seed_<seed>/``; runs with a ``result.json`` are skipped, so an interrupted command
picks up where it stopped. Hyperparameters come from the package's rl-zoo files (``zoo_configs/<algo>.yml``, the
entries ``python -m sb3_a2d.train`` uses); ``--set key=value`` overrides them (and names the run folder).
"""

import argparse
import csv
import inspect
import json
import multiprocessing
import os
import queue
import sys
import time
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np
import rl_zoo3
import torch as th
import yaml
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.preprocessing import is_image_space
from stable_baselines3.common.vec_env import VecEnv, sync_envs_normalization
from tqdm.auto import tqdm

from sb3_a2d import A2D
from sb3_a2d.experiments.evaluation import evaluate_returns
from sb3_a2d.experiments.pre_enc import collect_expert_data, pretrain_state_encoder
from sb3_a2d.zoo import load_zoo_config, register_zoo_algorithms

try:
    import fcntl
except ImportError:  # Windows
    fcntl = None

#: Gridworld short names (``--env``) and their Gymnasium ids
ENVS = {name: f"a2d_envs/{name}-v0" for name in ("FrozenLake", "TigerDoor", "TigerDoor1", "TigerDoor2", "TigerDoor3")}


@dataclass(frozen=True)
class Method:
    """One curve of the paper's figures.

    :param label: The paper's name
    :param algo: rl-zoo algorithm whose ``zoo_configs`` entry holds the hyperparameters
    :param observation_keys: Keys the env returns
    :param hyperparams: Entry overrides (before rl-zoo's conversion)
    :param needs_expert: Whether it starts from the RL (MDP) expert of the same env and seed
    :param sees_state: Whether the evaluated policy sees the full state (its target is then the MDP optimum)
    """

    label: str
    algo: str
    observation_keys: tuple[str, ...]
    hyperparams: dict[str, Any] = field(default_factory=dict)
    needs_expert: bool = False
    sees_state: bool = False


METHODS: dict[str, Method] = {
    "rl_mdp": Method("RL (MDP)", "ppo", ("state",), sees_state=True),
    "rl_image": Method("RL (Image)", "ppo", ("image",)),
    "rl_compact": Method("RL (Compact)", "ppo", ("compact",)),
    "rl_asym": Method("RL (Asym)", "asym_ppo", ("state", "image"), {"actor_keys": ["image"], "critic_keys": ["state"]}),
    "ail": Method("AIL", "a2d", ("state", "image"), {"trainee_keys": ["image"], "train_expert": False}, needs_expert=True),
    "pre_enc": Method(
        "Pre-Enc", "asym_ppo", ("state", "image"), {"actor_keys": ["image"], "critic_keys": ["state"]}, needs_expert=True
    ),
    "a2d_image": Method("A2D (Image)", "a2d", ("state", "image"), {"trainee_keys": ["image"]}),
    "a2d_compact": Method("A2D (Compact)", "a2d", ("state", "compact"), {"trainee_keys": ["compact"]}),
    "a2d_compact_q": Method("A2D (Compact, Q)", "a2d", ("state", "compact"), {"trainee_keys": ["compact"], "use_q": True}),
}
#: ``--methods main``: the paper's Fig. 3; ``all``: every method above
METHOD_GROUPS = {
    "main": ("rl_mdp", "rl_asym", "ail", "pre_enc", "rl_image", "a2d_image", "a2d_compact"),
    "all": tuple(METHODS),
}


@dataclass(frozen=True)
class RunSpec:
    """One (env, method, seed) run and every setting it uses."""

    env: str
    method: str
    seed: int
    budget: Optional[int]
    out: str
    overrides: tuple[tuple[str, Any], ...] = ()
    eval_freq: int = 20_000
    eval_interactions: int = 2000
    eval_episodes: int = 500
    final_eval_episodes: int = 2000
    expert_budget: int = 122_880
    pretrain_samples: int = 10_000
    pretrain_epochs: int = 100

    @property
    def method_folder(self) -> str:
        suffix = "".join(f"@{key}={value}" for key, value in self.overrides)
        return self.method + suffix

    @property
    def folder(self) -> Path:
        return Path(self.out) / self.env / self.method_folder / f"seed_{self.seed}"

    @property
    def expert_folder(self) -> Path:
        """Where the RL (MDP) run of this env and seed leaves the expert that AIL and Pre-Enc start from."""
        return Path(self.out) / self.env / "rl_mdp" / f"seed_{self.seed}"

    @property
    def has_expert(self) -> bool:
        return (self.expert_folder / "expert.json").is_file() and (self.expert_folder / "expert.zip").is_file()

    @property
    def finished(self) -> bool:
        return (self.folder / "result.json").is_file()

    def settings(self) -> dict[str, Any]:
        """The settings this run's numbers depend on (RL (MDP)'s expert budget only matters to it, AIL and Pre-Enc)."""
        names = ["budget", "overrides", "eval_freq", "eval_interactions", "eval_episodes", "final_eval_episodes"]
        if self.method in ("rl_mdp", "ail", "pre_enc"):
            names.append("expert_budget")
        if self.method == "pre_enc":
            names += ["pretrain_samples", "pretrain_epochs"]
        # Through JSON, as result.json stores them (tuples become lists)
        return json.loads(json.dumps({name: getattr(self, name) for name in names}))

    def check_recorded_settings(self) -> None:
        """Refuse to count a finished run made with other settings than this command's as one of its runs."""
        with open(self.folder / "result.json") as file:
            recorded = json.load(file)["spec"]
        differing = {
            name: (recorded.get(name), value) for name, value in self.settings().items() if recorded.get(name) != value
        }
        if differing:
            listed = ", ".join(f"{name} {old!r} there, {new!r} asked" for name, (old, new) in differing.items())
            raise SystemExit(
                f"{self.folder} was run with other settings ({listed}): pass the same settings, choose another --out, "
                "or delete that folder to rerun it"
            )

    def remove_stale_expert(self) -> None:
        """Remove the expert an interrupted earlier attempt at this RL (MDP) run left (perhaps under other settings),
        so that no run starts from it while this attempt makes a new one."""
        for name in ("expert.json", "expert.zip"):
            (self.folder / name).unlink(missing_ok=True)


PROGRESS_COLUMNS = (
    "interactions",
    "own_interactions",
    "trainee_return",
    "trainee_return_se",
    "trainee_episodes",
    "deterministic_return",
    "expert_return",
    "divergence",
    "beta",
    "wall_clock_s",
)


class GridworldEvalCallback(BaseCallback):
    """Evaluates every ``eval_freq`` interactions and appends a row to ``progress.csv``; saves the expert of an
    RL (MDP) run once it has spent ``expert_budget`` interactions.

    :param spec: The run
    :param eval_env: Evaluation VecEnv with the method's keys
    :param offset: Interactions spent before this run started (the expert's, for AIL and Pre-Enc)
    :param progress: Queue receiving ``(run folder, new interactions)`` for the command's progress bar
    :param expert_only: Stop once the expert is saved and write no ``progress.csv`` (the run's results are kept).
        The evaluations still run, as they draw from the same random streams as training: the expert is then
        the one the full run saved.
    """

    def __init__(
        self, spec: RunSpec, eval_env: VecEnv, offset: int, progress: Optional[Any] = None, expert_only: bool = False
    ) -> None:
        super().__init__()
        self.spec = spec
        self.eval_env = eval_env
        self.offset = offset
        self.progress = progress
        self.expert_only = expert_only
        self.next_eval = 0
        self.reported = 0
        self.start = time.perf_counter()
        self.expert_due = False
        self.expert_saved = False

    def _on_training_start(self) -> None:
        self.spec.folder.mkdir(parents=True, exist_ok=True)
        if not self.expert_only:
            with open(self.spec.folder / "progress.csv", "w", newline="") as file:
                csv.writer(file).writerow(PROGRESS_COLUMNS)

    def _on_step(self) -> bool:
        return not (self.expert_only and self.expert_saved)

    def _on_rollout_start(self) -> None:
        # Here the policy has been updated on every interaction counted so far (at rollout end it has not)
        self._save_expert_if_due()
        if self.num_timesteps >= self.next_eval:
            self.evaluate()

    def _on_rollout_end(self) -> None:
        if self.progress is not None:
            self.progress.put((str(self.spec.folder), self.num_timesteps - self.reported))
            self.reported = self.num_timesteps
        if self.spec.method == "rl_mdp" and not self.expert_saved and self.num_timesteps >= self.spec.expert_budget:
            # The update on these interactions comes after this call: save the expert at the next rollout start
            self.expert_due = True

    def _on_training_end(self) -> None:
        self._save_expert_if_due()
        if not self.expert_only:
            self.evaluate()

    def _save_expert_if_due(self) -> None:
        if self.expert_due and not self.expert_saved:
            # Written under temporary names and renamed, zip first: a run that waits for the expert starts once
            # expert.json exists, and then finds both files whole
            folder = self.spec.folder
            self.model.save(folder / "expert.partial.zip")
            os.replace(folder / "expert.partial.zip", folder / "expert.zip")
            with open(folder / "expert.partial.json", "w") as file:
                json.dump({"interactions": self.num_timesteps}, file)
            os.replace(folder / "expert.partial.json", folder / "expert.json")
            self.expert_saved = True

    def evaluate(self) -> dict[str, float]:
        """One evaluation row: the stochastic policy as the paper reports it, plus diagnostics."""
        row = evaluate_model(self.model, self.eval_env, self.spec, self.spec.eval_episodes, self.spec.eval_interactions)
        row.update(
            interactions=self.offset + self.num_timesteps,
            own_interactions=self.num_timesteps,
            wall_clock_s=round(time.perf_counter() - self.start, 2),
        )
        if not self.expert_only:
            with open(self.spec.folder / "progress.csv", "a", newline="") as file:
                csv.writer(file).writerow([row[column] for column in PROGRESS_COLUMNS])
        self.next_eval = self.num_timesteps + self.spec.eval_freq
        return row


def evaluate_model(
    model: Any, eval_env: VecEnv, spec: RunSpec, max_episodes: int, max_interactions: Optional[int]
) -> dict[str, float]:
    """The deployed policy's stochastic and deterministic returns, and, for A2D, its expert's and F(psi)."""
    if hasattr(model, "get_vec_normalize_env") and model.get_vec_normalize_env() is not None:
        sync_envs_normalization(model.get_env(), eval_env)

    def trainee(observation: dict, deterministic: bool) -> np.ndarray:
        return model.predict(observation, deterministic=deterministic)[0]

    stochastic = evaluate_returns(trainee, eval_env, False, max_episodes, max_interactions)
    deterministic = evaluate_returns(trainee, eval_env, True, min(100, max_episodes), max_interactions)
    row = {
        "trainee_return": stochastic.mean,
        "trainee_return_se": stochastic.standard_error,
        "trainee_episodes": len(stochastic.returns),
        "deterministic_return": deterministic.mean,
        "expert_return": float("nan"),
        "divergence": float("nan"),
        "beta": float("nan"),
    }
    if isinstance(model, A2D):

        def expert(observation: dict, deterministic: bool) -> np.ndarray:
            return model.predict_expert(observation, deterministic=deterministic)[0]

        row.update(
            expert_return=evaluate_returns(expert, eval_env, False, max_episodes, max_interactions).mean,
            divergence=model.divergence,
            beta=model.beta,
        )
    return row


def build_model(spec: RunSpec) -> tuple[Any, VecEnv, int]:
    """The method's model on its training env, its evaluation env, and the interactions spent before it started."""
    register_zoo_algorithms()
    method = METHODS[spec.method]
    env_id = ENVS[spec.env]
    hyperparams = {**method.hyperparams, **dict(spec.overrides)}
    offset = 0
    if method.needs_expert:
        with open(spec.expert_folder / "expert.json") as file:
            offset = json.load(file)["interactions"]
        if spec.method == "ail":
            hyperparams["expert"] = str(spec.expert_folder / "expert.zip")
    config = load_zoo_config(
        method.algo, env_id, hyperparams=hyperparams, env_kwargs={"observation_keys": list(method.observation_keys)}
    )
    env = config.make_vec_env(seed=spec.seed)
    eval_env = config.make_vec_env(n_envs=16, seed=10_000 + spec.seed, eval_env=True)
    kwargs = dict(config.hyperparams)
    if spec.method == "pre_enc":
        pretrained, samples = pretrain_encoder(spec, config, env)
        offset += samples
        policy_kwargs = dict(kwargs.get("policy_kwargs") or {})
        policy_kwargs.update(
            features_extractor_class="sb3_a2d.experiments.pre_enc.PretrainedStateEncoder",
            features_extractor_kwargs={"encoder_path": str(pretrained), "state_dim": env.observation_space["state"].shape[0]},
            critic_features_extractor_class="stable_baselines3.common.torch_layers.CombinedExtractor",
            critic_features_extractor_kwargs={},
        )
        kwargs["policy_kwargs"] = policy_kwargs
    model = rl_zoo3.ALGOS[method.algo](env=env, seed=spec.seed, device="cpu", verbose=0, **kwargs)
    return model, eval_env, offset


def pretrain_encoder(spec: RunSpec, config: Any, env: VecEnv) -> tuple[Path, int]:
    """Pre-Enc's encoder, fitted on ``pretrain_samples`` interactions of the RL (MDP) expert; returns its file and
    the interactions those rollouts cost."""
    expert = PPO.load(spec.expert_folder / "expert.zip", device="cpu")

    def predict(observation: dict, deterministic: bool) -> np.ndarray:
        return expert.predict({"state": observation["state"]}, deterministic=deterministic)[0]

    image_keys = tuple(key for key, space in env.observation_space.spaces.items() if is_image_space(space))
    data_env = config.make_vec_env(n_envs=8, seed=20_000 + spec.seed, eval_env=True)
    images, states = collect_expert_data(predict, data_env, image_keys, spec.pretrain_samples)
    image_space = spaces.Dict({key: env.observation_space[key] for key in image_keys})
    encoder, error = pretrain_state_encoder(images, states, image_space, epochs=spec.pretrain_epochs, seed=spec.seed)
    spec.folder.mkdir(parents=True, exist_ok=True)
    path = spec.folder / "encoder.pt"
    th.save(encoder.state_dict(), path)
    with open(spec.folder / "encoder.json", "w") as file:
        json.dump({"samples": spec.pretrain_samples, "epochs": spec.pretrain_epochs, "train_mse": error}, file)
    return path, spec.pretrain_samples


@contextmanager
def locked(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock (released by the OS if the process dies); fail at once if another process holds it."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as file:
        if fcntl is not None:  # POSIX only: elsewhere runs are not locked
            try:
                fcntl.flock(file, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError as error:
                raise RuntimeError(
                    f"{folder} is being run by another process (another command on the same --out): "
                    "wait for it, or give this command other seeds, methods or --out"
                ) from error
        yield


def run(spec: RunSpec, progress: Optional[Any] = None, expert_only: bool = False) -> dict[str, Any]:
    """Train and evaluate one run; write ``progress.csv`` and ``result.json``. Returns the result.

    With ``expert_only`` (RL (MDP) runs), train only until the expert is saved, and leave the run's results as
    they are: this remakes the expert of a finished run whose model files are gone (they are not committed).
    """
    with locked(spec.folder):
        return train_and_evaluate(spec, progress, expert_only)


def train_and_evaluate(spec: RunSpec, progress: Optional[Any], expert_only: bool) -> dict[str, Any]:
    """:func:`run`'s work, once the run's folder is locked."""
    if spec.method == "rl_mdp":
        spec.remove_stale_expert()
    th.set_num_threads(1)
    start = time.perf_counter()
    model, eval_env, offset = build_model(spec)
    budget = spec.budget or load_zoo_config(METHODS[spec.method].algo, ENVS[spec.env]).n_timesteps
    callback = GridworldEvalCallback(spec, eval_env, offset, progress, expert_only=expert_only)
    # The full budget even when only the expert is wanted: the learning-rate schedule depends on it
    model.learn(budget, callback=callback)
    if expert_only:
        if progress is not None:
            progress.put((str(spec.folder), budget - callback.reported))  # the bar counted this run's full budget
        return {"expert_interactions": model.num_timesteps}
    final = evaluate_model(model, eval_env, spec, spec.final_eval_episodes, None)
    result = {
        **{f"final_{key}": value for key, value in final.items()},
        "interactions": offset + model.num_timesteps,
        "own_interactions": model.num_timesteps,
        "offset": offset,
        "wall_clock_s": round(time.perf_counter() - start, 1),
        "spec": asdict(spec),
    }
    # A run counts as finished once result.json exists: it must never be seen half written
    with open(spec.folder / "result.partial.json", "w") as file:
        json.dump(result, file, indent=1)
    os.replace(spec.folder / "result.partial.json", spec.folder / "result.json")
    if progress is not None:
        progress.put((str(spec.folder), model.num_timesteps - callback.reported))
    return result


def parse_overrides(pairs: Sequence[str]) -> tuple[tuple[str, Any], ...]:
    """``["gae_lambda=0.5", ...]`` → ``(("gae_lambda", 0.5), ...)`` with YAML-typed values."""
    overrides = []
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects key=value (e.g. --set gae_lambda=0.5), got {pair!r}")
        overrides.append((key, yaml.safe_load(value)))
    return tuple(overrides)


def constructor_arguments(algo: type) -> set[str]:
    """The keyword arguments ``algo(...)`` accepts, following ``**kwargs`` up its base classes."""
    names: set[str] = set()
    for cls in algo.__mro__:
        if "__init__" not in vars(cls):
            continue
        parameters = inspect.signature(cls.__init__).parameters.values()
        names |= {parameter.name for parameter in parameters if parameter.kind is parameter.POSITIONAL_OR_KEYWORD}
        names |= {parameter.name for parameter in parameters if parameter.kind is parameter.KEYWORD_ONLY}
        if not any(parameter.kind is parameter.VAR_KEYWORD for parameter in parameters):
            break
    return names - {"self"}


def check_overrides(overrides: tuple[tuple[str, Any], ...], methods: Sequence[str], envs: Sequence[str]) -> None:
    """Fail before any run starts if a ``--set`` key is not an argument of some method's algorithm (rl-zoo's own
    entry keys, such as ``n_envs`` or ``normalize``, are taken by every method)."""
    if not overrides:
        return
    register_zoo_algorithms()
    refused: dict[str, list[str]] = {}
    for method in methods:
        if method == "rl_mdp":  # --set does not apply to it
            continue
        algo = METHODS[method].algo
        config = load_zoo_config(algo, ENVS[envs[0]], hyperparams=dict(overrides))
        accepted = constructor_arguments(rl_zoo3.ALGOS[algo])
        for key in dict(overrides):
            if key in config.hyperparams and key not in accepted:
                refused.setdefault(key, []).append(method)
    if refused:
        listed = "; ".join(f"{key} to {', '.join(refusing)}" for key, refusing in refused.items())
        refusing_any = {method for refusing in refused.values() for method in refusing}
        takers = [method for method in methods if method != "rl_mdp" and method not in refusing_any]
        fix = (
            f"leave those methods out of this command (e.g. --methods {','.join(takers)}) and run them in one without it"
            if takers
            else "no method asked for takes it: check the name against the algorithm's arguments"
        )
        raise SystemExit(f"--set gives an argument their algorithm does not have ({listed}): {fix}")


def plan_runs(args: argparse.Namespace) -> list[RunSpec]:
    """The requested runs, with the RL (MDP) runs that AIL / Pre-Enc start from added where needed."""
    unknown_envs = [env for env in args.env if env not in ENVS]
    if unknown_envs:
        raise SystemExit(f"Unknown env {unknown_envs}: choose from {list(ENVS)}")
    methods: list[str] = []
    for name in args.methods.split(","):
        names = METHOD_GROUPS.get(name, (name,))
        unknown = [method for method in names if method not in METHODS]
        if unknown:
            raise SystemExit(f"Unknown method {unknown}: choose from {list(METHODS)} or a group {list(METHOD_GROUPS)}")
        methods += [method for method in names if method not in methods]
    if any(METHODS[method].needs_expert for method in methods) and "rl_mdp" not in methods:
        methods.insert(0, "rl_mdp")  # AIL and Pre-Enc start from its expert
    if args.budget is not None and args.budget < args.expert_budget and "rl_mdp" in methods:
        raise SystemExit(f"--budget {args.budget} is below --expert-budget {args.expert_budget}: RL (MDP) would not reach it")
    overrides = parse_overrides(args.set)
    check_overrides(overrides, methods, args.env)
    settings = dict(
        budget=args.budget,
        out=str(args.out),
        eval_freq=args.eval_freq,
        eval_interactions=args.eval_interactions,
        eval_episodes=args.eval_episodes,
        final_eval_episodes=args.final_eval_episodes,
        expert_budget=args.expert_budget,
        pretrain_samples=args.pretrain_samples,
        pretrain_epochs=args.pretrain_epochs,
    )
    return [
        RunSpec(env, method, seed, overrides=overrides if method != "rl_mdp" else (), **settings)
        # Seed outermost: a command cut short leaves whole seeds finished, not every seed half done
        for seed in range(args.first_seed, args.first_seed + args.seeds)
        for method in methods
        for env in args.env
    ]


def run_all(specs: list[RunSpec], workers: int) -> float:
    """Run every unfinished spec, in the given order, on ``workers`` processes; returns the wall-clock seconds.

    A run is handed to a process only when one is free, so the order holds: a run that waits for its RL (MDP)
    expert goes ahead of every later run once that expert is saved, instead of behind runs already queued.
    Finished runs are skipped once their recorded settings are checked against these; a finished RL (MDP) run
    whose expert files are gone is rerun up to its expert (its results kept) if an unfinished run needs it.
    """
    for spec in specs:
        if spec.finished:
            spec.check_recorded_settings()
    wanted = {spec.expert_folder for spec in specs if METHODS[spec.method].needs_expert and not spec.finished}
    remake = [spec for spec in specs if spec.method == "rl_mdp" and spec.finished and spec.folder in wanted]
    remake = [spec for spec in remake if not spec.has_expert]
    todo = [spec for spec in specs if not spec.finished or spec in remake]
    skipped = len(specs) - len(todo)
    if skipped:
        print(f"Skipping {skipped} finished run(s)")
    if remake:
        print(f"Remaking the expert of {len(remake)} finished RL (MDP) run(s) (model files are not kept with results)")
    start = time.perf_counter()
    if not todo:
        return 0.0
    total = sum(spec.budget or 0 for spec in todo) or None
    context = multiprocessing.get_context("spawn")
    with context.Manager() as manager, ProcessPoolExecutor(workers, mp_context=context) as pool:
        progress = manager.Queue()
        bar = tqdm(total=total, unit="step", desc=f"{len(todo)} runs", dynamic_ncols=True)
        pending: dict[Any, RunSpec] = {}
        waiting = list(todo)
        failures: list[str] = []
        # RL (MDP) runs of this command, from when they were handed out: an expert file older than that is what an
        # earlier attempt left (the run removes it once it holds its folder's lock), not this run's
        experts_since: dict[Path, float] = {}

        def expert_ready(spec: RunSpec) -> bool:
            """Whether the RL (MDP) expert ``spec`` starts from is saved, by this command where it runs that run."""
            if not spec.has_expert or any(other.folder == spec.expert_folder for other in waiting):
                return False
            since = experts_since.get(spec.expert_folder)
            if since is None:
                return True
            try:
                saved = (spec.expert_folder / "expert.json").stat().st_mtime
            except FileNotFoundError:  # its run removed a stale one between the two looks
                return False
            return saved >= since

        while pending or waiting:
            ready = [spec for spec in waiting if not METHODS[spec.method].needs_expert or expert_ready(spec)]
            for spec in ready[: workers - len(pending)]:
                waiting.remove(spec)
                if spec.method == "rl_mdp":
                    experts_since[spec.folder] = time.time()
                try:
                    pending[pool.submit(run, spec, progress, spec in remake)] = spec
                except BrokenProcessPool as error:
                    # A process died (out of memory, a signal): the pool takes no more runs
                    failures += [f"{other.folder}: not started, {error}" for other in [spec, *waiting]]
                    waiting.clear()
                    break
            if not pending:
                failures += [f"{spec.folder}: no RL (MDP) expert at {spec.expert_folder}" for spec in waiting]
                break
            done, _ = wait(pending, timeout=1.0, return_when=FIRST_COMPLETED)
            for future in done:
                spec = pending.pop(future)
                error = future.exception()
                if error is not None:
                    failures.append(f"{spec.folder}: {type(error).__name__}: {error}")
                    # Its dependents may still start from an expert already there (that of another command's run)
                    experts_since.pop(spec.folder, None)
                bar.set_postfix_str(f"done {spec.env}/{spec.method_folder}/seed {spec.seed}")
            try:
                while True:
                    bar.update(progress.get_nowait()[1])
            except queue.Empty:
                pass
        bar.close()
    seconds = time.perf_counter() - start
    if failures:
        raise RuntimeError("Some runs failed (finished runs are kept; rerun to retry):\n" + "\n".join(failures))
    return seconds


def run_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_a2d.experiments.gridworld",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--env", nargs="+", default=["FrozenLake", "TigerDoor"], help=f"from {list(ENVS)}")
    parser.add_argument("--methods", default="main", help=f"comma-separated, from {list(METHODS)}, or main / all")
    parser.add_argument("--seeds", type=int, default=1, help="number of seeds")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--budget", type=int, default=None, help="interactions per run (default: the zoo entry's)")
    parser.add_argument("--workers", type=int, default=1, help="parallel runs (one process and one torch thread each)")
    parser.add_argument("--out", type=Path, default=Path("results/gridworld"))
    parser.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="hyperparameter overrides")
    parser.add_argument("--eval-freq", type=int, default=20_000)
    parser.add_argument("--eval-interactions", type=int, default=2000, help="per evaluation (the paper: 2000)")
    parser.add_argument("--eval-episodes", type=int, default=500, help="at most, per evaluation")
    parser.add_argument("--final-eval-episodes", type=int, default=2000)
    parser.add_argument(
        "--expert-budget", type=int, default=122_880, help="RL (MDP) interactions AIL/Pre-Enc start from (60 iterations)"
    )
    parser.add_argument("--pretrain-samples", type=int, default=10_000, help="Pre-Enc's expert interactions")
    parser.add_argument("--pretrain-epochs", type=int, default=100)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> None:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "plot":
        from sb3_a2d.experiments.plots import main as plot_main

        plot_main(argv[1:])
        return
    args = run_parser().parse_args(argv)
    specs = plan_runs(args)
    seconds = run_all(specs, args.workers)
    print(f"{len(specs)} run(s) in {args.out}; this command took {seconds / 60:.1f} min")


if __name__ == "__main__":
    main()
