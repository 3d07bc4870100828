"""Tests of the paper's gridworlds (``a2d_envs``) against their specification.

The specification is restated here independently of ``envs/gridworlds.py`` (layouts, cells, one-hot indices,
rewards, optimal returns), so that a change to the environments that breaks the spec fails a test. The optimal
returns are checked three ways: the literal numbers of the issue's table, the class attributes, and an exact
dynamic programme over the trainee's beliefs (which proves they are optimal, not just reachable).
"""

import functools
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import a2d_envs
from a2d_envs.gridworlds import AGENT, BUTTON, FLOOR, GOAL, HAZARD, WALL, GridWorldEnv, shortest_path_actions

Cell = tuple[int, int]

UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = {UP: (0, -1), RIGHT: (1, 0), DOWN: (0, 1), LEFT: (-1, 0)}


# ----- the specification, restated from the issue -----


@dataclass(frozen=True)
class Spec:
    """What the issue says about one environment."""

    env_id: str
    env_class: type[GridWorldEnv]
    rows: tuple[str, ...]  # "#" wall, anything else open
    start: Cell
    button: Cell | None
    # (goal cells, hazard cells) per hidden layout, in the order of the layout one-hot of "state"
    layouts: tuple[tuple[frozenset[Cell], frozenset[Cell]], ...]
    # The table, literally
    mdp: float
    pomdp: float
    blind: float
    state_size: int
    compact_size: int

    @property
    def walls(self) -> np.ndarray:
        return np.array([[char == "#" for char in row] for row in self.rows], dtype=bool)

    @property
    def size(self) -> int:
        return len(self.rows)

    @property
    def num_interior(self) -> int:
        return (self.size - 2) ** 2

    def agent_index(self, cell: Cell) -> int:
        """Index of the agent one-hot, ``(y - 1) * w + (x - 1)`` with ``w`` the interior width."""
        return (cell[1] - 1) * (self.size - 2) + (cell[0] - 1)

    def move(self, cell: Cell, action: int) -> Cell:
        dx, dy = MOVES[action]
        nxt = (cell[0] + dx, cell[1] + dy)
        return cell if self.walls[nxt[1], nxt[0]] else nxt


def _frozen_lake_spec() -> Spec:
    # Hazard one-hot index (hy - 2) * 3 + (hx - 2)
    hazards = [(2 + k % 3, 2 + k // 3) for k in range(9)]
    return Spec(
        env_id="a2d_envs/FrozenLake-v0",
        env_class=a2d_envs.FrozenLakeEnv,
        rows=("#######",) + ("#.....#",) * 5 + ("#######",),
        start=(1, 3),
        button=None,
        layouts=tuple((frozenset({(5, 3)}), frozenset({hazard})) for hazard in hazards),
        mdp=10.67,
        pomdp=4.0,
        blind=-26.67,
        state_size=34,
        compact_size=25,
    )


def _tiger_door_spec() -> Spec:
    upper, lower = frozenset({(5, 2)}), frozenset({(5, 4)})
    return Spec(
        env_id="a2d_envs/TigerDoor-v0",
        env_class=a2d_envs.TigerDoorEnv,
        # The picture: A start (1, 1), B button (1, 4), D doors (5, 2) and (5, 4)
        rows=(
            "#######",
            "#A#####",
            "#.#..D#",
            "#...###",
            "#B#..D#",
            "#######",
            "#######",
        ),
        start=(1, 1),
        button=(1, 4),
        # Layout index = the goal door; door 0 is the upper door
        layouts=((upper, lower), (lower, upper)),
        mdp=6.0,
        pomdp=2.0,
        blind=-54.0,
        state_size=30,
        compact_size=30,
    )


def _corridor_spec(number: int, mdp: float, pomdp: float, blind: float) -> Spec:
    left_x, right_x = 4 - number, 4 + number
    rows = tuple("".join("." if y in (3, 4) and left_x <= x <= right_x else "#" for x in range(9)) for y in range(9))
    left, right = frozenset({(left_x, 3), (left_x, 4)}), frozenset({(right_x, 3), (right_x, 4)})
    return Spec(
        env_id=f"a2d_envs/TigerDoor{number}-v0",
        env_class=getattr(a2d_envs, f"TigerDoor{number}Env"),
        rows=rows,
        start=(4, 4),
        button=(4, 3),
        layouts=((left, right), (right, left)),  # door 0 is the left column
        mdp=mdp,
        pomdp=pomdp,
        blind=blind,
        state_size=54,
        compact_size=54,
    )


SPECS = {
    "FrozenLake": _frozen_lake_spec(),
    "TigerDoor": _tiger_door_spec(),
    "TigerDoor1": _corridor_spec(1, mdp=18.0, pomdp=16.0, blind=-42.0),
    "TigerDoor2": _corridor_spec(2, mdp=16.0, pomdp=14.0, blind=-44.0),
    "TigerDoor3": _corridor_spec(3, mdp=14.0, pomdp=12.0, blind=-46.0),
}
ALL = list(SPECS)
TIGER_DOORS = [name for name in SPECS if name.startswith("TigerDoor")]
CORRIDORS = ["TigerDoor1", "TigerDoor2", "TigerDoor3"]


def layout_index(spec: Spec, state: np.ndarray) -> int:
    """The hidden layout, read from the expert's ``"state"`` vector."""
    hidden = state[spec.num_interior :]
    if spec.button is None:
        return int(np.argmax(hidden))
    return int(np.argmax(hidden[:2]))  # the goal one-hot


@functools.cache
def layout_seeds(name: str) -> tuple[int, ...]:
    """For each layout, a seed whose reset draws it: lets tests enumerate the layouts through the env's own reset."""
    spec = SPECS[name]
    env = spec.env_class(observation_keys=("state",))
    seeds: dict[int, int] = {}
    for seed in range(10_000):
        obs, _ = env.reset(seed=seed)
        seeds.setdefault(layout_index(spec, obs["state"]), seed)
        if len(seeds) == len(spec.layouts):
            return tuple(seeds[k] for k in range(len(spec.layouts)))
    raise AssertionError(f"{name}: only layouts {sorted(seeds)} drawn in 10,000 seeds")


# ----- exact optimal values by dynamic programming over beliefs -----


def optimal_value(spec: Spec, knows_layout: str, horizon: int = 100) -> float:
    """Exact optimal expected return of an agent that knows the layout ``"always"`` (the expert), ``"never"``
    (the Frozen Lake trainee) or once the button is pressed (``"button"``, the Tiger Door trainee).

    The agent's belief is the set of layouts consistent with what it has seen (uniform over them, since the prior
    is uniform and observations are deterministic): a belief-MDP over (cell, pressed, belief), solved by backward
    induction over the truncation horizon with the issue's rewards.
    """
    everything = frozenset(range(len(spec.layouts)))
    initial = (
        [(spec.start, False, frozenset({k})) for k in everything]
        if knows_layout == "always"
        else [(spec.start, False, everything)]
    )

    # Enumerate reachable belief states and, per action, their outcomes (probability, reward, next state or None)
    outcomes: dict[tuple, list[list[tuple[float, float, tuple | None]]]] = {}
    frontier = list(initial)
    while frontier:
        state = frontier.pop()
        if state in outcomes:
            continue
        cell, pressed, belief = state
        per_action = []
        for action in MOVES:
            nxt = spec.move(cell, action)
            now_pressed = pressed or nxt == spec.button
            results: list[tuple[float, float, tuple | None]] = []
            survivors = []
            for k in sorted(belief):
                goal, hazard = spec.layouts[k]
                if nxt in goal:
                    results.append((1.0 / len(belief), 18.0, None))
                elif nxt in hazard:
                    results.append((1.0 / len(belief), -102.0, None))
                else:
                    survivors.append(k)
            if survivors:
                if knows_layout == "always" or (knows_layout == "button" and now_pressed):
                    groups = [frozenset({k}) for k in survivors]
                else:
                    groups = [frozenset(survivors)]
                for group in groups:
                    nxt_state = (nxt, now_pressed, group)
                    results.append((len(group) / len(belief), -2.0, nxt_state))
                    frontier.append(nxt_state)
            per_action.append(results)
        outcomes[state] = per_action

    # Backward induction: value[s] is the optimal return with `steps_left` steps before truncation
    value = dict.fromkeys(outcomes, 0.0)
    for _ in range(horizon):
        new_value = {
            state: max(
                sum(p * (r + (value[nxt] if nxt is not None else 0.0)) for p, r, nxt in results)
                for results in per_action
            )
            for state, per_action in outcomes.items()
        }
        converged = all(abs(new_value[s] - value[s]) < 1e-9 for s in value)
        value = new_value
        if converged:
            # A fixed point of the backup stays one for every longer horizon
            break
    return float(np.mean([value[state] for state in initial]))


@pytest.mark.parametrize("name", ALL)
def test_table_and_class_attributes(name):
    spec = SPECS[name]
    env_class = spec.env_class
    # The table is rounded to two decimals; the class attributes are exact
    assert round(env_class.mdp_optimum, 2) == spec.mdp
    assert round(env_class.pomdp_optimum, 2) == spec.pomdp
    assert round(env_class.blind_imitation_return, 2) == spec.blind
    if name == "FrozenLake":
        assert env_class.mdp_optimum == pytest.approx((6 * 12 + 3 * 8) / 9)
        assert env_class.blind_imitation_return == pytest.approx((6 * 12 - 102 - 104 - 106) / 9)


@pytest.mark.parametrize("name", ALL)
def test_optima_are_optimal(name):
    """The class attributes are the true optima: exact DP over the layouts, the horizon and the trainee's beliefs."""
    spec = SPECS[name]
    trainee_knows = "never" if spec.button is None else "button"
    mdp, pomdp = optimal_value(spec, "always"), optimal_value(spec, trainee_knows)
    assert mdp == pytest.approx(spec.env_class.mdp_optimum, abs=1e-9)
    assert pomdp == pytest.approx(spec.env_class.pomdp_optimum, abs=1e-9)
    assert round(mdp, 2) == spec.mdp and round(pomdp, 2) == spec.pomdp


# ----- scripted policies in the real environments -----

# A policy maps (observation, step index) to an action
Policy = Callable[[dict, int], int]


def route(actions: list[int]) -> Policy:
    def act(obs: dict, t: int) -> int:
        return actions[t]

    return act


def frozen_lake_expert(obs: dict, t: int) -> int:
    spec = SPECS["FrozenLake"]
    hazard = spec.layouts[layout_index(spec, obs["state"])][1]
    ((_, hazard_y),) = hazard
    # Straight across (4 moves) unless the weak ice is on row 3; then over row 2 (6 moves)
    actions = [UP, RIGHT, RIGHT, RIGHT, RIGHT, DOWN] if hazard_y == 3 else [RIGHT] * 4
    return actions[t]


def tiger_door_expert(obs: dict, t: int) -> int:
    goal_door = layout_index(SPECS["TigerDoor"], obs["state"])
    # Down to the corridor, right, then up to the upper door (door 0) or down to the lower one: 7 moves
    return [DOWN, DOWN, RIGHT, RIGHT, UP if goal_door == 0 else DOWN, RIGHT, RIGHT][t]


def tiger_door_trainee(obs: dict, t: int) -> int:
    """Button first (3 moves), back to the junction (3 moves), then the door that the pressed button revealed."""
    if t < 6:
        return [DOWN, DOWN, DOWN, UP, RIGHT, RIGHT][t]
    goal = obs["compact"][25:27]
    assert goal.sum() == 1.0, "the button was pressed, so the compact view must show the goal"
    return [UP if goal[0] == 1.0 else DOWN, RIGHT, RIGHT][t - 6]


def corridor_expert(obs: dict, t: int) -> int:
    """Straight along row 4 to the goal column (door 0 is the left one)."""
    goal_door = int(np.argmax(obs["state"][49:51]))
    return LEFT if goal_door == 0 else RIGHT


def corridor_trainee(obs: dict, t: int) -> int:
    """Up onto the button, then along row 3 to the door that it revealed."""
    if t == 0:
        return UP
    goal = obs["compact"][49:51]
    assert goal.sum() == 1.0, "the button was pressed, so the compact view must show the goal"
    return LEFT if goal[0] == 1.0 else RIGHT


def expert_policy(name: str) -> Policy:
    if name == "FrozenLake":
        return frozen_lake_expert
    if name == "TigerDoor":
        return tiger_door_expert
    return corridor_expert


def trainee_policy(name: str) -> Policy:
    if name == "FrozenLake":
        return route([UP, UP, RIGHT, RIGHT, RIGHT, RIGHT, DOWN, DOWN])  # round the lake on row 1
    if name == "TigerDoor":
        return tiger_door_trainee
    return corridor_trainee


def blind_imitation_policy(name: str) -> Policy:
    """What a trainee imitating the expert without seeing the layout does: one fixed expert route."""
    if name == "FrozenLake":
        return route([RIGHT] * 4)
    if name == "TigerDoor":
        return route([DOWN, DOWN, RIGHT, RIGHT, UP, RIGHT, RIGHT])
    return route([LEFT] * int(name[-1]))


def rollout(env: gym.Env, policy: Policy, seed: int) -> tuple[float, int, bool, bool, dict]:
    obs, _ = env.reset(seed=seed)
    total, t = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, t))
        total += reward
        t += 1
        if terminated or truncated:
            return total, t, terminated, truncated, info


def returns_per_layout(name: str, policy: Policy) -> list[float]:
    spec = SPECS[name]
    env = spec.env_class(observation_keys=("state", "compact"))
    return [rollout(env, policy, seed)[0] for seed in layout_seeds(name)]


@pytest.mark.parametrize("name", ALL)
def test_expert_reaches_mdp_optimum(name):
    spec = SPECS[name]
    returns = returns_per_layout(name, expert_policy(name))
    assert np.mean(returns) == pytest.approx(spec.env_class.mdp_optimum, abs=1e-9)
    assert round(float(np.mean(returns)), 2) == spec.mdp
    if name == "FrozenLake":
        # 12 straight across, 8 with the detour when the ice is on row 3 (layouts 3, 4, 5)
        assert returns == [12, 12, 12, 8, 8, 8, 12, 12, 12]
    else:
        assert returns == [spec.mdp] * 2  # deterministic given the layout


@pytest.mark.parametrize("name", ALL)
def test_shortest_path_actions_are_the_mdp_expert(name):
    """The public BFS expert earns exactly what the hand-written expert earns, layout by layout."""
    env = SPECS[name].env_class(observation_keys=("state", "compact"))

    def shortest_path(obs: dict, t: int) -> int:
        return shortest_path_actions(env)[env.agent]

    returns = [rollout(env, shortest_path, seed)[0] for seed in layout_seeds(name)]
    assert returns == returns_per_layout(name, expert_policy(name))


@pytest.mark.parametrize("name", ALL)
def test_trainee_reaches_pomdp_optimum_every_episode(name):
    """The trainee's optimal routes do not depend on the layout: exact return in every episode."""
    spec = SPECS[name]
    env = spec.env_class(observation_keys=("state", "compact"))
    policy = trainee_policy(name)
    for seed in list(layout_seeds(name)) + list(range(20)):
        total, steps, terminated, truncated, info = rollout(env, policy, seed)
        assert total == spec.pomdp == spec.env_class.pomdp_optimum
        assert terminated and not truncated and info["is_success"]
    expected_steps = {"FrozenLake": 8, "TigerDoor": 9, "TigerDoor1": 2, "TigerDoor2": 3, "TigerDoor3": 4}
    assert steps == expected_steps[name]


def test_frozen_lake_round_the_lake_below():
    env = a2d_envs.FrozenLakeEnv(observation_keys=("state",))
    policy = route([DOWN, DOWN, RIGHT, RIGHT, RIGHT, RIGHT, UP, UP])
    assert [rollout(env, policy, seed)[0] for seed in layout_seeds("FrozenLake")] == [4.0] * 9


@pytest.mark.parametrize("name", ALL)
def test_blind_imitation_return(name):
    spec = SPECS[name]
    returns = returns_per_layout(name, blind_imitation_policy(name))
    assert np.mean(returns) == pytest.approx(spec.env_class.blind_imitation_return, abs=1e-9)
    assert round(float(np.mean(returns)), 2) == spec.blind
    if name == "FrozenLake":
        # Through the ice after 1, 2 or 3 moves when it is on row 3
        assert returns == [12, 12, 12, -102, -104, -106, 12, 12, 12]
    elif name == "TigerDoor":
        assert returns == [6, -114]
    else:
        offset = int(name[-1])
        assert returns == [20 - 2 * offset, -100 - 2 * offset]


@pytest.mark.parametrize("name", ALL)
def test_layouts_uniform(name):
    spec = SPECS[name]
    env = spec.env_class(observation_keys=("state",))
    num = 200 * len(spec.layouts)
    counts = np.bincount(
        [layout_index(spec, env.reset(seed=seed)[0]["state"]) for seed in range(num)], minlength=len(spec.layouts)
    )
    # ~5 standard deviations of a binomial(num, 1/k) count
    k = len(spec.layouts)
    assert np.all(np.abs(counts - num / k) < 5 * np.sqrt(num / k * (1 - 1 / k))), counts


# ----- dynamics, vectors and images against the spec -----


def expected_clean_image(spec: Spec, agent: Cell, pressed: bool, layout: int) -> np.ndarray:
    """The trainee's image as the issue defines it (6 px per cell), before noise."""
    grid = np.zeros((spec.size, spec.size, 3), dtype=np.uint8)
    grid[:] = FLOOR
    grid[spec.walls] = WALL
    goal, hazard = spec.layouts[layout]
    if spec.button is None:
        for cell in goal:  # Frozen Lake: the goal is drawn, the hazard never
            grid[cell[1], cell[0]] = GOAL
    else:
        grid[spec.button[1], spec.button[0]] = BUTTON
        if pressed:  # Tiger Doors: both doors once the button is pressed
            for cell in goal:
                grid[cell[1], cell[0]] = GOAL
            for cell in hazard:
                grid[cell[1], cell[0]] = HAZARD
    grid[agent[1], agent[0]] = AGENT
    return np.repeat(np.repeat(grid, 6, axis=0), 6, axis=1)


def test_colours_are_the_papers():
    # Paper, Figure 1: agent red, goal green, hazard blue, button pink
    assert (AGENT, GOAL, HAZARD, BUTTON, FLOOR) == ((255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 0, 255), (0, 0, 0))
    assert WALL == (128, 128, 128)


@pytest.mark.parametrize("name", ALL)
def test_spaces(name):
    spec = SPECS[name]
    env = spec.env_class()
    np.testing.assert_array_equal(env.walls, spec.walls)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Dict) and set(space.spaces) == {"state", "compact", "image"}
    assert space["state"].shape == (spec.state_size,) and space["state"].dtype == np.float32
    assert space["compact"].shape == (spec.compact_size,) and space["compact"].dtype == np.float32
    assert space["image"].shape == (6 * spec.size, 6 * spec.size, 3) and space["image"].dtype == np.uint8
    assert space["image"].shape[:2] == {7: (42, 42), 9: (54, 54)}[spec.size]
    assert env.action_space == gym.spaces.Discrete(4)


@pytest.mark.parametrize("name", ALL)
def test_dynamics_vectors_and_images_match_spec(name):
    """Random actions over many episodes: position, reward, termination, button, ``"state"``, ``"compact"`` and the
    noise-free image all match the spec, step by step."""
    spec = SPECS[name]
    env = spec.env_class(image_noise=0.0)
    rng = np.random.default_rng(0)
    n = spec.num_interior
    for episode in range(60):
        obs, info = env.reset(seed=episode)
        layout = layout_index(spec, obs["state"])
        goal, hazard = spec.layouts[layout]
        cell, pressed = spec.start, False
        for t in range(1, 101):
            # Check the observation of the current step
            agent = np.zeros(n, dtype=np.float32)
            agent[spec.agent_index(cell)] = 1.0
            if spec.button is None:
                hidden = np.zeros(9, dtype=np.float32)
                hidden[layout] = 1.0
                compact = agent
            else:
                hidden = np.zeros(5, dtype=np.float32)
                hidden[layout] = 1.0  # goal one-hot
                hidden[2 + 1 - layout] = 1.0  # hazard one-hot: the other door
                hidden[4] = float(pressed)
                compact = np.concatenate([agent, hidden if pressed else np.zeros(5, dtype=np.float32)])
            np.testing.assert_array_equal(obs["state"], np.concatenate([agent, hidden]))
            np.testing.assert_array_equal(obs["compact"], compact)
            np.testing.assert_array_equal(obs["image"], expected_clean_image(spec, cell, pressed, layout))
            assert info["agent"] == cell and info["pressed"] == pressed

            action = int(rng.integers(4))
            cell = spec.move(cell, action)
            expected_reward = -2.0 + (20.0 if cell in goal else -100.0 if cell in hazard else 0.0)
            pressed = pressed or cell == spec.button
            obs, reward, terminated, truncated, info = env.step(action)
            assert reward == expected_reward
            assert terminated == (cell in goal or cell in hazard)
            assert truncated == (not terminated and t == 100)
            if terminated or truncated:
                assert info["is_success"] == (cell in goal)
                break


@pytest.mark.parametrize("name", ALL)
def test_state_layout_indices_by_behaviour(name):
    """Walking into the cell that ``"state"`` names as goal (hazard) gives +18 (-102): the indices mean what they
    say, independently of the env's internals."""
    spec = SPECS[name]
    env = spec.env_class(observation_keys=("state",))
    n = spec.num_interior
    for seed in layout_seeds(name):
        obs, _ = env.reset(seed=seed)
        hidden = obs["state"][n:]
        if name == "FrozenLake":
            (k,) = np.flatnonzero(hidden)
            hx, hy = 2 + k % 3, 2 + k // 3  # index (hy - 2) * 3 + (hx - 2)
            # Along row 1, down column hx to row hy - 1, then one step down onto the ice
            actions = [UP] * 2 + [RIGHT] * (hx - 1) + [DOWN] * (hy - 1)
            rewards = [env.step(a)[1] for a in actions]
            assert rewards[-1] == -102.0 and env.agent == (hx, hy)
        elif name == "TigerDoor":
            assert hidden[0] + hidden[1] == 1 and hidden[2] + hidden[3] == 1 and hidden[0] == hidden[3]
            upper_is_goal = hidden[0] == 1.0  # door 0 is the upper door (5, 2)
            total = sum(env.step(a)[1] for a in [DOWN, DOWN, RIGHT, RIGHT, UP, RIGHT, RIGHT])
            assert total == (6.0 if upper_is_goal else -114.0)
        else:
            offset = int(name[-1])
            left_is_goal = hidden[0] == 1.0  # door 0 is the left column
            assert hidden[2] == (0.0 if left_is_goal else 1.0) and hidden[4] == 0.0
            total = sum(env.step(LEFT)[1] for _ in range(offset))
            assert total == (18.0 - 2 * (offset - 1) if left_is_goal else -100.0 - 2 * offset)


def test_agent_index_examples():
    # Spot checks of (y - 1) * w + (x - 1)
    obs, _ = a2d_envs.FrozenLakeEnv().reset(seed=0)
    assert np.flatnonzero(obs["state"][:25]).tolist() == [10]  # start (1, 3)
    obs, _ = a2d_envs.TigerDoorEnv().reset(seed=0)
    assert np.flatnonzero(obs["state"][:25]).tolist() == [0]  # start (1, 1)
    env = a2d_envs.TigerDoor2Env()
    obs, _ = env.reset(seed=0)
    assert np.flatnonzero(obs["state"][:49]).tolist() == [24]  # start (4, 4), w = 7
    obs = env.step(UP)[0]
    assert np.flatnonzero(obs["state"][:49]).tolist() == [17]  # button (4, 3)
    assert obs["state"][-1] == 1.0 and obs["compact"][-1] == 1.0


# ----- what the trainee may not see -----


def image_sequence(env: gym.Env, seed: int, actions: list[int]) -> tuple[list[np.ndarray], list[np.ndarray]]:
    obs, _ = env.reset(seed=seed)
    images, compacts = [obs["image"]], [obs["compact"]]
    for action in actions:
        obs, _, terminated, truncated, _ = env.step(action)
        images.append(obs["image"])
        compacts.append(obs["compact"])
        assert not (terminated or truncated)
    return images, compacts


def test_frozen_lake_image_hides_the_ice():
    env = a2d_envs.FrozenLakeEnv(image_noise=0.0)
    # Round the lake without the last (goal) move: the same path is safe for every layout
    path = [UP, UP, RIGHT, RIGHT, RIGHT, RIGHT, DOWN]
    sequences = [image_sequence(env, seed, path) for seed in layout_seeds("FrozenLake")]
    for images, compacts in sequences[1:]:
        for t in range(len(path) + 1):
            np.testing.assert_array_equal(images[t], sequences[0][0][t])
            np.testing.assert_array_equal(compacts[t], sequences[0][1][t])
    # The hazard colour never appears in any image of random episodes
    rng = np.random.default_rng(1)
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        for _ in range(100):
            assert not np.all(obs["image"] == np.array(HAZARD, dtype=np.uint8), axis=-1).any()
            obs, _, terminated, truncated, _ = env.step(int(rng.integers(4)))
            if terminated or truncated:
                break


@pytest.mark.parametrize("name", TIGER_DOORS)
def test_tiger_door_image_hides_the_doors_until_pressed(name):
    spec = SPECS[name]
    env = spec.env_class(image_noise=0.0)
    to_button = [DOWN, DOWN, DOWN] if name == "TigerDoor" else [UP]
    after = [UP] if name == "TigerDoor" else [DOWN, UP]  # more steps once pressed, away from the doors
    seeds = layout_seeds(name)
    (images_0, compacts_0), (images_1, compacts_1) = (image_sequence(env, s, to_button + after) for s in seeds)
    pressed_at = len(to_button)
    for t in range(pressed_at):
        np.testing.assert_array_equal(images_0[t], images_1[t])
        np.testing.assert_array_equal(compacts_0[t], compacts_1[t])
        assert not compacts_0[t][spec.num_interior :].any()
    for t in range(pressed_at, len(images_0)):
        assert not np.array_equal(images_0[t], images_1[t])
        assert not np.array_equal(compacts_0[t], compacts_1[t])
    # Once pressed, door 0 is green (goal) in layout 0 and blue (hazard) in layout 1
    door_0 = next(iter(spec.layouts[0][0]))
    tile = (slice(6 * door_0[1], 6 * door_0[1] + 6), slice(6 * door_0[0], 6 * door_0[0] + 6))
    assert np.all(images_0[0][tile] == np.array(FLOOR, dtype=np.uint8))
    assert np.all(images_0[-1][tile] == np.array(GOAL, dtype=np.uint8))
    assert np.all(images_1[-1][tile] == np.array(HAZARD, dtype=np.uint8))


# ----- properties -----


@pytest.mark.parametrize("name", ALL)
def test_seeding(name):
    spec = SPECS[name]
    env_a, env_b = spec.env_class(), spec.env_class()

    def episode(env: gym.Env, seed: int | None, rng: np.random.Generator) -> list:
        obs, _ = env.reset(seed=seed)
        trace = [obs]
        while True:
            obs, reward, terminated, truncated, _ = env.step(int(rng.integers(4)))
            trace.append((obs, reward, terminated, truncated))
            if terminated or truncated:
                return trace

    def flatten(trace: list) -> list:
        out = []
        for item in trace:
            obs = item if isinstance(item, dict) else item[0]
            out.extend(obs[key] for key in ("state", "compact", "image"))
            if not isinstance(item, dict):
                out.extend(item[1:])
        return out

    for seed in (0, 7, 123):
        # Same seed, same actions: identical episodes, noise included; also for the next, unseeded reset
        for reseed in (seed, None):
            trace_a = flatten(episode(env_a, reseed, np.random.default_rng(seed)))
            trace_b = flatten(episode(env_b, reseed, np.random.default_rng(seed)))
            assert len(trace_a) == len(trace_b)
            for x, y in zip(trace_a, trace_b):
                np.testing.assert_array_equal(x, y)
    # Different seeds: different noise, and not always the same layout
    images = [env_a.reset(seed=seed)[0]["image"] for seed in range(2)]
    assert not np.array_equal(images[0], images[1])
    layouts = {layout_index(spec, env_a.reset(seed=seed)[0]["state"]) for seed in range(20)}
    assert len(layouts) > 1
    # Noise is fresh at every step, not a fixed pattern: bump into a wall twice, same clean image, new noise
    into_wall = {"FrozenLake": LEFT, "TigerDoor": UP}.get(name, DOWN)
    env_a.reset(seed=0)
    first, second = (env_a.step(into_wall)[0]["image"] for _ in range(2))
    assert not np.array_equal(first, second)


@pytest.mark.parametrize("name", ALL)
def test_env_checkers(name):
    spec = SPECS[name]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # both checkers report problems as warnings
        gym_check_env(gym.make(spec.env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(spec.env_class(), warn=True)
        sb3_check_env(spec.env_class(observation_keys=("compact",)), warn=True)


def test_walls_block():
    env = a2d_envs.TigerDoorEnv(observation_keys=("state",))
    env.reset(seed=0)
    # Up and right from the start of Tiger Door are walls; so is left
    for action in (UP, RIGHT, LEFT):
        obs, reward, terminated, truncated, info = env.step(action)
        assert info["agent"] == (1, 1) and reward == -2.0 and not terminated and not truncated
        assert obs["state"][0] == 1.0
    # Frozen Lake: moving left at x = 1 stays
    env = a2d_envs.FrozenLakeEnv(observation_keys=("state",))
    env.reset(seed=0)
    obs, reward, _, _, info = env.step(LEFT)
    assert info["agent"] == (1, 3) and reward == -2.0 and obs["state"][10] == 1.0
    # The corridors: the button (4, 3) has wall above it, the start (4, 4) wall below it
    env = a2d_envs.TigerDoor3Env(observation_keys=("state",))
    env.reset(seed=0)
    assert env.step(DOWN)[4]["agent"] == (4, 4)
    assert env.step(UP)[4]["agent"] == (4, 3)
    assert env.step(UP)[4]["agent"] == (4, 3)


@pytest.mark.parametrize("max_steps", [1, 5, 100])
def test_truncation(max_steps):
    env = a2d_envs.TigerDoorEnv(max_steps=max_steps, observation_keys=("compact",))
    env.reset(seed=0)
    for t in range(1, max_steps + 1):
        _, reward, terminated, truncated, info = env.step(UP)  # into the wall: the episode can only time out
        assert reward == -2.0 and not terminated
        assert truncated == (t == max_steps)
    assert info["is_success"] is False
    assert env.max_steps == max_steps


def test_default_max_steps_is_100():
    assert a2d_envs.FrozenLakeEnv().max_steps == 100


def test_termination_wins_on_the_last_step():
    # The 7-move expert route with max_steps=7: the goal is reached on the last step, terminated not truncated
    env = a2d_envs.TigerDoorEnv(max_steps=7, observation_keys=("state",))
    total, steps, terminated, truncated, info = rollout(env, tiger_door_expert, layout_seeds("TigerDoor")[0])
    assert (total, steps, terminated, truncated, info["is_success"]) == (6.0, 7, True, False, True)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"image_noise": -0.01},
        {"image_noise": float("nan")},
        {"max_steps": 0},
        {"max_steps": -5},
        {"max_steps": 2.5},
        {"observation_keys": ("state", "pixels")},
        {"observation_keys": ()},
    ],
)
@pytest.mark.parametrize("name", ["FrozenLake", "TigerDoor2"])
def test_bad_kwargs_raise(name, kwargs):
    with pytest.raises(ValueError):
        SPECS[name].env_class(**kwargs)
    with pytest.raises(ValueError):
        gym.make(SPECS[name].env_id, **kwargs)


def test_unsupported_render_mode_raises():
    # Only the constructor: gym.make answers render_mode="human" by wrapping an rgb_array env in HumanRendering
    with pytest.raises(ValueError):
        a2d_envs.FrozenLakeEnv(render_mode="human")


def test_invalid_action_raises():
    env = a2d_envs.FrozenLakeEnv()
    env.reset(seed=0)
    for action in (4, -1, 1.5):
        with pytest.raises(ValueError):
            env.step(action)


@pytest.mark.parametrize("name", ALL)
def test_observation_keys_subset(name):
    spec = SPECS[name]
    for keys in [("compact",), ("state",), ("image",), ("image", "state")]:
        env = spec.env_class(observation_keys=keys)
        assert set(env.observation_space.spaces) == set(keys)
        obs, _ = env.reset(seed=0)
        assert set(obs) == set(keys) and obs in env.observation_space
        obs = env.step(0)[0]
        assert set(obs) == set(keys) and obs in env.observation_space
    # A subset returns the same values as the full observation for the same seed
    full = spec.env_class().reset(seed=3)[0]
    part = spec.env_class(observation_keys=("compact", "state")).reset(seed=3)[0]
    np.testing.assert_array_equal(full["state"], part["state"])
    np.testing.assert_array_equal(full["compact"], part["compact"])


@pytest.mark.parametrize("image_noise", [0.05, 0.1])
def test_noise_statistics(image_noise):
    """Noise is Gaussian with std ``image_noise`` of full scale (255): measured on the mid-grey wall pixels."""
    env = a2d_envs.FrozenLakeEnv(image_noise=image_noise, observation_keys=("image",))
    clean = a2d_envs.FrozenLakeEnv(image_noise=0.0, observation_keys=("image",)).reset(seed=0)[0]["image"]
    wall = np.all(clean == np.array(WALL, dtype=np.uint8), axis=-1)
    floor = np.all(clean == np.array(FLOOR, dtype=np.uint8), axis=-1)
    images = np.stack([env.reset(seed=seed)[0]["image"] for seed in range(100)]).astype(np.float64)
    noise = images[:, wall] - 128.0  # (100, wall pixels, 3): ~260k samples, none clipped at 128 +/- 10 sigma
    sigma = image_noise * 255.0
    assert noise.std() == pytest.approx(sigma, rel=0.02)
    assert abs(noise.mean()) < 0.05 * sigma
    # Gaussian shape: ~68.3% within one sigma, ~95.4% within two (rounding to integers blurs this a little)
    assert np.mean(np.abs(noise) <= sigma) == pytest.approx(0.683, abs=0.02)
    assert np.mean(np.abs(noise) <= 2 * sigma) == pytest.approx(0.954, abs=0.01)
    # Independent across pixels, channels and frames
    flat = noise.reshape(100, -1)
    assert abs(np.corrcoef(flat[:-1].ravel(), flat[1:].ravel())[0, 1]) < 0.02
    assert abs(np.corrcoef(flat[:, :-1].ravel(), flat[:, 1:].ravel())[0, 1]) < 0.02
    # Black floor is clipped at 0: E[max(0, N(0, sigma^2))] = sigma / sqrt(2 pi)
    assert images[:, floor].mean() == pytest.approx(sigma / np.sqrt(2 * np.pi), rel=0.1)


@pytest.mark.parametrize("name", ALL)
def test_render_shows_everything(name):
    spec = SPECS[name]
    env = spec.env_class(render_mode="rgb_array")
    for seed in layout_seeds(name):
        obs, _ = env.reset(seed=seed)
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
        assert frame.shape[0] > obs["image"].shape[0] and frame.shape[0] % spec.size == 0
        tile = frame.shape[0] // spec.size
        np.testing.assert_array_equal(frame, env.render())  # clean: no noise

        def colour(cell: Cell, frame: np.ndarray = frame, tile: int = tile) -> tuple[int, ...]:
            return tuple(int(c) for c in frame[cell[1] * tile + tile // 2, cell[0] * tile + tile // 2])

        goal, hazard = spec.layouts[layout_index(spec, obs["state"])]
        # The hidden hazard is drawn for people, before any button is pressed
        assert all(colour(cell) == HAZARD for cell in hazard)
        assert all(colour(cell) == GOAL for cell in goal)
        assert colour(spec.start) == AGENT
        if spec.button is not None:
            assert colour(spec.button) == BUTTON
    assert spec.env_class().render() is None  # no render_mode


@pytest.mark.parametrize("name", ALL)
def test_gym_make(name):
    spec = SPECS[name]
    assert spec.env_id in gym.registry
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # gym.make's passive checker warns on spec violations
        env = gym.make(spec.env_id)
        assert isinstance(env.unwrapped, spec.env_class)
        obs, _ = env.reset(seed=0)
        assert obs in env.observation_space
        for _ in range(3):
            obs, *_ = env.step(env.action_space.sample())
            assert obs in env.observation_space
    # kwargs reach the env
    env = gym.make(spec.env_id, max_steps=2, image_noise=0.0, observation_keys=("compact",))
    assert env.unwrapped.max_steps == 2 and env.unwrapped.image_noise == 0.0
    assert set(env.observation_space.spaces) == {"compact"}
