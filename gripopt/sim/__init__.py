"""Grasp-trial simulation in pybullet; the only package that imports pybullet (DESIGN §1)."""

from gripopt.sim.render import render_trial
from gripopt.sim.trial import Shape, TrialResult, TrialSpec, run_trial, run_trials

__all__ = [
    "Shape",
    "TrialResult",
    "TrialSpec",
    "pybullet_data_path",
    "render_trial",
    "run_trial",
    "run_trials",
]


def pybullet_data_path() -> str:
    """Folder of the meshes and robots that ship with pybullet (used by tests and bench)."""
    import pybullet_data

    return pybullet_data.getDataPath()
