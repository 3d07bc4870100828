"""The occluded-pedestrian env itself, :class:`OccludedPedestrianEnv` (the paper's continuous actions), and its
twin with discrete actions, :class:`OccludedPedestrianDiscreteEnv`: the arguments, the episode's set-up, the step,
the reward and the observations, on highway-env's ``AbstractEnv``.

:mod:`a2d_envs.driving` describes the scenario and is where its public names are imported from; the scene and the
road users are built in ``a2d_envs.driving_scene``, the observations in ``a2d_envs.driving_observations``.
"""

from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from a2d_envs.optional import require
from a2d_envs.validation import check_view_arguments

# The driving extra's package, named with its install command where it is missing (this module is imported when a
# driving id is made)
require("highway_env", "driving", "The driving scenario (a2d_envs.driving, the a2d_envs/OccludedPedestrian* ids)")

from highway_env.envs.common.abstract import AbstractEnv  # noqa: E402
from highway_env.envs.common.action import ActionType  # noqa: E402

from a2d_envs.driving_observations import (  # noqa: E402
    STATE_BOUND,
    STATE_FIELDS,
    _TraineeCamera,
    child_in_sight,
    expert_state,
)
from a2d_envs.driving_scene import (  # noqa: E402
    CHILD_START,
    EGO,
    EGO_LANE_Y,
    LANE_WIDTH,
    MAX_SPEED_FACTOR,
    NUM_WAYPOINTS,
    ROAD_EDGES,
    ROUTE_END,
    ROUTE_START,
    TRUCK_CENTRE,
    _AccelerationSteering,
    _Child,
    _DictObservation,
    _Ego,
    _road,
    _TargetSpeed,
    _Truck,
)

OBSERVATION_KEYS = ("state", "image")

SPEED_TOLERANCE = 0.4  # width of the speed reward, as a fraction of the speed limit


def speed_reward(speed: float, speed_limit: float) -> float:
    """The speed factor of the step reward: 1 at the speed limit, a Gaussian of width 0.4 * speed limit around it."""
    return float(np.exp(-(((speed - speed_limit) / (SPEED_TOLERANCE * speed_limit)) ** 2)))


class OccludedPedestrianEnv(AbstractEnv):
    """A child may run out from behind a parked truck (:mod:`a2d_envs.driving` describes the scene in full).

    :param child_probability: probability that a child is present in an episode (the paper: 0.5)
    :param child_speed_range: ``(low, high)`` of the uniform distribution of the child's running speed (m/s)
    :param trigger_distance: the child starts running once the ego's front is this close to it (m, along the road)
    :param speed_limit: the target speed of the route (m/s); the ego starts at it
    :param collision_penalty: subtracted from the reward on a collision with the child or the truck
    :param offroad_penalty: subtracted from the reward when the ego leaves the paved road
    :param max_steps: steps (of 0.2 s) after which the episode is truncated (the paper: 90)
    :param max_steering: steering angle (rad) at ``action[1] = +-1``
    :param image_size: side of the square trainee image in pixels (the view is always 24 m x 24 m); SB3's
        ``NatureCNN`` needs at least 36
    :param observation_keys: the views to return, a subset of ``("state", "image")``; dropping ``"image"`` skips
        the drawing
    :param render_mode: ``"rgb_array"`` returns highway-env's top-down picture for people, which shows everything
        (the child included); ``"human"`` opens its window
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["human", "rgb_array"], "render_fps": 5}

    #: Whether the image's bottom row is a speedometer
    speedometer: bool = True

    #: Policy steps per second (0.2 s steps) and simulation steps per second (two per policy step)
    policy_frequency: ClassVar[int] = 5
    simulation_frequency: ClassVar[int] = 10

    def __init__(
        self,
        child_probability: float = 0.5,
        child_speed_range: tuple[float, float] = (1.5, 3.5),
        trigger_distance: float = 12.0,
        speed_limit: float = 10.0,
        collision_penalty: float = 50.0,
        offroad_penalty: float = 50.0,
        max_steps: int = 90,
        max_steering: float = 0.25,
        image_size: int = 48,
        observation_keys: Sequence[str] = OBSERVATION_KEYS,
        render_mode: str | None = None,
    ) -> None:
        if not 0.0 <= child_probability <= 1.0:
            raise ValueError(f"child_probability must be in [0, 1], got {child_probability!r}")
        if len(child_speed_range) != 2 or not 0.0 < child_speed_range[0] <= child_speed_range[1]:
            raise ValueError(
                f"child_speed_range must be (low, high) with 0 < low <= high (m/s), got {child_speed_range!r}"
            )
        if not trigger_distance > 0.0:
            raise ValueError(f"trigger_distance must be positive (m), got {trigger_distance!r}")
        if not speed_limit > 0.0:
            raise ValueError(f"speed_limit must be positive (m/s), got {speed_limit!r}")
        if not (
            np.isfinite(collision_penalty)
            and collision_penalty >= 0
            and np.isfinite(offroad_penalty)
            and offroad_penalty >= 0
        ):
            raise ValueError(
                f"collision_penalty and offroad_penalty must be finite and >= 0 (they are subtracted), "
                f"got {collision_penalty!r} and {offroad_penalty!r}"
            )
        if int(max_steps) != max_steps or max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
        if not 0.0 < max_steering <= np.pi / 4:
            raise ValueError(f"max_steering must be in (0, pi/4] rad, got {max_steering!r}")
        if int(image_size) != image_size or image_size < 16:
            raise ValueError(f"image_size must be an integer >= 16 (NatureCNN needs >= 36), got {image_size!r}")
        check_view_arguments(observation_keys, OBSERVATION_KEYS, render_mode, self.metadata["render_modes"])

        self.child_probability = float(child_probability)
        self.child_speed_range = (float(child_speed_range[0]), float(child_speed_range[1]))
        self.trigger_distance = float(trigger_distance)
        self.speed_limit = float(speed_limit)
        self.collision_penalty = float(collision_penalty)
        self.offroad_penalty = float(offroad_penalty)
        self.max_steps = int(max_steps)
        self.max_steering = float(max_steering)
        self.image_size = int(image_size)
        self.observation_keys = tuple(key for key in OBSERVATION_KEYS if key in observation_keys)
        self.waypoints = np.linspace(ROUTE_START, ROUTE_END, NUM_WAYPOINTS + 1)[1:]

        all_spaces = {
            "state": spaces.Box(-STATE_BOUND, STATE_BOUND, (len(STATE_FIELDS),), dtype=np.float32),
            "image": spaces.Box(0, 255, (self.image_size, self.image_size, 3), dtype=np.uint8),
        }
        self.dict_observation_space = spaces.Dict({key: all_spaces[key] for key in self.observation_keys})
        self._camera = _TraineeCamera(self.image_size)

        self.ego: _Ego | None = None
        self.truck: _Truck | None = None
        self.child: _Child | None = None
        self._forced_child: bool | None = None
        self.child_present = False
        self.waypoints_passed = 0
        self.waypoints_collected = 0
        self.num_steps = 0
        # AbstractEnv.__init__ builds the spaces and calls reset(), so everything above must exist first
        super().__init__(render_mode=render_mode)

    # ----- highway-env hooks -----

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "observation": {"type": "Dict"},  # unused: define_spaces builds our own types
                "action": {"type": "AccelerationSteering"},
                "simulation_frequency": cls.simulation_frequency,
                "policy_frequency": cls.policy_frequency,
                "screen_width": 800,
                "screen_height": 200,
                "centering_position": [0.3, 0.5],
                "scaling": 8.0,
            }
        )
        return config

    def _make_action_type(self) -> ActionType:
        return _AccelerationSteering(self)

    def define_spaces(self) -> None:
        self.observation_type = _DictObservation(self)
        self.action_type = self._make_action_type()
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def _reset(self) -> None:
        self.road = _road(self.np_random)

        # Draw both numbers every episode, so that forcing the child leaves the rest of the random stream alone
        draw_present = bool(self.np_random.uniform() < self.child_probability)
        run_speed = float(self.np_random.uniform(*self.child_speed_range))
        self.child_present = draw_present if self._forced_child is None else self._forced_child

        self.ego = _Ego(
            self.road, [ROUTE_START, EGO_LANE_Y], speed=self.speed_limit, max_speed=MAX_SPEED_FACTOR * self.speed_limit
        )
        self.ego.max_steering = self.max_steering
        self.ego.color = EGO
        self.road.vehicles.append(self.ego)  # highway-env expects the ego first
        self.vehicle = self.ego
        self.truck = _Truck(self.road, TRUCK_CENTRE)
        self.road.objects.append(self.truck)
        self.child = None
        if self.child_present:
            self.child = self._make_child(run_speed)
            self.road.vehicles.append(self.child)
        self.waypoints_passed = 0
        self.waypoints_collected = 0
        self.num_steps = 0

    def _make_child(self, run_speed: float) -> "_Child":
        """The child of a child episode, waiting at ``CHILD_START`` (subclasses change how it behaves)."""
        return _Child(self.road, CHILD_START, run_speed, self.ego, self.trigger_distance)

    # ----- gymnasium API -----

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Start an episode. ``options={"child": True}`` (or ``False``) forces the child's presence."""
        options = dict(options or {})
        forced = options.pop("child", None)
        if forced is not None and not isinstance(forced, (bool, np.bool_)):
            raise ValueError(f"options['child'] must be True or False (or absent to draw it), got {forced!r}")
        unknown = [key for key in options if key != "config"]
        if unknown:
            raise ValueError(
                f"Unknown reset options {unknown}: the env understands 'child' (and highway-env's 'config')"
            )
        self._forced_child = None if forced is None else bool(forced)
        return super().reset(seed=seed, options=options or None)

    def step(self, action):
        self._check_action(action)
        self.time += 1 / self.config["policy_frequency"]
        self._simulate(action)
        self.num_steps += 1

        ego = self.ego
        while self.waypoints_passed < NUM_WAYPOINTS and ego.position[0] >= self.waypoints[self.waypoints_passed]:
            self.waypoints_passed += 1
            if abs(ego.position[1] - EGO_LANE_Y) <= LANE_WIDTH / 2:
                self.waypoints_collected += 1
        child_collision = bool(self.child is not None and self.child.crashed)
        collision = bool(ego.crashed)
        offroad = not ROAD_EDGES[0] <= ego.position[1] <= ROAD_EDGES[1]
        route_end = self.waypoints_passed == NUM_WAYPOINTS

        reward = self._step_reward()
        if collision:
            reward -= self.collision_penalty
        elif offroad:
            reward -= self.offroad_penalty
        terminated = collision or offroad or route_end
        truncated = not terminated and self.num_steps >= self.max_steps
        obs = self.observation_type.observe()
        info = self._info(obs, action)
        info.update(collision=collision, child_collision=child_collision, offroad=offroad)
        info["is_success"] = bool(route_end and not collision and not offroad)
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, truncated, info

    def _check_action(self, action) -> None:
        array = np.asarray(action, dtype=np.float64)
        if array.shape != (2,) or not np.all(np.isfinite(array)):
            raise ValueError(
                f"Invalid action {action!r}: expected [acceleration, steering], two finite numbers in [-1, 1]"
            )

    def _step_reward(self) -> float:
        lane_offset = (self.ego.position[1] - EGO_LANE_Y) / (LANE_WIDTH / 2)
        return speed_reward(self.ego.speed, self.speed_limit) * max(0.0, 1.0 - lane_offset**2)

    def _info(self, obs: Any, action: Any = None) -> dict[str, Any]:
        return {
            "speed": float(self.ego.speed),
            "collision": bool(self.ego.crashed),
            "child_collision": bool(self.child is not None and self.child.crashed),
            "offroad": False,
            "child_present": self.child_present,
            "waypoint_fraction": self.waypoints_collected / NUM_WAYPOINTS,
            "is_success": False,
        }

    def render(self) -> np.ndarray | None:
        frame = super().render()
        if self.viewer is not None and not self.viewer.enabled:
            # highway-env's viewer disables itself under SDL_VIDEODRIVER=dummy and then returns black frames
            raise RuntimeError(
                "highway-env draws nothing when SDL_VIDEODRIVER=dummy (every frame would be black); "
                "unset it or use SDL_VIDEODRIVER=offscreen for headless rendering"
            )
        return frame

    # ----- observations -----

    def observe(self) -> dict[str, np.ndarray]:
        """The current ``Dict`` observation (what ``reset`` and ``step`` return)."""
        obs = {}
        if "state" in self.observation_keys:
            obs["state"] = self._state()
        if "image" in self.observation_keys:
            obs["image"] = self._image()
        return obs

    def _state(self) -> np.ndarray:
        return expert_state(self.ego, self.child, self.speed_limit)

    def _image(self) -> np.ndarray:
        child = self.child.position if self.child is not None and self.child_visible() else None
        return self._camera.image(self.ego, child, MAX_SPEED_FACTOR * self.speed_limit if self.speedometer else None)

    def child_visible(self) -> bool:
        """Whether part of the child's body is in the ego driver's line of sight (not hidden by the truck)."""
        if self.child is None:
            return False
        return child_in_sight(self.ego, self.child.position)


class OccludedPedestrianDiscreteEnv(OccludedPedestrianEnv):
    """The occluded-pedestrian scenario with discrete actions: the index of a target speed.

    A low-level controller tracks the chosen speed (acceleration ``2.5 * error``, at most 5 m/s^2) and keeps the
    lane, so the policy decides only how fast to go.

    :param target_speeds: the target speeds (m/s) the actions choose between, in action order
    :param kwargs: the arguments of ``OccludedPedestrianEnv`` (``max_steering`` bounds the controller's steering)
    """

    def __init__(self, target_speeds: Sequence[float] = (0.0, 3.0, 6.0, 10.0), **kwargs: Any) -> None:
        speeds = tuple(float(speed) for speed in target_speeds)
        if len(speeds) < 2 or not all(np.isfinite(speed) and speed >= 0 for speed in speeds):
            raise ValueError(f"target_speeds must be at least two finite speeds >= 0 (m/s), got {target_speeds!r}")
        self.target_speeds = speeds
        super().__init__(**kwargs)

    def _make_action_type(self) -> ActionType:
        return _TargetSpeed(self, self.target_speeds)

    def _reset(self) -> None:
        super()._reset()
        self.ego.target_speed = self.speed_limit

    def _check_action(self, action) -> None:
        index = int(action) if np.ndim(action) == 0 else None
        if index is None or index != action or not 0 <= index < len(self.target_speeds):
            raise ValueError(f"Invalid action {action!r}: expected an integer in [0, {len(self.target_speeds)})")
