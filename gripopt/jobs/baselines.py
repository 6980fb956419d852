"""``baselines``: the standard finger concepts (flat, cutout, nominal_cut, sms) side by
side on one trial set for every part variant (the SMS paper's Fig. 7 comparison)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.jobs._base import (
    JobResult,
    ProgressCounter,
    check_writable,
    csv_text,
    resolve_task,
    shared_parameters,
    wrote_lines,
)
from gripopt.jobs._store import store_root, with_files_written
from gripopt.jobs._workers import WorkerOptions


def _cutout_design(task, cutout):
    """The cutout design of ``cutout`` (a Design, text, a best.yaml or a mapping)."""
    import dataclasses

    from gripopt.task import Design, parse_design_values

    if cutout is None or isinstance(cutout, Design):
        return cutout
    if isinstance(cutout, Mapping):
        cutout = ",".join(f"{key}={value}" for key, value in cutout.items())
    as_cutout = dataclasses.replace(task, design=Design("cutout", B=task.design.B))
    return parse_design_values(str(cutout), as_cutout, "--cutout")


def _quartile_fields(prefix: str, quartiles) -> dict[str, float]:
    return dict(zip((f"{prefix}_q1", f"{prefix}_median", f"{prefix}_q3"), map(float, quartiles)))


@dataclass(frozen=True, repr=False)
class BaselinesResult(JobResult):
    """The finger concepts on one trial set: per concept and part variant the held
    fraction, the alignment and the rotation errors after closure and after motion."""

    task: Any  # Task
    designs: dict  # concept name -> Design
    rows: tuple  # gripopt.evidence.baselines.BaselineRow, concept by concept
    variant_names: tuple[str, ...]
    n_trials: int  # the trial set's size, all variants
    store: Path
    task_path: str  # the task file as given (the report's re-run line)
    files: tuple[Path, ...] = ()

    @property
    def table(self) -> list[list]:
        """The rows of ``baselines.csv`` (columns
        :data:`~gripopt.evidence.baselines.BASELINE_COLUMNS`, angles as deg text)."""
        from gripopt.evidence.baselines import baseline_table

        return baseline_table(self.rows, self.variant_names)

    def _rotation_data(self):
        from gripopt.report.baselines import rotation_error_data

        return rotation_error_data(self.rows, self.variant_names)

    @property
    def ranking(self) -> list[tuple[str, float]]:
        """Concepts by the mean increase (over the variants) of their median rotation
        error from closure to motion, deg, smallest first."""
        from gripopt.report.baselines import increase_ranking

        return increase_ranking(self._rotation_data())

    def rotation_error_png(self) -> bytes:
        """``plots/rotation_error.png``: rotation error after closure and after motion,
        median and IQR per variant (the SMS paper's Fig. 7)."""
        from gripopt.report import plots
        from gripopt.report.baselines import plot_rotation_error

        return plots.figure_png_bytes(plot_rotation_error(self._rotation_data()))

    def write(self, out) -> list[Path]:
        """Write ``baselines.csv``, ``plots/rotation_error.png`` and ``report.html`` into
        ``out``; returns their paths."""
        from gripopt.evidence.baselines import BASELINE_COLUMNS
        from gripopt.report import html

        out_text = str(out)
        out = check_writable(Path(out))
        table = self.table
        write_text_atomic(out / "baselines.csv", csv_text(BASELINE_COLUMNS, table))
        png = self.rotation_error_png()
        write_bytes_atomic(out / "plots" / "rotation_error.png", png)
        html.write_report(
            {
                "title": f"gripopt — {self.task.name}: finger concepts side by side",
                "summary": [
                    ("task", str(self.task.source)),
                    (
                        "trial set",
                        f"{self.task.uncertainty.generator}, {self.n_trials} trials "
                        f"({len(self.variant_names)} variants)",
                    ),
                ]
                + [(name, f"{d.family} {d.describe()}") for name, d in self.designs.items()],
                "images": [
                    (
                        "Rotation error after closure (solid) and after motion (dashed), "
                        "median and IQR per variant (SMS paper, Fig. 7)",
                        png,
                    )
                ],
                "tables": [
                    ("Concepts × variants", BASELINE_COLUMNS, table),
                    (
                        "Mean increase of the median rotation error, closure → motion",
                        ("concept", "increase (deg)"),
                        [[name, f"{value:.2f}"] for name, value in self.ranking],
                    ),
                ],
                "reproduce": f"gripopt baselines {self.task_path} --out {out_text}",
            },
            out / "report.html",
        )
        return [out / "baselines.csv", out / "plots" / "rotation_error.png", out / "report.html"]

    def tables(self) -> dict[str, list[dict]]:
        """``"baselines"``: per concept and variant the trials, S, A and the rotation
        error quartiles (q1, median, q3) after closure and after motion and the increase
        of the median, rad; ``"increase"``: per concept the mean increase over the
        variants, rad, smallest first."""
        rows = [
            {
                "concept": r.concept,
                "variant": self.variant_names[r.variant],
                "trials": r.n_trials,
                "S": float(r.S),
                "A": float(r.A),
                **_quartile_fields("rotation_close", r.rotation_close),
                **_quartile_fields("rotation_motion", r.rotation_motion),
                "increase": float(r.increase),
            }
            for r in self.rows
        ]
        increase = [
            {"concept": name, "increase": math.radians(value)} for name, value in self.ranking
        ]
        return {"baselines": rows, "increase": increase}

    def summary(self) -> str:
        from gripopt.evidence.baselines import BASELINE_COLUMNS

        lines = [f"{name:12s} {d.family} {d.describe()}" for name, d in self.designs.items()]
        lines.append(" | ".join(BASELINE_COLUMNS))
        lines += [" | ".join(str(c) for c in row) for row in self.table]
        lines.append(
            "increase closure -> motion (deg, mean over variants): "
            + ", ".join(f"{n} {v:.2f}" for n, v in self.ranking)
        )
        return "\n".join([*lines, *wrote_lines(self.files, "report.html")])


@shared_parameters
def baselines(
    task,
    *,
    cutout=None,
    out=None,
    store=None,
    overrides=(),
    engine: str | None = None,
    workers: WorkerOptions | None = None,
    progress=None,
) -> BaselinesResult:
    """Evaluate the flat finger, a cutout, the nominal_cut finger and the SMS finger
    (stage 1's B*, t*) on the same trial set for every part variant; with ``out``,
    write ``baselines.csv``, ``plots/rotation_error.png`` and ``report.html``.

    The flat and cutout fingers get the width B of the part-shaped ones, so only the
    shape of the contact differs; the sms concept needs the task's SMS settings.

    Parameters
    ----------
    {task}
    cutout : Design, str or mapping, optional
        The cutout to compare: ``"d=1mm,w=2.4mm,..."`` (lengths in mm or m, angles in
        deg or rad), a run's ``best.yaml``, a mapping of values or a cutout Design.
        Default the task's design when it is a cutout, else the cutout paper's optimum
        (d 1 mm, w 2.4 mm, α 90°/110°).
    {out}
    store : path, optional
        Store root (a directory or a database file); default the task's output.
        Evaluations already in the store are not simulated again.
    overrides : sequence of str
        Task field overrides, e.g. ``["evaluation.motion_distance=0 mm"]``.
    {engine, workers, progress}

    Returns
    -------
    BaselinesResult

    Examples
    --------
    >>> import gripopt
    >>> result = gripopt.baselines("tasks/trapezoid_eol.yaml", out="baselines")
    >>> result.ranking  # [(concept, mean increase of the rotation error in deg), ...]
    """
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evidence import baselines as evidence
    from gripopt.search.store import Store
    from gripopt.task import Task

    if out is not None:
        check_writable(Path(out))
    task_path = str(task.source) if isinstance(task, Task) else str(task)
    task = resolve_task(task, overrides, engine)
    chosen = _cutout_design(task, cutout)
    names = evidence.variant_names(task)
    with (
        (workers or WorkerOptions()).executor() as executor,
        Store(store_root(store, task)) as opened,
    ):
        evaluator = Evaluator(task, executor)
        designs = evidence.baseline_designs(task, evaluator, chosen)
        counter = ProgressCounter(progress, "trials", evaluator.trial_count(len(designs)))
        rows = evidence.run_baselines(task, evaluator, opened, designs, counter.update)
    result = BaselinesResult(
        task, designs, tuple(rows), names, len(evaluator.trials), opened.path, task_path
    )
    return with_files_written(result, out)
