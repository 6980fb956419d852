"""What every job shares: the user error, notes and warnings, progress, resolving the task
and the design, the trial options, checked output paths, and the base of the result objects.

A job never prints. It says what it does through three channels the caller chooses how
to show:

- **notes** (which design was taken, which grasp was planned): log records of the
  ``gripopt`` logger at level INFO; the CLI prints them, a notebook shows them when
  logging is configured;
- **warnings** (a limit that makes f = 0, a bound that was reached): :class:`GripoptWarning`
  through :mod:`warnings`, which notebooks show by default;
- **progress**: a callable ``progress(what, done, total)`` passed as ``progress=`` to the
  job; ``None`` (the default) reports nothing.
"""

from __future__ import annotations

import csv
import io
import logging
import os
import tempfile
import warnings
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from gripopt.common.errors import GripoptError
from gripopt.common.files import output_file_problem, write_text_atomic

#: ``progress(what, done, total)``: ``what`` names the unit ("trials", "designs").
Progress = Callable[[str, int, int], None]

logger = logging.getLogger("gripopt")


class JobError(GripoptError, ValueError):
    """A problem the user can fix (bad input, an unwritable output, a missing service)."""


class GripoptWarning(UserWarning):
    """Something the user should know before trusting or using a result."""


def note(message: str, *, to_stderr: bool = False) -> None:
    """An informational line (the CLI prints it to stdout, or stderr with ``to_stderr``)."""
    logger.info(message, extra={"gripopt_stderr": to_stderr})


def warn(message: str) -> None:
    warnings.warn(message, GripoptWarning, stacklevel=3)


class ProgressCounter:
    """``update(n)`` adds n steps and reports ``progress(what, done, total)``; a total
    that was an estimate grows with the steps done beyond it."""

    def __init__(self, progress: Progress | None, what: str, total: int):
        self.progress, self.what, self.total, self.done = progress, what, int(total), 0
        if progress is not None:
            progress(what, 0, self.total)

    def update(self, n: int = 1) -> None:
        self.done += n
        self.total = max(self.total, self.done)
        if self.progress is not None:
            self.progress(self.what, self.done, self.total)


# ---------------------------------------------------------------------------------------
# The task and the design


def resolve_task(task, overrides: Sequence[str] = (), engine: str | None = None):
    """A :class:`~gripopt.task.Task` from a task or a task file path, with ``overrides``
    (``"gripper.max_force=5 N"``) and ``engine`` applied; a ``grasp: auto`` is planned
    (said as a note, with a warning when the planned grasp is poor or not held)."""
    from gripopt.planning.grasps import LOW_SCORE, with_planned_grasp
    from gripopt.task import Task, TaskError, load_task

    if isinstance(task, Task):
        if overrides:
            raise JobError("overrides apply to a task file: pass its path, not a loaded Task")
        source = task.source
        if engine is not None:
            task = task.with_engine(engine)
    else:
        source = task
        engine_override = [] if engine is None else [f"evaluation.engine={engine}"]
        task = load_task(task, [*overrides, *engine_override])
    for text in task.notes:
        note(text, to_stderr=True)
    try:
        task, planned = with_planned_grasp(task)
    except ValueError as error:
        raise TaskError(str(error)) from None
    if planned is not None:
        fragment = planned.to_fragment()
        note(
            f"grasp: auto -> position {', '.join(fragment['position'])}; rotation "
            f"{', '.join(fragment['rotation'])} (score {planned.score:.3f})",
            to_stderr=True,
        )
        if planned.score < LOW_SCORE:
            warn(
                f"the planned grasp scores {planned.score:.3f}, below {LOW_SCORE}: "
                f"check it with gripopt plan {source} --plot grasps.png"
            )
        warn_if_reference_not_held(task)
    return task


def warn_if_reference_not_held(task) -> None:
    """Simulate the planned grasp's unperturbed trial once and warn before the real work
    when the task's fingers do not hold it (every variant's reference)."""
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.parallel import Executor

    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=1)
        # The design the job will start from: stage 1's (B*, t*) for an SMS family (its
        # fingers, like stage 1, are built once: the job's builder is this one).
        design = evaluator.fingers.stage1_design(task.design) or task.design
        results = evaluator.reference_results(design)
    for variant, result in enumerate(results):
        if result.status != "held":
            warn(
                f"the planned grasp's reference trial (variant {variant}) ends "
                f"'{result.status}' with the design the job starts from: the planned pose "
                "may not suit these fingers"
            )


def resolve_design(task, design=None, run=None, fingers=None):
    """The design a job uses.

    Parameters
    ----------
    task : Task
    design : Design, str, mapping or None
        A :class:`~gripopt.task.Design`; values as text (``"d=1mm,w=2.4mm"``) or a
        ``best.yaml`` path; a mapping of values (SI or unit strings); ``"best"``: the best
        design of the latest finished run of this task in its store. ``None``: stage 1's
        (B*, t*) for a family with a stage 1, else the task's design.
    run : path, optional
        A run directory: its best design (``best.yaml``). Not together with ``design``.
    fingers : FingerBuilder, optional
        The task's builder, whose stage 1 is then reused.
    """
    from gripopt.task import Design, parse_design_values

    if run is not None:
        if design is not None:
            raise JobError("give a design or a run, not both")
        best = Path(run) / "best.yaml"
        if not best.is_file():
            raise JobError(f"--run {run}: no best.yaml in it (is it a finished run?)")
        chosen = parse_design_values(str(best), task)
        note(f"design: {chosen.describe()}, the best of the run {run}")
        return chosen
    if isinstance(design, Design):
        return design
    if isinstance(design, Mapping):
        text = ",".join(f"{key}={value}" for key, value in design.items())
        return parse_design_values(text, task)
    if design == "best":
        found = latest_finished_run(task)
        if found is None:
            raise JobError(
                f"--design best: the store in {task.output} has no finished run of task "
                f"{task.name!r}; run gripopt optimize first, or give --run RUN_DIR"
            )
        chosen = task.design.with_values(found["best"]["values"])
        note(f"design: {chosen.describe()}, the best of the latest finished run {found['run_dir']}")
        return chosen
    if design:
        return parse_design_values(str(design), task)
    latest = latest_finished_run(task, is_required=False)
    if latest is not None:
        note(
            f"note: a finished run of this task exists ({latest['run_dir']}); "
            "--design best uses its best design, this command the task's own"
        )
    start = fingers.stage1_design(task.design) if fingers is not None else None
    if start is None:
        return task.design
    note(
        f"design: stage 1's most compact feasible {start.describe()} (the start of an "
        "SMS task; --design to choose another)"
    )
    for warning in fingers.stage1_bound_warnings():
        warn(warning)
    return start


def resolve_task_and_design(task, design=None, run=None, overrides=(), engine=None):
    """What a job of one design starts from: the task (:func:`resolve_task`), its
    :class:`~gripopt.evaluation.fingers.FingerBuilder` and the design
    (:func:`resolve_design`, reusing the builder's stage 1)."""
    from gripopt.evaluation.fingers import FingerBuilder

    task = resolve_task(task, overrides, engine)
    builder = FingerBuilder.of(task)
    return task, builder, resolve_design(task, design, run, builder)


def check_buildable(task, builder, design) -> None:
    """Raise :class:`JobError` when ``builder`` cannot build ``design``'s fingers."""
    problem = builder.build_problem(design)
    if problem is not None:
        raise JobError(f"{task.source}: the {design.family} design {design.describe()}: {problem}")


def latest_finished_run(task, is_required: bool = True):
    """The latest completed run of ``task`` in the store of its output root, or None.

    ``is_required`` False: a store that cannot be read counts as none (the lookup is
    only for a note; the job itself does not need the store).
    """
    from gripopt.search.store import FILE_NAME, Store, StoreError

    if not (task.output / FILE_NAME).is_file():
        return None
    try:
        with Store(task.output) as store:
            finished = [
                r
                for r in store.runs()
                if r["task"] == task.name
                and r["status"] == "completed"
                and (r.get("best") or {}).get("values")
            ]
    except StoreError:
        if is_required:
            raise
        return None
    return finished[-1] if finished else None


def warn_limits(evaluator, design) -> None:
    """Say before simulating when a limit makes f = 0 whatever the trials do."""
    for reason in evaluator.limit_reasons(design):
        warn(f"f will be 0 for {design.describe()}: {reason}")


# ---------------------------------------------------------------------------------------
# Trial options


def check_trial_options(trials: int | None, seed: int | None) -> None:
    """Check ``trials`` and ``seed`` by the declarations of the task fields they override
    (``evaluation.n_trials``, ``evaluation.seed``), before anything is loaded."""
    from gripopt.task import Evaluation, declared_field, option_value

    option_value("--trials", trials, declared_field(Evaluation, "n_trials"))
    option_value("--seed", seed, declared_field(Evaluation, "seed"))


# ---------------------------------------------------------------------------------------
# Output files

#: The units finger STLs are written in, and their names in reports.
STL_UNIT_NAMES = {"mm": "millimetres", "m": "metres"}


def check_units(units: str) -> None:
    """The STL unit of ``--units`` / ``units=``: "mm" (what slicers read) or "m"."""
    if units not in STL_UNIT_NAMES:
        raise JobError(f"units {units!r}: accepted are 'mm' and 'm'")


def checked_output_file(value, what: str) -> Path | None:
    """The path of an output file, checked before the work (None when not given)."""
    if value is None:
        return None
    problem = output_file_problem(str(value))
    if problem:
        raise JobError(f"{what} {value} {problem}")
    return Path(value)


def check_writable(directory: Path) -> Path:
    """Create ``directory`` if needed; raise :class:`JobError` when it cannot hold files."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise JobError(f"the output directory {directory} is a file, not a directory")
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise JobError(
            f"cannot create the output directory {directory}: {error.strerror}"
        ) from None
    if not os.access(directory, os.W_OK):
        raise JobError(f"the output directory {directory} is not writable")
    return directory


def write_or_rescue(path: Path, text: str, what: str) -> None:
    """Write a result that lives nowhere else (no store): when the write fails after the
    work, keep the text in a file of the temporary directory and say where."""
    try:
        write_text_atomic(path, text)
        return
    except OSError as error:
        reason = error.strerror
    try:
        handle, rescued = tempfile.mkstemp(prefix="gripopt-", suffix=f"-{Path(path).name}")
        with os.fdopen(handle, "w", encoding="utf-8") as file:
            file.write(text)
        kept = f"the result is kept in {rescued}; move it where you want it"
    except OSError:
        kept = "it could not be kept elsewhere either; re-run with a writable path"
    raise JobError(f"cannot write {what} {path} ({reason}); {kept}")


def csv_text(columns: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    writer.writerows(rows)
    return buffer.getvalue()


# ---------------------------------------------------------------------------------------
# The documentation of shared parameters

#: The numpydoc entries of the parameters several jobs take alike: a job's docstring names
#: one on a line of its own as ``{name}`` and :func:`shared_parameters` writes it there, so
#: each is written, and corrected, in one place.
SHARED_PARAMETERS = {
    "task": """task : Task or path
    The task, or its YAML file.""",
    "design": """design : Design, str, mapping or None
    ``"d=1mm,w=2.4mm"``, a ``best.yaml`` path, a mapping of values, ``"best"`` (the
    latest finished run's best) or None (the task's design; stage 1's (B*, t*) for
    an SMS family).""",
    "run": """run : path, optional
    A run directory whose best design (``best.yaml``) to take; not together with
    ``design``.""",
    "out": """out : path, optional
    Output directory; nothing is written without it.""",
    "engine": """engine : {"pybullet", "mujoco"}, optional
    Physics engine of the trials (default the task's ``evaluation.engine``).""",
    "workers": """workers : WorkerOptions, optional
    Where the trials run: worker processes, backend (default one process per core).""",
    "engine, workers, progress": """engine, workers, progress
    As :func:`~gripopt.jobs.sweep.sweep`: the physics engine, the workers and the
    progress callback of the trials.""",
}


def shared_parameters(job):
    """Fill the ``{name}`` lines of ``job``'s docstring with :data:`SHARED_PARAMETERS`,
    at the line's indentation; returns ``job`` itself (a decorator)."""
    if job.__doc__ is None:  # python -OO strips docstrings
        return job
    lines = []
    for line in job.__doc__.splitlines():
        name = line.strip()
        if name.startswith("{") and name.endswith("}"):
            indent = line[: len(line) - len(line.lstrip())]
            if name[1:-1] not in SHARED_PARAMETERS:
                raise KeyError(
                    f"{job.__qualname__}'s docstring names {name}, which is none of "
                    f"SHARED_PARAMETERS: {', '.join(SHARED_PARAMETERS)}"
                )
            lines += [indent + text for text in SHARED_PARAMETERS[name[1:-1]].splitlines()]
        else:
            lines.append(line)
    job.__doc__ = "\n".join(lines)
    return job


# ---------------------------------------------------------------------------------------
# Results


def forwarded(path: str, doc: str, convert: Callable[[Any], Any] | None = None) -> property:
    """A read-only property giving ``self.<path>`` (dotted names), through ``convert``
    when given (``float`` for a NumPy number): how a result shows the fields of the
    object it wraps."""
    names = path.split(".")

    def get(self):
        value = self
        for name in names:
            value = getattr(value, name)
        return value if convert is None else convert(value)

    return property(get, doc=doc)


def wrote_lines(files, name: str | None = None) -> list[str]:
    """``wrote <path>`` for each of ``files``, or for the one named ``name``
    (``"report.html"``) when there is one: the last lines of a summary."""
    if name is not None:
        files = [path for path in files if Path(path).name == name][:1]
    return [f"wrote {path}" for path in files]


class JobResult:
    """The base of every job's result (each a ``@dataclass(frozen=True, repr=False)``).

    ``summary()`` is the text the command prints (also ``repr()`` and the notebook
    display); ``write(out)`` writes the command's files and returns their paths;
    ``tables()`` holds the result's tables as lists of row dicts, and ``to_frame(name)``
    turns one into a pandas DataFrame when pandas is installed (it is not a dependency).
    """

    def summary(self) -> str:
        raise NotImplementedError

    def write(self, out) -> list[Path]:
        raise NotImplementedError(f"{type(self).__name__} has no files to write")

    def tables(self) -> dict[str, list[dict]]:
        return {}

    def to_frame(self, name: str | None = None):
        tables = self.tables()
        if not tables:
            raise JobError(f"{type(self).__name__} has no tables")
        if name is None:
            name = next(iter(tables))
        if name not in tables:
            raise JobError(f"no table {name!r}; the tables are {', '.join(tables)}")
        try:
            import pandas
        except ImportError:
            raise ImportError(
                "to_frame() needs pandas (pip install pandas); tables() gives the same "
                "rows as dicts"
            ) from None
        return pandas.DataFrame(tables[name])

    def __repr__(self) -> str:  # dataclasses of results are declared with repr=False
        return self.summary()

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython and Jupyter
        printer.text(self.summary())
