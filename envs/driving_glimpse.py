"""The occluded pedestrian with a glimpse, :class:`OccludedPedestrianGlimpseEnv`, and its twin with discrete
actions, :class:`OccludedPedestrianGlimpseDiscreteEnv`: the child peeks out from behind the truck, hides, and runs
out only later, so that a driver that reacts to what it sees now can no longer stop.

The glimpsing child is built in ``a2d_envs.driving_scene``; :mod:`a2d_envs.driving` describes the scenario and is
where its public names are imported from.
"""

from collections.abc import Sequence
from typing import Any

import numpy as np

from a2d_envs.driving_env import OccludedPedestrianDiscreteEnv, OccludedPedestrianEnv
from a2d_envs.driving_scene import CHILD_START, _Child, _GlimpsingChild


class OccludedPedestrianGlimpseEnv(OccludedPedestrianEnv):
    """The occluded pedestrian with a glimpse: the child shows itself for a moment, hides, and then runs out.

    Everything is as in ``OccludedPedestrianEnv`` except the child and the speedometer. Once the ego's front is
    within ``glimpse_distance`` of the child, the child steps out from behind the truck (at 4 m/s, to the edge of
    the ego's lane, clear of its path), stands there ``glimpse_duration`` s and steps back into the truck's shadow.
    After ``hide_duration`` s in hiding it runs across as in the base scenario, once the ego's front is within
    ``trigger_distance`` (at once, for an ego that kept the speed limit).

    At the defaults, an ego at the speed limit sees the child (``child_visible()``) in a few consecutive steps, then
    not at all for a few steps, and sees it again only once it runs out, too late to stop: a driver that reacts to
    what it sees now hits it. A driver that remembers the glimpse has room to stop before the child's path and
    waits for it to cross (``ReactiveDriver`` and ``RememberingDriver``). The glimpse happens inside the image's
    view (up to an 18 m ``glimpse_distance``, the child's square is in view whenever it is in sight, for an ego in
    its lane), so the image shows the child exactly when it is in sight, until the ego has driven past it.

    The image has no speedometer by default: with one, a feed-forward policy could read the glimpse off its own
    speed (brake while it sees the child, then go on braking whenever it is slow near the truck). Without it, a
    single frame shows where the ego is, not how fast it goes. In the discrete-action twin, whose controller also
    keeps the lane, a frame then holds only the ego's position along the road and where the child is, if in sight;
    with continuous actions the ego's lateral position and heading, which the frame shows, could still be used to
    hold a bit. The speed still keeps the glimpse for a policy that does not read it: one that brakes while it
    sees the child and holds a slow speed for a short stretch before the child's path leaves that stretch slowly
    only if it braked, and avoids the child without memory at little cost when there is none (``InertialDriver``).
    So at the defaults a feed-forward policy can come close to the remembering driver's return: the scenario
    shows whether a policy avoids the child, not that it needed memory to.

    :param glimpse_distance: the child steps out once the ego's front is this close to it (m, along the road)
    :param glimpse_duration: how long the child stands out in view (s)
    :param hide_duration: how long the child hides again, at least, before it runs (s)
    :param speedometer: whether the image's bottom row shows the speed, as in ``OccludedPedestrianEnv``
    :param kwargs: the arguments of ``OccludedPedestrianEnv``
    """

    def __init__(
        self,
        glimpse_distance: float = 18.0,
        glimpse_duration: float = 0.3,
        hide_duration: float = 0.3,
        speedometer: bool = False,
        **kwargs: Any,
    ) -> None:
        if not (np.isfinite(glimpse_distance) and glimpse_distance > 0.0):
            raise ValueError(f"glimpse_distance must be positive and finite (m), got {glimpse_distance!r}")
        for name, duration in (("glimpse_duration", glimpse_duration), ("hide_duration", hide_duration)):
            if not (np.isfinite(duration) and duration >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0 (s), got {duration!r}")
        if not isinstance(speedometer, (bool, np.bool_)):
            raise ValueError(f"speedometer must be True or False, got {speedometer!r}")
        self.glimpse_distance = float(glimpse_distance)
        self.glimpse_duration = float(glimpse_duration)
        self.hide_duration = float(hide_duration)
        self.speedometer = bool(speedometer)
        super().__init__(**kwargs)

    def _make_child(self, run_speed: float) -> _Child:
        return _GlimpsingChild(
            self.road,
            CHILD_START,
            run_speed,
            self.ego,
            self.trigger_distance,
            self.glimpse_distance,
            self.glimpse_duration,
            self.hide_duration,
        )


class OccludedPedestrianGlimpseDiscreteEnv(OccludedPedestrianGlimpseEnv, OccludedPedestrianDiscreteEnv):
    """The glimpse scenario with discrete actions, the index of a target speed (see
    ``OccludedPedestrianDiscreteEnv``).

    :param target_speeds: the target speeds (m/s) the actions choose between, in action order
    :param kwargs: the arguments of ``OccludedPedestrianGlimpseEnv`` and ``OccludedPedestrianEnv``
    """

    def __init__(self, target_speeds: Sequence[float] = (0.0, 3.0, 6.0, 10.0), **kwargs: Any) -> None:
        super().__init__(target_speeds=target_speeds, **kwargs)
