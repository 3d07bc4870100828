"""Draw the README's pictures of the gridworlds: ``docs/images/<env>.png``.

Usage::

    python docs/make_env_images.py [--seed 0] [--out docs/images]

Each picture is made by the env itself. Left: ``render()`` (``render_mode="rgb_array"``), the picture for people,
which shows everything, the hidden hazard included. Then the trainee's noisy ``"image"`` observation at reset,
upscaled; for the Tiger Doors also the same image once the button is pressed, when the doors light up.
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
}


def panels(env_class: type, to_button: Optional[list[int]], seed: int) -> list[tuple[str, np.ndarray]]:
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
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    for name, (env_class, to_button) in ENVS.items():
        path = os.path.join(args.out, f"{name}.png")
        draw(name, panels(env_class, to_button, args.seed), path)
        print(f"wrote {path} ({os.path.getsize(path) / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()
