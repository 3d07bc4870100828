from sb3_a2d.asym_ppo.asym_ppo import AsymmetricPPO
from sb3_a2d.asym_ppo.policies import MultiInputPolicy

__all__ = ["AsymmetricPPO", "MultiInputPolicy"]
