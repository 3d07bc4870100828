"""Forward + backward time of the gridworlds' image features extractor per minibatch, one torch thread.

The image methods of the main figure spend most of their time here (10 epochs over every rollout). This times
`SmallCNN` as shipped (`nn.Conv2d`) against two other ways of computing the same function, and SB3's `NatureCNN`
for reference, then prints what the shipped kernels imply for a 400k-interaction image run: the floor that no
change of implementation alone removes.

    python benchmarks/cnn_kernels.py --batch-sizes 64 256
"""

import argparse
import time

import torch as th
import torch.nn.functional as F
from gymnasium import spaces
from stable_baselines3.common.torch_layers import NatureCNN

from sb3_a2d.common.torch_layers import SmallCNN

IMAGE_SPACE = spaces.Box(0, 255, (3, 42, 42), dtype="uint8")  # the gridworlds' image, channel first


def patch_matmul_forward(cnn: SmallCNN, images: th.Tensor) -> th.Tensor:
    """SmallCNN's function with its first layer as a matrix product over the non-overlapping patches."""
    first, second = cnn.cnn[0], cnn.cnn[2]
    batch, channels, height, width = images.shape
    patch = first.kernel_size[0]
    rows, columns = height // patch, width // patch
    patches = images.reshape(batch, channels, rows, patch, columns, patch).permute(0, 2, 4, 1, 3, 5)
    embedded = F.relu(F.linear(patches.reshape(batch, rows * columns, -1), first.weight.flatten(1), first.bias))
    grid = embedded.reshape(batch, rows, columns, -1).permute(0, 3, 1, 2)
    return cnn.linear(F.relu(second(grid)).flatten(1))


def milliseconds(forward, images: th.Tensor, repeats: int) -> float:
    for _ in range(5):
        forward(images).sum().backward()
    start = time.perf_counter()
    for _ in range(repeats):
        forward(images).sum().backward()
    return (time.perf_counter() - start) / repeats * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[64, 256])
    parser.add_argument("--repeats", type=int, default=100)
    parser.add_argument("--epochs", type=int, default=10, help="passes over each interaction (the zoo entries: 10)")
    parser.add_argument("--interactions", type=int, default=400_000)
    args = parser.parse_args()
    th.set_num_threads(1)
    th.manual_seed(0)
    cnn = SmallCNN(IMAGE_SPACE)
    channels_last = SmallCNN(IMAGE_SPACE).to(memory_format=th.channels_last)
    nature = NatureCNN(IMAGE_SPACE, features_dim=128)
    for batch_size in args.batch_sizes:
        images = th.rand(batch_size, *IMAGE_SPACE.shape)
        with th.no_grad():
            error = (patch_matmul_forward(cnn, images) - cnn(images)).abs().max().item()
        times = {
            "SmallCNN, nn.Conv2d (shipped)": milliseconds(cnn, images, args.repeats),
            "SmallCNN, channels_last": milliseconds(
                channels_last, images.contiguous(memory_format=th.channels_last), args.repeats
            ),
            f"SmallCNN, patches as a matmul (max |diff| {error:.1e})": milliseconds(
                lambda x: patch_matmul_forward(cnn, x), images, args.repeats
            ),
            "NatureCNN (SB3)": milliseconds(nature, images, args.repeats),
        }
        print(f"minibatch {batch_size}, forward + backward, 1 thread:")
        for name, value in times.items():
            print(f"  {name:55s} {value:7.2f} ms")
        shipped = times["SmallCNN, nn.Conv2d (shipped)"]
        floor = args.interactions * args.epochs / batch_size * shipped / 1e3
        print(
            f"  -> {args.epochs} epochs over {args.interactions:,} interactions: {floor:.0f} s of extractor arithmetic "
            f"alone per image run"
        )


if __name__ == "__main__":
    main()
