from sb3_a2d.a2d.a2d import A2D
from sb3_a2d.a2d.policies import MultiInputPolicy

__all__ = ["A2D", "MultiInputPolicy"]
