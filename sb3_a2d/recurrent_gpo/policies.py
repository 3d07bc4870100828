from sb3_a2d.common.recurrent.policies import RecurrentA2DPolicy

MultiInputLstmPolicy = RecurrentA2DPolicy

__all__ = ["MultiInputLstmPolicy"]
