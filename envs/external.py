"""Factories of the "external suite": MiniGrid and classic-control tasks with A2D's Dict observations.

``a2d_envs`` registers one Gymnasium id per configuration (see ``EXTERNAL_IDS``), with entry points that name the
factories below as strings, so MiniGrid is imported only when a MiniGrid id is made.

The factories build the underlying env without its Gymnasium wrappers (``gym.make(...).unwrapped``): the
registration of each id adds the env checker and, for the classic-control tasks, the ``TimeLimit`` of the
underlying id (500 steps for CartPole, 200 for Pendulum) outside the wrapper, so ``env.spec.max_episode_steps``
is set, ``gym.make(id, max_episode_steps=...)`` overrides the limit as for any id, and truncation reaches SB3
(which bootstraps from the value of the last state). MiniGrid envs truncate themselves after their ``max_steps``
(a constructor argument, so ``gym.make(id, max_steps=...)`` changes it).
"""

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from a2d_envs.wrappers import (
    DOOR_KEY_ACTIONS,
    NAVIGATION_ACTIONS,
    HiddenVelocity,
    MiniGridPrivileged,
    import_minigrid,
)

#: Pixels per cell of the RGB ids: a 3x3 view of 12 px cells is 36x36, the smallest image SB3's NatureCNN takes,
#: and a multiple of the cell size, so ``SmallCNN(patch_size=12)`` embeds one cell per patch (its default
#: ``patch_size=6`` also fits, with 2x2 patches per cell)
RGB_TILE_SIZE = 12


def make_minigrid(
    env_id: str,
    agent_view_size: int = 3,
    view: str = "symbolic",
    tile_size: int = RGB_TILE_SIZE,
    actions: Sequence[int] | None = None,
    n_stack: int = 1,
    observation_keys: Sequence[str] | None = None,
    state_frame: str = "egocentric",
    encoding: str = "scaled",
    **env_kwargs: Any,
) -> MiniGridPrivileged:
    """Make a MiniGrid env and wrap it in :class:`~a2d_envs.wrappers.MiniGridPrivileged`.

    :param env_id: a MiniGrid id, e.g. ``"MiniGrid-LavaGapS7-v0"``
    :param agent_view_size: side of the agent's egocentric view in cells (odd, at least 3)
    :param view: ``"symbolic"`` (key ``"view"``) or ``"rgb"`` (key ``"image"``)
    :param tile_size: pixels per cell of the RGB view
    :param actions: MiniGrid action ids the agent may use; ``None`` keeps all seven
    :param n_stack: number of frames of the view to stack (1: no stacking)
    :param observation_keys: keys to return; ``None`` returns the state and the view
    :param state_frame: frame of the state's grid, ``"egocentric"`` or ``"absolute"``
        (see :func:`~a2d_envs.wrappers.minigrid_state`)
    :param encoding: how the state and the symbolic view encode each cell, ``"scaled"`` or ``"one_hot"``
        (see :func:`~a2d_envs.wrappers.encode_minigrid_cells`)
    :param env_kwargs: passed to the MiniGrid env (e.g. ``max_steps``, ``render_mode``)
    :return: the wrapped env
    """
    import_minigrid()
    if (
        isinstance(agent_view_size, bool)
        or not isinstance(agent_view_size, (int, np.integer))
        or agent_view_size < 3
        or agent_view_size % 2 == 0
    ):
        raise ValueError(
            f"agent_view_size must be an odd integer of at least 3 (the agent sits in the middle of the view's "
            f"bottom row), got {agent_view_size!r}"
        )
    env = gym.make(env_id, agent_view_size=int(agent_view_size), **env_kwargs).unwrapped
    return MiniGridPrivileged(
        env,
        view=view,
        tile_size=tile_size,
        actions=actions,
        observation_keys=observation_keys,
        n_stack=n_stack,
        state_frame=state_frame,
        encoding=encoding,
    )


def make_hidden_velocity(
    env_id: str,
    position_indices: Sequence[int],
    n_stack: int = 4,
    observation_keys: Sequence[str] | None = None,
    **env_kwargs: Any,
) -> HiddenVelocity:
    """Make a vector-observation env and wrap it in :class:`~a2d_envs.wrappers.HiddenVelocity`.

    The env is made without its ``TimeLimit``: the registered ids add it outside the wrapper.

    :param env_id: a Gymnasium id, e.g. ``"CartPole-v1"``
    :param position_indices: the observation entries the trainee sees
    :param n_stack: number of frames of the view
    :param observation_keys: keys to return; ``None`` returns the state and the view
    :param env_kwargs: passed to the env (e.g. ``render_mode``)
    :return: the wrapped env
    """
    env = gym.make(env_id, **env_kwargs).unwrapped
    return HiddenVelocity(env, position_indices=position_indices, n_stack=n_stack, observation_keys=observation_keys)


_MINIGRID = "a2d_envs.external:make_minigrid"
_HIDDEN_VELOCITY = "a2d_envs.external:make_hidden_velocity"

#: Registered id -> ``(entry point, kwargs, max_episode_steps)``; ``None`` leaves truncation to the env
EXTERNAL_IDS: dict[str, tuple[str, dict[str, Any], int | None]] = {
    "a2d_envs/MiniGrid-LavaGapS7-View3-v0": (
        _MINIGRID,
        {"env_id": "MiniGrid-LavaGapS7-v0", "agent_view_size": 3, "actions": NAVIGATION_ACTIONS},
        None,
    ),
    "a2d_envs/MiniGrid-LavaCrossingS9N1-View3-v0": (
        _MINIGRID,
        {"env_id": "MiniGrid-LavaCrossingS9N1-v0", "agent_view_size": 3, "actions": NAVIGATION_ACTIONS},
        None,
    ),
    "a2d_envs/MiniGrid-DoorKey-5x5-View3-v0": (
        _MINIGRID,
        {"env_id": "MiniGrid-DoorKey-5x5-v0", "agent_view_size": 3, "actions": DOOR_KEY_ACTIONS},
        None,
    ),
    "a2d_envs/MiniGrid-LavaGapS7-RGB-v0": (
        _MINIGRID,
        {
            "env_id": "MiniGrid-LavaGapS7-v0",
            "agent_view_size": 3,
            "view": "rgb",
            "tile_size": RGB_TILE_SIZE,
            "actions": NAVIGATION_ACTIONS,
        },
        None,
    ),
    "a2d_envs/MiniGrid-MemoryS7-View3-Stack4-v0": (
        _MINIGRID,
        {"env_id": "MiniGrid-MemoryS7-v0", "agent_view_size": 3, "actions": NAVIGATION_ACTIONS, "n_stack": 4},
        None,
    ),
    # The same task without the stack, for trainees with a memory of their own (RecurrentA2D, RecurrentPPO). The
    # choice rests on which of two fixed cells holds the object shown at a third: in the absolute frame those
    # are the same inputs in every episode, and one-hot cells make a key and a ball as different as any two
    # objects (scaled, they differ by a tenth), for the state and the view alike
    "a2d_envs/MiniGrid-MemoryS7-View3-v0": (
        _MINIGRID,
        {
            "env_id": "MiniGrid-MemoryS7-v0",
            "agent_view_size": 3,
            "actions": NAVIGATION_ACTIONS,
            "state_frame": "absolute",
            "encoding": "one_hot",
        },
        None,
    ),
    "a2d_envs/CartPole-HiddenVelocity-v0": (
        _HIDDEN_VELOCITY,
        {"env_id": "CartPole-v1", "position_indices": (0, 2), "n_stack": 4},
        gym.spec("CartPole-v1").max_episode_steps,
    ),
    "a2d_envs/Pendulum-HiddenVelocity-v0": (
        _HIDDEN_VELOCITY,
        {"env_id": "Pendulum-v1", "position_indices": (0, 1), "n_stack": 4},
        gym.spec("Pendulum-v1").max_episode_steps,
    ),
}
