"""Training throughput of A2D against SB3's PPO with the same trainee network and env count, on Tiger Door with
images, in env steps per second (updates included).

Two pairs, in one run:

- at the zoo entries: the gridworld suite's A2D (Image) against its RL (Image), each built as the experiment runner
  builds it from ``zoo_configs/`` (the settings the results use);
- at the constructor's defaults: ``A2D("MultiInputPolicy", env)`` against ``PPO("MultiInputPolicy", env)`` on the
  same VecEnv shape (``--n-envs``), each with SB3's default ``CombinedExtractor`` for the image.

PPO reads only the image (the trainee's view); A2D additionally runs its expert (on ``state`` and, as it reads the
trainee's keys by default, on the image through a network of its own), the trainee's value function and the
projection. ``--control`` adds the same pair on the control suite's Hopper (joint positions over 4 frames), built
as that suite builds them: small MLPs, where the cost is the rest of A2D's iteration. ``--passes`` also counts,
per env step, the images each image network runs over at the defaults, forward only and forward with a backward
pass (counted, not timed: they follow from the settings and explain the defaults' ratio). ``--repeats N`` times
the defaults pairs again in N alternating windows each, after ``--warmup`` interactions, and prints the ratios'
median and spread: one pair of windows can be off by tens of percent on a machine whose speed drifts. ``--scale``
adds a table of A2D (Image)'s throughput at its zoo entry against the number of envs (with the entry's
interactions per iteration) and the minibatch size, for picking
settings on another machine. The load average is printed: compare numbers from one run on an idle machine.

    python benchmarks/throughput.py --steps 8192
    python benchmarks/throughput.py --steps 8192 --scale
    python benchmarks/throughput.py --steps 8192 --passes
    python benchmarks/throughput.py --steps 40960 --control
    python benchmarks/throughput.py --steps 8192 --control --repeats 5 --warmup 65536
"""

import argparse
import os
import statistics
import subprocess
import time
from collections import Counter
from pathlib import Path
from typing import Any

import rl_zoo3
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.torch_layers import NatureCNN

import a2d_envs  # noqa: F401
from a2d_experiments.runner import resolve
from sb3_a2d import A2D
from sb3_a2d.zoo import register_zoo_algorithms

ENV = "a2d_envs/TigerDoor-v0"
#: Interactions per iteration of the defaults pair (the constructors' n_steps on one env)
ITERATION = 2048


def steps_per_second(model: Any, steps: int) -> float:
    """Env steps per second over ``steps`` interactions, after one warm-up iteration (allocations, lazy init)."""
    model.learn(model.n_steps * model.n_envs)
    return timed_window(model, steps)


def timed_window(model: Any, steps: int) -> float:
    """Env steps per second of ``model`` over ``steps`` more interactions of its training."""
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - start)


def interleaved_ratios(a2d: Any, ppo: Any, steps: int, warmup: int, repeats: int) -> list[float]:
    """A2D / PPO env steps per second, ``repeats`` times: after ``warmup`` interactions of each (at least one
    iteration), windows of ``steps`` interactions alternate between the two, and each ratio is of a PPO window and
    the A2D window right after it. A machine's speed can drift by tens of percent between minutes; alternating keeps
    both sides of each ratio in the same minute, and the spread of the ratios says how far one can be trusted."""
    for model in (ppo, a2d):
        model.learn(max(warmup, model.n_steps * model.n_envs))
    return [timed_window(a2d, steps) / timed_window(ppo, steps) for _ in range(repeats)]


def ratios_text(ratios: list[float]) -> str:
    return f"median {statistics.median(ratios):.2f} (min {min(ratios):.2f}, max {max(ratios):.2f}, {len(ratios)} pairs)"


def zoo_model(method: str, suite: str = "gridworld", env: str = "TigerDoor", **overrides: Any) -> Any:
    """A suite's ``method`` on one of its envs (the gridworld suite's Tiger Door by default), as the runner builds
    it (``overrides`` as ``--set``)."""
    resolved = resolve(suite, env, method, tuple(overrides.items()))
    env = resolved.config.make_vec_env(seed=0)
    return rl_zoo3.ALGOS[resolved.algo](env=env, seed=0, device="cpu", verbose=0, **resolved.hyperparams)


def image_passes(model: Any, iterations: int = 2) -> dict[tuple[str, bool], float]:
    """Images per env step through each ``NatureCNN`` (the defaults' image network) of ``model`` over
    ``iterations`` more iterations, keyed by the network ("expert", "trainee" or "policy") and whether a backward
    pass follows (a forward with grad enabled: the updates' minibatches; the rollout's and the labels' run without).
    Call it after :func:`steps_per_second`, so that A2D's imitation buffer is full, as in a long run."""
    counts: Counter = Counter()
    steps = iterations * model.n_steps * model.n_envs

    def counter(network: str) -> Any:
        def hook(module: th.nn.Module, inputs: tuple[th.Tensor, ...], output: th.Tensor) -> None:
            counts[(network, th.is_grad_enabled())] += len(inputs[0])

        return hook

    handles = []
    for name, module in model.policy.named_modules():
        if isinstance(module, NatureCNN):
            network = name.split(".")[0] if name.startswith(("expert.", "trainee.")) else "policy"
            handles.append(module.register_forward_hook(counter(network)))
    try:
        model.learn(steps, reset_num_timesteps=False)
    finally:
        for handle in handles:
            handle.remove()
    return {key: count / steps for key, count in counts.items()}


def passes_text(passes: dict[tuple[str, bool], float], network: str) -> str:
    return f"{passes.get((network, False), 0.0):.1f} / {passes.get((network, True), 0.0):.1f}"


def load_line() -> str:
    return "load average " + ", ".join(f"{value:.2f}" for value in os.getloadavg()) + f" on {os.cpu_count()} cores"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=8192, help="timed interactions per model")
    parser.add_argument("--n-envs", type=int, default=8, help="envs of the defaults pair")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (the runner uses 1 per run)")
    parser.add_argument("--scale", action="store_true", help="also A2D (Image) against env count and minibatch")
    parser.add_argument("--passes", action="store_true", help="also count the defaults' image-network passes")
    parser.add_argument(
        "--control",
        action="store_true",
        help="also the control suite's Hopper (positions over 4 frames, VecNormalize, 8 envs x 256 steps): A2D at its "
        "constructor's defaults against PPO on the view, as the suite runs them (the mujoco extra)",
    )
    parser.add_argument(
        "--repeats",
        type=int,
        default=0,
        help="also time the defaults pairs (and the control pair with --control) in this many alternating PPO / A2D "
        "windows of --steps each, after --warmup interactions, and print the ratios' median and spread",
    )
    parser.add_argument(
        "--warmup",
        type=int,
        default=0,
        help="interactions before the alternating windows (at least one iteration): at the defaults beta reaches 0 "
        "after about 31 iterations, and the expert stops acting",
    )
    parser.add_argument("--write", type=Path, default=None, help="also write the printed lines to this file")
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    register_zoo_algorithms()
    lines: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)
        lines.append(line)

    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    say(f"commit {commit or 'unknown'}, torch {th.__version__}")
    say(f"Tiger Door (image), {args.steps} timed env steps per model, {args.threads} torch thread(s), {load_line()}")

    zoo = {method: steps_per_second(zoo_model(method), args.steps) for method in ("rl_image", "a2d_image")}
    say(f"zoo entries : RL (Image) {zoo['rl_image']:7.1f}, A2D (Image) {zoo['a2d_image']:7.1f} env-steps/s, "
          f"ratio A2D / PPO = {zoo['a2d_image'] / zoo['rl_image']:.2f}")  # fmt: skip

    def env(keys: tuple[str, ...]) -> Any:
        return make_vec_env(ENV, n_envs=args.n_envs, seed=0, env_kwargs=dict(observation_keys=keys))

    n_steps = ITERATION // args.n_envs
    ppo = PPO("MultiInputPolicy", env(("image",)), n_steps=n_steps, seed=0, device="cpu")
    a2d = A2D("MultiInputPolicy", env(("state", "image")), n_steps=n_steps, seed=0, device="cpu")
    defaults = {"ppo": steps_per_second(ppo, args.steps), "a2d": steps_per_second(a2d, args.steps)}
    say(f"defaults ({args.n_envs} envs x {n_steps} steps): PPO {defaults['ppo']:7.1f}, A2D {defaults['a2d']:7.1f} "
          f"env-steps/s, ratio A2D / PPO = {defaults['a2d'] / defaults['ppo']:.2f}")  # fmt: skip
    if args.repeats > 0:
        ppo = PPO("MultiInputPolicy", env(("image",)), n_steps=n_steps, seed=0, device="cpu")
        a2d = A2D("MultiInputPolicy", env(("state", "image")), n_steps=n_steps, seed=0, device="cpu")
        ratios = interleaved_ratios(a2d, ppo, args.steps, args.warmup, args.repeats)
        say(f"defaults, alternating windows after {args.warmup} interactions: A2D / PPO {ratios_text(ratios)}")
    if args.passes:
        ppo_passes, a2d_passes = image_passes(ppo), image_passes(a2d)
        say("images per env step through each image network at the defaults, forward only / forward and backward: "
            f"PPO {passes_text(ppo_passes, 'policy')}; A2D's expert {passes_text(a2d_passes, 'expert')}, "
            f"trainee {passes_text(a2d_passes, 'trainee')}")  # fmt: skip

    if args.control:
        # Small MLPs and no image: what A2D adds to PPO's iteration is the rest of it (the expert's update, the value
        # fit, the projection), not a second encoder
        hopper = {
            method: steps_per_second(zoo_model(method, "control", "HopperP"), args.steps)
            for method in ("ppo_view", "a2d")
        }
        ratio = hopper["a2d"] / hopper["ppo_view"]
        say(f"control, HopperP (4 frames, VecNormalize, 8 envs x 256 steps): PPO (view) {hopper['ppo_view']:7.1f}, "
            f"A2D {hopper['a2d']:7.1f} env-steps/s, ratio A2D / PPO = {ratio:.2f}")  # fmt: skip
        if args.repeats > 0:
            models = {method: zoo_model(method, "control", "HopperP") for method in ("ppo_view", "a2d")}
            ratios = interleaved_ratios(models["a2d"], models["ppo_view"], args.steps, args.warmup, args.repeats)
            say(f"control, HopperP, alternating windows after {args.warmup} interactions: A2D / PPO "
                f"{ratios_text(ratios)}")  # fmt: skip
    if args.scale:
        entry = resolve("gridworld", "TigerDoor", "a2d_image")
        iteration = entry.config.n_envs * entry.hyperparams["n_steps"]
        say(f"\nA2D (Image) at its zoo entry, {iteration} interactions per iteration, env-steps/s")
        batches = (64, 128, 256, 512)
        say("| envs | " + " | ".join(f"minibatch {batch}" for batch in batches) + " |")
        say("|---|" + "---|" * len(batches))
        for n_envs in (1, 8, 32):
            speeds = [
                steps_per_second(
                    zoo_model(
                        "a2d_image",
                        n_envs=n_envs,
                        n_steps=iteration // n_envs,
                        batch_size=batch,
                        imitation_batch_size=batch,
                    ),
                    args.steps,
                )
                for batch in batches
            ]
            say(f"| {n_envs} | " + " | ".join(f"{speed:.0f}" for speed in speeds) + " |")
    say(load_line())
    if args.write is not None:
        args.write.parent.mkdir(parents=True, exist_ok=True)
        args.write.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
