"""``sweep``: the reference grasp offset along one axis at a time, the outcome per offset
(the cutout paper's §4 experiments, its Fig. 6)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.jobs._base import (
    JobError,
    JobResult,
    ProgressCounter,
    check_writable,
    forwarded,
    resolve_task_and_design,
    shared_parameters,
)
from gripopt.jobs._store import store_root, with_files_written
from gripopt.jobs._workers import WorkerOptions


def simulated_sweep(
    task,
    design,
    trials,
    *,
    store=None,
    fingers=None,
    workers: WorkerOptions | None = None,
    progress=None,
):
    """Simulate a sweep trial set, or take it from the store.

    Returns the :class:`~gripopt.evidence.sweeps.SweepOutcome` and the path of the store's
    database file.
    """
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evidence import sweeps as evidence
    from gripopt.search.store import Store

    with (
        (workers or WorkerOptions()).executor() as executor,
        Store(store_root(store, task)) as opened,
    ):
        evaluator = Evaluator(task, executor, fingers=fingers)
        counter = ProgressCounter(progress, "trials", len(trials))
        outcome = evidence.simulate_sweep(evaluator, opened, design, trials, counter.update)
    return outcome, opened.path


def sweep_rows(table) -> list[dict]:
    """The rows of a :class:`~gripopt.evidence.outcomes.SweepTable` as dicts (SI)."""
    from gripopt.evidence.sweep_sets import axis_dimension

    units = {"length": "m", "angle": "rad"}
    return [
        {
            "axis": str(axis),
            "offset": float(table.offsets[i]),
            "unit": units[axis_dimension(str(axis))],
            "success": float(table.success[i]),
            "misaligned": float(table.misaligned[i]),
            "failure": float(table.failure[i]),
            "n": int(table.n[i]),
            "n_invalid": int(table.n_invalid[i]),
        }
        for i, axis in enumerate(table.axes)
    ]


def design_label(design) -> str:
    return f"{design.family} {design.describe()}"


@dataclass(frozen=True, repr=False)
class SweepResult(JobResult):
    """An offset sweep of one design: the outcome fractions per axis and offset."""

    task: Any  # Task
    design: Any  # Design
    outcome: Any  # gripopt.evidence.sweeps.SweepOutcome
    store: Path
    files: tuple[Path, ...] = ()

    trials = forwarded(
        "outcome.trials",
        "The sweep trial set (:class:`~gripopt.evidence.sweep_sets.SweepTrialSet`).",
    )

    @property
    def table(self):
        """Outcome fractions per axis and offset
        (:class:`~gripopt.evidence.outcomes.SweepTable`, offsets in m or rad)."""
        return self.outcome.table

    n_simulated = forwarded(
        "outcome.n_simulated", "Trials simulated now (0 when the store had the sweep)."
    )

    def sweep_png(self) -> bytes:
        """``plots/sweep.png``: success / misaligned / failure stacked per offset."""
        from gripopt.report import plots, sweeps

        title = f"{self.task.name}: {design_label(self.design)}"
        figure = sweeps.plot_sweep(sweeps.sweep_plot_data(self.table), title=title)
        return plots.figure_png_bytes(figure)

    def write(self, out) -> list[Path]:
        """Write ``sweep.csv`` and ``plots/sweep.png`` into ``out``; returns their paths."""
        from gripopt.evidence.sweeps import sweep_csv

        out = check_writable(Path(out))
        write_text_atomic(out / "sweep.csv", sweep_csv(self.table))
        write_bytes_atomic(out / "plots" / "sweep.png", self.sweep_png())
        return [out / "sweep.csv", out / "plots" / "sweep.png"]

    def tables(self) -> dict[str, list[dict]]:
        """``"sweep"``: per axis and offset (m or rad, ``unit``) the outcome fractions,
        ``n`` valid and ``n_invalid`` trials."""
        return {"sweep": sweep_rows(self.table)}

    def summary(self) -> str:
        lines = [
            f"design: {design_label(self.design)}",
            f"{len(self.trials)} trials ({self.n_simulated} simulated, the rest from the store)",
        ]
        if self.files:
            lines.append(f"wrote {' and '.join(str(path) for path in self.files)}")
        return "\n".join(lines)


def _axis_text(values, what: str) -> str | None:
    """``--range`` / ``--step`` text from text or a mapping of axis values (SI numbers or
    unit strings)."""
    if values is None or isinstance(values, str):
        return values
    if isinstance(values, Mapping):
        return ",".join(
            f"{axis}={value!r}" if isinstance(value, (int, float)) else f"{axis}={value}"
            for axis, value in values.items()
        )
    raise JobError(f"{what}: give text such as 'z=2mm,Rx=5deg' or a mapping of axis values")


@shared_parameters
def sweep(
    task,
    design=None,
    *,
    run=None,
    axes=None,
    ranges=None,
    steps=None,
    out=None,
    store=None,
    overrides=(),
    engine: str | None = None,
    workers: WorkerOptions | None = None,
    progress=None,
) -> SweepResult:
    """Offset the reference grasp along one axis at a time and tabulate the outcome per
    offset; with ``out``, write ``sweep.csv`` and ``plots/sweep.png``.

    Parameters
    ----------
    {task}
    {design}
    {run}
    axes : str or sequence of str, optional
        Axes to sweep, e.g. ``"y,z,Rx"`` or ``["y", "z", "Rx"]``; default the axes the
        task's uncertainty perturbs.
    ranges : str or mapping, optional
        Half-range per axis: ``"3mm"`` (every swept axis of that dimension),
        ``"z=3mm,Rx=10deg"``, or ``{"z": 3e-3, "Rx": "10 deg"}`` (numbers in m or rad).
        Default twice the task's uncertainty bound.
    steps : str or mapping, optional
        Offset step, the same forms as ``ranges``; default a fifth of the range.
    {out}
    store : path, optional
        Store root (a directory or a database file); default the task's output. A sweep
        already in the store is not simulated again.
    overrides : sequence of str
        Task field overrides, e.g. ``["evaluation.hold_time=0.05 s"]``.
    {engine}
    {workers}
    progress : callable, optional
        ``progress(what, done, total)`` as the trials are simulated.

    Returns
    -------
    SweepResult

    Examples
    --------
    >>> import gripopt
    >>> result = gripopt.sweep("tasks/magnet.yaml", axes="z,Rx", ranges="z=2mm,Rx=6deg",
    ...                        steps="1mm,3deg", out="sweep")
    >>> result.tables()["sweep"][0]  # offsets in m or rad
    """
    from gripopt.evidence import sweeps as evidence
    from gripopt.evidence.sweep_sets import sweep_trial_set

    task, builder, chosen = resolve_task_and_design(task, design, run, overrides, engine)
    if axes is not None and not isinstance(axes, str):
        axes = ",".join(axes)
    axes = evidence.sweep_axes(axes or evidence.uncertain_axes(task))
    ranges = evidence.parse_axis_values(_axis_text(ranges, "ranges"), axes, "range")
    steps = evidence.parse_axis_values(_axis_text(steps, "steps"), axes, "step")
    defaults = evidence.default_ranges(
        task.uncertainty.bounds.as_array(), [a for a in axes if a not in ranges]
    )
    ranges = {axis: ranges.get(axis, defaults.get(axis)) for axis in axes}
    steps = {axis: steps.get(axis, ranges[axis] / 5) for axis in axes}
    evidence.check_sweep_size(ranges, steps, 1 + len(task.variants))
    trials = sweep_trial_set(axes, ranges, steps, n_variants=1 + len(task.variants))
    if out is not None:
        check_writable(Path(out))
    outcome, database = simulated_sweep(
        task,
        chosen,
        trials,
        store=store,
        fingers=builder,
        workers=workers,
        progress=progress,
    )
    return with_files_written(SweepResult(task, chosen, outcome, database), out)
