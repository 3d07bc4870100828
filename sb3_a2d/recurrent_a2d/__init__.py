from sb3_a2d.recurrent_a2d.policies import MultiInputLstmPolicy
from sb3_a2d.recurrent_a2d.recurrent_a2d import RecurrentA2D

__all__ = ["MultiInputLstmPolicy", "RecurrentA2D"]
