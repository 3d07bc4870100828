"""Download a shared model into a log folder, with rl-zoo3's ``load_from_hub``:
``python -m sb3_a2d.load_from_hub --algo a2d_trpo --env a2d_envs/TigerDoor-v0 -orga <user> -f logs``.

Every ``python -m rl_zoo3.load_from_hub`` flag works; see :mod:`sb3_a2d.zoo.cli`.
"""

from sb3_a2d.zoo.cli import load_from_hub

if __name__ == "__main__":
    load_from_hub()
