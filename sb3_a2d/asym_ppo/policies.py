from sb3_a2d.common.asymmetric.policies import AsymmetricActorCriticPolicy

MultiInputPolicy = AsymmetricActorCriticPolicy

__all__ = ["MultiInputPolicy"]
