"""Grasp-trial simulation in pybullet and MuJoCo; the only package that imports either
(docs/decisions.md). ``run_trial``/``run_trials`` take the engine's name (default pybullet)."""

from gripopt.sim.engines import DEFAULT_ENGINE, ENGINES, engine_version, run_trial, run_trials
from gripopt.sim.render import render_trial
from gripopt.sim.spec import Shape, TrialResult, TrialSpec

__all__ = [
    "DEFAULT_ENGINE",
    "ENGINES",
    "Shape",
    "TrialResult",
    "TrialSpec",
    "engine_version",
    "pybullet_data_path",
    "render_trial",
    "run_trial",
    "run_trials",
]


def pybullet_data_path() -> str:
    """Folder of the meshes and robots that ship with pybullet (used by tests and bench)."""
    import pybullet_data

    return pybullet_data.getDataPath()
