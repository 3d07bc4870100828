"""The RL (MDP) expert that AIL and Pre-Enc start from: how it is told apart from experts made under other
settings (:func:`expert_fingerprint`), whether it is there, whole (:func:`expert_ready`), and how an RL (MDP) run
commits it (:func:`save_expert`) to ``seed_<n>.expert/`` beside its run folder.
"""

import functools
import hashlib
import json
from dataclasses import asdict
from typing import TYPE_CHECKING, Any

from a2d_experiments import storage
from a2d_experiments.hyperparams import resolve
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


def expert_ready(spec: "RunSpec") -> bool:
    """Whether the expert ``spec`` starts from is committed, whole, by an RL (MDP) run with this command's
    settings."""
    record = storage.read_expert(spec.expert_folder)
    return record is not None and record.get("fingerprint") == expert_fingerprint(spec)


def remove_stale_expert(spec: "RunSpec") -> None:
    """Remove the expert of this RL (MDP) run's folder if another attempt saved it under other settings, so that
    no run starts from it. Call under the run's lock."""
    folder = storage.expert_folder(spec.folder)
    storage.remove_tree(storage.partial_folder(folder))
    if folder.exists() and not expert_ready(spec):
        storage.remove_tree(folder)


def save_expert(spec: "RunSpec", model: Any, interactions: int) -> None:
    """Commit ``model`` as the expert of the RL (MDP) run ``spec``, whole: ``expert.zip`` and ``expert.json`` (its
    interactions, fingerprint, spec and provenance) are written into ``seed_<n>.expert.partial/`` and that folder
    renamed to ``seed_<n>.expert/``. Call under the run's lock.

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
    record = {
        "interactions": interactions,
        "fingerprint": expert_fingerprint(spec),
        "spec": asdict(spec),
        "provenance": provenance(spec.family.envs[spec.env].requires),
    }
    storage.write_json(partial / "expert.json", record)
    storage.remove_tree(folder)  # a stale one (remove_stale_expert ran at the start; nothing else writes it)
    storage.commit_folder(partial, folder)
