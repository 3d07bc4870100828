"""What the gridworlds of :mod:`a2d_envs.gridworlds` share: :class:`GridWorldEnv`, their base class, with the moves,
the rewards, the three views and the pixel noise; and :func:`shortest_path_actions`, the MDP-optimal policy of a
layout.

Cells are ``(x, y)``: ``x`` is the column from the left, ``y`` the row from the top; the outer ring is wall.
Actions: 0 = up (y-1), 1 = right (x+1), 2 = down (y+1), 3 = left (x-1); a move into a wall leaves the agent in
place. Every step costs -2; entering the goal adds +20 and entering the hazard adds -100, both terminating.
Episodes are truncated after ``max_steps`` steps. A world (a subclass) sets the walls, the start and button cells,
and how its hidden layout is drawn and shown; the paper's worlds are in :mod:`a2d_envs.gridworlds`, which the
public names of this module are importable from too.
"""

from collections import deque
from collections.abc import Sequence
from statistics import NormalDist
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from a2d_envs.validation import check_view_arguments

Cell = tuple[int, int]

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = ((0, -1), (1, 0), (0, 1), (-1, 0))  # (dx, dy) per action

STEP_REWARD = -2.0
GOAL_REWARD = 20.0
HAZARD_REWARD = -100.0

OBSERVATION_KEYS = ("state", "compact", "image")

# RGB colours of the pixel observation (the paper's figure: agent red, goal green, hazard blue, button pink)
FLOOR = (0, 0, 0)
WALL = (128, 128, 128)
AGENT = (255, 0, 0)
GOAL = (0, 255, 0)
HAZARD = (0, 0, 255)
BUTTON = (255, 0, 255)


# Every channel value a clean image can hold; the noise table has one row per value
_PIXEL_LEVELS = np.unique(np.array([FLOOR, WALL, AGENT, GOAL, HAZARD, BUTTON], dtype=np.uint8))
_NOISE_TABLE_WIDTH = 1 << 16
_NOISE_TABLES: dict[float, np.ndarray] = {}


def shortest_path_actions(env: "GridWorldEnv") -> dict[Cell, int]:
    """The MDP-optimal action in every cell from which the goal can be reached, in the current layout of ``env``.

    Every step costs the same and entering the goal ends the episode, so the shortest path to a goal cell that
    avoids the hazard is the MDP optimum: a breadth-first search back from the goal over the env's own walls, goal
    and hazard cells. Ties go to the lowest action index. This is the omniscient expert that the asymmetric
    imitation (AIL) of the paper imitates.

    :param env: A gridworld (``env.unwrapped`` of a made env), after ``reset``
    :return: ``{(x, y): action}`` for every cell but the goal's
    """
    blocked = set(env.hazard_cells)
    distance = {cell: 0 for cell in env.goal_cells}
    frontier = deque(env.goal_cells)
    while frontier:
        x, y = frontier.popleft()
        for dx, dy in MOVES:
            previous = (x - dx, y - dy)
            if not env.walls[previous[1], previous[0]] and previous not in distance and previous not in blocked:
                distance[previous] = distance[(x, y)] + 1
                frontier.append(previous)
    actions = {}
    for (x, y), steps in distance.items():
        if steps > 0:
            actions[(x, y)] = next(
                action for action, (dx, dy) in enumerate(MOVES) if distance.get((x + dx, y + dy), -1) == steps - 1
            )
    return actions


def _noise_table(image_noise: float) -> np.ndarray:
    """Flat table ``[level * 2**16 + u] -> clip(round(level + 255 * image_noise * z_u), 0, 255)``.

    ``z_u`` are the 2**16 equiprobable quantiles of the standard normal (rescaled to unit variance), so a uniform
    16-bit ``u`` yields Gaussian pixel noise of standard deviation ``image_noise`` (tails cut at 4.3 sigma).
    """
    if image_noise not in _NOISE_TABLES:
        normal = NormalDist()
        quantiles = np.array([normal.inv_cdf((u + 0.5) / _NOISE_TABLE_WIDTH) for u in range(_NOISE_TABLE_WIDTH)])
        quantiles /= quantiles.std()
        noisy = _PIXEL_LEVELS[:, None].astype(np.float64) + 255.0 * image_noise * quantiles[None, :]
        _NOISE_TABLES[image_noise] = np.clip(np.rint(noisy), 0, 255).astype(np.uint8).ravel()
    return _NOISE_TABLES[image_noise]


def _parse_walls(layout: Sequence[str]) -> np.ndarray:
    """Boolean wall mask indexed ``[y, x]`` from rows of ``#`` (wall) and any other character (open)."""
    rows = [row.replace(" ", "") for row in layout]
    if len({len(row) for row in rows}) != 1:
        raise ValueError(f"Every layout row must have the same width, got {rows}")
    return np.array([[char == "#" for char in row] for row in rows], dtype=bool)


class GridWorldEnv(gym.Env):
    """Base class of the A2D gridworlds.

    Subclasses define the walls, the start and button cells, and how the hidden layout (which cells are goal and
    hazard) is drawn at each reset.

    :param max_steps: number of steps after which the episode is truncated
    :param image_noise: standard deviation of the Gaussian pixel noise, as a fraction of full scale (the paper
        uses 0.05); with ``0.0`` the image is a deterministic function of what the trainee may know
    :param observation_keys: the views to return, a subset of ``("state", "compact", "image")``; dropping
        ``"image"`` skips rendering and noise, which makes the env several times faster
    :param render_mode: ``"rgb_array"`` renders a large, clean picture for people that shows everything,
        including what the trainee cannot see
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 4}

    tile_size: ClassVar[int] = 6
    render_tile_size: ClassVar[int] = 32

    #: Layout rows, ``#`` for walls; set by subclasses
    layout: ClassVar[Sequence[str]] = ()
    start: ClassVar[Cell] = (1, 1)
    button: ClassVar[Cell | None] = None

    def __init__(
        self,
        max_steps: int = 100,
        image_noise: float = 0.05,
        observation_keys: Sequence[str] = OBSERVATION_KEYS,
        render_mode: str | None = None,
    ) -> None:
        if int(max_steps) != max_steps or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        if not np.isfinite(image_noise) or image_noise < 0:
            raise ValueError(
                f"image_noise must be a non-negative fraction of full scale (e.g. 0.05), got {image_noise!r}"
            )
        check_view_arguments(observation_keys, OBSERVATION_KEYS, render_mode, self.metadata["render_modes"])
        self.max_steps = int(max_steps)
        self.image_noise = float(image_noise)
        self.observation_keys = tuple(key for key in OBSERVATION_KEYS if key in observation_keys)
        self.render_mode = render_mode

        self.walls = _parse_walls(self.layout)
        self.height, self.width = self.walls.shape
        # Interior width: the agent one-hot indexes (y - 1) * interior_width + (x - 1)
        self.interior_width = self.width - 2
        self.num_interior = (self.width - 2) * (self.height - 2)

        state_size = self.num_interior + self._layout_size()
        compact_size = self.num_interior + self._compact_layout_size()
        image_shape = (self.height * self.tile_size, self.width * self.tile_size, 3)
        all_spaces = {
            "state": spaces.Box(0.0, 1.0, (state_size,), dtype=np.float32),
            "compact": spaces.Box(0.0, 1.0, (compact_size,), dtype=np.float32),
            "image": spaces.Box(0, 255, image_shape, dtype=np.uint8),
        }
        self.observation_space = spaces.Dict({key: all_spaces[key] for key in self.observation_keys})
        self.action_space = spaces.Discrete(4)

        self._background_cache: dict[Any, np.ndarray] = {}
        self._noise_table = _noise_table(self.image_noise)
        self._agent_rows = np.searchsorted(_PIXEL_LEVELS, np.array(AGENT, dtype=np.uint8)).astype(np.int32)
        self._agent_rows *= _NOISE_TABLE_WIDTH
        # random_raw yields 64-bit words, four 16-bit draws each
        self._raw_draws = -(-int(np.prod(image_shape)) // 4)

        self.agent: Cell = self.start
        self.pressed = False
        self.goal_cells: frozenset[Cell] = frozenset()
        self.hazard_cells: frozenset[Cell] = frozenset()
        self.num_steps = 0

    # ----- hooks for subclasses -----

    def _layout_size(self) -> int:
        """Length of the hidden-layout part of ``"state"``."""
        raise NotImplementedError

    def _compact_layout_size(self) -> int:
        """Length of the layout part of ``"compact"``."""
        raise NotImplementedError

    def _sample_layout(self) -> None:
        """Draw the hidden layout with ``self.np_random``: sets ``goal_cells``, ``hazard_cells`` and its index."""
        raise NotImplementedError

    def _layout_vector(self, revealed: bool) -> np.ndarray:
        """The layout part of ``"state"`` (``revealed=True``) or of ``"compact"``."""
        raise NotImplementedError

    def _visible_cells(self) -> dict[Cell, tuple[int, int, int]]:
        """Cells drawn in the trainee's image (besides walls and agent) and their colours."""
        raise NotImplementedError

    def _background_key(self) -> Any:
        """A hashable key of everything ``_visible_cells`` depends on (the image background is cached on it)."""
        raise NotImplementedError

    # ----- gymnasium API -----

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.agent = self.start
        self.pressed = False
        self.num_steps = 0
        self._sample_layout()
        return self._observation(), self._info()

    def step(self, action):
        move = int(action)
        if move != action or not 0 <= move < 4:
            raise ValueError(f"Invalid action {action!r}: expected an integer in [0, 4)")
        dx, dy = MOVES[move]
        x, y = self.agent[0] + dx, self.agent[1] + dy
        if not self.walls[y, x]:
            self.agent = (x, y)
        self.num_steps += 1

        reward = STEP_REWARD
        terminated = False
        if self.agent in self.goal_cells:
            reward += GOAL_REWARD
            terminated = True
        elif self.agent in self.hazard_cells:
            reward += HAZARD_REWARD
            terminated = True
        elif self.agent == self.button:
            self.pressed = True
        truncated = not terminated and self.num_steps >= self.max_steps
        info = self._info()
        if terminated or truncated:
            info["is_success"] = self.agent in self.goal_cells
        return self._observation(), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        cells = {cell: GOAL for cell in self.goal_cells}
        cells.update({cell: HAZARD for cell in self.hazard_cells})
        if self.button is not None:
            cells[self.button] = BUTTON
        cells[self.agent] = AGENT
        frame = self._draw(cells, self.render_tile_size)
        # Thin grid lines make the cells countable for people
        frame[:: self.render_tile_size, :] = 60
        frame[:, :: self.render_tile_size] = 60
        return frame

    # ----- observations -----

    def _info(self) -> dict[str, Any]:
        return {"agent": self.agent, "pressed": self.pressed}

    def _agent_one_hot(self) -> np.ndarray:
        one_hot = np.zeros(self.num_interior, dtype=np.float32)
        one_hot[(self.agent[1] - 1) * self.interior_width + (self.agent[0] - 1)] = 1.0
        return one_hot

    def _observation(self) -> dict[str, np.ndarray]:
        obs = {}
        agent = (
            self._agent_one_hot() if ("state" in self.observation_keys or "compact" in self.observation_keys) else None
        )
        if "state" in self.observation_keys:
            obs["state"] = np.concatenate([agent, self._layout_vector(revealed=True)])
        if "compact" in self.observation_keys:
            obs["compact"] = np.concatenate([agent, self._layout_vector(revealed=False)])
        if "image" in self.observation_keys:
            obs["image"] = self._image()
        return obs

    def _draw(self, cells: dict[Cell, tuple[int, int, int]], tile: int) -> np.ndarray:
        grid = np.zeros((self.height, self.width, 3), dtype=np.uint8)
        grid[self.walls] = WALL
        for (x, y), colour in cells.items():
            grid[y, x] = colour
        return np.repeat(np.repeat(grid, tile, axis=0), tile, axis=1)

    def _image(self) -> np.ndarray:
        key = self._background_key()
        background = self._background_cache.get(key)
        if background is None:
            clean = self._draw(self._visible_cells(), self.tile_size)
            # Row of each pixel's clean value in the noise table, pre-multiplied by the table's width
            background = np.searchsorted(_PIXEL_LEVELS, clean).astype(np.int32) * _NOISE_TABLE_WIDTH
            self._background_cache[key] = background
        t = self.tile_size
        x, y = self.agent
        rows = background.copy()
        rows[y * t : (y + 1) * t, x * t : (x + 1) * t] = self._agent_rows
        if self.image_noise == 0.0:
            return _PIXEL_LEVELS[rows // _NOISE_TABLE_WIDTH]
        # One uniform 16-bit draw per pixel picks a Gaussian quantile from the noise table: the same
        # distribution as clip(round(clean + N(0, sigma^2))), without drawing a normal per pixel
        uniform = self.np_random.bit_generator.random_raw(self._raw_draws).view(np.uint16)[: rows.size]
        rows += uniform.reshape(rows.shape)
        return self._noise_table.take(rows)
