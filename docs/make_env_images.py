"""Draw the README's pictures of the gridworlds: ``docs/images/<env>.png``.

Usage::

    python docs/make_env_images.py [--seed 0] [--out docs/images] [NAME ...]

Each picture is made by the env itself. Left: ``render()`` (``render_mode="rgb_array"``), the picture for people,
which shows everything, the hidden hazard included. Then the trainee's noisy ``"image"`` observation at reset,
upscaled; for the Tiger Doors also the same image once the button is pressed, when the doors light up, and for
Tiger Door Memory the image one step off the button, when they are dark again.
"""

import argparse
import os
from typing import Optional

import matplotlib

matplotlib.use("Agg")  # files only, no window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import a2d_envs  # noqa: E402
from a2d_envs.gridworlds import DOWN, UP  # noqa: E402

#: env class and the actions from the start onto the button (None: no button)
ENVS = {
    "FrozenLake": (a2d_envs.FrozenLakeEnv, None),
    "TigerDoor": (a2d_envs.TigerDoorEnv, [DOWN, DOWN, DOWN]),
    "TigerDoor1": (a2d_envs.TigerDoor1Env, [UP]),
    "TigerDoor2": (a2d_envs.TigerDoor2Env, [UP]),
    "TigerDoor3": (a2d_envs.TigerDoor3Env, [UP]),
    "TigerDoorMemory": (a2d_envs.TigerDoorMemoryEnv, [DOWN, DOWN]),
}
#: Envs whose doors go dark again off the button: the actions after it whose image is shown too
OFF_BUTTON = {"TigerDoorMemory": [UP]}


def panels(
    env_class: type, to_button: Optional[list[int]], seed: int, off_button: Optional[list[int]] = None
) -> list[tuple[str, np.ndarray]]:
    """The pictures of one env, each with its caption."""
    env = env_class(render_mode="rgb_array")
    obs, _ = env.reset(seed=seed)
    size = obs["image"].shape[0]
    out = [
        ("render(): everything", env.render()),
        (f"trainee image {size}x{size}, reset", obs["image"]),
    ]
    if to_button is not None:
        for action in to_button:
            obs, *_ = env.step(action)
        out.append(("trainee image, button pressed", obs["image"]))
    if off_button is not None:
        for action in off_button:
            obs, *_ = env.step(action)
        out.append(("trainee image, off the button", obs["image"]))
    return out


def draw(name: str, pictures: list[tuple[str, np.ndarray]], path: str) -> None:
    fig, axes = plt.subplots(1, len(pictures), figsize=(3.0 * len(pictures), 3.3), dpi=100)
    for i, (ax, (caption, picture)) in enumerate(zip(np.atleast_1d(axes), pictures)):
        # The render is resampled smoothly so that its 1-px grid lines survive rescaling; the trainee's small
        # images are blown up with nearest-neighbour so that tiles and per-pixel noise stay sharp
        ax.imshow(picture, interpolation="antialiased" if i == 0 else "nearest")
        ax.set_title(caption, fontsize=8)
        ax.set_axis_off()
    fig.suptitle(name, fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seed", type=int, default=0, help="reset seed (the hidden layout and the noise)")
    parser.add_argument("--out", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "images"))
    parser.add_argument("names", nargs="*", metavar="NAME", help=f"envs to draw, of {', '.join(ENVS)} (default: all)")
    args = parser.parse_args()
    unknown = sorted(set(args.names) - set(ENVS))
    if unknown:
        parser.error(f"unknown envs {unknown}: choose from {', '.join(ENVS)}")
    os.makedirs(args.out, exist_ok=True)
    for name, (env_class, to_button) in ENVS.items():
        if args.names and name not in args.names:
            continue
        path = os.path.join(args.out, f"{name}.png")
        draw(name, panels(env_class, to_button, args.seed, OFF_BUTTON.get(name)), path)
        print(f"wrote {path} ({os.path.getsize(path) / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
