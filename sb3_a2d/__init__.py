import os

from sb3_a2d.a2d import A2D
from sb3_a2d.a2d_trpo import A2DTRPO
from sb3_a2d.asym_ppo import AsymmetricPPO
from sb3_a2d.common.a2d_algorithm import A2DAlgorithm
from sb3_a2d.common.asymmetric.keys import AsymmetricKeys
from sb3_a2d.common.asymmetric.policies import A2DPolicy, AsymmetricActorCriticPolicy
from sb3_a2d.common.callbacks import A2DEvalCallback
from sb3_a2d.common.export import export_trainee, export_trainee_torchscript, load_trainee
from sb3_a2d.gpo import GPO
from sb3_a2d.recurrent_a2d import RecurrentA2D
from sb3_a2d.recurrent_gpo import RecurrentGPO

version_file = os.path.join(os.path.dirname(__file__), "version.txt")
with open(version_file) as file_handler:
    __version__ = file_handler.read().strip()

__all__ = [
    "A2D",
    "A2DTRPO",
    "GPO",
    "A2DAlgorithm",
    "A2DEvalCallback",
    "A2DPolicy",
    "AsymmetricActorCriticPolicy",
    "AsymmetricKeys",
    "AsymmetricPPO",
    "RecurrentA2D",
    "RecurrentGPO",
    "__version__",
    "export_trainee",
    "export_trainee_torchscript",
    "load_trainee",
]
