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
    make_executor,
    resolve_task,
)

__all__ = ["CrosscheckResult", "crosscheck"]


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

    @property
    def designs(self):
        """Per design a :class:`~gripopt.evidence.crosscheck.DesignCrosscheck`."""
        return self.crosscheck.designs

    @property
    def slice(self):
        """The :class:`~gripopt.evidence.crosscheck.SliceCrosscheck`, or None."""
        return self.crosscheck.slice

    @property
    def total_agreement(self) -> float:
        """Fraction of all trials with the same outcome on both engines."""
        return self.crosscheck.total_agreement

    def document(self) -> dict:
        """Every figure (``--json``)."""
        return self.crosscheck.document()

    def _rows(self) -> list[list[str]]:
        from gripopt.evidence.crosscheck import ENGINE_PAIR

        rows = []
        for item in self.designs:
            a, b = (item.evaluations[engine] for engine in ENGINE_PAIR)
            rows.append([f"{item.design.family} {item.design.describe()}",
                         int(item.confusion.sum()), f"{item.agreement:.3f}",
                         f"{item.kappa:.3f}", f"{item.held_agreement:.3f}",
                         f"{item.position_difference[0] * 1e3:.3f} / "
                         f"{item.position_difference[1] * 1e3:.3f}",
                         f"{math.degrees(item.rotation_difference[0]):.2f} / "
                         f"{math.degrees(item.rotation_difference[1]):.2f}",
                         f"{a.objective:.3f}", f"{b.objective:.3f}"])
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
                f"{math.degrees(item.rotation_difference[1]):.2f} deg")
            lines.append("  index    pybullet   mujoco")
            for key in (*a.indices, "f"):
                va = a.objective if key == "f" else a.indices[key]
                vb = b.objective if key == "f" else b.indices[key]
                lines.append(f"  {key:6s} {va:9.3f} {vb:9.3f}")
        result = self.crosscheck
        lines.append(f"all designs: agreement {result.total_agreement:.3f}, held-or-lost "
                     f"agreement {result.total_held_agreement:.3f}; MuJoCo's wall time per "
                     f"trial {result.cost_ratio:.2f}x pybullet's")
        if self.slice is not None:
            s = self.slice
            unit, factor, rho = self._slice_display()
            lines.append(f"slice {s.variable}: Spearman {rho}; best "
                         + ", ".join(f"{e} {v / factor:g} {unit}" for e, v in s.best.items())
                         + (" (same grid point)" if s.same_choice
                            else " (different grid points)"))
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        from gripopt.evidence.crosscheck import ENGINE_PAIR

        designs = []
        for item in self.designs:
            row = {"design": f"{item.design.family} {item.design.describe()}",
                   "trials": int(item.confusion.sum()), "agreement": item.agreement,
                   "kappa": item.kappa, "held_agreement": item.held_agreement,
                   "position_difference_median_m": item.position_difference[0],
                   "position_difference_p95_m": item.position_difference[1],
                   "rotation_difference_median_rad": item.rotation_difference[0],
                   "rotation_difference_p95_rad": item.rotation_difference[1]}
            for engine in ENGINE_PAIR:
                row[f"f_{engine}"] = item.evaluations[engine].objective
            designs.append(row)
        tables = {"designs": designs}
        if self.slice is not None:
            s = self.slice
            tables["slice"] = [{s.variable: float(v),
                                **{engine: float(s.objective[engine][i])
                                   for engine in ENGINE_PAIR}}
                               for i, v in enumerate(s.values)]
        return tables

    def report(self) -> tuple[list[tuple[str, bytes]], dict]:
        """The report's pictures (title, PNG bytes) and its document for
        :func:`gripopt.report.html.write_report`."""
        from gripopt.evaluation.quality import TRIAL_STATUSES
        from gripopt.evidence.crosscheck import ENGINE_PAIR
        from gripopt.report import crosscheck_plots, plots

        result, task = self.crosscheck, self.task
        titles = [f"{d.design.describe()}\nagree {d.agreement:.2f}, kappa {d.kappa:.2f}"
                  for d in result.designs]
        images = [("Outcomes: pybullet (rows) against MuJoCo (columns)", plots.figure_png_bytes(
            crosscheck_plots.plot_confusion([d.confusion for d in result.designs], titles,
                                            TRIAL_STATUSES)))]
        tables = [("Per design", ["design", "trials", "agreement", "kappa",
                                  "held-or-lost agreement", "pose diff median / p95 (mm)",
                                  "rotation diff median / p95 (deg)", "f pybullet",
                                  "f mujoco"], self._rows())]
        if result.slice is not None:
            s = result.slice
            unit, factor, rho = self._slice_display()
            images.append((f"Objective along the {s.variable} slice (Spearman {rho})",
                           plots.figure_png_bytes(crosscheck_plots.plot_slice(
                               s.values, s.objective, s.variable, unit, 1 / factor))))
            tables.append((f"Slice of {s.variable}", [f"{s.variable} ({unit})", *ENGINE_PAIR],
                           [[f"{v / factor:g}",
                             *(f"{s.objective[e][i]:.3f}" for e in ENGINE_PAIR)]
                            for i, v in enumerate(s.values)]))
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
        from gripopt.common.files import write_text_atomic

        path = Path(path)
        write_text_atomic(path, json_module.dumps(self.document(), indent=1) + "\n")
        return path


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
    jobs: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
) -> CrosscheckResult:
    """Evaluate designs on pybullet and on MuJoCo with one trial set and compare the
    verdicts: per design the confusion matrix of the outcomes, agreement and Cohen's κ,
    the final-pose and rotation differences, every index and f of both engines.

    Parameters
    ----------
    task : Task or path
        The task, or its YAML file.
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
    jobs : int, optional
        Worker processes (default all cores).
    backend : {"loky", "dask"}
        Where the workers run.
    scheduler : str, optional
        ``"tcp://HOST:8786"`` for the Dask backend.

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
    from gripopt.evidence.crosscheck import crosscheck as crosscheck_engines
    from gripopt.task import Design, parse_design_values

    source = task
    task = resolve_task(task, overrides)
    if trials is not None and trials < 1:
        raise JobError(f"--trials must be at least 1; got {trials}")
    if designs is None:
        given = []
    elif isinstance(designs, (str, Path, Design, Mapping)):
        given = [designs]
    else:
        given = list(designs)
    texts = [_design_text(d) for d in given]
    chosen = [d if isinstance(d, Design) else parse_design_values(text, task)
              for d, text in zip(given, texts)]
    if not chosen and not concepts:
        chosen = [task.design]
    if out is not None:
        check_writable(Path(out))
    with make_executor(jobs, backend, scheduler) as executor:
        try:
            numbers = crosscheck_engines(task, chosen, executor, n_trials=trials,
                                         slice_variable=slice, with_concepts=concepts)
        except ValueError as error:
            raise JobError(str(error)) from None
    command = _command(source, task, overrides, texts, concepts, trials, slice, out)
    result = CrosscheckResult(task, numbers, command)
    files = []
    if out is not None:
        files += result.write(out)
    if json is not None:
        files.append(result.write_json(json))
    return replace(result, files=tuple(files)) if files else result


def _command(source, task, overrides, designs, concepts, trials, slice_variable, out) -> str:
    """The command line that reproduces this crosscheck."""
    from gripopt.task import Task

    path = task.source if isinstance(source, Task) else source
    parts = ["gripopt crosscheck", str(path), *(f"--set {o}" for o in overrides)]
    parts += [f"--design {d}" for d in designs]
    if concepts:
        parts.append("--concepts")
    if trials is not None:
        parts.append(f"--trials {trials}")
    if slice_variable is not None:
        parts.append(f"--slice {slice_variable}")
    return " ".join([*parts, f"--out {out if out is not None else 'OUT'}"])
