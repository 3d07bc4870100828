from sb3_a2d.a2d_trpo.a2d_trpo import A2DTRPO
from sb3_a2d.a2d_trpo.policies import MultiInputPolicy

__all__ = ["A2DTRPO", "MultiInputPolicy"]
