"""Tests of the environments that need memory: ``a2d_envs/TigerDoorMemory-v0`` and the occluded pedestrian with a
glimpse of the child (``a2d_envs/OccludedPedestrianGlimpse-v0`` and its discrete twin).

Tiger Door Memory is restated here independently of ``envs/gridworlds.py`` (layout, views, rewards). Its optimal
returns are checked against exact computations on that restatement: a dynamic programme over the beliefs of an
agent with memory (and of the expert, and of an agent that sees nothing), every deterministic memoryless policy,
exact values of random and locally improved stochastic memoryless policies, and blind imitation of the expert.
The restatement itself is checked against the env step by step. The driving tests measure, over seeded
episodes, what the child does and what the image shows, and what drivers with and without memory do.
"""

import importlib.util
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import a2d_envs
from a2d_envs.gridworlds import AGENT, BUTTON, FLOOR, GOAL, HAZARD, WALL

Cell = tuple[int, int]
UP, RIGHT, DOWN, LEFT = 0, 1, 2, 3
MOVES = {UP: (0, -1), RIGHT: (1, 0), DOWN: (0, 1), LEFT: (-1, 0)}

MEMORY_ID = "a2d_envs/TigerDoorMemory-v0"
GLIMPSE_ID = "a2d_envs/OccludedPedestrianGlimpse-v0"
GLIMPSE_DISCRETE_ID = "a2d_envs/OccludedPedestrianGlimpseDiscrete-v0"
GLIMPSE_IDS = (GLIMPSE_ID, GLIMPSE_DISCRETE_ID)

needs_highway_env = pytest.mark.skipif(importlib.util.find_spec("highway_env") is None, reason="needs highway-env")


# ----- Tiger Door Memory, restated -----

# A start, B button, D doors: door 0 is the left one
ROWS = (
    "#######",
    "#D...D#",
    "###.###",
    "###A###",
    "###.###",
    "###B###",
    "#######",
)
WALLS = np.array([[char == "#" for char in row] for row in ROWS], dtype=bool)
START, BUTTON_CELL = (3, 3), (3, 5)
DOORS = ((1, 1), (5, 1))
# (goal, hazard) per layout, in the order of the goal one-hot of "state"
LAYOUTS = ((DOORS[0], DOORS[1]), (DOORS[1], DOORS[0]))
NUM_INTERIOR = 25
HORIZON = 100
TABLE = {"mdp": 12.0, "memory": 4.0, "memoryless": -48.0, "blind": -48.0}

OPEN_CELLS = [(x, y) for y in range(7) for x in range(7) if not WALLS[y, x]]
NON_TERMINAL = [cell for cell in OPEN_CELLS if cell not in DOORS]


def move(cell: Cell, action: int) -> Cell:
    dx, dy = MOVES[action]
    nxt = (cell[0] + dx, cell[1] + dy)
    return cell if WALLS[nxt[1], nxt[0]] else nxt


def view(cell: Cell, layout: int) -> tuple:
    """What the trainee sees in a cell: where it is, and the layout only while on the button."""
    return (cell, layout if cell == BUTTON_CELL else None)


def agent_index(cell: Cell) -> int:
    return (cell[1] - 1) * 5 + (cell[0] - 1)


def step_reward(nxt: Cell, layout: int) -> tuple[float, bool]:
    goal, hazard = LAYOUTS[layout]
    if nxt == goal:
        return 18.0, True
    if nxt == hazard:
        return -102.0, True
    return -2.0, False


# ----- exact optima -----


def belief_value(knows: str) -> float:
    """Exact optimal expected return of an agent that knows the layout ``"always"`` (the expert), never
    (``"never"``), or from the history of its views (``"views"``: the trainee with memory).

    The belief is the set of layouts consistent with what the agent has seen (uniform over it: the prior is uniform
    and the views deterministic). An agent with memory keeps it between views; that is what makes this the
    optimum over history-dependent policies. Backward induction over (cell, belief) and the truncation horizon.
    """
    everything = frozenset(range(len(LAYOUTS)))
    initial = [(START, frozenset({k})) for k in everything] if knows == "always" else [(START, everything)]
    outcomes: dict[tuple, list[list[tuple[float, float, tuple | None]]]] = {}
    frontier = list(initial)
    while frontier:
        state = frontier.pop()
        if state in outcomes:
            continue
        cell, belief = state
        per_action = []
        for action in MOVES:
            nxt = move(cell, action)
            results: list[tuple[float, float, tuple | None]] = []
            groups: dict[tuple, set[int]] = {}
            for k in sorted(belief):
                reward, terminal = step_reward(nxt, k)
                if terminal:
                    results.append((1.0 / len(belief), reward, None))
                    continue
                key = {"always": (k,), "never": (), "views": (view(nxt, k),)}[knows]
                groups.setdefault(key, set()).add(k)
            for group in groups.values():
                nxt_state = (nxt, frozenset(group))
                results.append((len(group) / len(belief), -2.0, nxt_state))
                frontier.append(nxt_state)
            per_action.append(results)
        outcomes[state] = per_action

    value = dict.fromkeys(outcomes, 0.0)
    for _ in range(HORIZON):
        value = {
            state: max(
                sum(p * (r + (value[n] if n is not None else 0.0)) for p, r, n in results) for results in per_action
            )
            for state, per_action in outcomes.items()
        }
    return float(np.mean([value[state] for state in initial]))


# The memoryless trainee's views: one per non-terminal cell off the button, and one per layout on it
VIEWS = sorted({view(cell, k) for cell in NON_TERMINAL for k in range(2)}, key=str)
VIEW_INDEX = {v: i for i, v in enumerate(VIEWS)}
CELL_INDEX = {cell: i for i, cell in enumerate(OPEN_CELLS)}
# Tables of the restated dynamics, indexed by open-cell index (doors included, as absorbing cells)
NEXT = np.array([[CELL_INDEX[move(cell, a)] for a in MOVES] for cell in OPEN_CELLS])
VIEW_OF = np.array([[VIEW_INDEX.get(view(cell, k), 0) for k in range(2)] for cell in OPEN_CELLS])
REWARD = np.array([[step_reward(cell, k)[0] for k in range(2)] for cell in OPEN_CELLS])  # on entering the cell
TERMINAL = np.array([cell in DOORS for cell in OPEN_CELLS])


def deterministic_memoryless_returns(policies: np.ndarray) -> np.ndarray:
    """Expected returns of deterministic memoryless policies, ``policies[n, view] -> action``, by simulating each
    layout (the dynamics are deterministic)."""
    n = len(policies)
    total = np.zeros(n)
    for k in range(2):
        cell = np.full(n, CELL_INDEX[START])
        alive = np.ones(n, dtype=bool)
        for _ in range(HORIZON):
            nxt = NEXT[cell, policies[np.arange(n), VIEW_OF[cell, k]]]
            total += np.where(alive, REWARD[nxt, k], 0.0) / 2
            alive &= ~TERMINAL[nxt]
            cell = np.where(alive, nxt, cell)
    return total


def stochastic_memoryless_returns(policies: np.ndarray) -> np.ndarray:
    """Exact expected returns of stochastic memoryless policies, ``policies[n, view, action]`` probabilities: the
    distribution over (layout, cell) is carried forward through the horizon."""
    n = len(policies)
    cells = len(OPEN_CELLS)
    total = np.zeros(n)
    for k in range(2):
        probabilities = policies[:, VIEW_OF[:, k], :]  # (n, cell, action)
        transition = np.zeros((n, cells, cells))
        for action in MOVES:
            np.add.at(transition, (slice(None), np.arange(cells), NEXT[:, action]), probabilities[:, :, action])
        transition[:, :, TERMINAL] = 0.0  # the episode ends on entering a door: no mass stays there
        expected_reward = np.einsum("nca,ca->nc", probabilities, REWARD[NEXT, k])
        distribution = np.zeros((n, cells))
        distribution[:, CELL_INDEX[START]] = 1.0
        for _ in range(HORIZON):
            total += np.einsum("nc,nc->n", distribution, expected_reward) / 2
            distribution = np.einsum("nc,ncd->nd", distribution, transition)
    return total


def test_table_and_class_attributes():
    env_class = a2d_envs.TigerDoorMemoryEnv
    assert env_class.mdp_optimum == TABLE["mdp"] == 20 - 2 * 4
    assert env_class.pomdp_optimum == TABLE["memory"] == 20 - 2 * 8
    assert env_class.memoryless_optimum == TABLE["memoryless"] == (12 - 108) / 2
    assert env_class.blind_imitation_return == TABLE["blind"] == (12 - 108) / 2


def test_belief_dp_gives_the_mdp_and_memory_optima():
    assert belief_value("always") == pytest.approx(TABLE["mdp"], abs=1e-9)
    assert belief_value("views") == pytest.approx(TABLE["memory"], abs=1e-9)
    # An agent that sees nothing can only gamble, which is also the best without memory
    assert belief_value("never") == pytest.approx(TABLE["blind"], abs=1e-9)


def test_every_deterministic_memoryless_policy():
    assert len(VIEWS) == 8  # 6 cells off the button and the button once per layout
    grids = np.meshgrid(*[np.arange(4)] * len(VIEWS), indexing="ij")
    policies = np.stack([grid.ravel() for grid in grids], axis=1)  # all 4**8
    returns = deterministic_memoryless_returns(policies)
    assert returns.max() == pytest.approx(TABLE["memoryless"], abs=1e-9)
    # The best ones gamble: up, up, then one side; none presses the button and gets to the goal it saw
    best = policies[np.isclose(returns, returns.max())]
    start_view = VIEW_INDEX[view(START, 0)]
    assert np.all(best[:, start_view] == UP)


def test_stochastic_memoryless_policies_do_no_better():
    rng = np.random.default_rng(0)
    # Random policies, from nearly deterministic to nearly uniform
    policies = np.concatenate([rng.dirichlet([alpha] * 4, size=(400, len(VIEWS))) for alpha in (0.05, 0.3, 1.0, 5.0)])
    assert stochastic_memoryless_returns(policies).max() <= TABLE["memoryless"] + 1e-9
    # Local search from random starts: perturb the logits, keep what improves
    logits = rng.normal(size=(64, len(VIEWS), 4)) * 2.0

    def softmax(x: np.ndarray) -> np.ndarray:
        e = np.exp(x - x.max(axis=-1, keepdims=True))
        return e / e.sum(axis=-1, keepdims=True)

    values = stochastic_memoryless_returns(softmax(logits))
    for _ in range(60):
        candidate = logits + rng.normal(size=logits.shape) * 0.7
        candidate_values = stochastic_memoryless_returns(softmax(candidate))
        better = candidate_values > values
        logits[better], values[better] = candidate[better], candidate_values[better]
    assert values.max() <= TABLE["memoryless"] + 1e-9
    assert values.max() > TABLE["memoryless"] - 5.0  # the search does climb to the gamble
    # The exact evaluation agrees with backward induction, and with the deterministic one on deterministic policies
    np.testing.assert_allclose(stochastic_memoryless_returns(policies[::7]), backward_returns(policies[::7]), atol=1e-9)
    deterministic = np.concatenate([rng.integers(4, size=(50, len(VIEWS))), np.full((1, len(VIEWS)), UP)])
    deterministic[-1, [VIEW_INDEX[view((3, 1), 0)], VIEW_INDEX[view((2, 1), 0)]]] = LEFT  # the gamble
    expected = deterministic_memoryless_returns(deterministic)
    assert expected[-1] == TABLE["memoryless"]
    np.testing.assert_allclose(stochastic_memoryless_returns(np.eye(4)[deterministic]), expected, atol=1e-9)


def backward_returns(policies: np.ndarray) -> np.ndarray:
    """The same values as ``stochastic_memoryless_returns``, by backward induction over the steps left."""
    total = np.zeros(len(policies))
    for k in range(2):
        probabilities = policies[:, VIEW_OF[:, k], :]
        continues = ~TERMINAL[NEXT]  # (cell, action)
        value = np.zeros((len(policies), len(OPEN_CELLS)))
        for _ in range(HORIZON):
            after = REWARD[NEXT, k][None] + np.where(continues[None], value[:, NEXT], 0.0)
            value = np.einsum("nca,nca->nc", probabilities, after)
        total += value[:, CELL_INDEX[START]] / 2
    return total


def test_blind_imitation_of_the_expert():
    """The expert goes up, up and then to the goal; averaged over the layouts, the side is 50/50 at the junction
    (and on along the side taken: the expert is on (2, 1) only when the goal is on the left)."""
    policy = np.full((len(VIEWS), 4), 0.25)  # the views the expert never visits: any action
    for cell, action in [((3, 3), UP), ((3, 2), UP), ((2, 1), LEFT), ((4, 1), RIGHT)]:
        policy[VIEW_INDEX[view(cell, 0)]] = np.eye(4)[action]
    policy[VIEW_INDEX[view((3, 1), 0)]] = [0.0, 0.5, 0.0, 0.5]
    assert stochastic_memoryless_returns(policy[None])[0] == pytest.approx(TABLE["blind"], abs=1e-9)


def test_memoryless_is_strictly_below_memory():
    best_memoryless = TABLE["memoryless"]
    assert best_memoryless < belief_value("views") - 50.0
    assert a2d_envs.TigerDoorMemoryEnv.memoryless_optimum < a2d_envs.TigerDoorMemoryEnv.pomdp_optimum


# ----- Tiger Door Memory, the env -----


def layout_of(obs: dict) -> int:
    return int(np.argmax(obs["state"][NUM_INTERIOR : NUM_INTERIOR + 2]))


def layout_seeds() -> tuple[int, int]:
    env = a2d_envs.TigerDoorMemoryEnv(observation_keys=("state",))
    seeds: dict[int, int] = {}
    for seed in range(100):
        seeds.setdefault(layout_of(env.reset(seed=seed)[0]), seed)
    return seeds[0], seeds[1]


def clean_image(agent: Cell, layout: int) -> np.ndarray:
    grid = np.zeros((7, 7, 3), dtype=np.uint8)
    grid[:] = FLOOR
    grid[WALLS] = WALL
    grid[BUTTON_CELL[1], BUTTON_CELL[0]] = BUTTON
    if agent == BUTTON_CELL:  # the doors, only while the agent stands on the button
        goal, hazard = LAYOUTS[layout]
        grid[goal[1], goal[0]] = GOAL
        grid[hazard[1], hazard[0]] = HAZARD
    grid[agent[1], agent[0]] = AGENT
    return np.repeat(np.repeat(grid, 6, axis=0), 6, axis=1)


def test_dynamics_views_and_images_match_the_restatement():
    """Random actions: position, reward, termination, ``"state"``, ``"compact"`` and the clean image are the
    restatement's, step by step, which is what the exact optima above are computed on."""
    env = a2d_envs.TigerDoorMemoryEnv(image_noise=0.0)
    rng = np.random.default_rng(0)
    for episode in range(40):
        obs, info = env.reset(seed=episode)
        layout = layout_of(obs)
        cell, pressed = START, False
        for t in range(1, HORIZON + 1):
            agent = np.zeros(NUM_INTERIOR, dtype=np.float32)
            agent[agent_index(cell)] = 1.0
            hidden = np.zeros(5, dtype=np.float32)
            hidden[layout] = 1.0
            hidden[2 + 1 - layout] = 1.0
            hidden[4] = float(pressed)
            np.testing.assert_array_equal(obs["state"], np.concatenate([agent, hidden]))
            shown = hidden if cell == BUTTON_CELL else np.zeros(5, dtype=np.float32)
            np.testing.assert_array_equal(obs["compact"], np.concatenate([agent, shown]))
            np.testing.assert_array_equal(obs["image"], clean_image(cell, layout))
            assert info["agent"] == cell and info["pressed"] == pressed

            action = int(rng.integers(4)) if rng.uniform() < 0.7 else DOWN  # down often, to reach the button
            cell = move(cell, action)
            pressed = pressed or cell == BUTTON_CELL
            expected_reward, terminal = step_reward(cell, layout)
            obs, reward, terminated, truncated, info = env.step(action)
            assert reward == expected_reward and terminated == terminal
            assert truncated == (not terminal and t == HORIZON)
            if terminated or truncated:
                assert info["is_success"] == (cell == LAYOUTS[layout][0])
                break


def test_views_agree_between_layouts_except_on_the_button():
    """The premise of the memoryless bound: a path onto the button and away gives both layouts the same compact
    view and the same clean image everywhere but on the button; there they show the doors."""
    env = a2d_envs.TigerDoorMemoryEnv(image_noise=0.0)
    path = [DOWN, DOWN, UP, UP, UP, UP, DOWN]  # onto the button, back to the junction and one down
    traces = []
    for seed in layout_seeds():
        obs, _ = env.reset(seed=seed)
        trace = [(env.agent, obs)]
        for action in path:
            obs, _, terminated, truncated, _ = env.step(action)
            assert not (terminated or truncated)
            trace.append((env.agent, obs))
        traces.append(trace)
    for (cell, obs_0), (_, obs_1) in zip(*traces):
        same = cell != BUTTON_CELL
        assert np.array_equal(obs_0["compact"], obs_1["compact"]) == same
        assert np.array_equal(obs_0["image"], obs_1["image"]) == same
        if same:
            assert not obs_0["compact"][NUM_INTERIOR:].any()
    # On the button the goal door is green, in its layout
    tile = (slice(6 * 1, 6 * 2), slice(6 * 1, 6 * 2))  # door 0, the left door (1, 1)
    assert np.all(traces[0][2][1]["image"][tile] == np.array(GOAL, dtype=np.uint8))
    assert np.all(traces[1][2][1]["image"][tile] == np.array(HAZARD, dtype=np.uint8))
    assert np.all(traces[0][3][1]["image"][tile] == np.array(FLOOR, dtype=np.uint8))  # gone one step later
    # The start's view returns on the way back: a memoryless policy cannot go down there first and up later
    np.testing.assert_array_equal(traces[0][0][1]["compact"], traces[0][4][1]["compact"])
    np.testing.assert_array_equal(traces[0][0][1]["image"], traces[0][4][1]["image"])
    # The button is a dead end: it is always left by the same cell
    assert {move(BUTTON_CELL, a) for a in MOVES} == {BUTTON_CELL, (3, 4)}


class MemoryTrainee:
    """The optimal trainee with memory: onto the button, remember the goal it shows, up to the junction, to it."""

    def __init__(self) -> None:
        self.goal: int | None = None

    def __call__(self, obs: dict, t: int) -> int:
        if t < 2:
            return DOWN
        if t == 2:
            goal = obs["compact"][NUM_INTERIOR : NUM_INTERIOR + 2]
            assert goal.sum() == 1.0, "the compact view shows the goal on the button"
            self.goal = int(np.argmax(goal))
        if t < 6:
            return UP
        return LEFT if self.goal == 0 else RIGHT


def rollout(env: gym.Env, policy, seed: int) -> tuple[float, int, dict]:
    obs, _ = env.reset(seed=seed)
    total, t = 0.0, 0
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs, t))
        total += reward
        t += 1
        if terminated or truncated:
            return total, t, info


def test_policies_reach_their_returns_in_the_env():
    env = a2d_envs.TigerDoorMemoryEnv(observation_keys=("state", "compact"))

    def expert(obs: dict, t: int) -> int:
        return [UP, UP][t] if t < 2 else (LEFT if layout_of(obs) == 0 else RIGHT)

    def gamble(obs: dict, t: int) -> int:
        return [UP, UP, LEFT, LEFT][t]

    seeds = layout_seeds()
    assert [rollout(env, expert, seed)[:2] for seed in seeds] == [(12.0, 4)] * 2
    assert [rollout(env, gamble, seed)[0] for seed in seeds] == [12.0, -108.0]
    for seed in list(seeds) + list(range(10)):
        total, steps, info = rollout(env, MemoryTrainee(), seed)
        assert (total, steps, info["is_success"]) == (TABLE["memory"], 8, True)


def test_spaces_and_registration():
    assert a2d_envs.MEMORY_IDS == {
        MEMORY_ID: "a2d_envs.gridworlds:TigerDoorMemoryEnv",
        GLIMPSE_ID: "a2d_envs.driving:OccludedPedestrianGlimpseEnv",
        GLIMPSE_DISCRETE_ID: "a2d_envs.driving:OccludedPedestrianGlimpseDiscreteEnv",
    }
    assert set(a2d_envs.MEMORY_IDS) <= set(gym.registry)
    # Not among the ids with zoo entries
    assert not set(a2d_envs.MEMORY_IDS) & (set(a2d_envs.GRIDWORLD_IDS) | set(a2d_envs.DRIVING_IDS))
    env = gym.make(MEMORY_ID, max_steps=7, image_noise=0.0, observation_keys=("compact", "image"))
    assert isinstance(env.unwrapped, a2d_envs.TigerDoorMemoryEnv) and env.unwrapped.max_steps == 7
    assert set(env.observation_space.spaces) == {"compact", "image"}
    space = a2d_envs.TigerDoorMemoryEnv().observation_space
    assert space["state"] == space["compact"] == gym.spaces.Box(0.0, 1.0, (30,), np.float32)
    assert space["image"] == gym.spaces.Box(0, 255, (42, 42, 3), np.uint8)
    np.testing.assert_array_equal(a2d_envs.TigerDoorMemoryEnv().walls, WALLS)


def test_env_checkers_seeding_and_render():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(gym.make(MEMORY_ID, render_mode="rgb_array").unwrapped)
        sb3_check_env(a2d_envs.TigerDoorMemoryEnv(), warn=True)
    env_a, env_b = a2d_envs.TigerDoorMemoryEnv(), a2d_envs.TigerDoorMemoryEnv()
    for seed in (0, 5):
        obs_a, obs_b = env_a.reset(seed=seed)[0], env_b.reset(seed=seed)[0]
        for action in [DOWN, DOWN, UP, UP]:
            for key in obs_a:
                np.testing.assert_array_equal(obs_a[key], obs_b[key])
            obs_a, obs_b = env_a.step(action)[0], env_b.step(action)[0]
    # The render shows the doors for people at all times
    env = a2d_envs.TigerDoorMemoryEnv(render_mode="rgb_array")
    _obs, _ = env.reset(seed=layout_seeds()[0])
    frame = env.render()
    tile = frame.shape[0] // 7
    assert tuple(frame[tile + tile // 2, tile + tile // 2]) == GOAL
    assert tuple(frame[tile + tile // 2, 5 * tile + tile // 2]) == HAZARD


# ----- the occluded pedestrian with a glimpse -----


# The child's centre and corners (pulled in by 1 cm), for the line-of-sight test, as in tests/test_driving.py
CHILD_POINTS = np.array([[0.0, 0.0], [-0.49, -0.49], [0.49, -0.49], [0.49, 0.49], [-0.49, 0.49]])


def run_glimpse_episode(env: gym.Env, driver, seed: int, child: bool) -> dict:
    """One episode, with what happens at each step: in sight (by an independent line-of-sight test), the env's
    ``child_visible()``, child pixels in the image, whether the child's square is surely inside the image's view
    (some pixel centre in it, 0.5 m apart, 4 m behind to 20 m ahead of the ego's centre), whether the child runs,
    and whether it is in the ego's path."""
    from a2d_envs import driving
    from tests.test_driving import eye_of, is_colour, sight_blocked

    base = env.unwrapped
    obs, info = env.reset(seed=seed, options={"child": child})
    keys = ("in_sight", "visible", "drawn", "in_view", "running", "in_path", "speed")
    steps: dict[str, list] = {key: [] for key in keys}
    memory, total = None, 0.0
    while True:
        action, memory = driver.predict(obs, memory)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps["speed"].append(base.ego.speed)
        if base.child is not None:
            corners = base.child.position + CHILD_POINTS
            steps["in_sight"].append(not sight_blocked(eye_of(env), corners).all())
            steps["visible"].append(base.child_visible())
            steps["drawn"].append(bool(is_colour(obs["image"], driving.CHILD).any()))
            ahead = base.child.position[0] - base.ego.position[0]
            steps["in_view"].append(-4.75 <= ahead <= 20.75)
            steps["running"].append(base.child.running)
            lateral = abs(base.child.position[1] - base.ego.position[1])
            steps["in_path"].append(lateral < (driving.EGO_WIDTH + driving.CHILD_SIZE) / 2)
        if terminated or truncated:
            return dict(info, episode_return=total, **{key: np.array(value) for key, value in steps.items()})


def make_glimpse(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **kwargs)


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_glimpse_spaces_and_defaults(env_id):
    from a2d_envs import driving

    env = make_glimpse(env_id)
    classes = {
        GLIMPSE_ID: driving.OccludedPedestrianGlimpseEnv,
        GLIMPSE_DISCRETE_ID: driving.OccludedPedestrianGlimpseDiscreteEnv,
    }
    assert type(env.unwrapped) is classes[env_id]
    assert set(env.observation_space.spaces) == {"state", "image"}
    assert env.observation_space["state"].shape == (11,)
    assert env.observation_space["image"] == gym.spaces.Box(0, 255, (48, 48, 3), np.uint8)
    if env_id == GLIMPSE_ID:
        assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    else:
        assert env.action_space == gym.spaces.Discrete(4)
        assert isinstance(env.unwrapped, driving.OccludedPedestrianDiscreteEnv)
    base = env.unwrapped
    glimpse = (base.glimpse_distance, base.glimpse_duration, base.hide_duration, base.speedometer)
    assert glimpse == (18.0, 0.3, 0.3, False)
    assert (base.trigger_distance, base.child_speed_range, base.max_steps) == (12.0, (1.5, 3.5), 90)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check_env(make_glimpse(env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(classes[env_id](), warn=True)


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_child_is_seen_then_hidden_before_it_crosses(env_id):
    """In every child episode, at the speed limit (``ReactiveDriver``) and slowly (``CautiousDriver``): the child
    comes into sight while it has not started to run, goes out of sight again, and only then runs into the ego's
    path; the image shows it exactly in the steps in which it is in sight."""
    from a2d_envs.driving import CautiousDriver, ReactiveDriver

    env = make_glimpse(env_id)
    for driver in (ReactiveDriver(env), CautiousDriver(env)):
        for seed in range(8):
            steps = run_glimpse_episode(env, driver, seed, child=True)
            np.testing.assert_array_equal(steps["in_sight"], steps["visible"])
            in_view = steps["in_view"]
            np.testing.assert_array_equal(steps["drawn"][in_view], steps["in_sight"][in_view])
            assert not (steps["drawn"] & ~steps["in_sight"]).any()
            first_seen = int(np.argmax(steps["in_sight"]))
            assert steps["in_sight"][first_seen] and in_view[first_seen] and not steps["running"][first_seen]
            hidden_again = first_seen + int(np.argmin(steps["in_sight"][first_seen:]))
            assert not steps["in_sight"][hidden_again]
            assert steps["in_sight"][first_seen:hidden_again].all() and hidden_again - first_seen >= 2
            assert not steps["running"][:hidden_again].any() and not steps["in_path"][: hidden_again + 1].any()
            assert steps["in_path"].any(), "the child runs into the ego's path (before it, or into it)"
            crossing = int(np.argmax(steps["in_path"]))
            # Hidden for some steps, then in sight again as it runs out, before or as it enters the path
            assert crossing > hidden_again + 1
            assert steps["in_sight"][crossing] and in_view[crossing]


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_at_the_speed_limit_the_glimpse_fits_in_four_stacked_frames(env_id):
    """For an ego at the speed limit, the child hides for fewer steps than 4 stacked frames span: at the defaults
    the scenario tells a memory from a single frame, not from a stack of 4 (the memory suite's stacked baseline),
    which still holds the glimpse when the child hides."""
    from a2d_envs.driving import ReactiveDriver

    env = make_glimpse(env_id)
    driver = ReactiveDriver(env)
    for seed in range(4):
        steps = run_glimpse_episode(env, driver, seed, child=True)
        first_seen = int(np.argmax(steps["in_sight"]))
        hidden_again = first_seen + int(np.argmin(steps["in_sight"][first_seen:]))
        seen_again = hidden_again + int(np.argmax(steps["in_sight"][hidden_again:]))
        assert 0 < seen_again - hidden_again < 4


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_image_differs_from_an_empty_road_only_where_the_child_is_in_sight(env_id):
    from a2d_envs.driving import CautiousDriver
    from tests.test_driving import eye_of, sight_blocked

    with_child, without_child = make_glimpse(env_id), make_glimpse(env_id)
    driver = CautiousDriver(with_child)  # it ignores the child entries: both envs see the same actions
    for seed in (0, 1):
        obs_a, _ = with_child.reset(seed=seed, options={"child": True})
        obs_b, _ = without_child.reset(seed=seed, options={"child": False})
        differed = 0
        for _ in range(60):
            action, _ = driver.predict(obs_a)
            obs_a, *_ = with_child.step(action)
            obs_b, *_ = without_child.step(action)
            child = with_child.unwrapped.child
            corners = child.position + CHILD_POINTS
            in_sight = not sight_blocked(eye_of(with_child), corners).all()
            ahead = child.position[0] - with_child.unwrapped.ego.position[0]
            if -4.75 <= ahead <= 20.75:  # the child's square surely inside the view (see run_glimpse_episode)
                assert np.array_equal(obs_a["image"], obs_b["image"]) != in_sight
                differed += in_sight
        assert differed > 0


@needs_highway_env
def test_no_speedometer_by_default():
    """Without the speedometer one frame does not show the speed (with it, a feed-forward policy could keep the
    glimpse in its own speed)."""
    from a2d_envs import driving

    def image(env: driving.OccludedPedestrianEnv, speed: float) -> np.ndarray:
        env.reset(seed=0, options={"child": False})
        env.ego.position = np.array([30.0, 0.0])
        env.ego.speed = speed
        return env.observe()["image"]

    glimpse = driving.OccludedPedestrianGlimpseDiscreteEnv
    np.testing.assert_array_equal(image(glimpse(), 10.0), image(glimpse(), 3.0))
    for env in (driving.OccludedPedestrianDiscreteEnv(), glimpse(speedometer=True)):
        fast, slow = image(env, 10.0), image(env, 3.0)
        assert not np.array_equal(fast, slow)
        np.testing.assert_array_equal(fast[:-1], slow[:-1])  # only the bottom row


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_memory_avoids_the_child_and_reaction_does_not(env_id):
    from a2d_envs.driving import CautiousDriver, ReactiveDriver, RememberingDriver

    env = make_glimpse(env_id)
    episodes = 24
    remembering = [run_glimpse_episode(env, RememberingDriver(env), seed, child=True) for seed in range(episodes)]
    reactive = [run_glimpse_episode(env, ReactiveDriver(env), seed, child=True) for seed in range(episodes)]
    assert not any(r["collision"] for r in remembering)
    assert all(r["is_success"] for r in remembering)
    assert np.mean([r["child_collision"] for r in reactive]) >= 0.9
    for r in reactive:
        # It did react: it braked while it saw the glimpse, before the child ran
        before_run = ~r["running"]
        assert r["speed"][before_run].min() < 9.0
    # Without a child both keep the speed limit, which the always-cautious driver cannot
    for driver_class in (RememberingDriver, ReactiveDriver):
        for seed in range(3):
            r = run_glimpse_episode(env, driver_class(env), seed, child=False)
            assert r["is_success"] and r["speed"].min() > 9.9
    cautious = run_glimpse_episode(env, CautiousDriver(env), 0, child=False)
    assert cautious["speed"].min() < 3.5


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_a_driver_without_memory_keeps_the_glimpse_in_its_speed(env_id):
    """``InertialDriver`` remembers nothing, yet avoids the child: stopping for the glimpse leaves the ego slow
    through the stretch where it holds ``slow_speed``. The same stretch without the stop hits the child, and an ego
    that saw nothing keeps close to the speed limit through it."""
    from a2d_envs.driving import InertialDriver, RememberingDriver

    class StretchOnly(InertialDriver):
        def _look(self, image):
            return False, False  # never sees the child: only the stretch's slow speed is left

    env = make_glimpse(env_id)
    episodes = 24
    inertial = [run_glimpse_episode(env, InertialDriver(env), seed, child=True) for seed in range(episodes)]
    assert not any(r["collision"] for r in inertial) and all(r["is_success"] for r in inertial)
    # Braking for the glimpse, with the stretch's slow speed after it, leaves the ego at under half the speed limit
    # when the child runs out: slow enough to stop
    assert all(r["speed"][np.argmax(r["running"])] < 0.5 * env.unwrapped.speed_limit for r in inertial)
    stretch_only = [run_glimpse_episode(env, StretchOnly(env), seed, child=True) for seed in range(episodes)]
    assert np.mean([r["child_collision"] for r in stretch_only]) >= 0.9
    for seed in range(3):
        empty = run_glimpse_episode(env, InertialDriver(env), seed, child=False)
        remembering = run_glimpse_episode(env, RememberingDriver(env), seed, child=False)
        assert empty["is_success"] and empty["speed"].min() > 0.6 * env.unwrapped.speed_limit
        assert empty["episode_return"] >= remembering["episode_return"] - 1.0
    with pytest.raises(ValueError, match="target_speeds"):
        InertialDriver(make_glimpse(GLIMPSE_DISCRETE_ID, target_speeds=(0.0, 10.0)))


@needs_highway_env
@pytest.mark.parametrize("env_id", GLIMPSE_IDS)
def test_the_paper_drivers_in_the_glimpse_scenario(env_id):
    """The privileged and cautious drivers come within the trigger distance only once the child has hidden again,
    so it starts to run where it would in the base scenario, and their slow speed still avoids it; the careless
    driver hits it."""
    from a2d_envs.driving import EGO_LENGTH, CarelessDriver, CautiousDriver, PrivilegedDriver
    from tests.test_driving import run_episode

    env = make_glimpse(env_id, observation_keys=("state",))
    base = env.unwrapped
    for safe in (PrivilegedDriver, CautiousDriver):
        driver = safe(env)
        for seed in range(10):
            obs, _ = env.reset(seed=seed, options={"child": True})
            while not base.child.running:
                obs, *_ = env.step(driver.predict(obs)[0])
            gap = base.child.position[0] - (base.ego.position[0] + EGO_LENGTH / 2)
            # Within the simulation step (0.1 s) in which the ego's front crossed the trigger distance
            assert base.trigger_distance - 0.1 * base.speed_limit <= gap <= base.trigger_distance
        assert not any(run_episode(env, driver, seed, child=True)["collision"] for seed in range(10))
    careless = [run_episode(env, CarelessDriver(env), seed, child=True)["child_collision"] for seed in range(10)]
    assert np.mean(careless) >= 0.8


@needs_highway_env
def test_remembering_driver_keeps_its_memory_in_the_recurrent_state():
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.evaluation import evaluate_policy

    from a2d_envs.driving import ReactiveDriver, RememberingDriver

    vec_env = make_vec_env(GLIMPSE_DISCRETE_ID, n_envs=2, seed=0, env_kwargs={"child_probability": 1.0})
    driver = RememberingDriver(vec_env)
    obs = vec_env.reset()
    actions, state = driver.predict(obs, state=None, episode_start=np.ones(2, dtype=bool))
    assert actions.shape == (2,) and state[0].shape == (2, 2) and not state[0].any()
    # A remembered sighting holds (stop: target speed 0) until the episode starts again
    seen_in_env_0 = (np.array([[True, False], [False, False]]),)
    _, state = driver.predict(obs, state=seen_in_env_0, episode_start=np.zeros(2, dtype=bool))
    assert state[0].tolist() == [[True, False], [False, False]]
    actions, state = driver.predict(obs, state=state, episode_start=np.array([False, True]))
    assert actions.tolist() == [0, 3] and state[0].tolist() == [[True, False], [False, False]]
    actions, state = driver.predict(obs, state=state, episode_start=np.array([True, False]))
    assert actions.tolist() == [3, 3] and not state[0].any()
    remembering, _ = evaluate_policy(driver, vec_env, n_eval_episodes=4)
    reactive, _ = evaluate_policy(ReactiveDriver(vec_env), vec_env, n_eval_episodes=4)
    # Collisions cost 50, which the remembering driver never pays and the reactive one does
    assert remembering > 40.0 and reactive < 0.0


@needs_highway_env
def test_glimpse_bad_input_raises():
    from a2d_envs import driving

    for kwargs in (
        {"glimpse_distance": 0.0},
        {"glimpse_distance": float("nan")},
        {"glimpse_duration": -0.1},
        {"hide_duration": float("inf")},
        {"speedometer": "yes"},
        {"trigger_distance": 0.0},  # the base class's checks still apply
    ):
        with pytest.raises(ValueError):
            driving.OccludedPedestrianGlimpseEnv(**kwargs)
    with pytest.raises(ValueError, match="target_speeds"):
        driving.OccludedPedestrianGlimpseDiscreteEnv(target_speeds=(5.0,))
    with pytest.raises(ValueError, match="image"):
        driving.RememberingDriver(make_glimpse(GLIMPSE_ID, observation_keys=("state",)))
    with pytest.raises(ValueError, match="stop"):
        driving.ReactiveDriver(make_glimpse(GLIMPSE_DISCRETE_ID, target_speeds=(3.0, 10.0)))
    with pytest.raises(ValueError, match="image"):
        driving.ReactiveDriver(make_glimpse(GLIMPSE_ID)).predict({"state": np.zeros(11, np.float32)})
