"""The base of the A2D algorithms' mixins (:mod:`sb3_a2d.common.arguments`, ``save_load``, ``mixture_rollout``,
``expert_gradient``, ``projection``, ``logs``): at run time a mixin sits before ``OnPolicyAlgorithm`` in an
algorithm's bases and needs no base of its own; for the type checker it is an ``OnPolicyAlgorithm``, so that the
attributes it reads are known."""

from typing import TYPE_CHECKING

from stable_baselines3.common.on_policy_algorithm import OnPolicyAlgorithm

AlgorithmMixin = OnPolicyAlgorithm if TYPE_CHECKING else object
