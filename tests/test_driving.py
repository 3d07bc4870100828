"""Tests of the occluded-pedestrian driving scenario (``a2d_envs.driving``) against its specification.

The geometry the tests rely on (where the truck is, what the trainee's view covers, when the child counts as
visible) is restated here and checked independently of the env's own shortcuts: line of sight is tested by
sampling points along each sight line, not with the env's shadow wedge.
"""

import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import a2d_envs
from a2d_envs import driving
from a2d_envs.driving import (
    CarelessDriver,
    CautiousDriver,
    OccludedPedestrianDiscreteEnv,
    OccludedPedestrianEnv,
    PrivilegedDriver,
)

CONTINUOUS_ID = "a2d_envs/OccludedPedestrian-v0"
DISCRETE_ID = "a2d_envs/OccludedPedestrianDiscrete-v0"
IDS = (CONTINUOUS_ID, DISCRETE_ID)
CLASSES = {CONTINUOUS_ID: OccludedPedestrianEnv, DISCRETE_ID: OccludedPedestrianDiscreteEnv}

# ----- the scene, restated from the env's documentation -----
TRUCK_BOX = (50.0, 2.25, 60.0, 4.75)  # x0, y0, x1, y1 (m)
CHILD_START = (60.8, 3.5)
EGO_LENGTH = 5.0
ROUTE_END = 100.0
STEP_SECONDS = 0.2
VIEW = {"behind": 4.0, "ahead": 20.0, "side": 12.0}  # the trainee's view around the ego's centre (m)
CHILD_RGB = (255, 40, 40)
OCCLUDED_RGB = (0, 0, 0)
TRUCK_RGB = (200, 200, 0)


def make(env_id: str = CONTINUOUS_ID, **kwargs) -> gym.Env:
    return gym.make(env_id, **kwargs)


def eye_of(env: OccludedPedestrianEnv) -> np.ndarray:
    ego = env.unwrapped.ego
    return ego.position + EGO_LENGTH / 2 * np.array([np.cos(ego.heading), np.sin(ego.heading)])


def sight_blocked(eye: np.ndarray, points: np.ndarray, samples: int = 400) -> np.ndarray:
    """Whether the segment from ``eye`` to each point passes through the truck (strictly inside it), by sampling."""
    t = np.linspace(0.0, 1.0, samples)[None, :, None]
    along = eye[None, None, :] + t * (points[:, None, :] - eye[None, None, :])
    x0, y0, x1, y1 = TRUCK_BOX
    inside = (along[..., 0] > x0) & (along[..., 0] < x1) & (along[..., 1] > y0) & (along[..., 1] < y1)
    return inside.any(axis=1)


def pixel_world_positions(env: gym.Env) -> np.ndarray:
    """World ``(x, y)`` of every pixel centre of the trainee's image (rows: far to near; columns: left to right)."""
    base = env.unwrapped
    size = base.image_size
    ego = base.ego
    forward = VIEW["ahead"] - (np.arange(size) + 0.5) * (VIEW["ahead"] + VIEW["behind"]) / size
    right = -VIEW["side"] + (np.arange(size) + 0.5) * 2 * VIEW["side"] / size
    f, r = np.meshgrid(forward, right, indexing="ij")
    c, s = np.cos(ego.heading), np.sin(ego.heading)
    return np.stack([ego.position[0] + c * f - s * r, ego.position[1] + s * f + c * r], axis=-1)


def is_colour(image: np.ndarray, rgb: tuple[int, int, int]) -> np.ndarray:
    return np.all(image == np.array(rgb, dtype=np.uint8), axis=-1)


def run_episode(env: gym.Env, driver, seed: int, child: bool) -> dict:
    obs, info = env.reset(seed=seed, options={"child": child})
    total, steps, speeds = 0.0, 0, []
    while True:
        action, _ = driver.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        total += reward
        steps += 1
        speeds.append(info["speed"])
        if terminated or truncated:
            return dict(info, episode_return=total, steps=steps, min_speed=min(speeds), terminated=terminated)


# ----- import, registration, spaces -----


def test_import_does_not_load_highway_env():
    # Gridworld users must not pay for highway-env (~1 s, pygame): the driving ids use string entry points
    code = (
        "import sys, a2d_envs; print('highway_env' in sys.modules, 'pygame' in sys.modules, 'sb3_a2d' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["False", "False", "False"]


def test_registered_ids():
    assert set(IDS) <= set(gym.registry)
    assert a2d_envs.DRIVING_IDS == {
        CONTINUOUS_ID: "a2d_envs.driving:OccludedPedestrianEnv",
        DISCRETE_ID: "a2d_envs.driving:OccludedPedestrianDiscreteEnv",
    }
    for env_id, env_class in CLASSES.items():
        assert type(make(env_id).unwrapped) is env_class


@pytest.mark.parametrize("env_id", IDS)
def test_spaces(env_id):
    env = make(env_id)
    assert set(env.observation_space.spaces) == {"state", "image"}
    assert env.observation_space["state"].shape == (len(driving.STATE_FIELDS),) == (11,)
    assert env.observation_space["image"] == gym.spaces.Box(0, 255, (48, 48, 3), np.uint8)
    if env_id == CONTINUOUS_ID:
        assert env.action_space == gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
    else:
        assert env.action_space == gym.spaces.Discrete(4)
        assert env.unwrapped.target_speeds == (0.0, 3.0, 6.0, 10.0)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    only_image = make(env_id, observation_keys=("image",), image_size=64)
    obs, _ = only_image.reset(seed=0)
    assert set(obs) == {"image"} and obs["image"].shape == (64, 64, 3)


@pytest.mark.parametrize("env_id", IDS)
def test_env_checkers(env_id):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # both checkers report problems as warnings
        gym_check_env(make(env_id, render_mode="rgb_array").unwrapped)
        sb3_check_env(CLASSES[env_id](), warn=True)
        sb3_check_env(CLASSES[env_id](observation_keys=("image",)), warn=True)


def test_state_at_reset_and_while_the_child_runs():
    env = make(observation_keys=("state",))
    index = driving.STATE_INDEX
    state, _ = env.reset(seed=0, options={"child": True})
    state = state["state"]
    np.testing.assert_allclose(state[[index["ego_x"], index["ego_y"], index["ego_heading"]]], 0.0)
    assert state[index["ego_speed"]] == pytest.approx(1.0)  # starts at the speed limit
    assert state[index["child_present"]] == 1.0
    np.testing.assert_allclose(state[[index["child_dx"], index["child_dy"]]], np.array(CHILD_START) / 10, rtol=1e-6)
    # The waiting child's velocity relative to the ego is minus the ego's (10 m/s along x)
    np.testing.assert_allclose(state[[index["child_dvx"], index["child_dvy"]]], [-1.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(state[[index["truck_dx"], index["truck_dy"]]], [5.5, 0.35], rtol=1e-6)
    run_speed = env.unwrapped.child.run_speed
    # Drive on until the child runs: it moves towards -y at its drawn speed
    while not env.unwrapped.child.running:
        state = env.step(np.zeros(2))[0]["state"]
    state = env.step(np.zeros(2))[0]["state"]
    assert state[index["child_dvy"]] == pytest.approx(-run_speed / 10, rel=1e-5)
    # Without a child, its entries are zero
    state = env.reset(seed=0, options={"child": False})[0]["state"]
    np.testing.assert_array_equal(state[index["child_present"] : index["child_dvy"] + 1], 0.0)


# ----- occlusion -----


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_hidden_child_leaves_the_image_unchanged_until_in_sight(env_id, seed):
    """Same seed and actions with and without the child: identical images for as long as the child is behind the
    truck (also while it is inside the field of view), then the child shows up, several pixels large."""
    with_child, without_child = make(env_id), make(env_id)
    obs_a, _ = with_child.reset(seed=seed, options={"child": True})
    obs_b, _ = without_child.reset(seed=seed, options={"child": False})
    # CautiousDriver ignores the child entries, so both envs see the same actions; it is slow enough that the
    # child runs out in front of it
    driver = CautiousDriver(with_child)
    hidden_in_view = 0
    for _ in range(90):
        np.testing.assert_array_equal(obs_a["image"], obs_b["image"])
        action, _ = driver.predict(obs_a)
        obs_a, *_ = with_child.step(action)
        obs_b, *_ = without_child.step(action)
        child = with_child.unwrapped.child
        corners = child.position + np.array([[-0.49, -0.49], [0.49, -0.49], [0.49, 0.49], [-0.49, 0.49], [0, 0]])
        blocked = sight_blocked(eye_of(with_child), corners)
        if not blocked.all():
            break
        assert not with_child.unwrapped.child_visible()
        ahead = child.position[0] - with_child.unwrapped.ego.position[0]
        if -VIEW["behind"] < ahead < VIEW["ahead"]:
            hidden_in_view += 1
    else:
        pytest.fail("the child never came into sight")
    # The child was inside the field of view for several steps before it came into sight: occlusion, not distance,
    # hid it
    assert hidden_in_view >= 3
    assert with_child.unwrapped.child_visible()
    child_pixels = is_colour(obs_a["image"], CHILD_RGB)
    assert child_pixels.sum() >= 9
    assert not is_colour(obs_b["image"], CHILD_RGB).any()
    assert not np.array_equal(obs_a["image"], obs_b["image"])


@pytest.mark.parametrize("heading", [0.0, 0.06])
def test_every_pixel_behind_the_truck_is_black(heading):
    """Against an independent line-of-sight test of each pixel: pixels behind the truck are black, the others are
    not (up to pixels whose centre lies within one pixel of a shadow edge)."""
    env = make(render_mode=None)
    env.reset(seed=0, options={"child": False})
    base = env.unwrapped
    checked = 0
    for ego_x, ego_y in [(40.0, 0.0), (44.0, -1.0), (48.0, 0.5), (52.0, -3.0)]:
        base.ego.position = np.array([ego_x, ego_y])
        base.ego.heading = heading
        image = base.observe()["image"]
        points = pixel_world_positions(env).reshape(-1, 2)
        blocked = sight_blocked(eye_of(env), points)
        x0, y0, x1, y1 = TRUCK_BOX
        on_truck = (points[:, 0] >= x0) & (points[:, 0] <= x1) & (points[:, 1] >= y0) & (points[:, 1] <= y1)
        black = is_colour(image, OCCLUDED_RGB).reshape(-1)
        # Pixels next to the shadow's edge (by one pixel, 0.5 m) may go either way
        shifted = [blocked]
        for dx, dy in [(0.5, 0.0), (-0.5, 0.0), (0.0, 0.5), (0.0, -0.5)]:
            shifted.append(sight_blocked(eye_of(env), points + np.array([dx, dy])))
        certain = np.all(shifted, axis=0) | ~np.any(shifted, axis=0)
        relevant = certain & ~on_truck
        assert np.array_equal(black[relevant], blocked[relevant])
        assert blocked[relevant].sum() > 50  # the shadow is in view at these positions
        checked += relevant.sum()
    assert checked > 4 * 0.8 * 48 * 48 - 4 * 48 * 48 * 0.1


# ----- the child -----


def test_child_frequency_and_speed():
    env = make(observation_keys=("state",))
    n = 400
    present, speeds = [], []
    for seed in range(n):
        _, info = env.reset(seed=seed)
        present.append(info["child_present"])
        if env.unwrapped.child is not None:
            speeds.append(env.unwrapped.child.run_speed)
    count = sum(present)
    # Binomial(400, 0.5): mean 200, sd 10; [167, 233] is a 99.9 % interval
    assert 167 <= count <= 233, count
    assert all(1.5 <= speed <= 3.5 for speed in speeds)
    assert np.std(speeds) > 0.4  # drawn, not fixed (uniform on [1.5, 3.5] has sd 0.58)
    env = make(observation_keys=("state",), child_probability=0.0)
    assert not any(env.reset(seed=seed)[1]["child_present"] for seed in range(20))


def test_forced_options():
    env = make(observation_keys=("state",))
    for seed in range(10):
        for child in (True, False):
            _, info = env.reset(seed=seed, options={"child": child})
            assert info["child_present"] is child
            assert (env.unwrapped.child is not None) is child
    # Forcing leaves the random stream alone: a seed whose own draw has a child gives the same child when forced
    naturals = [seed for seed in range(20) if env.reset(seed=seed)[1]["child_present"]]
    assert naturals
    for seed in naturals[:3]:
        env.reset(seed=seed)
        natural_speed = env.unwrapped.child.run_speed
        env.reset(seed=seed, options={"child": True})
        assert env.unwrapped.child.run_speed == natural_speed
    with pytest.raises(ValueError, match="True or False"):
        env.reset(seed=0, options={"child": 1})
    with pytest.raises(ValueError, match="Unknown reset options"):
        env.reset(seed=0, options={"kid": True})


def test_child_starts_at_the_trigger_distance():
    env = make(observation_keys=("state",), trigger_distance=15.0)
    env.reset(seed=0, options={"child": True})
    child, ego = env.unwrapped.child, env.unwrapped.ego
    while not child.running:
        gap = child.position[0] - (ego.position[0] + EGO_LENGTH / 2)
        assert gap > 15.0
        env.step(np.zeros(2))
    # It started within the last step (10 m/s * 0.2 s = 2 m)
    assert 13.0 <= child.position[0] - (ego.position[0] + EGO_LENGTH / 2) <= 15.0


# ----- rewards and termination -----


@pytest.mark.parametrize("env_id", IDS)
def test_route_end_terminates_with_success(env_id):
    env = make(env_id, observation_keys=("state",))
    result = run_episode(env, PrivilegedDriver(env), seed=0, child=False)
    assert result["terminated"] and result["is_success"]
    assert result["waypoint_fraction"] == 1.0 and not result["collision"]
    # At the speed limit all the way: 100 m at 10 m/s in 0.2 s steps, reward 1 per step
    assert result["steps"] == ROUTE_END / 10 / STEP_SECONDS
    assert result["episode_return"] == pytest.approx(result["steps"], rel=1e-3)


def test_waypoints_count_tenths():
    env = make(observation_keys=("state",))
    env.reset(seed=0, options={"child": False})
    fractions = []
    for _ in range(50):
        fractions.append(env.step(np.zeros(2))[4]["waypoint_fraction"])
    # 2 m per step, a waypoint every 10 m
    assert fractions[4] == pytest.approx(0.1) and fractions[3] == 0.0
    assert fractions[24] == pytest.approx(0.5)
    assert np.all(np.diff(fractions) >= 0)


def test_child_collision_terminates_with_penalty():
    env = make(observation_keys=("state",), collision_penalty=50.0)
    env.reset(seed=0, options={"child": True})
    while True:
        _, reward, terminated, truncated, info = env.step(np.zeros(2))  # full speed, straight on
        if terminated or truncated:
            break
    assert terminated and info["collision"] and info["child_collision"] and not info["is_success"]
    assert -50.0 <= reward <= 1.0 - 50.0


def test_truck_collision_terminates():
    env = make(observation_keys=("state",))
    env.reset(seed=0, options={"child": False})
    env.unwrapped.ego.position = np.array([40.0, 3.5])  # in the parking strip, heading for the truck
    for _ in range(10):
        _, reward, terminated, _truncated, info = env.step(np.zeros(2))
        if terminated:
            break
    assert terminated and info["collision"] and not info["child_collision"]
    assert reward < -49.0
    assert env.unwrapped.ego.position[0] + EGO_LENGTH / 2 >= TRUCK_BOX[0] - 1.0


def test_leaving_the_road_terminates():
    env = make(observation_keys=("state",), offroad_penalty=30.0)
    env.reset(seed=0, options={"child": False})
    for _step in range(90):
        _, reward, terminated, truncated, info = env.step(np.array([0.0, -1.0]))  # hard left
        if terminated or truncated:
            break
    assert terminated and info["offroad"] and not info["collision"] and not info["is_success"]
    assert env.unwrapped.ego.position[1] < -6.0
    assert reward == pytest.approx(-30.0)  # outside the lane the step reward is 0


@pytest.mark.parametrize("env_id,stop", [(CONTINUOUS_ID, np.array([-1.0, 0.0])), (DISCRETE_ID, 0)])
def test_truncation_at_90_steps(env_id, stop):
    env = make(env_id, observation_keys=("state",))
    env.reset(seed=0, options={"child": True})
    for step in range(1, 91):
        _, reward, terminated, truncated, info = env.step(stop)
        assert not terminated
        assert truncated == (step == 90)
        assert 0.0 <= reward <= 1.0
    assert info["speed"] == 0.0 and not info["is_success"]
    short = make(env_id, observation_keys=("state",), max_steps=3)
    short.reset(seed=0)
    assert [short.step(stop)[3] for _ in range(3)] == [False, False, True]


def test_step_reward_is_in_unit_interval_and_peaks_at_the_speed_limit():
    env = make(observation_keys=("state",))
    rng = np.random.default_rng(0)
    rewards = []
    for seed in range(5):
        env.reset(seed=seed)
        for _ in range(90):
            _, reward, terminated, truncated, _info = env.step(rng.uniform(-1, 1, 2) * [1.0, 0.2])
            if terminated or truncated:
                break
            rewards.append(reward)
    assert len(rewards) > 100 and min(rewards) >= 0.0 and max(rewards) <= 1.0
    assert driving.speed_reward(10.0, 10.0) == 1.0
    # Per metre driven, slower is always worse below ~0.9 of the speed limit: slowing down has a price
    per_metre = [driving.speed_reward(v, 10.0) / v for v in (2.0, 3.0, 5.0, 7.0, 9.0)]
    assert np.all(np.diff(per_metre) > 0)


# ----- drivers -----


@pytest.mark.parametrize("env_id", IDS)
def test_drivers_collision_behaviour(env_id):
    env = make(env_id, observation_keys=("state",))
    episodes = 30
    results = {}
    for driver_class in (PrivilegedDriver, CautiousDriver, CarelessDriver):
        driver = driver_class(env)
        results[driver_class] = [run_episode(env, driver, seed, child=True) for seed in range(episodes)]
        results[driver_class, "empty"] = [run_episode(env, driver, seed, child=False) for seed in range(10)]
    for safe in (PrivilegedDriver, CautiousDriver):
        assert not any(r["collision"] for r in results[safe])
        assert all(r["is_success"] for r in results[safe] + results[safe, "empty"])
    careless_collisions = np.mean([r["child_collision"] for r in results[CarelessDriver]])
    assert careless_collisions >= 0.8
    # The privileged driver keeps the speed limit without a child; the cautious one slows down regardless
    assert all(r["min_speed"] > 9.9 for r in results[PrivilegedDriver, "empty"])
    assert all(r["min_speed"] < 3.5 for r in results[CautiousDriver, "empty"])
    assert all(r["min_speed"] < 3.5 for r in results[PrivilegedDriver])
    privileged = np.mean([r["episode_return"] for r in results[PrivilegedDriver] + results[PrivilegedDriver, "empty"]])
    cautious = np.mean([r["episode_return"] for r in results[CautiousDriver] + results[CautiousDriver, "empty"]])
    assert privileged > cautious


def test_cautious_driver_ignores_the_child_entries():
    env = make(observation_keys=("state",))
    obs, _ = env.reset(seed=0, options={"child": True})
    driver = CautiousDriver(env)
    rng = np.random.default_rng(0)
    index = driving.STATE_INDEX
    for _ in range(40):
        scrambled = obs["state"].copy()
        scrambled[index["child_present"] : index["child_dvy"] + 1] = rng.normal(size=5)
        np.testing.assert_array_equal(driver.predict(obs)[0], driver.predict({"state": scrambled})[0])
        obs, *_ = env.step(driver.predict(obs)[0])


@pytest.mark.parametrize("env_id", IDS)
def test_drivers_work_with_sb3_vec_envs(env_id):
    vec_env = make_vec_env(env_id, n_envs=2, seed=0, env_kwargs={"observation_keys": ("state",)})
    driver = PrivilegedDriver(vec_env)
    obs = vec_env.reset()
    actions, state = driver.predict(obs, state=None, episode_start=np.ones(2, dtype=bool), deterministic=True)
    assert actions.shape == ((2, 2) if env_id == CONTINUOUS_ID else (2,)) and state is None
    assert vec_env.action_space.contains(actions[0])
    mean_return, _ = evaluate_policy(driver, vec_env, n_eval_episodes=4)
    assert mean_return > 35.0


def test_drivers_reject_bad_input():
    with pytest.raises(TypeError, match="OccludedPedestrianEnv"):
        PrivilegedDriver(gym.make("a2d_envs/TigerDoor-v0"))
    with pytest.raises(ValueError, match="observation_keys"):
        CautiousDriver(make(observation_keys=("image",)))
    with pytest.raises(ValueError, match="target_speeds"):
        CautiousDriver(make(DISCRETE_ID, target_speeds=(0.0, 5.0, 10.0)))
    CarelessDriver(make(DISCRETE_ID, target_speeds=(0.0, 5.0, 10.0)))  # it never slows down, so it needs no slow target
    with pytest.raises(ValueError, match="observation\\['state'\\]"):
        CarelessDriver(make()).predict({"image": np.zeros((48, 48, 3), np.uint8)})


# ----- rendering -----


def test_images_are_not_black():
    env = make(render_mode="rgb_array")
    obs, _ = env.reset(seed=0, options={"child": True})
    frame = env.render()
    assert frame.shape == (200, 800, 3) and frame.dtype == np.uint8
    # highway-env silently returns all-black frames when its viewer is disabled: demand a real picture
    assert frame.mean() > 40 and len(np.unique(frame.reshape(-1, 3), axis=0)) >= 4
    # The render shows everything, the hidden child included (it is the only red-ish object; the ego is green)
    for _ in range(22):
        obs, *_ = env.step(np.zeros(2))
    assert not env.unwrapped.child_visible()
    frame = env.render()
    red = (frame[..., 0] > 200) & (frame[..., 1] < 130) & (frame[..., 2] < 130)
    assert red.sum() >= 9
    # The trainee's image: mostly drawn, and showing the ego and the truck
    assert is_colour(obs["image"], OCCLUDED_RGB).mean() < 0.5
    assert is_colour(obs["image"], TRUCK_RGB).sum() > 20


def test_sdl_dummy_driver_is_refused():
    # Under SDL_VIDEODRIVER=dummy highway-env's viewer disables itself and every frame is black; the env says so
    code = (
        "import gymnasium as gym, a2d_envs\n"
        "env = gym.make('a2d_envs/OccludedPedestrian-v0', render_mode='rgb_array')\n"
        "env.reset(seed=0)\n"
        "try:\n"
        "    env.render()\n"
        "except RuntimeError as error:\n"
        "    print('refused:', error)\n"
    )
    environ = dict(os.environ, SDL_VIDEODRIVER="dummy")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=environ, check=True).stdout
    assert "refused:" in out and "offscreen" in out


# ----- seeding and bad input -----


@pytest.mark.parametrize("env_id", IDS)
def test_seeding(env_id):
    def action(rng: np.random.Generator):
        return rng.uniform(-1, 1, 2) * [1.0, 0.1] if env_id == CONTINUOUS_ID else int(rng.integers(4))

    def trace(env: gym.Env, seed) -> list:
        rng = np.random.default_rng(0)
        obs, info = env.reset(seed=seed)
        out = [obs["state"], obs["image"], info["child_present"]]
        for _ in range(60):
            obs, reward, terminated, truncated, _ = env.step(action(rng))
            out += [obs["state"], obs["image"], reward, terminated, truncated]
            if terminated or truncated:
                break
        return out

    env_a, env_b = make(env_id), make(env_id)
    for seed in (0, 7, 123):
        for reseed in (seed, None):  # also the next, unseeded reset
            for x, y in zip(trace(env_a, reseed), trace(env_b, reseed), strict=True):
                np.testing.assert_array_equal(x, y)
    # Different seeds: different children
    speeds = set()
    for seed in range(20):
        env_a.reset(seed=seed, options={"child": True})
        speeds.add(env_a.unwrapped.child.run_speed)
    assert len(speeds) == 20


@pytest.mark.parametrize(
    "kwargs",
    [
        {"child_probability": 1.5},
        {"child_speed_range": (2.0, 1.0)},
        {"child_speed_range": (0.0, 1.0)},
        {"trigger_distance": 0.0},
        {"speed_limit": -1.0},
        {"collision_penalty": -5.0},
        {"offroad_penalty": float("nan")},
        {"max_steps": 0},
        {"max_steering": 1.0},
        {"image_size": 8},
        {"observation_keys": ("compact",)},
        {"observation_keys": ()},
        {"render_mode": "ansi"},
    ],
)
def test_bad_kwargs_raise(kwargs):
    with pytest.raises(ValueError):
        OccludedPedestrianEnv(**kwargs)


def test_bad_target_speeds_and_actions_raise():
    with pytest.raises(ValueError, match="target_speeds"):
        OccludedPedestrianDiscreteEnv(target_speeds=(5.0,))
    with pytest.raises(ValueError, match="target_speeds"):
        OccludedPedestrianDiscreteEnv(target_speeds=(-1.0, 5.0))
    env = make()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="acceleration, steering"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="acceleration, steering"):
        env.step(np.array([np.nan, 0.0]))
    env = make(DISCRETE_ID)
    env.reset(seed=0)
    for bad in (4, -1, 1.5):
        with pytest.raises(ValueError, match="integer in \\[0, 4\\)"):
            env.step(bad)
