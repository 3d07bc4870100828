"""Saving and loading the package's models safely: every save is atomic, and a file is checked before SB3 reads it.

- :func:`save_atomically` writes a file beside its target and renames it over the target (``os.replace``, atomic
  on POSIX and Windows), so a save that fails part-way (disk full, a file-size limit, a killed process) leaves
  the previous file whole and loadable.
- :func:`check_model_file` refuses, before SB3 unpickles anything, a file that is not a saved model, one with a
  missing or corrupt member, and one that another algorithm saved, naming the class that saved it and the one to
  load it with. It reads only the zip's directory and the JSON keys of its ``data`` member.
- :func:`saved_network_arguments` and :func:`expert_from_file` read a saved A2D model's keys and expert.

Loading a model runs code from the file (SB3's ``load`` unpickles its schedules and classes): load only files you
trust, as with SB3 and PyTorch.
"""

import json
import os
import pathlib
import secrets
import zipfile
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.save_util import load_from_zip_file

from sb3_a2d.common.asymmetric.keys import a2d_network_keys
from sb3_a2d.common.asymmetric.policies import A2DPolicy

#: The algorithms of this package whose files :func:`check_model_file` tells apart, nearest subclass first
PACKAGE_ALGORITHMS = ("RecurrentGPO", "RecurrentA2D", "A2DTRPO", "GPO", "A2D", "AsymmetricPPO")
#: Those whose models are A2D models (with an expert and a trainee): a model of one can start another from its expert
A2D_FAMILY = ("A2D", "A2DTRPO", "RecurrentA2D", "GPO", "RecurrentGPO")


class ParameterMismatchError(ValueError):
    """Saved parameters that do not fit a model's networks (raised by ``set_parameters``)."""


def fsync_file(path: str | os.PathLike) -> None:
    """Flush a written file's contents to disk."""
    with open(path, "rb") as file:
        os.fsync(file.fileno())


def fsync_folder(folder: str | os.PathLike) -> None:
    """Flush a folder's entries (a rename) to disk, where the filesystem can: some (network filesystems, Windows)
    cannot open or sync a folder, and there the rename is as durable as the filesystem makes it anyway."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return  # the folder cannot be opened for syncing here (see the docstring)
    try:
        os.fsync(descriptor)
    except OSError:
        pass  # EINVAL: this filesystem does not sync folders (see the docstring)
    finally:
        os.close(descriptor)


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[pathlib.Path]:
    """A temporary path beside ``path`` to write the file to: once the block ends, the file is flushed to disk and
    renamed onto ``path`` (``os.replace``, atomic on POSIX and Windows), so that a reader sees the former file or
    the new one, never part of one. If the block raises (a full disk, a failing writer) the temporary file is
    removed and ``path`` left as it was; a kill leaves at most a hidden ``.<name>.<...>.tmp<suffix>`` file beside it.

    For writers that take a path (``np.savez``, ``Figure.savefig``, SB3's ``model.save``, ``torch.save``): the
    temporary name keeps ``path``'s suffix, by which such writers choose the format (or add one).

    :param path: The file to write
    """
    path = pathlib.Path(path)
    temporary = path.with_name(f".{path.stem}.{os.getpid()}-{secrets.token_hex(4)}.tmp{path.suffix}")
    try:
        yield temporary
        fsync_file(temporary)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)  # gone after the rename; what a failed write left, otherwise
    fsync_folder(path.parent)


def save_atomically(write: Callable[[Any], None], path: Any, suffix: str | None = None) -> None:
    """Call ``write(temporary_path)`` and rename the file over ``path`` (:func:`atomic_path`).

    :param write: Writes the file to the path it is given (e.g. SB3's ``save``)
    :param path: The target: a path (a file object is handed to ``write`` as it is)
    :param suffix: The suffix SB3 adds to a path without one (``"zip"`` for models), so the target is the file SB3
        would have written
    """
    if not isinstance(path, (str, os.PathLike)):
        write(path)
        return
    target = pathlib.Path(path)
    if suffix is not None and target.suffix == "":
        target = target.with_suffix(f".{suffix}")
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(target) as temporary:
        write(temporary)


def _model_path(path: Any) -> pathlib.Path | None:
    """The file SB3's ``load`` reads for ``path`` (it tries ``path`` and ``path.zip``), or None."""
    if not isinstance(path, (str, os.PathLike)):
        return None  # a file object: SB3 reads it
    candidates = [pathlib.Path(path), pathlib.Path(f"{path}.zip")]
    return next((candidate for candidate in candidates if candidate.is_file()), None)


def saved_algorithm(data: dict[str, Any]) -> str:
    """The algorithm that wrote a model's ``data`` (parsed as JSON, nothing unpickled), told apart by the arguments
    it saved: this package's class name, or a description of another library's model."""
    policy_module = str((data.get("policy_class") or {}).get("__module__", "")) if isinstance(data, dict) else ""
    if "expert_keys" in data:
        # GPO's models hold its inner clip, and those of a recurrent trainee the sequence length that RecurrentA2D's
        # constructor sets (RecurrentGPO's too, which inherits it)
        recurrent = "imitation_sequence_length" in data
        if "inner_clip_range" in data:
            return "RecurrentGPO" if recurrent else "GPO"
        if recurrent:
            return "RecurrentA2D"
        return "A2DTRPO" if "cg_damping" in data else "A2D"
    if policy_module.startswith("sb3_a2d") and "actor_keys" in json.dumps(data.get("policy_kwargs", "")):
        return "AsymmetricPPO"
    if policy_module.startswith("sb3_contrib.common.recurrent"):
        return "sb3_contrib.RecurrentPPO"
    if "cg_damping" in data:
        return "sb3_contrib.TRPO"
    if "clip_range" in data and "n_epochs" in data:
        return "stable_baselines3.PPO"
    library = policy_module.split(".")[0] or "another library"
    return f"a {library} model (its policy class is defined in {policy_module or 'an unknown module'})"


def _family(cls: type) -> str:
    """The nearest of :data:`PACKAGE_ALGORITHMS` among ``cls``'s bases (a user's subclass loads its base's files)."""
    for base in cls.__mro__:
        if base.__name__ in PACKAGE_ALGORITHMS and base.__module__.startswith("sb3_a2d"):
            return base.__name__
    return cls.__name__


def required_members(algorithm: str, data: dict[str, Any]) -> list[str]:
    """The zip members without which a file of ``algorithm`` cannot load: the data, the parameters and the
    optimizers' states (SB3's ``_get_torch_save_params``)."""
    if algorithm == "AsymmetricPPO":
        return ["data", "policy.pth", "policy.optimizer.pth"]
    members = ["data", "policy.pth", "expert.optimizer.pth", "trainee.optimizer.pth", "imitation_optimizer.pth"]
    if data.get("use_q"):
        members.append("q_optimizer.pth")
    return members


def check_model_file(path: Any, cls: type) -> None:
    """Refuse a file ``cls.load`` cannot load, before SB3 unpickles anything, with an error that says what the file
    is: not a zip (or a truncated one), a zip without SB3's ``data``, a member missing or corrupt, or a model that
    another algorithm saved (named, with the class to load it with). The file is left as it was, and closed.

    :param path: What was given to ``load``
    :param cls: The class whose ``load`` was called
    :raises ValueError: naming the problem and the fix
    """
    existing = _model_path(path)
    if existing is None:
        return  # a file object, or a missing file (SB3 raises its FileNotFoundError)
    owner = cls.__name__
    fix = "Pass the path of a file written by model.save() (the file was not changed)."
    if not zipfile.is_zipfile(existing):
        raise ValueError(
            f"{owner}.load: {str(existing)!r} is not a saved model (not a zip file, or a truncated one). {fix}"
        )
    with zipfile.ZipFile(existing) as archive:
        names = archive.namelist()
        corrupt = archive.testzip()
        if corrupt is not None:
            raise ValueError(
                f"{owner}.load: {str(existing)!r} is a zip file but not a whole saved model: its member {corrupt!r} is "
                f"corrupt. {fix}"
            )
        if "data" not in names:
            raise ValueError(
                f"{owner}.load: {str(existing)!r} is a zip file but not a saved model: it lacks the member 'data'. "
                f"{fix}"
            )
        try:
            data = json.loads(archive.read("data"))
        except (json.JSONDecodeError, UnicodeDecodeError) as error:
            raise ValueError(
                f"{owner}.load: the 'data' of {str(existing)!r} is not the JSON that model.save() writes ({error}). "
                f"{fix}"
            ) from None
    if not isinstance(data, dict):
        raise ValueError(f"{owner}.load: the 'data' of {str(existing)!r} is not a saved model's. {fix}")
    saver, family = saved_algorithm(data), _family(cls)
    if saver != family:
        loader = f"sb3_a2d.{saver}.load" if saver in PACKAGE_ALGORITHMS else f"{saver}.load"
        raise ValueError(
            f"{owner}.load: {str(existing)!r} was saved by {saver}, not by {family}: its arguments and networks are "
            f"another algorithm's, which {owner} would misread. Load it with {loader}(...)."
            + (
                " To start an A2D model from its expert, pass expert=<this path> to the constructor."
                if saver in A2D_FAMILY and family in A2D_FAMILY
                else ""
            )
        )
    missing = [member for member in required_members(family, data) if member not in names]
    if missing:
        raise ValueError(
            f"{owner}.load: {str(existing)!r} is a saved {family} model with missing members {missing}: it was cut "
            f"short or edited, and its networks or optimizers cannot be restored. {fix}"
        )


def saved_network_arguments(path: Any, names: Sequence[str]) -> dict[str, Any]:
    """The values of ``names`` a saved model was built with (key lists as tuples)."""
    data, _, _ = load_from_zip_file(path, device="cpu", load_data=True)
    if hasattr(path, "seek"):
        path.seek(0)  # a file object is read again by load
    if data is None:
        raise ValueError(f"{path!r} holds no saved model data.")
    return {name: tuple(data[name]) if isinstance(data.get(name), list) else data.get(name) for name in names}


def expert_from_file(path: str, device: th.device | str) -> ActorCriticPolicy:
    """The expert of a saved A2D model (any of this package's A2D classes), or the policy of a saved SB3 on-policy
    model."""
    existing = _model_path(path)
    if existing is not None and not zipfile.is_zipfile(existing):
        raise ValueError(f"expert={path!r} is not a saved model (not a zip file, or a truncated one).")
    data, params, _ = load_from_zip_file(path, device=device)
    if data is None or "policy_class" not in data:
        raise ValueError(f"{path!r} is not a saved SB3 model (no policy_class in its data).")
    policy_class = data["policy_class"]
    if issubclass(policy_class, A2DPolicy):
        policy = policy_class(
            data["observation_space"],
            data["action_space"],
            lambda _: 0.0,
            keys=a2d_network_keys(data["expert_keys"], data["trainee_keys"], data["expert_reads_trainee_keys"]),
            use_q=data["use_q"],
            **data.get("policy_kwargs", {}),
        )
        policy.load_state_dict(params["policy"])
        return policy.expert
    if issubclass(policy_class, ActorCriticPolicy):
        policy = policy_class(
            data["observation_space"], data["action_space"], lambda _: 0.0, **data.get("policy_kwargs", {})
        )
        policy.load_state_dict(params["policy"])
        return policy
    raise ValueError(f"The model in {path!r} has a {policy_class}, not an ActorCriticPolicy.")
