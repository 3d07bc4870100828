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

A world here is its layout, its hidden part and its optimal returns; what the worlds share (the moves and rewards,
the views, the pixel noise, and :func:`shortest_path_actions`, the MDP-optimal policy) is in
``a2d_envs.gridworld_base``, whose public names are importable from here.
"""

from typing import Any, ClassVar

import numpy as np

from a2d_envs.gridworld_base import (  # noqa: F401
    AGENT,
    BUTTON,
    DOWN,
    FLOOR,
    GOAL,
    GOAL_REWARD,
    HAZARD,
    HAZARD_REWARD,
    LEFT,
    MOVES,
    OBSERVATION_KEYS,
    RIGHT,
    STEP_REWARD,
    UP,
    WALL,
    Cell,
    GridWorldEnv,
    shortest_path_actions,
)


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
