"""Evidence an engineer trusts: offset sweeps and simulation beside real trials.

Orchestration only: the numbers come from the sweep sets, outcome tables, real trials,
success filter and agreement modules of :mod:`gripopt.evidence`; the figures
(:mod:`gripopt.report.sweeps`) and the files are made by the jobs :mod:`gripopt.jobs.sweep`
and :mod:`gripopt.jobs.compare`. Simulated sweeps are kept in the store under the content
hash of (physics, object, design, sweep trial set), so ``compare`` re-uses a sweep that
``sweep`` (or an earlier ``compare``) simulated at the same offsets.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import AXES
from gripopt.common.units import UnitError, format_si, quoted, to_si
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evidence.agreement import AxisAgreement
from gripopt.evidence.outcomes import SweepTable, sweep_table
from gripopt.evidence.sweep_sets import SweepTrialSet, axis_dimension
from gripopt.search.store import Store
from gripopt.task import Design, Task, spaced_unit


class EvidenceError(GripoptError, ValueError):
    """Bad sweep or comparison arguments (axes, ranges, steps)."""


@dataclass(frozen=True)
class SweepOutcome:
    """A simulated sweep: its trial set, per-trial statuses and the outcome table."""

    trials: SweepTrialSet
    statuses: tuple[str, ...]
    table: SweepTable
    n_simulated: int  # 0 when the store had it


#: Most trials a sweep may ask for (all axes and variants): hours of work on one core
#: (docs/performance.md gives a trial's cost); a larger sweep is almost always a step typo.
MAX_SWEEP_TRIALS = 100_000


def parse_axis_values(text: str | None, axes: Sequence[str], what: str) -> dict[str, float]:
    """``"2mm"`` (every swept axis of that dimension) or ``"y=2mm,Rx=5deg"`` → SI per axis.

    A value must apply to a swept axis: ``Rx=5deg`` when Rx is not swept, ``z=5deg``
    (an angle for a length axis) or ``5deg`` when no swept axis is an angle are errors,
    never ignored.
    """
    if not text:
        return {}
    values = {}
    for item in (s.strip() for s in text.split(",") if s.strip()):
        name, sep, raw = item.rpartition("=")
        name = name.strip()
        if sep and name not in AXES:
            raise EvidenceError(
                f"--{what}: unknown axis {quoted(name)}; accepted: {', '.join(AXES)}"
            )
        if sep and name not in axes:
            raise EvidenceError(
                f"--{what} {quoted(item)}: {name} is not swept (--axes {','.join(axes)})"
            )
        targets = [name] if sep else list(axes)
        applied = []
        for axis in targets:
            dimension = axis_dimension(axis)
            try:
                value = to_si(spaced_unit(raw.strip()), dimension)
            except UnitError as error:
                if sep:
                    raise EvidenceError(f"--{what} {axis}: {error}") from None
                continue  # an unqualified value applies to the axes of its dimension
            if value <= 0:
                raise EvidenceError(f"--{what} {axis} must be positive; got {quoted(raw.strip())}")
            values[axis] = value
            applied.append(axis)
        if not applied:
            raise EvidenceError(
                f"--{what} {quoted(item)}: applies to no swept axis (--axes {','.join(axes)}: "
                f"lengths such as 2mm for x, y, z; angles such as 5deg for Rx, Ry, Rz)"
            )
    return values


def sweep_trial_count(ranges: dict[str, float], steps: dict[str, float], n_variants: int) -> float:
    """Trials a sweep needs: per variant one reference plus ``2k + 1`` offsets per axis
    (:func:`~gripopt.evidence.sweep_sets.sweep_offsets`); a float, so a huge count
    cannot overflow."""
    per_variant = 1.0 + sum(
        2.0 * math.floor(ranges[axis] / steps[axis] + 1e-9) + 1.0 for axis in ranges
    )
    return n_variants * per_variant


def check_sweep_size(ranges: dict[str, float], steps: dict[str, float], n_variants: int) -> None:
    """Refuse a sweep of more than :data:`MAX_SWEEP_TRIALS` trials, with its count."""
    count = sweep_trial_count(ranges, steps, n_variants)
    if count > MAX_SWEEP_TRIALS:
        shown = f"{count:.3g}" if count >= 1e9 else f"{int(count)}"
        raise EvidenceError(
            f"this sweep needs {shown} trials ({n_variants} variant(s)), more than the "
            f"{MAX_SWEEP_TRIALS} accepted; use a larger --step or a smaller --range"
        )


def uncertain_axes(task: Task) -> str:
    """The axes the task's uncertainty perturbs, as ``--axes`` text (the sweep default)."""
    bounds = task.uncertainty.bounds.as_array()
    axes = [axis for axis, bound in zip(AXES, bounds) if bound > 0]
    if not axes:
        raise EvidenceError(
            f"{task.source}: the task's uncertainty perturbs no axis; give --axes, e.g. "
            "--axes y,z,Rx, and --range"
        )
    return ",".join(axes)


def sweep_axes(text: str) -> list[str]:
    axes = [a.strip() for a in text.split(",") if a.strip()]
    unknown = [a for a in axes if a not in AXES]
    if unknown or not axes:
        raise EvidenceError(
            f"--axes: unknown axis {unknown[0] if unknown else text!r}; accepted: {', '.join(AXES)}"
        )
    repeated = [a for i, a in enumerate(axes) if a in axes[:i]]
    if repeated:
        raise EvidenceError(f"--axes: {repeated[0]} is given twice; give each axis once")
    return axes


def default_ranges(task_bounds: np.ndarray, axes: Sequence[str]) -> dict[str, float]:
    """Twice the task's uncertainty bound per axis (a sweep should reach past it)."""
    ranges = {}
    for axis in axes:
        bound = float(task_bounds[AXES.index(axis)])
        if bound <= 0:
            raise EvidenceError(
                f"--range: the task has no uncertainty bound on {axis}; give one, e.g. "
                f"--range {axis}={'2mm' if axis_dimension(axis) == 'length' else '5deg'}"
            )
        ranges[axis] = 2.0 * bound
    return ranges


def simulate_sweep(
    evaluator: Evaluator,
    store: Store,
    design: Design,
    trials: SweepTrialSet,
    progress: Callable[[int], None] | None = None,
) -> SweepOutcome:
    """Simulate a sweep trial set (or take it from the store) and tabulate its outcomes."""
    key = evaluator.key(design, trials)
    stored = store.get_evaluation(key)
    n_simulated = 0
    if stored is None:
        (scored,) = evaluator.simulate([(design, trials)], progress)
        records = evaluator.records(trials, [result for result, _ in scored])
        document = {
            "kind": "sweep",
            "design": {"family": design.family, **design.values()},
            "n_trials": len(records),
        }
        store.put_evaluation(key, document, [r.as_dict() for r in records])
        statuses = tuple(r.status for r in records)
        n_simulated = len(records)
    else:
        statuses = tuple(t["status"] for t in store.get_trials(key))
    table = sweep_table(trials, list(statuses))
    return SweepOutcome(trials, statuses, table, n_simulated)


def sweep_csv(table: SweepTable) -> str:
    """Per axis and offset: the outcome fractions (offsets in mm or deg, unit column)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        ["axis", "offset", "unit", "success", "misaligned", "failure", "n", "n_invalid"]
    )
    for i, axis in enumerate(table.axes):
        shown = format_si(float(table.offsets[i]), axis_dimension(axis))
        value, unit = shown.split(" ")
        writer.writerow(
            [
                axis,
                value,
                unit,
                repr(float(table.success[i])),
                repr(float(table.misaligned[i])),
                repr(float(table.failure[i])),
                int(table.n[i]),
                int(table.n_invalid[i]),
            ]
        )
    return buffer.getvalue()


def agreement_rows(result: dict[str, AxisAgreement]) -> list[list]:
    rows = []
    for axis, a in result.items():
        dimension = axis_dimension(axis)

        def shown(value: float, dimension: str = dimension) -> str:
            if value is None or not math.isfinite(value):
                return "—"
            return format_si(float(value), dimension)

        rows.append(
            [
                axis,
                f"{shown(a.real_crossings[0])} / {shown(a.real_crossings[1])}",
                f"{shown(a.simulated_crossings[0])} / {shown(a.simulated_crossings[1])}",
                f"{shown(a.crossing_difference[0])} / {shown(a.crossing_difference[1])}",
                a.majority_agreement,
                a.kappa,
                len(a.offsets),
            ]
        )
    return rows


AGREEMENT_COLUMNS = (
    "axis",
    "real 50 % crossing (− / +)",
    "simulated 50 % crossing (− / +)",
    "difference (− / +)",
    "majority agreement",
    "Cohen's κ",
    "offsets",
)
