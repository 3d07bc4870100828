"""Train with rl-zoo3, A2D included: ``python -m sb3_a2d.train --algo a2d --env a2d_envs/TigerDoor-v0``.

Every ``python -m rl_zoo3.train`` flag works; see :mod:`sb3_a2d.zoo.cli` for the defaults that differ.
"""

from sb3_a2d.zoo.cli import train

if __name__ == "__main__":
    train()
