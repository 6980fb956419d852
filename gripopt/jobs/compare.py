"""``compare``: simulated outcomes beside real grasp trials at the same offsets (the
cutout paper's §4, Figs. 6–7, with the agreement per axis)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.jobs._base import (
    JobResult,
    check_writable,
    forwarded,
    resolve_task_and_design,
    shared_parameters,
    wrote_lines,
)
from gripopt.jobs._store import with_files_written
from gripopt.jobs._workers import WorkerOptions
from gripopt.jobs.sweep import design_label, simulated_sweep, sweep_rows


def agreement_dicts(agreement: dict) -> list[dict]:
    """Per axis: the 50 % crossings (m or rad; NaN where none), the majority agreement,
    Cohen's κ and the number of matched offsets."""
    rows = []
    for axis, a in agreement.items():
        row: dict[str, Any] = {"axis": axis}
        for name, pair in (
            ("real_crossing", a.real_crossings),
            ("simulated_crossing", a.simulated_crossings),
            ("crossing_difference", a.crossing_difference),
        ):
            row[f"{name}_minus"], row[f"{name}_plus"] = (float(v) for v in pair)
        row["majority_agreement"] = float(a.majority_agreement)
        row["kappa"] = float(a.kappa)
        row["offsets"] = len(a.offsets)
        rows.append(row)
    return rows


@dataclass(frozen=True, repr=False)
class ComparisonResult(JobResult):
    """A design's simulated sweep beside the real trials at the same offsets, with the
    agreement per axis."""

    task: Any  # Task
    design: Any  # Design
    real: Any  # gripopt.evidence.real_trials.RealTrials
    outcome: Any  # gripopt.evidence.sweeps.SweepOutcome
    agreement: dict  # axis -> gripopt.evidence.agreement.AxisAgreement
    store: Path
    task_path: str  # the task file as given (the report's re-run line)
    files: tuple[Path, ...] = ()

    trials = forwarded(
        "outcome.trials",
        "The simulated trial set (:class:`~gripopt.evidence.sweep_sets.SweepTrialSet`).",
    )

    table = forwarded(
        "outcome.table", "The simulated outcome fractions per axis and offset (m or rad)."
    )

    @property
    def real_table(self):
        """The real outcome fractions per axis and offset (m or rad)."""
        return self.real.table()

    n_simulated = forwarded(
        "outcome.n_simulated", "Trials simulated now (0 when the store had them)."
    )

    def raw_png(self) -> bytes:
        """``plots/raw.png``: raw outcomes, real above and simulated below (Fig. 6)."""
        from gripopt.report import plots, sweeps

        data = sweeps.raw_comparison_data(self.real_table, self.table)
        return plots.figure_png_bytes(sweeps.plot_raw_comparison(data))

    def filtered_png(self) -> bytes:
        """``plots/filtered.png``: success probability after the median filter (Fig. 7)."""
        from gripopt.report import plots, sweeps

        data = sweeps.filtered_comparison_data(self.real_table, self.table)
        return plots.figure_png_bytes(sweeps.plot_filtered_comparison(data))

    def write(self, out) -> list[Path]:
        """Write ``plots/raw.png``, ``plots/filtered.png``, ``sweep.csv`` (the simulated
        sweep) and ``report.html`` into ``out``; returns their paths."""
        from gripopt.evidence import sweeps as evidence
        from gripopt.report import html

        out_text = str(out)
        out = check_writable(Path(out))
        raw, filtered = self.raw_png(), self.filtered_png()
        write_bytes_atomic(out / "plots" / "raw.png", raw)
        write_bytes_atomic(out / "plots" / "filtered.png", filtered)
        write_text_atomic(out / "sweep.csv", evidence.sweep_csv(self.table))
        html.write_report(
            {
                "title": f"gripopt — {self.task.name}: simulation beside real trials",
                "summary": [
                    ("task", str(self.task.source)),
                    ("design", design_label(self.design)),
                    ("real trials", f"{self.real.path} ({len(self.real)} grasps)"),
                    (
                        "simulated trials",
                        f"{len(self.trials)} ({self.n_simulated} simulated now)",
                    ),
                ],
                "images": [
                    ("Raw outcomes: real (top) and simulated (bottom), cutout paper Fig. 6", raw),
                    (
                        "Success probability after the median filter, cutout paper Fig. 7",
                        filtered,
                    ),
                ],
                "tables": [
                    (
                        "Agreement per axis",
                        evidence.AGREEMENT_COLUMNS,
                        evidence.agreement_rows(self.agreement),
                    )
                ],
                "reproduce": f"gripopt compare {self.task_path} --real {self.real.path} "
                f"--out {out_text}",
            },
            out / "report.html",
        )
        return [
            out / "plots" / "raw.png",
            out / "plots" / "filtered.png",
            out / "sweep.csv",
            out / "report.html",
        ]

    def tables(self) -> dict[str, list[dict]]:
        """``"agreement"``: per axis the real and simulated 50 % crossings on the negative
        and positive side and their difference (m or rad), the majority agreement,
        Cohen's κ and the matched offsets; ``"sweep"``: the simulated outcome fractions
        per axis and offset; ``"real"``: the real ones."""
        return {
            "agreement": agreement_dicts(self.agreement),
            "sweep": sweep_rows(self.table),
            "real": sweep_rows(self.real_table),
        }

    def summary(self) -> str:
        lines = ["axis  majority agreement  kappa"]
        for axis, a in self.agreement.items():
            lines.append(f"{axis:<5} {a.majority_agreement:18.3f}  {a.kappa:.3f}")
        return "\n".join([*lines, *wrote_lines(self.files, "report.html")])


@shared_parameters
def compare(
    task,
    real,
    design=None,
    *,
    run=None,
    out=None,
    store=None,
    overrides=(),
    engine: str | None = None,
    workers: WorkerOptions | None = None,
    progress=None,
) -> ComparisonResult:
    """Simulate the offsets of real grasp trials (or take them from the store) and
    measure how well simulation and reality agree, axis by axis; with ``out``, write
    ``plots/raw.png``, ``plots/filtered.png``, ``sweep.csv`` and ``report.html``.

    Parameters
    ----------
    {task}
    real : path or RealTrials
        The CSV of real trials (``docs/real_trials.md``: one grasp a row, with its axis,
        offset in mm or deg and outcome), or the trials read by
        :func:`~gripopt.evidence.real_trials.read_real_trials`.
    {design}
    {run}
    {out}
    store : path, optional
        Store root (a directory or a database file); default the task's output. A sweep
        at the same offsets already in the store (from ``sweep`` or an earlier
        ``compare``) is not simulated again.
    overrides : sequence of str
        Task field overrides, e.g. ``["finger.d=5 mm"]``.
    {engine, workers, progress}

    Returns
    -------
    ComparisonResult

    Examples
    --------
    >>> import gripopt
    >>> result = gripopt.compare("tasks/magnet.yaml", "tasks/magnet_real_trials_example.csv",
    ...                          design="d=5mm,w=0mm", out="compare")
    >>> result.agreement["y"].kappa  # Cohen's κ of the majority outcomes on y
    """
    from gripopt.evidence.agreement import agreement
    from gripopt.evidence.real_trials import RealTrials, read_real_trials
    from gripopt.evidence.sweep_sets import sweep_trial_set_from_offsets
    from gripopt.task import Task

    trials_real = real if isinstance(real, RealTrials) else read_real_trials(real)
    if out is not None:
        check_writable(Path(out))
    task_path = str(task.source) if isinstance(task, Task) else str(task)
    task, builder, chosen = resolve_task_and_design(task, design, run, overrides, engine)
    trials = sweep_trial_set_from_offsets(trials_real.offsets_by_axis())
    outcome, database = simulated_sweep(
        task,
        chosen,
        trials,
        store=store,
        fingers=builder,
        workers=workers,
        progress=progress,
    )
    agreement = agreement(trials_real, outcome.table)
    result = ComparisonResult(task, chosen, trials_real, outcome, agreement, database, task_path)
    return with_files_written(result, out)
