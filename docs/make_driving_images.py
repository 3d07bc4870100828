"""Draw the README's pictures of the driving scenario: ``docs/images/OccludedPedestrian.png`` and ``.gif``.

Usage::

    python docs/make_driving_images.py [--out docs/images] [--no-gif]

One child episode of ``a2d_envs/OccludedPedestrian-v0`` driven by ``CautiousDriver`` (the first seed from 0 whose
child runs slower than 2 m/s, so that it runs for a while before it comes into sight). Each picture pairs
highway-env's ``render()`` (``render_mode="rgb_array"``), the picture for people, which shows everything, with the
trainee's ``"image"`` observation, in which the truck hides the child. The PNG shows four moments; the GIF shows
every step (5 per second, as the env runs).
"""

import argparse
import os

import matplotlib

matplotlib.use("Agg")  # files only, no window
import a2d_envs  # noqa: E402, F401  (registers the ids)
import gymnasium as gym  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from a2d_envs.driving import CautiousDriver  # noqa: E402
from PIL import Image  # noqa: E402


def record(max_seed: int = 100) -> tuple[int, list[dict]]:
    """The chosen seed and, for every step from the reset on: render, trainee image and what happened."""
    env = gym.make("a2d_envs/OccludedPedestrian-v0", render_mode="rgb_array")
    for seed in range(max_seed):
        env.reset(seed=seed, options={"child": True})
        if env.unwrapped.child.run_speed < 2.0:
            break
    else:
        raise RuntimeError(f"No seed below {max_seed} has a child slower than 2 m/s")
    obs, info = env.reset(seed=seed, options={"child": True})
    driver = CautiousDriver(env)
    frames, step = [], 0
    while True:
        child = env.unwrapped.child
        frames.append(
            {
                "step": step,
                "render": env.render(),
                "image": obs["image"],
                "speed": info["speed"],
                "running": child.running,
                "visible": env.unwrapped.child_visible(),
            }
        )
        action, _ = driver.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        step += 1
        if terminated or truncated:
            return seed, frames


def caption(frame: dict) -> str:
    child = "visible" if frame["visible"] else ("hidden, running" if frame["running"] else "hidden, waiting")
    return f"step {frame['step']}, {frame['speed']:.1f} m/s, child {child}"


def key_moments(frames: list[dict]) -> list[dict]:
    """Four moments: the child waits unseen in the trainee's view; it runs, still hidden; it is in sight; the ego
    passes where it crossed."""
    waiting = [f for f in frames if not f["running"] and (f["image"] == 0).all(axis=-1).any()]
    running_hidden = [f for f in frames if f["running"] and not f["visible"]]
    visible = [f for f in frames if f["visible"] and f["running"]]
    chosen = [waiting[-1] if waiting else frames[0]]
    if running_hidden:
        chosen.append(running_hidden[len(running_hidden) // 2])
    chosen.append(visible[min(2, len(visible) - 1)])
    chosen.append(frames[min(visible[0]["step"] + 12, len(frames) - 1)])
    return chosen


def draw_png(frames: list[dict], seed: int, path: str) -> None:
    moments = key_moments(frames)
    fig, axes = plt.subplots(len(moments), 2, figsize=(10, 2.1 * len(moments)), dpi=100, width_ratios=[4, 1])
    for row, frame in zip(axes, moments):
        row[0].imshow(frame["render"], interpolation="antialiased")
        row[0].set_title(f"render(): everything -- {caption(frame)}", fontsize=8)
        row[1].imshow(frame["image"], interpolation="nearest")
        row[1].set_title("trainee image 48x48", fontsize=8)
        for ax in row:
            ax.set_axis_off()
    fig.suptitle(f"OccludedPedestrian-v0, CautiousDriver, child episode (seed {seed})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def draw_gif(frames: list[dict], path: str) -> None:
    pictures = []
    for frame in frames:
        render = Image.fromarray(frame["render"]).resize((600, 150), Image.Resampling.BILINEAR)
        image = Image.fromarray(frame["image"]).resize((150, 150), Image.Resampling.NEAREST)
        canvas = Image.new("RGB", (760, 150), (255, 255, 255))
        canvas.paste(render, (0, 0))
        canvas.paste(image, (610, 0))
        pictures.append(canvas.quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    pictures[0].save(path, save_all=True, append_images=pictures[1:], duration=200, loop=0, optimize=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", default=os.path.join("docs", "images"), help="output folder")
    parser.add_argument("--no-gif", action="store_true", help="only the PNG")
    args = parser.parse_args()
    os.makedirs(args.out, exist_ok=True)
    seed, frames = record()
    png = os.path.join(args.out, "OccludedPedestrian.png")
    draw_png(frames, seed, png)
    print(f"{png}: {os.path.getsize(png) / 1e3:.0f} kB")
    if not args.no_gif:
        gif = os.path.join(args.out, "OccludedPedestrian.gif")
        draw_gif(frames, gif)
        print(f"{gif}: {os.path.getsize(gif) / 1e3:.0f} kB, {len(frames)} frames")


if __name__ == "__main__":
    main()
