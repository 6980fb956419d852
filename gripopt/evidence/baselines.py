"""Baselines: finger concepts side by side on one trial set (flat, cutout, part-shaped).

The numbers only: which designs stand for each concept, and the per-concept, per-variant
rows (held fraction, alignment, rotation error after closure and after the motion).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gripopt.evaluation.evaluator import Evaluator
from gripopt.search.store import Store
from gripopt.task import Design

#: The cutout compared when the task does not define one: the cutout paper's optimum.
PAPER_CUTOUT = {"d": 1e-3, "w": 2.4e-3, "alpha1": math.radians(90), "alpha2": math.radians(110)}


@dataclass(frozen=True)
class BaselineRow:
    """One finger concept on one part variant."""

    concept: str
    variant: int
    n_trials: int
    S: float  # held fraction over valid trials
    A: float  # alignment index of this variant's held trials
    rotation_close: tuple[float, float, float]  # rad: 25 %, median, 75 % over held trials
    rotation_motion: tuple[float, float, float]

    @property
    def increase(self) -> float:
        """Median rotation error after motion minus after closure, rad."""
        return self.rotation_motion[1] - self.rotation_close[1]


def baseline_designs(task, evaluator: Evaluator, cutout: Design | None = None) -> dict[str, Design]:
    """flat, nominal_cut, cutout and sms designs to compare (docs/concepts.md's four families).

    The part-shaped fingers use stage 1's (B*, t*) when the task has SMS settings for a
    feasible selection; flat and cutout fingers use the same width B so only the shape
    of the contact differs.
    """
    from gripopt.part_shaped.stage1 import SMSError

    base = {"B": task.design.B, "t": task.design.t}
    try:
        selection = evaluator.fingers.stage.selection
        base = {"B": selection.B, "t": selection.t}
        has_sms = True
    except SMSError:
        has_sms = False
    designs = {"flat": Design("flat", B=base["B"])}
    if cutout is None:
        if task.design.family == "cutout":
            cutout = task.design
        else:
            cutout = Design("cutout", B=base["B"], **PAPER_CUTOUT)
    designs["cutout"] = cutout
    designs["nominal_cut"] = Design("nominal_cut", B=base["B"], t=base["t"])
    if has_sms:
        designs["sms"] = Design("sms", B=base["B"], t=base["t"])
    return designs


def variant_names(task) -> tuple[str, ...]:
    """Names of the task's part variants, in trial order: "nominal", then the file stems."""
    return ("nominal", *(mesh.path.stem for mesh in task.variants))


def _quartiles(values: Sequence[float]) -> tuple[float, float, float]:
    finite = np.asarray([v for v in values if math.isfinite(v)], float)
    if len(finite) == 0:
        return (math.nan, math.nan, math.nan)
    q = np.percentile(finite, [25, 50, 75])
    return (float(q[0]), float(q[1]), float(q[2]))


def baseline_rows(concept: str, evaluation, evaluator: Evaluator) -> list[BaselineRow]:
    """Per variant: S, A and the rotation errors after closure and after motion."""
    from gripopt.evaluation import quality

    rows = []
    for variant in range(len(evaluator.parts)):
        records = [r for r in evaluation.records if r.variant == variant and not r.is_reference]
        valid = [r for r in records if r.status != "invalid"]
        held = [r for r in valid if r.status in quality.HELD_STATUSES]
        alignment = evaluator.variant_alignment(held)
        rows.append(
            BaselineRow(
                concept=concept,
                variant=variant,
                n_trials=len(records),
                S=len(held) / max(1, len(valid)),
                A=alignment,
                rotation_close=_quartiles([r.rotation_error_close for r in held]),
                rotation_motion=_quartiles([r.rotation_error_motion for r in held]),
            )
        )
    return rows


def run_baselines(
    task,
    evaluator: Evaluator,
    store: Store,
    designs: dict[str, Design],
    progress: Callable[[int], None] | None = None,
) -> list[BaselineRow]:
    """Evaluate every concept on the task's trial set (all variants) and tabulate.

    Evaluations already in the store are not simulated again.
    """
    from gripopt.evaluation.records import Evaluation, TrialRecord

    rows = []
    missing = [
        (name, d) for name, d in designs.items() if store.get_evaluation(evaluator.key(d)) is None
    ]
    fresh = dict(
        zip([n for n, _ in missing], evaluator.evaluate_many([d for _, d in missing], progress))
    )
    for evaluation in fresh.values():
        store.put_evaluation(
            evaluation.key,
            evaluation.document(with_trials=False),
            [r.as_dict() for r in evaluation.records],
        )
    for name, design in designs.items():
        evaluation = fresh.get(name)
        if evaluation is None:  # from the store: rebuild the records the table needs
            key = evaluator.key(design)
            records = tuple(TrialRecord.from_dict(t) for t in store.get_trials(key))
            evaluation = Evaluation.from_document(store.get_evaluation(key), design, records)
        rows.extend(baseline_rows(name, evaluation, evaluator))
    return rows


BASELINE_COLUMNS = (
    "concept",
    "variant",
    "trials",
    "S",
    "A",
    "rotation error after closure, median [IQR] (deg)",
    "after motion, median [IQR] (deg)",
    "increase (deg)",
)


def baseline_table(rows: Sequence[BaselineRow], variant_names: Sequence[str]) -> list[list]:
    def degrees(q):
        if not math.isfinite(q[1]):
            return "—"
        return f"{math.degrees(q[1]):.2f} [{math.degrees(q[0]):.2f}, {math.degrees(q[2]):.2f}]"

    return [
        [
            r.concept,
            variant_names[r.variant],
            r.n_trials,
            round(r.S, 3),
            round(r.A, 3),
            degrees(r.rotation_close),
            degrees(r.rotation_motion),
            "—" if not math.isfinite(r.increase) else f"{math.degrees(r.increase):.2f}",
        ]
        for r in rows
    ]
