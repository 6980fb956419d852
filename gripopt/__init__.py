"""gripopt: simulation-based design of 3D-printable fingers for parallel-jaw grippers.

The public names are re-exported here and imported on first use, so that
``import gripopt`` stays cheap (the simulator and the plotting stack load only when
they are needed)::

    from gripopt import load_task, Evaluator, Executor

    task = load_task("tasks/magnet.yaml")
    with Executor(n_jobs=2) as executor:
        evaluation = Evaluator(task, executor).evaluate(task.design)
    print(evaluation.indices, evaluation.objective)
"""

from importlib import import_module

_PUBLIC = {
    "load_task": "gripopt.task",
    "Task": "gripopt.task",
    "Design": "gripopt.task",
    "TaskError": "gripopt.task",
    "Evaluator": "gripopt.evaluation.evaluator",
    "Evaluation": "gripopt.evaluation.evaluator",
    "Executor": "gripopt.evaluation.parallel",
    "TrialSpec": "gripopt.sim",
    "TrialResult": "gripopt.sim",
    "run_trial": "gripopt.sim",
    "finger_geometry": "gripopt.evaluation.fingers",
    "run_optimization": "gripopt.jobs.optimize",
    "Store": "gripopt.search.store",
    "make_rng": "gripopt.common.perturb",
    "calibrate": "gripopt.camera.calibration",
    "measure": "gripopt.camera.measure",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'gripopt' has no attribute {name!r}")
