"""The paper's gridworlds: Frozen Lake, Tiger Door and Tiger Doors 1/2/3; and Tiger Door Memory, which needs memory.

Each environment returns a ``spaces.Dict`` observation with three views of the same world:

- ``"state"``: the omniscient, compact state the expert sees (agent one-hot over the interior cells, then the
  hidden layout: hazard one-hot for Frozen Lake; goal one-hot, hazard one-hot and button flag for the Tiger Doors);
- ``"compact"``: the partially observed, compact view (Frozen Lake: the agent one-hot only; Tiger Doors: the same
  layout as ``"state"`` with the goal, hazard and button entries zero until the button is pressed);
- ``"image"``: the partially observed pixels (6 px per cell, uint8) with Gaussian noise, in which the hazard is
  never drawn in Frozen Lake and the doors are drawn in the Tiger Doors only once the button is pressed.

In the paper's worlds the current ``"compact"`` view (or image) is a sufficient statistic of everything the trainee
has seen. ``TigerDoorMemoryEnv`` shows the doors only while the agent stands on the button, so a trainee that
maps the current view alone to actions cannot use what it saw there.

Cells are ``(x, y)``: ``x`` is the column from the left, ``y`` the row from the top; the outer ring is wall.
Actions: 0 = up (y-1), 1 = right (x+1), 2 = down (y+1), 3 = left (x-1); a move into a wall leaves the agent in
place. Every step costs -2; entering the goal adds +20 and entering the hazard adds -100, both terminating.
Episodes are truncated after ``max_steps`` steps.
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


class FrozenLakeEnv(GridWorldEnv):
    """Frozen Lake (7x7, 5x5 interior): cross from (1, 3) to the goal (5, 3) without stepping on the weak ice.

    The weak ice (the hazard) is drawn uniformly from the nine cells {2, 3, 4} x {2, 3, 4} at each reset; the
    expert sees where it is (``"state"``, length 34), the trainee does not (``"compact"`` is the agent one-hot,
    length 25; the image never shows the hazard).

    Optimal returns (episode return, undiscounted):

    - MDP (expert): 10.67 = (6 * 12 + 3 * 8) / 9 -- straight across in 4 moves (12), or a 6-move detour (8) when
      the ice is on row 3;
    - POMDP (trainee): 4 -- round the lake in 8 moves;
    - blind imitation of the expert (straight across): -26.67 = (6 * 12 - 102 - 104 - 106) / 9.
    """

    layout = (
        "#######",
        "#.....#",
        "#.....#",
        "#.....#",
        "#.....#",
        "#.....#",
        "#######",
    )
    start = (1, 3)
    goal: ClassVar[Cell] = (5, 3)
    hazard_candidates: ClassVar[tuple[Cell, ...]] = tuple((x, y) for y in (2, 3, 4) for x in (2, 3, 4))

    mdp_optimum: ClassVar[float] = 96.0 / 9.0
    pomdp_optimum: ClassVar[float] = 4.0
    blind_imitation_return: ClassVar[float] = -240.0 / 9.0

    def _layout_size(self) -> int:
        return len(self.hazard_candidates)

    def _compact_layout_size(self) -> int:
        return 0

    def _sample_layout(self) -> None:
        self.hazard_index = int(self.np_random.integers(len(self.hazard_candidates)))
        self.goal_cells = frozenset({self.goal})
        self.hazard_cells = frozenset({self.hazard_candidates[self.hazard_index]})

    def _layout_vector(self, revealed: bool) -> np.ndarray:
        if not revealed:
            return np.zeros(0, dtype=np.float32)
        one_hot = np.zeros(len(self.hazard_candidates), dtype=np.float32)
        # index (hy - 2) * 3 + (hx - 2), which is the order of hazard_candidates
        one_hot[self.hazard_index] = 1.0
        return one_hot

    def _visible_cells(self) -> dict[Cell, tuple[int, int, int]]:
        return {self.goal: GOAL}

    def _background_key(self) -> Any:
        return None


class _TigerDoorBase(GridWorldEnv):
    """Shared logic of the Tiger Doors: two doors, one goal and one tiger (hazard), revealed by a button.

    ``"state"``: agent one-hot | goal one-hot (2) | hazard one-hot (2) | pressed (1). ``"compact"`` has the same
    layout with the last five entries zero until the button is pressed. Door 0 is listed first in ``doors``.
    """

    doors: ClassVar[tuple[tuple[Cell, ...], tuple[Cell, ...]]] = ((), ())
    button: ClassVar[Cell | None] = None

    def _layout_size(self) -> int:
        return 5

    def _compact_layout_size(self) -> int:
        return 5

    def _sample_layout(self) -> None:
        self.goal_door = int(self.np_random.integers(2))
        self.goal_cells = frozenset(self.doors[self.goal_door])
        self.hazard_cells = frozenset(self.doors[1 - self.goal_door])

    def _layout_vector(self, revealed: bool) -> np.ndarray:
        vector = np.zeros(5, dtype=np.float32)
        if revealed or self.pressed:
            vector[self.goal_door] = 1.0
            vector[2 + 1 - self.goal_door] = 1.0
            vector[4] = float(self.pressed)
        return vector

    def _visible_cells(self) -> dict[Cell, tuple[int, int, int]]:
        cells = {self.button: BUTTON}
        if self.pressed:
            cells.update({cell: GOAL for cell in self.goal_cells})
            cells.update({cell: HAZARD for cell in self.hazard_cells})
        return cells

    def _background_key(self) -> Any:
        return self.goal_door if self.pressed else None


class TigerDoorEnv(_TigerDoorBase):
    """Tiger Door (7x7): from (1, 1), press the button at (1, 4) to see which door hides the tiger.

    Doors are (5, 2) (door 0, the upper door) and (5, 4); the goal is behind one of them, 50/50 at each reset.
    ``"state"`` and ``"compact"`` have length 30.

    Optimal returns: MDP (expert) 6 (7 moves straight to the goal); POMDP (trainee) 2 (button first, 9 moves);
    blind imitation of the expert -54 = (6 - 114) / 2.
    """

    layout = (
        "#######",
        "#.#####",
        "#.#...#",
        "#...###",
        "#.#...#",
        "#######",
        "#######",
    )
    start = (1, 1)
    button = (1, 4)
    doors = (((5, 2),), ((5, 4),))

    mdp_optimum: ClassVar[float] = 6.0
    pomdp_optimum: ClassVar[float] = 2.0
    blind_imitation_return: ClassVar[float] = -54.0


def _corridor_layout(door_offset: int) -> tuple[str, ...]:
    """9x9 layout with rows 3 and 4 open between the door columns ``4 -/+ door_offset``."""
    rows = []
    for y in range(9):
        rows.append("".join("." if y in (3, 4) and abs(x - 4) <= door_offset else "#" for x in range(9)))
    return tuple(rows)


class TigerDoorCorridorEnv(_TigerDoorBase):
    """Tiger Doors 1/2/3 (9x9): only rows 3 and 4 are open; start (4, 4), button (4, 3) right above it.

    The doors are the two-cell columns ``x = 4 - door_offset`` (door 0, the left one) and ``x = 4 + door_offset``,
    one goal and one hazard, 50/50 at each reset. ``"state"`` and ``"compact"`` have length 54.
    Subclasses set ``door_offset`` to 1, 2 or 3 (Tiger Door 1, 2, 3).

    Optimal returns with ``d = door_offset``: MDP 20 - 2d (d moves to the goal); POMDP 18 - 2d (button, then d
    moves); blind imitation (20 - 2d) / 2 + (-100 - 2d) / 2 = -40 - 2d.
    """

    door_offset: ClassVar[int] = 1
    start = (4, 4)
    button = (4, 3)

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        left, right = 4 - cls.door_offset, 4 + cls.door_offset
        cls.layout = _corridor_layout(cls.door_offset)
        cls.doors = (((left, 3), (left, 4)), ((right, 3), (right, 4)))
        cls.mdp_optimum = 20.0 - 2.0 * cls.door_offset
        cls.pomdp_optimum = 18.0 - 2.0 * cls.door_offset
        cls.blind_imitation_return = -40.0 - 2.0 * cls.door_offset


class TigerDoor1Env(TigerDoorCorridorEnv):
    """Tiger Door 1: doors at x = 3 and x = 5, next to the start. Optima: MDP 18, POMDP 16, blind imitation -42."""

    door_offset = 1


class TigerDoor2Env(TigerDoorCorridorEnv):
    """Tiger Door 2: doors at x = 2 and x = 6. Optima: MDP 16, POMDP 14, blind imitation -44."""

    door_offset = 2


class TigerDoor3Env(TigerDoorCorridorEnv):
    """Tiger Door 3: doors at x = 1 and x = 7. Optima: MDP 14, POMDP 12, blind imitation -46."""

    door_offset = 3


class TigerDoorMemoryEnv(_TigerDoorBase):
    """Tiger Door Memory (7x7): the button shows the doors only while the agent stands on it.

    Layout: a T. The doors are the ends of the top row, (1, 1) (door 0, the left door) and (5, 1); a one-cell
    corridor ``x = 3`` runs down from the junction (3, 1) to the button (3, 5), a dead end. The agent starts in the
    middle of it, at (3, 3). The goal is behind one door and the tiger (hazard) behind the other, 50/50 at each
    reset. ``"state"`` (length 30) is agent one-hot | goal one-hot | hazard one-hot | pressed (the button was
    visited), as in Tiger Door; ``"compact"`` (length 30) equals it while the agent stands on the button and has
    zeros after the agent one-hot everywhere else; the image draws the doors only while the agent is on the button.

    Why this layout: the button is a dead end, so the agent leaves it by the same cell, (3, 4), whatever it saw
    there, and its position cannot carry the layout. From the button to the junction (3, 1), where it must choose
    a door, it takes 4 moves and sees 4 views, (3, 4), (3, 3), (3, 2) and (3, 1), that are the same in both
    layouts; one of them is the start's view, where at reset it had to go down instead of up. So the trainee must
    remember for at least 4 steps both that it has been on the button and what it saw there.

    Optimal returns (episode return, undiscounted):

    - MDP (expert): 12 -- up to the junction and on to the goal, 4 moves;
    - POMDP with memory (a policy of the history, the trainee's belief): 4 -- down onto the button (2 moves), then
      up to the junction (4) and to the goal it saw (2), 8 moves. Without visiting the button the belief stays
      50/50 and the best is the gamble below;
    - best memoryless (any policy, deterministic or stochastic, of the current view alone): -48, the gamble:
      straight to a door, (12 - 108) / 2. Proof: the views differ between the layouts only on the button, which
      is always left by (3, 4); so if the two layouts' episodes are run on the same random numbers wherever the
      views agree, they visit the same sequence of corridor cells (the button's layout-dependent action only
      changes how long the agent stays on it) and enter the same door, or none. A door is at least 4 moves from
      the start, so in each such pair one episode gets at most 20 - 8 = 12 (the goal; -200 if truncated first),
      the other at most -100 - 8 = -108 (the tiger; or -200), and with no door both get -200: the pair's mean is
      at most -48, and so is the expectation;
    - blind imitation of the expert (its actions averaged over the layouts: up, up, then left or right 50/50):
      -48 = (12 - 108) / 2.
    """

    layout = (
        "#######",
        "#.....#",
        "###.###",
        "###.###",
        "###.###",
        "###.###",
        "#######",
    )
    start = (3, 3)
    button = (3, 5)
    doors = (((1, 1),), ((5, 1),))

    mdp_optimum: ClassVar[float] = 12.0
    #: The optimum of the POMDP, whose policies may depend on the whole history (i.e. have memory)
    pomdp_optimum: ClassVar[float] = 4.0
    memoryless_optimum: ClassVar[float] = -48.0
    blind_imitation_return: ClassVar[float] = -48.0

    def _on_button(self) -> bool:
        return self.agent == self.button

    def _layout_vector(self, revealed: bool) -> np.ndarray:
        vector = np.zeros(5, dtype=np.float32)
        if revealed or self._on_button():
            vector[self.goal_door] = 1.0
            vector[2 + 1 - self.goal_door] = 1.0
            vector[4] = float(self.pressed)
        return vector

    def _visible_cells(self) -> dict[Cell, tuple[int, int, int]]:
        cells = {self.button: BUTTON}
        if self._on_button():
            cells.update({cell: GOAL for cell in self.goal_cells})
            cells.update({cell: HAZARD for cell in self.hazard_cells})
        return cells

    def _background_key(self) -> Any:
        return self.goal_door if self._on_button() else None
