"""gripopt: simulation-based design of 3D-printable fingers for parallel-jaw grippers.

Every command of the ``gripopt`` program is a function here, taking a task (or the path
of its YAML file) and keyword arguments that mirror the command's flags, and returning a
result that holds the numbers, prints a summary and writes the command's files::

    import gripopt

    run = gripopt.optimize("tasks/magnet.yaml", out="results")
    print(run)                        # the summary the command prints
    run.best                          # the optimum, a Design
    fingers = gripopt.export("tasks/magnet.yaml", design=run.best, out="fingers")

``docs/api.md`` lists the functions with an example each. The names are imported on
first use, so ``import gripopt`` stays cheap (the simulator and the plotting stack load
only when a job needs them).
"""

from importlib import import_module

_PUBLIC = {
    # the task
    "load_task": "gripopt.task",
    "Task": "gripopt.task",
    "Design": "gripopt.task",
    "TaskError": "gripopt.task",
    # the jobs, one per command, and their results
    "optimize": "gripopt.jobs.optimize",
    "RunResult": "gripopt.jobs.optimize",
    "evaluate": "gripopt.jobs.evaluate",
    "EvaluationResult": "gripopt.jobs.evaluate",
    "export": "gripopt.jobs.export",
    "ExportResult": "gripopt.jobs.export",
    "replay": "gripopt.jobs.replay",
    "ReplayResult": "gripopt.jobs.replay",
    "sms": "gripopt.jobs.sms",
    "SMSResult": "gripopt.jobs.sms",
    "baselines": "gripopt.jobs.baselines",
    "BaselinesResult": "gripopt.jobs.baselines",
    "sweep": "gripopt.jobs.sweep",
    "SweepResult": "gripopt.jobs.sweep",
    "compare": "gripopt.jobs.compare",
    "ComparisonResult": "gripopt.jobs.compare",
    "crosscheck": "gripopt.jobs.crosscheck",
    "CrosscheckResult": "gripopt.jobs.crosscheck",
    "crosscheck_tasks": "gripopt.jobs.crosscheck",
    "CrosscheckTotal": "gripopt.jobs.crosscheck",
    "plan": "gripopt.jobs.plan",
    "PlanResult": "gripopt.jobs.plan",
    "calibrate": "gripopt.jobs.camera",
    "CalibrationResult": "gripopt.jobs.camera",
    "measure": "gripopt.jobs.camera",
    "MeasurementResult": "gripopt.jobs.camera",
    "runs": "gripopt.jobs.runs",
    "RunsResult": "gripopt.jobs.runs",
    "rebuild_report": "gripopt.jobs.runs",  # the report command (gripopt.report is the figures)
    "ReportResult": "gripopt.jobs.runs",
    "bench": "gripopt.jobs.bench",
    "BenchResult": "gripopt.jobs.bench",
    # the errors a user can meet: every one is a GripoptError
    "GripoptError": "gripopt.common.errors",
    "UnitError": "gripopt.common.units",
    "InputFileError": "gripopt.common.files",
    "GeometryError": "gripopt.geometry.mesh",
    "DecompositionError": "gripopt.geometry.part",
    "SMSError": "gripopt.part_shaped.sms_error",
    "ParallelError": "gripopt.evaluation.parallel",
    "WorkerDiedError": "gripopt.evaluation.parallel",
    "SimulationCrashError": "gripopt.evaluation.evaluator",
    "StoreError": "gripopt.search.store",
    "RunError": "gripopt.search.run",
    "RealTrialsError": "gripopt.evidence.real_trials",
    "EvidenceError": "gripopt.evidence.sweeps",
    "CameraError": "gripopt.camera",
    "WorkInStoreError": "gripopt.jobs._store",
    # what the jobs share
    "JobError": "gripopt.jobs._base",
    "GripoptWarning": "gripopt.jobs._base",
    "JobResult": "gripopt.jobs._base",
    "WorkerOptions": "gripopt.jobs._workers",
    # lower-level building blocks for scripts that go beyond the commands
    "Evaluator": "gripopt.evaluation.evaluator",
    "Evaluation": "gripopt.evaluation.records",
    "Executor": "gripopt.evaluation.parallel",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name: str):
    if name in _PUBLIC:
        return getattr(import_module(_PUBLIC[name]), name)
    raise AttributeError(f"module 'gripopt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return __all__
