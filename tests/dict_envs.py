"""Small Dict-observation envs for the algorithm tests: a privileged key and a deployable key."""

from typing import Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces


class TargetReachEnv(gym.Env):
    """A 1-D point must reach a hidden target: ``state`` = (position, target), ``obs`` = (position,).

    ``action_type`` is ``"box"`` (a velocity in [-1, 1]), ``"discrete"`` (left / stay / right) or
    ``"multidiscrete"`` (unsupported by A2D, for the error test). ``max_steps`` truncates the episode.
    """

    def __init__(self, action_type: str = "box", max_steps: int = 20) -> None:
        self.action_type = action_type
        self.max_steps = max_steps
        self.observation_space = spaces.Dict(
            {
                "state": spaces.Box(-2.0, 2.0, (2,), dtype=np.float32),
                "obs": spaces.Box(-2.0, 2.0, (1,), dtype=np.float32),
            }
        )
        if action_type == "box":
            self.action_space = spaces.Box(-1.0, 1.0, (1,), dtype=np.float32)
        elif action_type == "discrete":
            self.action_space = spaces.Discrete(3)
        else:
            self.action_space = spaces.MultiDiscrete([3, 3])
        self.position = 0.0
        self.target = 0.0
        self.steps = 0

    def _obs(self) -> dict[str, np.ndarray]:
        return {
            "state": np.array([self.position, self.target], dtype=np.float32),
            "obs": np.array([self.position], dtype=np.float32),
        }

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        self.position = 0.0
        self.target = float(self.np_random.choice([-1.0, 1.0]))
        self.steps = 0
        return self._obs(), {}

    def step(self, action):
        if self.action_type == "box":
            move = float(np.clip(np.asarray(action).flatten()[0], -1, 1)) * 0.25
        elif self.action_type == "discrete":
            move = (int(action) - 1) * 0.25
        else:
            move = (int(np.asarray(action)[0]) - 1) * 0.25
        self.position = float(np.clip(self.position + move, -2.0, 2.0))
        self.steps += 1
        reward = -abs(self.position - self.target)
        terminated = abs(self.position - self.target) < 0.1
        truncated = self.steps >= self.max_steps
        return self._obs(), reward, terminated, truncated, {}
