"""Upload a model trained by ``python -m sb3_a2d.train`` to the Hugging Face Hub, with rl-zoo3's ``push_to_hub``:
``python -m sb3_a2d.push_to_hub --algo a2d_trpo --env a2d_envs/TigerDoor-v0 -f logs -orga <user>``.

Every ``python -m rl_zoo3.push_to_hub`` flag works; see :mod:`sb3_a2d.zoo.cli`.
"""

from sb3_a2d.zoo.cli import push_to_hub

if __name__ == "__main__":
    push_to_hub()
