"""Argument checks shared by the environments: a clear error that names the problem and the fix."""

from collections.abc import Sequence


def check_view_arguments(
    observation_keys: Sequence[str], known_keys: Sequence[str], render_mode: str | None, render_modes: Sequence[str]
) -> None:
    """Raise ``ValueError`` unless ``observation_keys`` is a non-empty subset of ``known_keys`` and ``render_mode``
    is ``None`` or one of ``render_modes``."""
    unknown = [key for key in observation_keys if key not in known_keys]
    if unknown or len(observation_keys) == 0:
        raise ValueError(
            f"observation_keys must be a non-empty subset of {tuple(known_keys)}, got {tuple(observation_keys)}"
        )
    if render_mode is not None and render_mode not in render_modes:
        raise ValueError(f"render_mode must be one of {list(render_modes)} or None, got {render_mode!r}")
