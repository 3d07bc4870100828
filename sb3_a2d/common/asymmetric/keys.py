"""Which keys of a Dict observation each network of an asymmetric algorithm reads, and the one check of them.

An asymmetric algorithm trains networks that read different keys of the same Dict observation: A2D's expert
reads the privileged state and its trainee the deployable view; ``AsymmetricPPO``'s value function reads the
state and its actor the view. :class:`AsymmetricKeys` holds, for each network, the keys it reads; every check
of a key set against an observation space, and every selection of keys from an observation, goes through it.
"""

from collections.abc import Iterable, Iterator, Mapping, Sequence
from typing import TypeVar

from gymnasium import spaces

Value = TypeVar("Value")


def sub_space(observation_space: spaces.Dict, keys: Sequence[str]) -> spaces.Dict:
    """The Dict space holding only ``keys`` of ``observation_space``, in the given order."""
    return spaces.Dict({key: observation_space[key] for key in keys})


def missing_keys_error(reader: str, keys: Sequence[str], available: Iterable[str], where: str, fix: str) -> ValueError:
    """The error for a network whose keys are not all ``available``: it names the network, the missing keys, the
    available ones and how to fix it.

    :param reader: The network, e.g. ``"trainee"``
    :param keys: The keys it reads
    :param available: The keys there are
    :param where: What holds the available keys, e.g. ``"the observation space"``
    :param fix: The sentence that says how to fix it
    """
    available = list(available)
    missing = [key for key in keys if key not in available]
    return ValueError(
        f"The {reader} reads the observation keys {list(keys)}, but {missing} are missing from {where} "
        f"(available keys: {available}). {fix}"
    )


class AsymmetricKeys(Mapping[str, tuple[str, ...]]):
    """The keys of a Dict observation that each network of an asymmetric algorithm reads.

    A read-only mapping from the network's name to its keys, e.g.
    ``AsymmetricKeys(expert=("state", "image"), trainee=("image",))`` for A2D or
    ``AsymmetricKeys(actor=("image",), critic=("state",))`` for ``AsymmetricPPO``. The names appear in the errors.

    :param readers: For each network, the keys it reads (non-empty, in the order its features extractor sees them)
    """

    def __init__(self, **readers: Sequence[str]) -> None:
        if not readers:
            raise ValueError(
                "AsymmetricKeys needs at least one network and its keys, e.g. AsymmetricKeys(trainee=['image'])."
            )
        for reader, keys in readers.items():
            if isinstance(keys, str):
                raise ValueError(f"The {reader}'s keys must be a sequence of key names, got the string {keys!r}.")
            if len(keys) == 0:
                raise ValueError(f"The {reader} reads no observation key: name at least one.")
        self._readers = {reader: tuple(keys) for reader, keys in readers.items()}

    def __getitem__(self, reader: str) -> tuple[str, ...]:
        return self._readers[reader]

    def __iter__(self) -> Iterator[str]:
        return iter(self._readers)

    def __len__(self) -> int:
        return len(self._readers)

    def __repr__(self) -> str:
        return f"AsymmetricKeys({', '.join(f'{reader}={list(keys)}' for reader, keys in self._readers.items())})"

    @property
    def all_keys(self) -> tuple[str, ...]:
        """Every key that some network reads, each once, in the networks' order."""
        return tuple(dict.fromkeys(key for keys in self._readers.values() for key in keys))

    def check(self, observation_space: spaces.Space, fix: str = "") -> None:
        """Check that the observation space is a Dict that holds every network's keys.

        :param observation_space: The env's observation space
        :param fix: What the caller can change to fix a missing key (appended to the error)
        :raises ValueError: naming the network and the missing keys
        """
        if not isinstance(observation_space, spaces.Dict):
            readers = ", ".join(f"the {reader} {list(keys)}" for reader, keys in self._readers.items())
            raise ValueError(
                f"The networks read keys of a dict observation ({readers}): they need a Dict observation space, got "
                f"{observation_space}. Wrap the env so that it returns a dict, e.g. {{'state': ..., 'image': ...}}."
            )
        for reader, keys in self._readers.items():
            if any(key not in observation_space.spaces for key in keys):
                raise missing_keys_error(reader, keys, observation_space.spaces, "the observation space", fix)

    def select(self, observation: Mapping[str, Value], reader: str) -> dict[str, Value]:
        """The sub-dict of ``observation`` that the network ``reader`` reads (the observation may hold more keys).

        :raises ValueError: naming the missing keys, if the observation lacks some
        """
        keys = self._readers[reader]
        if any(key not in observation for key in keys):
            raise missing_keys_error(
                reader, keys, observation, "the observation", "Pass a dict that holds at least these keys."
            )
        return {key: observation[key] for key in keys}

    def space(self, observation_space: spaces.Dict, reader: str) -> spaces.Dict:
        """The sub-Dict of ``observation_space`` that the network ``reader`` reads."""
        return sub_space(observation_space, self._readers[reader])
