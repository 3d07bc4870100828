"""Occluded pedestrian: the paper's safety-critical driving scenario, built on highway-env.

A straight road runs along ``x``. The ego car starts at ``x = 0`` in its lane (centre ``y = 0``) at the speed limit
and follows a route of 10 waypoints to ``x = 100 m``. A truck is parked at the roadside ahead (``x`` in [50, 60] m,
in the parking strip on the ego's right, ``y`` in [2.25, 4.75] m). In a share of the episodes (50 % by default) a
child waits hidden just past the truck's front and runs across the road, at a speed drawn at reset, once the ego's
front comes within ``trigger_distance`` of it.

Coordinates follow highway-env: ``x`` along the road, ``y`` to the ego's right (down on highway-env's screen); the
oncoming lane is at ``y = -4``; the paved road spans ``y`` in [-6, 5] m with a 2 m sidewalk on each side.

Observations are a ``spaces.Dict`` (choose the keys with ``observation_keys``):

- ``"state"`` (the expert's, privileged; ``float32``, length 11, see ``STATE_FIELDS``): ego position, heading and
  speed; whether a child is present; the child's position and velocity relative to the ego (zeros without one);
  the truck's position relative to the ego. Positions are in units of 10 m, speeds in units of the speed limit.
- ``"image"`` (the trainee's sensor; ``uint8``, ``image_size x image_size x 3``): a view that moves and turns with
  the ego (it faces up; 4 m behind to 20 m ahead, 12 m either side). Everything the ego's driver cannot see --
  the region behind the truck, found by line-of-sight tests from the front of the ego -- is black. The child is
  drawn (as a 2 m red square, 4 x 4 px at the default size) only once part of its body is in the line of sight.
  The bottom row is a speedometer: its white part is ``speed / (1.5 * speed_limit)`` of the width, because a single
  frame would otherwise not show the speed.

The trainee can therefore never tell a child episode from an empty one before the child steps out from behind the
truck; the expert knows from the first step.

Reward per step: ``exp(-((speed - speed_limit) / (0.4 * speed_limit))**2) * max(0, 1 - (y / 2 m)**2)``, in
[0, 1], which is highest at the speed limit in the middle of the lane. Per metre driven it is highest a little
below the speed limit (at about 0.91 of it, where ``s * (1 - s) = 0.08`` for ``s = speed / speed_limit``): a
route driven just under the speed limit earns slightly more than one at it, and slowing down further costs
reward. Minus ``collision_penalty`` on a collision (with the child or the truck) and ``offroad_penalty`` on
leaving the paved road. The episode ends (terminated) on a collision, on leaving the road or at the end of the
route, and is truncated after ``max_steps`` (90, the paper's limit) steps of 0.2 s.

``info`` holds ``collision``, ``child_collision``, ``offroad``, ``child_present``, ``waypoint_fraction``
(waypoints passed in the ego's lane / 10) and ``is_success`` (the end of the route reached).

Actions: ``OccludedPedestrianEnv`` takes ``[acceleration, steering]`` in [-1, 1] (the paper's action space),
mapped to +-5 m/s^2 and +-``max_steering`` rad; ``OccludedPedestrianDiscreteEnv`` takes the index of a target
speed, which a low-level controller tracks while keeping the lane.

``OccludedPedestrianGlimpseEnv`` and its discrete twin add a glimpse: the child peeks out from behind the truck
for a moment, hides again, and runs out only later, when a driver that reacts to what it sees now can no longer
stop; one that remembers the glimpse can, and so can one whose own speed keeps it.

Hand-coded drivers (``PrivilegedDriver``, ``CautiousDriver``, ``CarelessDriver``; ``ReactiveDriver``,
``InertialDriver`` and ``RememberingDriver``, which look for the child in the image, the last with memory) have
SB3's ``predict``.

The envs are built in ``a2d_envs.driving_env`` (``OccludedPedestrianEnv`` and its discrete twin) and
``a2d_envs.driving_glimpse`` (the glimpse scenario), the scene, the observations and the drivers in
``a2d_envs.driving_scene``, ``a2d_envs.driving_observations`` and ``a2d_envs.driving_drivers``; their public names are
importable from here.
"""

from a2d_envs.optional import require

# The driving extra's package, named with its install command where it is missing (this module is imported when a
# driving id is made)
require("highway_env", "driving", "The driving scenario (a2d_envs.driving, the a2d_envs/OccludedPedestrian* ids)")

from a2d_envs import driving_observations  # noqa: E402
from a2d_envs.driving_drivers import (  # noqa: E402, F401
    CarelessDriver,
    CautiousDriver,
    InertialDriver,
    PrivilegedDriver,
    ReactiveDriver,
    RememberingDriver,
)
from a2d_envs.driving_env import (  # noqa: E402, F401
    OBSERVATION_KEYS,
    SPEED_TOLERANCE,
    OccludedPedestrianDiscreteEnv,
    OccludedPedestrianEnv,
    speed_reward,
)
from a2d_envs.driving_glimpse import (  # noqa: E402, F401
    OccludedPedestrianGlimpseDiscreteEnv,
    OccludedPedestrianGlimpseEnv,
)
from a2d_envs.driving_observations import (  # noqa: E402, F401
    CHILD_MARKER,
    PALETTE,
    POSITION_SCALE,
    STATE_BOUND,
    STATE_INDEX,
    VIEW_AHEAD,
    VIEW_BEHIND,
    VIEW_SIDE,
    _TraineeCamera,
    child_in_sight,
    expert_state,
)
from a2d_envs.driving_scene import (  # noqa: E402, F401
    ACCELERATION_RANGE,
    CHILD,
    CHILD_SIZE,
    CHILD_START,
    CHILD_STOP_Y,
    EGO,
    EGO_LANE_Y,
    EGO_LENGTH,
    EGO_WIDTH,
    GRASS,
    LANE_WIDTH,
    LINE,
    MAX_SPEED_FACTOR,
    NUM_WAYPOINTS,
    OCCLUDED,
    ONCOMING_LANE_Y,
    PARKING,
    PARKING_Y,
    PEEK_SPEED,
    PEEK_Y,
    ROAD,
    ROAD_EDGES,
    ROUTE_END,
    ROUTE_START,
    SIDEWALK,
    SIDEWALK_WIDTH,
    SPEEDOMETER,
    TRUCK,
    TRUCK_CENTRE,
    TRUCK_LENGTH,
    TRUCK_WIDTH,
    _AccelerationSteering,
    _Child,
    _DictObservation,
    _Ego,
    _GlimpsingChild,
    _road,
    _TargetSpeed,
    _Truck,
    lane_keeping_steering,
)

# Documented here, where users import it from
#: Names of the entries of ``"state"``, in order
STATE_FIELDS = driving_observations.STATE_FIELDS
