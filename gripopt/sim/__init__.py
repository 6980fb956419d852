"""Grasp-trial simulation in pybullet; the only package that imports pybullet (DESIGN §1)."""

from gripopt.sim.render import render_trial
from gripopt.sim.trial import Shape, TrialResult, TrialSpec, run_trial, run_trials

__all__ = ["Shape", "TrialResult", "TrialSpec", "render_trial", "run_trial", "run_trials"]
