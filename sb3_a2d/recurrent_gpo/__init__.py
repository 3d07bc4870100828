from sb3_a2d.recurrent_gpo.policies import MultiInputLstmPolicy
from sb3_a2d.recurrent_gpo.recurrent_gpo import RecurrentGPO

__all__ = ["MultiInputLstmPolicy", "RecurrentGPO"]
