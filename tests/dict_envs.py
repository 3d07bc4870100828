"""Small Dict-observation envs for the algorithm tests: a privileged key and a deployable key."""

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

    def reset(self, *, seed: int | None = None, options: dict | None = None):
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


class SparseCorridorEnv(gym.Env):
    """A corridor of ``length`` cells with MiniGrid's sparse reward, for a learning test on a [0, 1] reward.

    The agent starts at the left end and must reach the right end (actions: left, right); reaching it pays
    ``1 - 0.9 t / max_steps`` (MiniGrid's reward) and ends the episode, every other step pays 0. ``state`` is the
    position one-hot (the privileged key), ``view`` says only whether each neighbour is a wall and whether the goal
    is next to the agent, so the trainee must act from local cues: going right whatever it sees is optimal.
    """

    def __init__(self, length: int = 8, max_steps: int = 30) -> None:
        self.length = length
        self.max_steps = max_steps
        self.observation_space = spaces.Dict(
            {
                "state": spaces.Box(0.0, 1.0, (length,), dtype=np.float32),
                "view": spaces.Box(0.0, 1.0, (3,), dtype=np.float32),
            }
        )
        self.action_space = spaces.Discrete(2)
        self.position = 0
        self.steps = 0

    def _obs(self) -> dict[str, np.ndarray]:
        state = np.zeros(self.length, dtype=np.float32)
        state[self.position] = 1.0
        view = np.array(
            [self.position == 0, self.position == self.length - 1, self.position == self.length - 2], dtype=np.float32
        )
        return {"state": state, "view": view}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.position = 0
        self.steps = 0
        return self._obs(), {}

    def step(self, action):
        self.position = int(np.clip(self.position + (1 if int(action) == 1 else -1), 0, self.length - 1))
        self.steps += 1
        terminated = self.position == self.length - 1
        reward = 1.0 - 0.9 * self.steps / self.max_steps if terminated else 0.0
        return self._obs(), reward, terminated, self.steps >= self.max_steps and not terminated, {}


class CueMemoryEnv(gym.Env):
    """A cue shown once, to be recalled later: the smallest task that needs a memory, for tests of recurrent trainees.

    At reset a cue ``c`` in {0, 1} is drawn. Each episode lasts ``delay + 1`` steps; the action of the last step pays
    1 if it equals the cue and 0 otherwise, and the other actions pay nothing. ``state`` (privileged) holds the cue
    one-hot and the step one-hot at every step; ``view`` holds the cue one-hot at the first step only (zeros after)
    and the step one-hot. So the expert on the state can always answer, a memoryless trainee of the view at best
    guesses (return 0.5), and a trainee that remembers its first view gets 1.
    """

    def __init__(self, delay: int = 3) -> None:
        self.delay = delay
        size = 2 + delay + 1
        self.observation_space = spaces.Dict(
            {
                "state": spaces.Box(0.0, 1.0, (size,), dtype=np.float32),
                "view": spaces.Box(0.0, 1.0, (size,), dtype=np.float32),
            }
        )
        self.action_space = spaces.Discrete(2)
        self.cue = 0
        self.steps = 0

    def _obs(self) -> dict[str, np.ndarray]:
        state = np.zeros(2 + self.delay + 1, dtype=np.float32)
        state[self.cue] = 1.0
        state[2 + self.steps] = 1.0
        view = state.copy()
        if self.steps > 0:
            view[:2] = 0.0
        return {"state": state, "view": view}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.cue = int(self.np_random.integers(2))
        self.steps = 0
        return self._obs(), {}

    def step(self, action):
        last = self.steps == self.delay
        reward = float(int(action) == self.cue) if last else 0.0
        self.steps = min(self.steps + 1, self.delay)
        return self._obs(), reward, last, False, {}
