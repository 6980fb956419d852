"""``evaluate``: one design's trial set, its outcomes and quality indices."""

from __future__ import annotations

import dataclasses
import json as json_module
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.common.units import format_si
from gripopt.jobs._base import (
    JobResult,
    ProgressCounter,
    check_buildable,
    check_trial_options,
    check_writable,
    checked_output_file,
    forwarded,
    resolve_task_and_design,
    shared_parameters,
    warn_limits,
    write_or_rescue,
)
from gripopt.jobs._workers import WorkerOptions

__all__ = ["EvaluationResult", "evaluate", "index_table"]


def index_table(evaluation, weights: dict[str, float]) -> str:
    """The indices of ``evaluation`` with their weights and 95 % intervals, and f."""
    from gripopt.evaluation.quality import INDEX_LABELS

    lines = ["index            value   weight  95% interval"]
    for key, label in INDEX_LABELS.items():
        value = evaluation.indices[key]
        shown = "   n/a" if value != value else f"{value:6.3f}"
        interval = evaluation.intervals.get(key)
        text = f"[{interval[0]:.3f}, {interval[1]:.3f}]" if interval else ""
        lines.append(f"{key} {label:<13} {shown}  {weights[key]:6.3g}  {text}")
    lines.append(f"objective f      {evaluation.objective:6.3f}")
    fractions = evaluation.fractions
    lines.append(
        f"S counts every held grasp: success {fractions['success']:.3f} + "
        f"misaligned {fractions['misaligned']:.3f}"
    )
    return "\n".join(lines)


@dataclass(frozen=True, repr=False)
class EvaluationResult(JobResult):
    """One design evaluated on the task's trial set: the evaluation and how it was run."""

    task: Any  # Task
    evaluation: Any  # Evaluation
    wall_time: float  # s, the simulation of every trial
    n_references: int  # unperturbed reference trials (one per part variant)
    coverage_note: str  # how C was counted, with a warning when it is coarse
    files: tuple[Path, ...] = ()
    variant_rows: tuple = ()  # BaselineRow per part variant, when the task has variants
    variant_names: tuple[str, ...] = ()

    design = forwarded("evaluation.design", "The evaluated :class:`~gripopt.task.Design`.")

    objective = forwarded("evaluation.objective", "The objective f, in [0, 1].", float)

    @property
    def indices(self) -> dict[str, float]:
        """The quality indices S C A W R T V K, each in [0, 1] (R is NaN unless computed)."""
        return dict(self.evaluation.indices)

    def json_text(self) -> str:
        """The document of ``--json`` (every figure and every trial)."""
        return json_module.dumps(self.evaluation.document(), indent=1) + "\n"

    def trials_csv_text(self) -> str:
        """The table of ``--trials-csv``: one row per trial, SI units in the header."""
        from gripopt.evaluation.records import trials_csv

        return trials_csv(
            [r.as_dict() for r in self.evaluation.records], self.evaluation.collision_model
        )

    def write_json(self, path) -> Path:
        """Write the evaluation as JSON to ``path`` (``--json``); when the write fails the
        document is kept in a temporary file and the error says where."""
        path = checked_output_file(path, "--json")
        write_or_rescue(path, self.json_text(), "--json")
        return path

    def write_trials_csv(self, path) -> Path:
        """Write one row per trial to ``path`` (``--trials-csv``), kept as ``write_json``."""
        path = checked_output_file(path, "--trials-csv")
        write_or_rescue(path, self.trials_csv_text(), "--trials-csv")
        return path

    def write(self, out) -> list[Path]:
        """Write ``evaluation.json`` and ``trials.csv`` into the directory ``out``."""
        out = check_writable(Path(out))
        return [self.write_json(out / "evaluation.json"), self.write_trials_csv(out / "trials.csv")]

    def summary(self) -> str:
        evaluation, design = self.evaluation, self.design
        lines = [
            f"design: {design.family} {design.describe()}",
            f"trials: {evaluation.n_trials} perturbed (+{self.n_references} reference), "
            f"seed {evaluation.seed}, {self.wall_time:.1f} s",
            "outcomes: " + ", ".join(f"{k} {v}" for k, v in evaluation.counts.items()),
            f"finger volume: {format_si(evaluation.finger_volume, 'volume')} each",
            index_table(evaluation, self.task.objective.weights.as_dict()),
            self.coverage_note,
            *(f"why f = 0: {reason}" for reason in evaluation.zero_reasons),
            *self._collision_model_lines(),
            *self._variant_lines(),
        ]
        return "\n".join(lines)

    def _collision_model_lines(self) -> list[str]:
        from gripopt.geometry.finger import fallback_description

        fallback = fallback_description(self.evaluation.collision_model)
        if fallback is None:
            return []
        return [
            f"note: collision model {self.evaluation.collision_model}: the fingers "
            f"were simulated on {fallback}, not on their exact pieces"
        ]

    def _variant_lines(self) -> list[str]:
        if not self.variant_rows:
            return []
        width = max(len(name) for name in self.variant_names)
        lines = [
            "per variant: held, A, rotation error after closure -> after motion "
            "(median over held trials)"
        ]
        for row in self.variant_rows:
            held = round(row.S * row.n_trials)
            errors = "—"
            if math.isfinite(row.rotation_close[1]):
                errors = (
                    f"{math.degrees(row.rotation_close[1]):.2f} deg -> "
                    f"{math.degrees(row.rotation_motion[1]):.2f} deg"
                )
            lines.append(
                f"  {self.variant_names[row.variant]:<{width}}  "
                f"{held}/{row.n_trials}  A {row.A:.3f}  {errors}"
            )
        return lines

    def tables(self) -> dict[str, list[dict]]:
        from gripopt.evaluation.quality import INDEX_LABELS
        from gripopt.evaluation.records import trial_rows

        weights = self.task.objective.weights.as_dict()
        indices = []
        for key, label in INDEX_LABELS.items():
            interval = self.evaluation.intervals.get(key)
            indices.append(
                {
                    "index": key,
                    "label": label,
                    "value": self.evaluation.indices[key],
                    "weight": weights[key],
                    "low": interval[0] if interval else None,
                    "high": interval[1] if interval else None,
                }
            )
        trials = trial_rows(
            [r.as_dict() for r in self.evaluation.records], self.evaluation.collision_model
        )
        return {"indices": indices, "trials": trials}


@shared_parameters
def evaluate(
    task,
    design=None,
    *,
    run=None,
    trials: int | None = None,
    seed: int | None = None,
    robustness: bool = False,
    engine: str | None = None,
    overrides=(),
    json=None,
    trials_csv=None,
    workers: WorkerOptions | None = None,
    progress=None,
) -> EvaluationResult:
    """Simulate the task's trial set for one design and compute its quality indices.

    Parameters
    ----------
    {task}
    design : Design, str, mapping or None
        ``"d=1mm,w=2.4mm"`` (lengths in any unit string, angles in "deg" or "rad"), a
        ``best.yaml`` path, a mapping of values (SI: m, rad), ``"best"`` (the latest
        finished run's best) or None (the task's design; stage 1's (B*, t*) for an SMS
        family).
    {run}
    trials : int, optional
        Perturbed trials per part variant (default the task's ``evaluation.n_trials``).
    seed : int, optional
        Seed of the trial set (default the task's ``evaluation.seed``).
    robustness : bool
        Also compute R (a second trial set at larger perturbations).
    {engine}
    overrides : sequence of str
        Task field overrides, e.g. ``["gripper.max_force=5 N"]``.
    json : path, optional
        Also write the evaluation (every figure and trial) as JSON; checked before the work.
    trials_csv : path, optional
        Also write one row per trial (SI units: m, rad); checked before the work.
    {workers}
    progress : callable, optional
        ``progress("trials", done, total)`` as trials finish.

    Returns
    -------
    EvaluationResult
        ``result.evaluation`` holds the indices, f, the outcome counts and every trial.

    Examples
    --------
    >>> import gripopt
    >>> result = gripopt.evaluate("tasks/magnet.yaml", "d=1mm,w=2.4mm,alpha1=90deg",
    ...                           trials=20, json="eval.json")
    >>> result.objective, result.evaluation.counts
    """
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evidence.baselines import baseline_rows, variant_names

    check_trial_options(trials, seed)
    json_path = checked_output_file(json, "--json")
    csv_path = checked_output_file(trials_csv, "--trials-csv")
    task, builder, chosen = resolve_task_and_design(task, design, run, overrides, engine)
    check_buildable(task, builder, chosen)
    start = time.perf_counter()
    with (workers or WorkerOptions()).executor() as executor:
        evaluator = Evaluator(
            task,
            executor,
            n_trials=trials,
            seed=seed,
            with_robustness=robustness,
            fingers=builder,
        )
        warn_limits(evaluator, chosen)
        counter = ProgressCounter(progress, "trials", evaluator.trial_count())
        evaluation = evaluator.evaluate(chosen, progress=counter.update)
    wall = time.perf_counter() - start
    variants = {}
    if task.variants:
        variants = dict(
            variant_rows=tuple(baseline_rows("design", evaluation, evaluator)),
            variant_names=variant_names(task),
        )
    result = EvaluationResult(
        task, evaluation, wall, len(evaluator.parts), evaluator.coverage_note(), **variants
    )
    files = []
    if json_path:
        files.append(result.write_json(json_path))
    if csv_path:
        files.append(result.write_trials_csv(csv_path))
    return dataclasses.replace(result, files=tuple(files))
