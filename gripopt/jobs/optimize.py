"""``optimize``: the main job, one optimization run of a task, and its result.

The search itself — store-backed evaluation, resume, the auto search's race — is
:mod:`gripopt.search.run`, the validation of the best designs
:mod:`gripopt.search.validation`, and the run directory's files
:mod:`gripopt.jobs._run_files`; this module holds the job :func:`optimize` (the
``gripopt optimize`` command), which returns a :class:`RunResult`, and
:func:`run_optimization`, the search and the files on a given evaluator and store.
"""

from __future__ import annotations

import dataclasses
import shlex
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from gripopt.common.units import display_unit
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.finger_files import print_sheet_lines
from gripopt.jobs._base import (
    JobError,
    JobResult,
    Progress,
    ProgressCounter,
    check_units,
    check_writable,
    resolve_task,
    shared_parameters,
    warn,
    warn_limits,
)
from gripopt.jobs._run_files import (
    RESOLVED_TASK,
    fallback_lines,
    rebuild_outputs,
    run_history,
    tie_lines,
    validation_lines,
    write_outputs,
)
from gripopt.jobs._workers import WorkerOptions
from gripopt.search import optimizers
from gripopt.search.run import (
    RunError,
    RunSummary,
    check_output_root,
    planned_evaluations,
    run_search,
)
from gripopt.search.store import Store
from gripopt.task import DESIGN_VARIABLES, Design, Task


def run_optimization(
    task: Task, evaluator: Evaluator, store: Store, root: Path, *, units: str = "mm", **search
) -> RunSummary:
    """The search of the task's design space (:func:`gripopt.search.run.run_search`,
    which takes the keyword arguments ``search``: ``method``, ``resume``, ``on_point``,
    ``on_trials``, ``on_leader``), then the run directory's files, rebuilt from the store
    (finger STLs in ``units``: "mm", what slicers read, or "m")."""
    summary = run_search(task, evaluator, store, root, **search)
    if summary.status != "completed":
        return summary
    try:
        files = write_outputs(
            store, summary.run_id, task, evaluator, wall_time=summary.wall_time, units=units
        )
    except OSError as error:
        run_dir = summary.run_dir
        rebuild = (
            f"rebuild them with 'gripopt report {run_dir}'"
            if (run_dir / RESOLVED_TASK).is_file()
            else "run the same optimization again: every evaluation comes from the store"
        )
        raise RunError(
            f"run {summary.run_id} is complete in the store {store.path}, but its files "
            f"could not be written ({error.strerror}: {error.filename}); free the space or "
            f"fix the permissions, then {rebuild}"
        ) from None
    return dataclasses.replace(summary, files=tuple(files))


@dataclass(frozen=True, repr=False, kw_only=True)
class RunResult(JobResult, RunSummary):
    """One optimization run: the search's record (:class:`RunSummary`: its id, status,
    chosen point, counts, validation and files) with the task, the history and the
    run's notes; ``best``, ``objective`` and ``indices`` read the chosen point."""

    task: Task  #: the task searched (after overrides)
    history: tuple[dict, ...]  #: the rows of ``history.csv``, one per point
    store: Path  #: the output root holding ``gripopt.sqlite``
    units: str  #: unit of the finger STLs
    resume_command: str = ""  #: the command that continues an interrupted run
    ties: tuple[str, ...] = ()  #: the auto search's ties with the highest f, as sentences
    fallbacks: tuple[str, ...] = ()  #: a note on points simulated on a fallback collision model
    printability: tuple[str, ...] = ()  #: the written STLs' printability, then its problems

    @property
    def best(self) -> Design | None:
        """The best design (None for an interrupted run)."""
        point = self.best_point
        return None if point is None else self.task.design.with_values(point.values)

    @property
    def objective(self) -> float | None:
        """The best design's objective f on the search's trial set, in [0, 1]."""
        return None if self.best_point is None else self.best_point.objective

    @property
    def indices(self) -> dict:
        """The best design's indices S C A W R T V K (nan where not defined)."""
        return {} if self.best_point is None else dict(self.best_point.indices)

    @property
    def f(self) -> float | None:
        """The best design's objective f (same as ``objective``)."""
        return self.objective

    @property
    def is_completed(self) -> bool:
        """True when the run finished (not interrupted)."""
        return self.status == "completed"

    def summary(self) -> str:
        lines = [
            f"run {self.run_id}: {self.status}, {self.n_points} points, "
            f"{self.n_designs_simulated} designs simulated "
            f"({self.n_trials_simulated} trials), {self.n_designs_reused} taken from the store, "
            + (
                f"{self.n_designs_infeasible} not simulated (outside the SMS feasible set, "
                "not buildable or no room for the mount; history.csv says which), "
                if self.n_designs_infeasible
                else ""
            )
            + f"{self.wall_time:.1f} s"
        ]
        if not self.is_completed:
            return lines[0]
        lines.append(f"best: {self.best.describe()}  f = {self.objective:.4f}")
        lines.append(
            "indices: " + ", ".join(f"{k} {v:.3f}" for k, v in self.indices.items() if v == v)
        )
        lines += validation_lines(self.validation)
        lines += list(self.ties)
        lines += list(self.fallbacks)
        if self.stop_reason == "zero_objective":
            lines.append(
                "stopped early: the start and every design of the first batch (slice, "
                "simplex, population or screen) scored f = 0"
            )
        if self.stop_reason == "no_feasible_refinement":
            lines.append(
                "the refinement stopped with budget left: its last rounds around the best "
                "design found nothing feasible to simulate"
            )
        lines += [f"why f = 0: {reason}" for reason in self.zero_reasons]
        lines += list(self.printability)
        lines.append(f"results: {self.run_dir}/report.html")
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        """``history``: every point (as ``history.csv``); ``validation``: the top designs
        on the search's and on a fresh trial set (design values in display units; the
        fresh figures None where no seed changes the set: factorial, sweep)."""
        rows = []
        for rank, row in enumerate((self.validation or {}).get("designs", ()), 1):
            entry = {"rank": rank}
            for name, value in row["values"].items():
                unit, size = display_unit(DESIGN_VARIABLES[name].dimension)
                entry[f"{name}_{unit}"] = value / size
            for key in ("f_search", "f_fresh", "S_fresh"):
                # None on a trial set no seed changes (factorial, sweep): no fresh set.
                low, high = row[f"{key}_interval"] or (None, None)
                entry.update({key: row[key], f"{key}_low": low, f"{key}_high": high})
            rows.append(entry)
        return {"history": [dict(row) for row in self.history], "validation": rows}

    def write(self, out) -> list[Path]:
        """Write the run directory's files (best fingers, ``gripper.urdf``, ``best.yaml``,
        ``history.csv``, ``trials.csv``, plots, ``report.html``) into ``out``, rebuilt
        from the store; returns their paths."""
        if not self.is_completed:
            raise JobError(
                f"run {self.run_id} was interrupted: it has no files yet; continue it with "
                f"{self.resume_command}"
            )
        out = check_writable(Path(out))
        return rebuild_outputs(
            self.store, self.run_id, self.task, out, units=self.units, wall_time=self.wall_time
        )


@shared_parameters
def optimize(
    task,
    *,
    method: str | None = None,
    out=None,
    resume: bool = False,
    units: str = "mm",
    overrides=(),
    engine: str | None = None,
    workers: WorkerOptions | None = None,
    progress: Progress | None = None,
    on_point: Callable[[optimizers.Point, int], None] | None = None,
    on_leader: Callable[..., None] | None = None,
    on_trials: Callable[[int], None] | None = None,
) -> RunResult:
    """Search the free design variables of the task's finger family and write the run.

    Every evaluation goes through the store ``<out>/gripopt.sqlite``: a design evaluated
    before (in this run, an interrupted one or another run) is not simulated again. The
    run writes ``<out>/<task>/<run-id>/``: the best fingers (STL, URDF), ``best.yaml``,
    ``history.csv``, ``trials.csv``, plots and ``report.html``. The best designs are
    validated on a fresh trial set. A Ctrl-C (KeyboardInterrupt) during the search ends
    the run as "interrupted" (``resume=True`` continues it to the same result).

    Parameters
    ----------
    task : Task or path
        The task, or its YAML file; it needs at least one free design variable
        (``finger.d: {min: 0 mm, max: 10 mm}``).
    method : {"auto", "coordinate", "nelder-mead", "differential-evolution"}, optional
        The search method (default the task's ``optimizer.method``, itself ``"auto"``
        by default: docs/search.md).
    out : path, optional
        Output root holding the store and the run directories (default the task's
        output).
    resume : bool
        Continue the latest unfinished run of this task with the same settings.
    units : {"mm", "m"}
        Unit of the finger STLs (mm is what slicers read); the URDF stays in SI.
    overrides : sequence of str
        Task field overrides, e.g. ``["evaluation.n_trials=20", "gripper.max_force=5 N"]``.
    {engine}
    {workers}
    progress : callable, optional
        ``progress("points", done, total)`` after each point of the history; ``total``
        is an upper bound of the points (a search may stop before it).
    on_point : callable, optional
        ``on_point(point, n_trials)`` with each new history point
        (:class:`~gripopt.search.optimizers.Point`: ``index``, ``stage``, ``values`` in
        m and rad, ``objective``, ``indices``) and the trials simulated so far; called
        before ``progress``.
    on_leader : callable, optional
        The auto search: ``on_leader(point, interval, trials_used, budget=budget)`` when
        a fidelity step of the race is decided and when the design is chosen: the
        leader, the bootstrap interval of its f, and the trials used of the budget.
    on_trials : callable, optional
        ``on_trials(n)`` as each chunk of ``n`` trials finishes (a batch of designs can
        take minutes: this is what shows it is moving).

    Returns
    -------
    RunResult
        The best design, its f and indices, the history, the validation, the counts and
        the files written (``status`` "interrupted" after a Ctrl-C: then no files).

    Examples
    --------
    >>> import gripopt
    >>> run = gripopt.optimize("tasks/magnet.yaml", method="coordinate",
    ...                        workers=gripopt.WorkerOptions(jobs=2),
    ...                        overrides=["evaluation.n_trials=10"], out="results")
    >>> run.best.describe(), run.f  # lengths in mm, angles in degrees; f in [0, 1]
    """
    from gripopt.task import Optimizer, declared_field, option_value

    option_value("--method", method, declared_field(Optimizer, "method"))
    check_units(units)
    given = task
    task = resolve_task(task, overrides, engine)
    root = Path(out) if out else task.output
    check_output_root(root)
    # The same settings, or the resumed run would not be this one (it resumes by them).
    source = given.source if isinstance(given, Task) else given
    resume_command = shlex.join(
        [
            "gripopt",
            "optimize",
            str(source),
            "--resume",
            *(["--out", str(out)] if out else []),
            *(["--method", method] if method else []),
            *(["--engine", engine] if engine else []),
            *(argument for override in overrides for argument in ("--set", override)),
        ]
    )
    with (workers or WorkerOptions()).executor() as executor, Store(root) as store:
        evaluator = Evaluator(task, executor)
        total = 0
        if task.free:
            start = evaluator.fingers.stage1_design(task.design) or task.design
            warn_limits(evaluator, start)
            for warning in evaluator.fingers.stage1_bound_warnings():
                warn(warning)
            total = planned_evaluations(task, method or task.optimizer.method, start)
        counter = ProgressCounter(progress, "points", total)

        def point_seen(point: optimizers.Point) -> None:
            if on_point is not None:
                on_point(point, evaluator.n_trials_simulated)
            counter.update()

        summary = run_optimization(
            task,
            evaluator,
            store,
            root,
            method=method,
            resume=resume,
            units=units,
            on_point=point_seen,
            on_leader=on_leader,
            on_trials=on_trials,
        )
        history = tuple(run_history(store, summary.run_id, task))
        ties = tie_lines(
            (store.get_run(summary.run_id).get("best") or {}).get("ties") or [],
            store.run_points(summary.run_id),
            task,
        )
    return RunResult(
        **{field.name: getattr(summary, field.name) for field in dataclasses.fields(summary)},
        task=task,
        history=history,
        store=root,
        units=units,
        resume_command=resume_command,
        ties=tuple(ties),
        fallbacks=tuple(fallback_lines(list(history))),
        printability=print_sheet_lines(summary.run_dir / "fingers", task.gripper.min_wall)
        if summary.status == "completed"
        else (),
    )
