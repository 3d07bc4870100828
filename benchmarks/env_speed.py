"""Environment speed: steps per second of a single env with random actions, resets included.

Usage::

    python benchmarks/env_speed.py [--steps 10000] [--repeats 3] [--match OccludedPedestrian]

Every a2d_envs gridworld runs with its default settings (all three observation keys, image noise 0.05), which
is what training sees. The driving scenario (``a2d_envs/OccludedPedestrian-v0`` and its Discrete variant, which
need highway-env) runs with its default ``"state"`` and ``"image"`` keys, and once with ``"state"`` alone, which
shows what drawing the occluded image costs; random actions end many of its episodes early (off the road), so
its resets are timed often. For reference, MiniGrid's ``MiniGrid-Empty-8x8-v0`` (a grid of a similar size) runs with
its default observation (a 7x7x3 symbolic egocentric view) and with 48x48 RGB pixels (6 px per cell, like ours).

To benchmark another environment, add a ``(name, factory)`` entry to ``ENTRIES``; a factory returns a fresh env.
"""

import argparse
import time
from collections.abc import Callable

import gymnasium as gym

import a2d_envs

#: Name of the entry the others are compared with
REFERENCE = "MiniGrid-Empty-8x8-v0"


def _minigrid(pixels: bool) -> Callable[[], gym.Env]:
    def make() -> gym.Env:
        import minigrid  # noqa: F401  (registers the MiniGrid ids; imported lazily, it is only a reference)
        from minigrid.wrappers import RGBImgObsWrapper

        env = gym.make("MiniGrid-Empty-8x8-v0")
        return RGBImgObsWrapper(env, tile_size=6) if pixels else env

    return make


def _a2d(env_id: str, **kwargs) -> Callable[[], gym.Env]:
    return lambda: gym.make(env_id, **kwargs)


ENTRIES: list[tuple[str, Callable[[], gym.Env]]] = [
    *((env_id, _a2d(env_id)) for env_id in a2d_envs.GRIDWORLD_IDS),
    *((env_id, _a2d(env_id)) for env_id in a2d_envs.DRIVING_IDS),
    *((f"{env_id} (state only)", _a2d(env_id, observation_keys=("state",))) for env_id in a2d_envs.DRIVING_IDS),
    (REFERENCE, _minigrid(pixels=False)),
    (f"{REFERENCE} (RGB 48x48)", _minigrid(pixels=True)),
]


def steps_per_second(make_env: Callable[[], gym.Env], steps: int, repeats: int, seed: int = 0) -> float:
    """Best of ``repeats`` timed runs of ``steps`` random-action steps (best, because the other load on a shared
    machine only ever slows a run down). Actions are drawn before timing; resets are timed."""
    env = make_env()
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    env.reset(seed=seed)
    for action in actions[:500]:  # warm-up: caches, first allocations
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    best = 0.0
    for _ in range(repeats):
        env.reset(seed=seed)
        start = time.perf_counter()
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        best = max(best, steps / (time.perf_counter() - start))
    env.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=10_000, help="timed steps per run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per env; the best is reported")
    parser.add_argument("--match", default="", help="only the entries whose name contains this text (e.g. Occluded)")
    args = parser.parse_args()

    entries = [(name, make_env) for name, make_env in ENTRIES if args.match in name]
    if not entries:
        raise SystemExit(f"No entry matches {args.match!r}; the entries are {[name for name, _ in ENTRIES]}")
    results = [(name, steps_per_second(make_env, args.steps, args.repeats)) for name, make_env in entries]
    reference = dict(results).get(REFERENCE)

    width = max(len(name) for name, _ in results)
    print(f"{'env':<{width}} | {'steps/s':>9} | vs {REFERENCE}")
    print(f"{'-' * width}-|-{'-' * 9}-|-{'-' * (3 + len(REFERENCE))}")
    for name, speed in results:
        ratio = f"{speed / reference:.2f}x" if reference else "n/a"
        print(f"{name:<{width}} | {speed:>9,.0f} | {ratio}")
    print(f"({args.steps} random-action steps per run, resets included, best of {args.repeats} runs, single env)")


if __name__ == "__main__":
    main()
