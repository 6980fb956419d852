"""``crosscheck``: the second engine's verdict on the same trials, and its report.

The numbers come from :func:`gripopt.evidence.crosscheck.crosscheck`; this job resolves
the designs, runs it on the workers, and writes ``report.html`` with its plots (and the
figures as JSON).
"""

from __future__ import annotations

import json as json_module
import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from gripopt.jobs._base import (
    JobError,
    JobResult,
    check_writable,
    forwarded,
    resolve_task,
    shared_parameters,
)
from gripopt.jobs._workers import WorkerOptions

__all__ = ["CrosscheckResult", "CrosscheckTotal", "crosscheck", "crosscheck_tasks"]


def _design_text(design) -> str:
    """A design as ``--design`` takes it (text as given; a Design by its values)."""
    from gripopt.task import Design

    if isinstance(design, Design):
        return design.describe().replace(", ", ",")
    if isinstance(design, Mapping):
        return ",".join(f"{key}={value}" for key, value in design.items())
    return str(design)


@dataclass(frozen=True, repr=False)
class CrosscheckResult(JobResult):
    """Designs evaluated on pybullet and MuJoCo with one trial set, side by side."""

    task: Any  # Task
    crosscheck: Any  # gripopt.evidence.crosscheck.Crosscheck: per design and the slice
    command: str  # the command line that reproduces this crosscheck
    files: tuple[Path, ...] = ()

    designs = forwarded(
        "crosscheck.designs", "Per design a :class:`~gripopt.evidence.crosscheck.DesignCrosscheck`."
    )

    slice = forwarded(
        "crosscheck.slice", "The :class:`~gripopt.evidence.crosscheck.SliceCrosscheck`, or None."
    )

    total_agreement = forwarded(
        "crosscheck.total_agreement",
        "Fraction of all trials with the same outcome on both engines.",
    )

    def document(self) -> dict:
        """Every figure (``--json``)."""
        return self.crosscheck.document()

    def _rows(self) -> list[list[str]]:
        from gripopt.evidence.crosscheck import ENGINE_PAIR

        rows = []
        for item in self.designs:
            a, b = (item.evaluations[engine] for engine in ENGINE_PAIR)
            rows.append(
                [
                    f"{item.design.family} {item.design.describe()}",
                    int(item.confusion.sum()),
                    f"{item.agreement:.3f}",
                    f"{item.kappa:.3f}",
                    f"{item.held_agreement:.3f}",
                    f"{item.position_difference[0] * 1e3:.3f} / "
                    f"{item.position_difference[1] * 1e3:.3f}",
                    f"{math.degrees(item.rotation_difference[0]):.2f} / "
                    f"{math.degrees(item.rotation_difference[1]):.2f}",
                    f"{a.objective:.3f}",
                    f"{b.objective:.3f}",
                ]
            )
        return rows

    def _slice_display(self):
        """(unit, factor, rho text) of the slice, for the summary and the report."""
        from gripopt.report import plots
        from gripopt.task import DESIGN_VARIABLES

        s = self.slice
        unit, factor = plots.display_unit(DESIGN_VARIABLES[s.variable].dimension)
        rho = "n/a" if s.spearman != s.spearman else f"{s.spearman:.3f}"
        return unit, factor, rho

    def summary(self) -> str:
        from gripopt.evidence.crosscheck import ENGINE_PAIR

        lines = []
        for item in self.designs:
            a, b = (item.evaluations[engine] for engine in ENGINE_PAIR)
            lines.append(f"design: {item.design.family} {item.design.describe()}")
            lines.append(
                f"  trials {int(item.confusion.sum())}: agreement {item.agreement:.3f}, "
                f"kappa {item.kappa:.3f}, held-or-lost agreement {item.held_agreement:.3f}; "
                f"final pose difference median "
                f"{item.position_difference[0] * 1e3:.3f} mm, p95 "
                f"{item.position_difference[1] * 1e3:.3f} mm; rotation median "
                f"{math.degrees(item.rotation_difference[0]):.2f} deg, p95 "
                f"{math.degrees(item.rotation_difference[1]):.2f} deg"
            )
            lines.append("  index    pybullet   mujoco")
            for key in (*a.indices, "f"):
                va = a.objective if key == "f" else a.indices[key]
                vb = b.objective if key == "f" else b.indices[key]
                lines.append(f"  {key:6s} {va:9.3f} {vb:9.3f}")
        result = self.crosscheck
        lines.append(
            f"all designs: agreement {result.total_agreement:.3f}, held-or-lost "
            f"agreement {result.total_held_agreement:.3f}; MuJoCo's wall time per "
            f"trial {result.cost_ratio:.2f}x pybullet's"
        )
        if self.slice is not None:
            s = self.slice
            unit, factor, rho = self._slice_display()
            lines.append(
                f"slice {s.variable}: Spearman {rho}; best "
                + ", ".join(f"{e} {v / factor:g} {unit}" for e, v in s.best.items())
                + (" (same grid point)" if s.same_choice else " (different grid points)")
            )
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        from gripopt.evidence.crosscheck import ENGINE_PAIR

        designs = []
        for item in self.designs:
            row = {
                "design": f"{item.design.family} {item.design.describe()}",
                "trials": int(item.confusion.sum()),
                "agreement": item.agreement,
                "kappa": item.kappa,
                "held_agreement": item.held_agreement,
                "position_difference_median_m": item.position_difference[0],
                "position_difference_p95_m": item.position_difference[1],
                "rotation_difference_median_rad": item.rotation_difference[0],
                "rotation_difference_p95_rad": item.rotation_difference[1],
            }
            for engine in ENGINE_PAIR:
                row[f"f_{engine}"] = item.evaluations[engine].objective
            designs.append(row)
        tables = {"designs": designs}
        if self.slice is not None:
            s = self.slice
            tables["slice"] = [
                {
                    s.variable: float(v),
                    **{engine: float(s.objective[engine][i]) for engine in ENGINE_PAIR},
                }
                for i, v in enumerate(s.values)
            ]
        return tables

    def report(self) -> tuple[list[tuple[str, bytes]], dict]:
        """The report's pictures (title, PNG bytes) and its document for
        :func:`gripopt.report.html.write_report`."""
        from gripopt.evaluation.quality import TRIAL_STATUSES
        from gripopt.evidence.crosscheck import ENGINE_PAIR
        from gripopt.report import crosscheck_plots, plots

        result, task = self.crosscheck, self.task
        titles = [
            f"{d.design.describe()}\nagree {d.agreement:.2f}, kappa {d.kappa:.2f}"
            for d in result.designs
        ]
        images = [
            (
                "Outcomes: pybullet (rows) against MuJoCo (columns)",
                plots.figure_png_bytes(
                    crosscheck_plots.plot_confusion(
                        [d.confusion for d in result.designs], titles, TRIAL_STATUSES
                    )
                ),
            )
        ]
        tables = [
            (
                "Per design",
                [
                    "design",
                    "trials",
                    "agreement",
                    "kappa",
                    "held-or-lost agreement",
                    "pose diff median / p95 (mm)",
                    "rotation diff median / p95 (deg)",
                    "f pybullet",
                    "f mujoco",
                ],
                self._rows(),
            )
        ]
        if result.slice is not None:
            s = result.slice
            unit, factor, rho = self._slice_display()
            images.append(
                (
                    f"Objective along the {s.variable} slice (Spearman {rho})",
                    plots.figure_png_bytes(
                        crosscheck_plots.plot_slice(
                            s.values, s.objective, s.variable, unit, 1 / factor
                        )
                    ),
                )
            )
            tables.append(
                (
                    f"Slice of {s.variable}",
                    [f"{s.variable} ({unit})", *ENGINE_PAIR],
                    [
                        [f"{v / factor:g}", *(f"{s.objective[e][i]:.3f}" for e in ENGINE_PAIR)]
                        for i, v in enumerate(s.values)
                    ],
                )
            )
        document = {
            "title": f"gripopt — {task.name}: pybullet beside MuJoCo",
            "summary": [
                ("task", str(task.source)),
                ("trials per variant", str(result.n_trials)),
                ("agreement (all designs)", f"{result.total_agreement:.3f}"),
                ("held-or-lost agreement (all designs)", f"{result.total_held_agreement:.3f}"),
                ("MuJoCo / pybullet wall time per trial", f"{result.cost_ratio:.2f}"),
            ],
            "images": images,
            "tables": tables,
            "reproduce": self.command,
        }
        return images, document

    def write(self, out) -> list[Path]:
        """Write ``plots/crosscheck_<i>.png`` and ``report.html`` into ``out``; returns
        the paths, the report last."""
        from gripopt.common.files import write_bytes_atomic
        from gripopt.report import html

        out = check_writable(Path(out))
        images, document = self.report()
        paths = []
        for i, (_, png) in enumerate(images):
            path = out / "plots" / f"crosscheck_{i}.png"
            write_bytes_atomic(path, png)
            paths.append(path)
        html.write_report(document, out / "report.html")
        return [*paths, out / "report.html"]

    def write_json(self, path) -> Path:
        """Write every figure as JSON to ``path`` (``--json``)."""
        return _write_json(self.document(), path)


@shared_parameters
def crosscheck(
    task,
    designs=None,
    *,
    concepts: bool = False,
    trials: int | None = None,
    slice: str | None = None,
    out=None,
    json=None,
    overrides=(),
    workers: WorkerOptions | None = None,
) -> CrosscheckResult:
    """Evaluate designs on pybullet and on MuJoCo with one trial set and compare the
    verdicts: per design the confusion matrix of the outcomes, agreement and Cohen's κ,
    the final-pose and rotation differences, every index and f of both engines.

    Parameters
    ----------
    {task}
    designs : str, Design, mapping or a sequence of them, optional
        ``"d=7.5mm,w=0mm"`` (any length unit string; angles "deg" or "rad"), a
        ``best.yaml`` path, a :class:`~gripopt.task.Design` or a mapping of SI values
        (m, rad). Default: the task's design (none with ``concepts``).
    concepts : bool
        Also the finger concepts of ``gripopt baselines`` (flat, cutout, nominal cut, SMS).
    trials : int, optional
        Perturbed trials per variant (default the task's ``evaluation.n_trials``).
    slice : str, optional
        A free design variable ("d", "w", ...): also compare f along its slice through the
        first design (``optimizer.n_points`` grid points between its bounds).
    out : path, optional
        Directory for ``report.html`` and ``plots/``; nothing is written without it.
    json : path, optional
        Also write every figure as JSON (SI: m, rad, s).
    overrides : sequence of str
        Task field overrides, e.g. ``["optimizer.n_points=5"]``.
    {workers}

    Returns
    -------
    CrosscheckResult
        ``result.designs`` per design, ``result.slice`` along the slice.

    Examples
    --------
    >>> import gripopt
    >>> checked = gripopt.crosscheck("tasks/magnet.yaml", "d=7.5mm", trials=20, slice="d",
    ...                              out="crosscheck")
    >>> checked.total_agreement
    """
    resolved = resolve_task(task, overrides)
    if trials is not None and trials < 1:
        raise JobError(f"--trials must be at least 1; got {trials}")
    if out is not None:
        check_writable(Path(out))
    with (workers or WorkerOptions()).executor() as executor:
        result = _crosscheck_task(
            task,
            resolved,
            _designs_given(designs),
            concepts,
            trials,
            slice,
            overrides,
            out,
            executor,
        )
    return _with_files(result, out, json)


def _with_files(result, out, json):
    """``result`` with its report written to ``out`` and its figures to ``json``."""
    files = []
    if out is not None:
        files += result.write(out)
    if json is not None:
        files.append(_write_json(result.document(), json))
    return replace(result, files=tuple(files)) if files else result


def _write_json(document: dict, path) -> Path:
    from gripopt.common.files import write_text_atomic

    path = Path(path)
    write_text_atomic(path, json_module.dumps(document, indent=1) + "\n")
    return path


def _designs_given(designs) -> list:
    """``designs`` as a list (one design, a sequence of them, or None)."""
    from gripopt.task import Design

    if designs is None:
        return []
    if isinstance(designs, (str, Path, Design, Mapping)):
        return [designs]
    return list(designs)


def _crosscheck_task(
    source, task, given, concepts, trials, slice_variable, overrides, out, executor
) -> CrosscheckResult:
    """One task's crosscheck on ``executor`` (``source`` as given, ``task`` resolved)."""
    from gripopt.evidence.crosscheck import crosscheck as crosscheck_engines
    from gripopt.task import Design, parse_design_values

    texts = [_design_text(d) for d in given]
    chosen = [
        d if isinstance(d, Design) else parse_design_values(text, task)
        for d, text in zip(given, texts)
    ]
    if not chosen and not concepts:
        chosen = [task.design]
    try:
        numbers = crosscheck_engines(
            task,
            chosen,
            executor,
            n_trials=trials,
            slice_variable=slice_variable,
            with_concepts=concepts,
        )
    except ValueError as error:
        raise JobError(str(error)) from None
    command = _command(
        [_source_path(source, task)], overrides, texts, concepts, trials, slice_variable, out
    )
    return CrosscheckResult(task, numbers, command)


def _source_path(source, task) -> str:
    """The task file a command line names: the path given, or the Task's own file."""
    from gripopt.task import Task

    return str(task.source if isinstance(source, Task) else source)


@dataclass(frozen=True, repr=False)
class CrosscheckTotal(JobResult):
    """Crosschecks of several tasks and the totals over all their trials: the figures
    docs/crosscheck.md sums (``gripopt crosscheck TASK TASK ...``)."""

    results: tuple[CrosscheckResult, ...]  # one per task, in the order given
    command: str
    files: tuple[Path, ...] = ()

    @property
    def designs(self):
        """Every task's :class:`~gripopt.evidence.crosscheck.DesignCrosscheck` in order."""
        return [item for result in self.results for item in result.designs]

    @property
    def n_agreeing(self) -> int:
        """Trials of every task with the same outcome on both engines."""
        from gripopt.evidence.crosscheck import agreement_of

        return agreement_of(self.designs)[0]

    @property
    def n_trials(self) -> int:
        """Trials of every task (each design's on both engines counted once)."""
        from gripopt.evidence.crosscheck import agreement_of

        return agreement_of(self.designs)[1]

    @property
    def totals(self):
        """The :class:`~gripopt.evidence.crosscheck.Totals` over every task's designs."""
        from gripopt.evidence.crosscheck import Totals

        return Totals(tuple(self.designs))

    total_agreement = forwarded(
        "totals.total_agreement",
        "Fraction of all trials of all tasks with the same outcome on both engines.",
    )
    total_held_agreement = forwarded(
        "totals.total_held_agreement", "Held-or-lost agreement over every trial of every task."
    )
    cost_ratio = forwarded(
        "totals.cost_ratio", "MuJoCo's wall time per trial over pybullet's, all tasks, one run."
    )

    def total_line(self) -> str:
        """The totals as one sentence."""
        from gripopt.evidence.crosscheck import agreement_of

        held = round(self.total_held_agreement * self.n_trials)
        parts = ", ".join(
            f"{r.task.name} {same} of {n}"
            for r in self.results
            for same, n in [agreement_of(r.designs)]
        )
        return (
            f"all tasks ({self.n_trials} trials): agreement {self.total_agreement:.3f} "
            f"({self.n_agreeing} of {self.n_trials}: {parts}), held-or-lost agreement "
            f"{self.total_held_agreement:.3f} ({held} of {self.n_trials}); MuJoCo's wall "
            f"time per trial {self.cost_ratio:.2f}x pybullet's"
        )

    def summary(self) -> str:
        blocks = [f"task: {r.task.name} ({r.task.source})\n{r.summary()}" for r in self.results]
        return "\n".join([*blocks, self.total_line()])

    def tables(self) -> dict[str, list[dict]]:
        """``designs``: every task's designs (as :meth:`CrosscheckResult.tables`, with the
        task); ``tasks``: the agreement per task and over all."""
        from gripopt.evidence.crosscheck import agreement_of, held_agreement_of

        designs, tasks = [], []
        for result in self.results:
            designs += [{"task": result.task.name, **row} for row in result.tables()["designs"]]
            same, n = agreement_of(result.designs)
            tasks.append(
                {
                    "task": result.task.name,
                    "trials": n,
                    "agreeing": same,
                    "agreement": same / max(1, n),
                    "held_agreement": held_agreement_of(result.designs),
                }
            )
        tasks.append(
            {
                "task": "all",
                "trials": self.n_trials,
                "agreeing": self.n_agreeing,
                "agreement": self.total_agreement,
                "held_agreement": self.total_held_agreement,
            }
        )
        return {"designs": designs, "tasks": tasks}

    def document(self) -> dict:
        """Every figure (``--json``): each task's document and the totals."""
        return {
            "tasks": {r.task.name: r.document() for r in self.results},
            "n_trials": self.n_trials,
            "n_agreeing": self.n_agreeing,
            "total_agreement": self.total_agreement,
            "total_held_agreement": self.total_held_agreement,
            "cost_ratio_mujoco_over_pybullet": self.cost_ratio,
        }

    def write(self, out) -> list[Path]:
        """Each task's report into ``out/<task name>/``; returns the paths."""
        out = check_writable(Path(out))
        return [path for r in self.results for path in r.write(out / r.task.name)]

    def write_json(self, path) -> Path:
        """Write every figure as JSON to ``path`` (``--json``)."""
        return _write_json(self.document(), path)


def crosscheck_tasks(
    tasks,
    designs=None,
    *,
    concepts: bool = False,
    trials: int | None = None,
    out=None,
    json=None,
    overrides=(),
    workers: WorkerOptions | None = None,
) -> CrosscheckTotal:
    """:func:`crosscheck` of several tasks, and the agreement over all their trials.

    Each design goes to every task whose finger family takes it (``d=1mm,...`` to the
    cutout tasks; a ``best.yaml`` to the tasks of its family); a design no task takes is
    an error. The overrides apply to every task. Without designs each task is checked on
    its own design, or on its concepts with ``concepts``.

    Parameters
    ----------
    tasks : sequence of Task or path
        Two or more tasks (task names must differ: each report goes to ``out/<name>/``).
    designs, concepts, trials, overrides, workers
        As :func:`crosscheck` (no slice: a slice is of one task).
    out : path, optional
        Directory of the reports, one per task in ``out/<task name>/``.
    json : path, optional
        Every figure of every task and the totals as JSON.

    Returns
    -------
    CrosscheckTotal
        ``result.results`` per task; ``total_agreement``, ``n_agreeing`` of ``n_trials``.

    Examples
    --------
    >>> import gripopt
    >>> total = gripopt.crosscheck_tasks(["tasks/magnet.yaml", "tasks/trapezoid_eol.yaml"],
    ...                                  concepts=True, out="crosscheck")
    >>> total.total_agreement
    """
    from gripopt.task import Design, TaskError, parse_design_values

    resolved = [resolve_task(task, overrides) for task in tasks]
    names = [task.name for task in resolved]
    if len(set(names)) != len(names):
        raise JobError(
            f"crosscheck: the tasks must have different names (their reports go "
            f"to OUT/<name>/); got {', '.join(names)}"
        )
    if trials is not None and trials < 1:
        raise JobError(f"--trials must be at least 1; got {trials}")
    given = _designs_given(designs)
    per_task: list[list] = [[] for _ in resolved]
    for design in given:
        errors = []
        for chosen, task in zip(per_task, resolved):
            try:
                if not isinstance(design, Design):
                    parse_design_values(_design_text(design), task)
                elif design.family != task.design.family:
                    raise TaskError(
                        f"a {design.family} design is not of the task's {task.design.family} family"
                    )
            except TaskError as error:
                errors.append(f"{task.name}: {error}")
                continue
            chosen.append(design)
        if len(errors) == len(resolved):
            raise JobError(
                f"--design {_design_text(design)!r} fits none of the tasks: " + "; ".join(errors)
            )
    if out is not None:
        check_writable(Path(out))
    with (workers or WorkerOptions()).executor() as executor:
        results = tuple(
            _crosscheck_task(
                source,
                task,
                chosen,
                concepts,
                trials,
                None,
                overrides,
                None if out is None else Path(out) / task.name,
                executor,
            )
            for source, task, chosen in zip(tasks, resolved, per_task)
        )
    command = _command(
        [_source_path(s, t) for s, t in zip(tasks, resolved)],
        overrides,
        [_design_text(d) for d in given],
        concepts,
        trials,
        None,
        out,
    )
    return _with_files(CrosscheckTotal(results, command), out, json)


def _command(paths, overrides, designs, concepts, trials, slice_variable, out) -> str:
    """The command line that reproduces a crosscheck of the task files ``paths``."""
    parts = ["gripopt crosscheck", *paths, *(f"--set {o}" for o in overrides)]
    parts += [f"--design {d}" for d in designs]
    if concepts:
        parts.append("--concepts")
    if trials is not None:
        parts.append(f"--trials {trials}")
    if slice_variable is not None:
        parts.append(f"--slice {slice_variable}")
    return " ".join([*parts, f"--out {out if out is not None else 'OUT'}"])
