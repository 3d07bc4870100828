"""The RL (MDP) expert that AIL and Pre-Enc start from: how it is told apart from experts made under other
settings (:func:`expert_fingerprint`), whether it is there, whole (:func:`expert_ready`), how an RL (MDP) run
commits it (:func:`save_expert`) to ``seed_<n>.expert/`` beside its run folder, with the observation normalisation
it was trained under where its entry normalises, and how a run reads that back (:func:`expert_statistics`).
"""

import functools
import hashlib
import json
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from a2d_experiments import storage
from a2d_experiments.hyperparams import resolve
from a2d_experiments.normalisation import ObservationStatistics, load_statistics, save_statistics, statistics_of
from a2d_experiments.provenance import provenance

if TYPE_CHECKING:
    from a2d_experiments.planning import RunSpec


@functools.lru_cache(maxsize=256)
def _fingerprint(suite: str, env: str, seed: int, settings: str) -> str:
    # The entry's hyperparameters, not the constructor's defaults (RL (MDP) is SB3's PPO, whose defaults are its
    # pinned version's), so that experts saved before defaults were recorded stay usable
    record = resolve(suite, env, "rl_mdp").record()
    record.pop("defaults")
    record.pop("policy_defaults")
    text = json.dumps(
        {"suite": suite, "env": env, "seed": seed, "settings": json.loads(settings), **record}, sort_keys=True
    )
    return hashlib.sha256(text.encode()).hexdigest()


def expert_fingerprint(spec: "RunSpec") -> str:
    """What identifies the expert the RL (MDP) run of ``spec``'s env and seed saves: its settings and resolved
    hyperparameters (an expert saved under others is never used)."""
    expert = spec.expert_spec()
    return _fingerprint(expert.suite, expert.env, expert.seed, json.dumps(expert.settings(), sort_keys=True))


@functools.lru_cache(maxsize=256)
def expert_normalises(suite: str, env: str) -> bool:
    """Whether the RL (MDP) entry of ``env`` normalises (``normalize``): its expert is then committed with the
    statistics it was trained under (:data:`a2d_experiments.storage.EXPERT_NORMALISATION_FILE`)."""
    return resolve(suite, env, "rl_mdp").config.normalize


def expert_ready(spec: "RunSpec") -> bool:
    """Whether the expert ``spec`` starts from is committed, whole, by an RL (MDP) run with this command's
    settings: with its normalisation statistics where its entry normalises (an expert committed before the runner
    kept them is remade, as a missing one is)."""
    record = storage.read_expert(spec.expert_folder)
    if record is None or record.get("fingerprint") != expert_fingerprint(spec):
        return False
    return (
        not expert_normalises(spec.suite, spec.env)
        or (spec.expert_folder / storage.EXPERT_NORMALISATION_FILE).is_file()
    )


def expert_statistics(spec: "RunSpec") -> ObservationStatistics | None:
    """The observation normalisation the expert that ``spec`` starts from was trained under, as its RL (MDP) run
    committed it: ``None`` where that run's entry does not normalise (the expert read its keys as the env gives
    them).

    :raises RuntimeError: if the entry normalises and the expert has no statistics, or unreadable ones, naming the
        file and how to remake it
    """
    if not expert_normalises(spec.suite, spec.env):
        return None
    path = spec.expert_folder / storage.EXPERT_NORMALISATION_FILE
    remake = (
        "run this command again: the runner remakes an expert without its statistics (it reruns the finished "
        "RL (MDP) run up to its expert, its results kept)"
    )
    try:
        return load_statistics(path)
    except FileNotFoundError:
        raise RuntimeError(
            f"{spec.folder}: the RL (MDP) expert at {spec.expert_folder} has no {path.name}, the VecNormalize "
            "statistics it was trained under, without which it would read observations scaled otherwise (it was "
            f"committed before the runner kept them, or the file was removed): {remake}"
        ) from None
    except ValueError as error:
        raise RuntimeError(
            f"{spec.folder}: the RL (MDP) expert's statistics are unreadable ({error}): {remake}"
        ) from error


def remove_stale_expert(spec: "RunSpec") -> None:
    """Remove the expert of this RL (MDP) run's folder if another attempt saved it under other settings, so that
    no run starts from it. Call under the run's lock."""
    folder = storage.expert_folder(spec.folder)
    storage.remove_tree(storage.partial_folder(folder))
    if folder.exists() and not expert_ready(spec):
        storage.remove_tree(folder)


def save_expert(spec: "RunSpec", model: Any, interactions: int) -> None:
    """Commit ``model`` as the expert of the RL (MDP) run ``spec``, whole: ``expert.zip``, ``expert.json`` (its
    interactions, fingerprint, spec and provenance) and, where its env normalises, the ``VecNormalize``
    statistics it scales observations with now (:data:`a2d_experiments.storage.EXPERT_NORMALISATION_FILE`) are
    written into ``seed_<n>.expert.partial/`` and that folder renamed to ``seed_<n>.expert/``. Call under the run's
    lock.

    :param spec: The RL (MDP) run
    :param model: Its model, after the update on ``interactions`` interactions
    :param interactions: The interactions the model has been trained on
    """
    folder = storage.expert_folder(spec.folder)
    partial = storage.partial_folder(folder)
    storage.remove_tree(partial)
    partial.mkdir(parents=True)
    with storage.atomic_path(partial / "expert.zip") as temporary:
        model.save(temporary)
    vec_normalize = model.get_vec_normalize_env()
    if vec_normalize is not None:
        save_statistics(statistics_of(vec_normalize), partial / storage.EXPERT_NORMALISATION_FILE)
    record = {
        "interactions": interactions,
        "fingerprint": expert_fingerprint(spec),
        "spec": asdict(spec),
        "provenance": provenance(spec.family.envs[spec.env].requires),
    }
    storage.write_json(partial / "expert.json", record)
    storage.remove_tree(folder)  # a stale one (remove_stale_expert ran at the start; nothing else writes it)
    storage.commit_folder(partial, folder)
