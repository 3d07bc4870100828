"""Behaviour cloning of a hand-coded expert into an SB3 policy: now :mod:`sb3_a2d.experiments.cloning` (tested
there); this module re-exports it for the benchmark scripts that import ``cloning``."""

from sb3_a2d.experiments.cloning import clone_into_policy, clone_privileged_driver, collect_labelled_states

__all__ = ["clone_into_policy", "clone_privileged_driver", "collect_labelled_states"]
