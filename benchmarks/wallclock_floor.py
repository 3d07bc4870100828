"""The main figure's wall-clock floor on this machine: the work its runs cannot avoid at the zoo entries' settings,
against the target of 30 minutes per seed on 2 cores.

Each image method runs a few iterations through the harness (``run``, as ``--workers`` runs it, no evaluation)
with every :class:`SmallCNN` call counted by batch size and by whether a backward pass follows it (grad enabled
and trainable weights). The last iteration's counts, once the imitation buffer is full, are extrapolated to the
budget. Each kind of call is then timed alone on one torch thread (forward, or forward + backward, of the same
network on random images), and each method's training VecEnv, built as the harness builds it, is timed on random
actions. The sum is what the runs would cost if nothing but the extractor's kernels and the env steps ran: no
heads, no optimiser, no SB3 bookkeeping, no evaluation, perfect packing on the 2 cores.

The extractor's arithmetic rate is printed beside a large single-thread matrix product's, which bounds what
faster kernels for the same network could gain. ``--results`` compares each method's measured run time with its
floor and prints the measured process time per seed.

    python benchmarks/wallclock_floor.py --results results/gridworld
"""

import argparse
import copy
import json
import math
import tempfile
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm
from torch import nn

import a2d_experiments.gridworld as gridworld
import a2d_experiments.runner as runner
from a2d_experiments.gridworld import METHODS, RunSpec
from sb3_a2d.common.torch_layers import SmallCNN
from sb3_a2d.zoo import load_zoo_config

#: The main figure's methods whose policies read the image, and the ones that do not
IMAGE_METHODS = ("a2d_image", "rl_image", "rl_asym", "ail", "pre_enc")
VECTOR_METHODS = ("a2d_compact", "rl_mdp")
TARGET_MINUTES = 30.0


class CallCounter:
    """Counts SmallCNN calls as ``(iteration, batch size, backward)``; iteration ``-1`` is before ``learn``."""

    def __init__(self) -> None:
        self.counts: Counter = Counter()
        self.iteration = -1
        self.counting = True
        self.interactions_per_iteration = 0
        self.module: SmallCNN | None = None

    def reset(self) -> None:
        self.counts.clear()
        self.iteration = -1
        self.counting = True

    def install(self) -> None:
        counter = self
        forward, learn, evaluate_model = SmallCNN.forward, OnPolicyAlgorithm.learn, runner.evaluate_model

        def counted_forward(module: SmallCNN, observations: th.Tensor) -> th.Tensor:
            if counter.counting:
                backward = th.is_grad_enabled() and any(parameter.requires_grad for parameter in module.parameters())
                counter.counts[(counter.iteration, len(observations), backward)] += 1
                if counter.module is None:
                    counter.module = module  # timed below: the network these runs use
            return forward(module, observations)

        def counted_learn(model: OnPolicyAlgorithm, *args: Any, **kwargs: Any) -> Any:
            counter.iteration = 0
            counter.interactions_per_iteration = model.n_steps * model.env.num_envs
            collect = model.collect_rollouts

            def collect_and_count(*collect_args: Any, **collect_kwargs: Any) -> bool:
                # A rollout starts each iteration: the calls before the next one belong to this iteration
                if model.num_timesteps > 0:
                    counter.iteration += 1
                return collect(*collect_args, **collect_kwargs)

            model.collect_rollouts = collect_and_count  # type: ignore[method-assign]
            return learn(model, *args, **kwargs)

        def uncounted_evaluation(*args: Any, **kwargs: Any) -> Any:
            counter.counting = False
            try:
                return evaluate_model(*args, **kwargs)
            finally:
                counter.counting = True

        SmallCNN.forward = counted_forward  # type: ignore[method-assign]
        OnPolicyAlgorithm.learn = counted_learn  # type: ignore[method-assign]
        runner.evaluate_model = uncounted_evaluation  # the runner's evaluations are not training

    def extrapolated(self, budget: int) -> Counter:
        """``(batch size, backward) -> calls`` of a run of ``budget`` interactions."""
        last = max(iteration for iteration, _, _ in self.counts)
        iterations = math.ceil(budget / self.interactions_per_iteration)
        total: Counter = Counter()
        for (iteration, batch, backward), calls in self.counts.items():
            total[(batch, backward)] += calls
            if iteration == last:
                total[(batch, backward)] += calls * (iterations - 1 - last)
        return total


def milliseconds(module: nn.Module, batch: int, backward: bool, seconds: float = 0.3) -> float:
    """One call of ``module`` on ``batch`` random images (and its backward pass), one thread."""
    images = th.rand(batch, *module._observation_space.shape)  # type: ignore[attr-defined]

    def call() -> None:
        if backward:
            module(images).sum().backward()
        else:
            with th.no_grad():
                module(images)

    for _ in range(3):
        call()
    calls, start = 0, time.perf_counter()
    while calls < 5 or time.perf_counter() - start < seconds:
        call()
        calls += 1
    return (time.perf_counter() - start) / calls * 1e3


def flops_per_sample(module: nn.Module, backward: bool) -> float:
    """Multiply-adds ×2 of one image through ``module``'s convolutions and linear layers; a backward pass costs
    twice the forward's, less the first layer's input gradient (images need none)."""
    forward_flops: list[float] = []

    def hook(layer: nn.Module, inputs: tuple, output: th.Tensor) -> None:
        if isinstance(layer, nn.Conv2d):
            kernel = layer.kernel_size[0] * layer.kernel_size[1] * layer.in_channels // layer.groups
            forward_flops.append(2.0 * output[0].numel() * kernel)
        else:
            forward_flops.append(2.0 * layer.in_features * layer.out_features)

    handles = [
        layer.register_forward_hook(hook) for layer in module.modules() if isinstance(layer, (nn.Conv2d, nn.Linear))
    ]
    with th.no_grad():
        module(th.zeros(1, *module._observation_space.shape))  # type: ignore[attr-defined]
    for handle in handles:
        handle.remove()
    total = sum(forward_flops)
    return total + (2 * total - forward_flops[0] if backward else 0.0)


def matmul_gflops(size: int = 1024, repeats: int = 20) -> float:
    a, b = th.rand(size, size), th.rand(size, size)
    for _ in range(3):
        a @ b
    start = time.perf_counter()
    for _ in range(repeats):
        a @ b
    return 2 * size**3 * repeats / (time.perf_counter() - start) / 1e9


def measured_process_minutes(results: Path) -> tuple[dict[str, list[float]], dict[str, float]]:
    """Per method, its runs' wall-clock (s) over every env and seed; per seed, the sum over its runs (min)."""
    by_method: dict[str, list[float]] = defaultdict(list)
    by_seed: dict[str, float] = defaultdict(float)
    for path in sorted(results.glob("*/*/seed_*/result.json")):
        method = path.parent.parent.name
        if method not in IMAGE_METHODS + VECTOR_METHODS:
            continue
        seconds = json.loads(path.read_text())["wall_clock_s"]
        by_method[method].append(seconds)
        by_seed[path.parent.name] += seconds / 60
    return by_method, by_seed


def env_seconds(env: str, method: str, budget: int, steps: int = 2048) -> float:
    """Seconds the method's training VecEnv (as the harness builds it) takes for ``budget`` random-action steps."""
    config = load_zoo_config(
        METHODS[method].algo,
        gridworld.ENVS[env],
        hyperparams=dict(METHODS[method].hyperparams),
        env_kwargs={"observation_keys": list(METHODS[method].observation_keys)},
    )
    vec_env = config.make_vec_env(seed=0)
    vec_env.reset()
    actions = [
        [vec_env.action_space.sample() for _ in range(vec_env.num_envs)] for _ in range(steps // vec_env.num_envs)
    ]
    start = time.perf_counter()
    for action in actions:
        vec_env.step(action)
    rate = steps / (time.perf_counter() - start)
    vec_env.close()
    return budget / rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--env", choices=["TigerDoor", "FrozenLake"], default="TigerDoor", help="counted on this env")
    parser.add_argument("--budget", type=int, default=400_000, help="interactions per run, as the main figure")
    parser.add_argument("--iterations", type=int, default=4, help="iterations counted per method (buffer full by 3)")
    parser.add_argument("--results", type=Path, default=None, help="a results folder for the measured times")
    args = parser.parse_args()
    if args.iterations < 3:
        raise SystemExit(
            f"--iterations {args.iterations}: at least 3, so that the last one sees a full imitation buffer"
        )
    if args.budget < args.iterations * 2048:
        raise SystemExit(f"--budget {args.budget} is below the {args.iterations} iterations counted: raise it")
    th.set_num_threads(1)
    counter = CallCounter()
    counter.install()
    kernels: dict[str, float] = {}
    steps = {method: env_seconds(args.env, method, args.budget) for method in (*IMAGE_METHODS, *VECTOR_METHODS)}
    print(
        f"Counted on {args.env}, {args.iterations} iterations per method, extrapolated to {args.budget:,} interactions"
    )
    print(f"{'method':14s} {'images fwd+bwd / fwd only':>26s} {'extractor':>10s} {'env steps':>10s}   short run")
    with tempfile.TemporaryDirectory() as out:
        settings = dict(eval_freq=10**9, final_eval_episodes=1, expert_budget=2048)
        # The expert AIL and Pre-Enc start from: any RL (MDP) policy will do for counting
        gridworld.run(RunSpec(args.env, "rl_mdp", 0, 2048, out, **settings))
        for method in IMAGE_METHODS:
            counter.reset()
            start = time.perf_counter()
            gridworld.run(RunSpec(args.env, method, 0, args.iterations * 2048, out, **settings))
            short_run = time.perf_counter() - start
            counter.counting = False  # from here on, the calls are the timings'
            if counter.interactions_per_iteration != 2048:
                raise SystemExit(
                    f"{method}'s entry gathers {counter.interactions_per_iteration} per iteration, not 2048"
                )
            assert counter.module is not None
            module = copy.deepcopy(counter.module).requires_grad_(True)
            cost = {key: milliseconds(module, *key) / 1e3 for key in {key[1:] for key in counter.counts}}
            short_kernels = sum(calls * cost[key[1:]] for key, calls in counter.counts.items())
            calls = counter.extrapolated(args.budget)
            kernels[method] = sum(n * cost[key] for key, n in calls.items())
            trained = sum(n * batch for (batch, backward), n in calls.items() if backward)
            inferred = sum(n * batch for (batch, backward), n in calls.items() if not backward)
            print(
                f"{METHODS[method].label:14s} {trained / 1e6:10.2f} M / {inferred / 1e6:5.2f} M "
                f"{kernels[method]:8.0f} s "
                f"{steps[method]:8.0f} s   {short_run:5.1f} s, {short_kernels / short_run:.0%} "
                "of it in the extractor"
            )
    # Both gridworlds use the same entries and render images alike: twice the one env's counts
    floor = 2 * (sum(kernels.values()) + sum(steps.values())) / 60
    print(
        f"\nBoth gridworlds, the main figure's 7 methods: {2 * sum(kernels.values()) / 60:.1f} min of extractor "
        "kernels "
        f"+ {2 * sum(steps.values()) / 60:.1f} min of env steps (training only) = {floor:.1f} min of process, "
        f"{floor / 2:.1f} min on 2 cores at best, against a target of {TARGET_MINUTES:.0f} min"
    )
    module = copy.deepcopy(counter.module).requires_grad_(True)  # type: ignore[arg-type]
    achieved = flops_per_sample(module, True) * 64 / milliseconds(module, 64, True) / 1e6
    peak = matmul_gflops()
    at_peak = 2 * sum(kernels.values()) / 60 * achieved / peak
    print(
        f"SmallCNN forward + backward at minibatch 64 runs at {achieved:.1f} GFLOP/s, a 1024x1024 matrix product at "
        f"{peak:.1f} GFLOP/s: extractor kernels as fast as that product would take {at_peak:.1f} min of process"
    )
    if args.results is None:
        return
    by_method, by_seed = measured_process_minutes(args.results)
    if not by_method:
        raise SystemExit(f"No result.json of the main figure's methods under {args.results}")
    print(f"\nMeasured in {args.results}, mean per run:")
    for method in IMAGE_METHODS:
        if by_method[method]:
            mean = sum(by_method[method]) / len(by_method[method])
            floor_run = kernels[method] + steps[method]
            print(f"  {METHODS[method].label:14s} {mean:6.0f} s, {mean / floor_run:.1f}x its floor ({floor_run:.0f} s)")
    for method in VECTOR_METHODS:
        if by_method[method]:
            mean = sum(by_method[method]) / len(by_method[method])
            print(
                f"  {METHODS[method].label:14s} {mean:6.0f} s, {mean / steps[method]:.1f}x its env steps "
                f"({steps[method]:.0f} s)"
            )
    listed = ", ".join(f"{seed.removeprefix('seed_')}: {minutes:.1f}" for seed, minutes in sorted(by_seed.items()))
    print(f"Process time per seed (min): {listed}; on 2 cores at best half of each")


if __name__ == "__main__":
    main()
