"""Record a video of a model trained by ``python -m sb3_a2d.train`` (for A2D: the trainee), with rl-zoo3's
``record_video``: ``python -m sb3_a2d.record_video --algo a2d_trpo --env a2d_envs/TigerDoor-v0 -n 500``.

Every ``python -m rl_zoo3.record_video`` flag works; see :mod:`sb3_a2d.zoo.cli`.
"""

from sb3_a2d.zoo.cli import record_video

if __name__ == "__main__":
    record_video()
