"""Replay a model trained by ``python -m sb3_a2d.train`` (for A2D: the trainee), with rl-zoo3's ``enjoy``:
``python -m sb3_a2d.enjoy --algo a2d --env a2d_envs/TigerDoor-v0 --no-render``.

Every ``python -m rl_zoo3.enjoy`` flag works; see :mod:`sb3_a2d.zoo.cli` for the defaults that differ.
"""

from sb3_a2d.zoo.cli import enjoy

if __name__ == "__main__":
    enjoy()
