"""Where a job simulates its trials: :class:`WorkerOptions`, the worker processes and the
backend they run on, which every simulating job takes as ``workers=`` (the CLI's
``--jobs``, ``--backend`` and ``--scheduler``).

None of these options changes a result: the trials, and so every figure, are the same
on one worker or many, locally or on a Dask cluster; only the time differs.
"""

from __future__ import annotations

from dataclasses import dataclass

from gripopt.jobs._base import JobError, warn


@dataclass(frozen=True)
class WorkerOptions:
    """The workers of a job, checked when made (a :class:`~gripopt.jobs._base.JobError`
    or :class:`~gripopt.task.TaskError` names the bad value as the CLI flag would).

    Examples
    --------
    >>> import gripopt
    >>> run = gripopt.optimize("tasks/magnet.yaml", workers=gripopt.WorkerOptions(jobs=2))
    >>> gripopt.WorkerOptions(backend="dask", scheduler="tcp://HOST:8786")  # a cluster
    """

    #: Worker processes, an integer ≥ 1; None: one per core. More than 4 per core are
    #: capped to that, with a warning, when the workers start.
    jobs: int | None = None
    #: ``"loky"``: processes on this machine; ``"dask"``: the workers of the Dask
    #: cluster at ``scheduler`` (then ``jobs`` is not used: the cluster has its own).
    backend: str = "loky"
    #: The Dask scheduler's address, e.g. ``"tcp://HOST:8786"`` (backend "dask" only).
    scheduler: str | None = None

    def __post_init__(self) -> None:
        from gripopt.evaluation.parallel import BACKENDS
        from gripopt.task import integer, option_value

        # frozen: the checked value (an int) replaces what was given
        object.__setattr__(self, "jobs", option_value("--jobs", self.jobs, integer(None, 1)))
        if self.backend not in BACKENDS:
            raise JobError(f"unknown backend {self.backend!r}; accepted: {', '.join(BACKENDS)}")

    def executor(self):
        """The workers, started: an :class:`~gripopt.evaluation.parallel.Executor` to use
        as a context manager (``with workers.executor() as executor:``)."""
        from gripopt.evaluation.parallel import Executor, max_jobs

        jobs = self.jobs
        if jobs is not None and jobs > max_jobs():
            warn(f"--jobs {jobs} is more than {max_jobs()} (4 per core); using {max_jobs()}")
            jobs = max_jobs()
        # isolate: with --jobs 1 too, a crash in native code ends its item, not the command
        return Executor(n_jobs=jobs, backend=self.backend, scheduler=self.scheduler, isolate=True)
