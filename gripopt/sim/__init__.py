"""Grasp-trial simulation in pybullet; the only package that imports pybullet (DESIGN §1)."""

from gripopt.sim.trial import Shape, TrialResult, TrialSpec, run_trial

__all__ = ["Shape", "TrialResult", "TrialSpec", "run_trial"]
