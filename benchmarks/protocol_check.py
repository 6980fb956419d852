"""Does a change of the trial protocol change the physics? A statistical check.

A grasp is chaotic: a 0.1 µm nudge of a trial's start moves its final pose by ~0.1 mm,
so a protocol change (a setting of the engines, a step saved) is never compared trial
for trial. It is compared as a statistician would: on the same trials, scene by scene,

- each outcome's fraction (success, misaligned, failure, interference, invalid) with
  its Wilson 95 % interval: the two protocols agree when each one's fraction lies
  inside the other's interval. Success and misaligned are decided against each
  variant's reference trial, a single trial with its own chaos, so both protocols'
  trials are classed against today's reference trials (the changed protocol's own
  classes are printed beside, and how far the two references ended apart);
- f, A and the median rotation error after the motion (held trials): the paired
  bootstrap of the difference (changed − today's), the same resamples of the trials
  for both; they agree when its 95 % interval contains 0, or lies within a margin too
  small to matter (:data:`NEGLIGIBLE`: 0.005 of f and of A, 0.05° of rotation).

The scenes: the magnet at three designs (the flat start, the cutout paper's optimum and
an optimum of the auto search on the ridge, :data:`MAGNET_OPTIMUM`), and the trapezoid's
four concepts (flat, cutout, nominal cut, SMS at stage 1's B*, t*) with the motion
sequence on its four variants. The trapezoid's factorial set has 17 poses a variant; the
check draws a Sobol set of the same bounds instead, so that every scene has at least
``--trials`` perturbed trials.

    python benchmarks/protocol_check.py --change evaluation.skip_cruise=false
    python benchmarks/protocol_check.py --change "evaluation.rest_time=20 ms" \
        --both evaluation.engine=mujoco
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation import quality
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.evaluation.worker import alignments, bootstrap_objectives
from gripopt.evidence.baselines import PAPER_CUTOUT, baseline_designs
from gripopt.task import Design, load_task

ROOT = Path(__file__).resolve().parents[1]
MAGNET = ROOT / "tasks" / "magnet.yaml"
TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"
#: The magnet's optimum of the protocol and convergence tables: the auto search's choice
#: from the committed reference of 2026-12-25 09:31 (polyhedral contacts, the first
#: refinement box 0.15 of each span), a design on the ridge that holds the disc in every
#: trial. Kept when the reference moved (the box's 0.2: d 6.22 mm, w 1.17 mm, α
#: 83.4°/43.9°) so that docs/crosscheck.md's convergence table re-runs as it was
#: measured; the tables measured before polyhedral contacts (docs/performance.md's) used
#: the optimum of then, d 5.43588 mm, w 0.99944 mm, 75.8 deg / 54.8 deg.
MAGNET_OPTIMUM = {
    "d": 7.57814e-3,
    "w": 1.26650e-3,
    "alpha1": math.radians(77.3864),
    "alpha2": math.radians(47.4423),
}
#: Perturbed trials per scene, at least (the issue's 200).
N_TRIALS = 200
N_RESAMPLES = 1000
LEVEL = 0.95
STATUSES = ("success", "misaligned", "failure", "interference", "invalid")
#: Differences too small to matter, even where the trials see them: of f and A (both in
#: [0, 1]), and of the median rotation error (degrees; a trial's own chaos moves its
#: final pose by ~0.6°).
NEGLIGIBLE = {"f": 0.005, "A": 0.005, "rotation_error_deg": 0.05}


def scenes(n_trials: int) -> list[tuple[str, Path, list[str], Callable]]:
    """(name, task file, overrides, designs of the task) per scene group."""
    magnet = [f"evaluation.n_trials={n_trials}"]
    per_variant = math.ceil(n_trials / 4)  # the trapezoid's four variants
    trapezoid = [
        "uncertainty.generator=sobol",
        "uncertainty.distribution=uniform",
        f"evaluation.n_trials={per_variant}",
    ]

    def magnet_designs(task, evaluator):
        return {
            "flat start": task.design,
            "paper's cutout": Design("cutout", B=task.design.B, **PAPER_CUTOUT),
            "reference optimum": task.design.with_values(MAGNET_OPTIMUM),
        }

    def trapezoid_designs(task, evaluator):
        return baseline_designs(task, evaluator)

    return [
        ("magnet", MAGNET, magnet, magnet_designs),
        ("trapezoid", TRAPEZOID, trapezoid, trapezoid_designs),
    ]


def _rotation_medians(evaluation, picks: np.ndarray) -> np.ndarray:
    """Median rotation error after the motion (rad) over the held trials of each resample
    (rows of trial positions among the perturbed trials); NaN where none is held."""
    perturbed = [r for r in evaluation.records if not r.is_reference]
    errors = np.array(
        [
            r.rotation_error_motion if r.status in quality.HELD_STATUSES else np.nan
            for r in perturbed
        ]
    )
    chosen = errors[picks]
    with np.errstate(all="ignore"):
        return np.array([np.nanmedian(row) if np.isfinite(row).any() else np.nan for row in chosen])


def _paired(today: np.ndarray, changed: np.ndarray, observed: float, negligible: float) -> dict:
    """The paired bootstrap interval of changed − today; they agree when it contains 0
    (no difference the trials can see) or lies within ±``negligible`` (a difference the
    trials see but too small to matter)."""
    differences = changed - today
    differences = differences[np.isfinite(differences)]
    tail = 50.0 * (1.0 - LEVEL)
    low, high = (
        np.percentile(differences, [tail, 100.0 - tail])
        if len(differences)
        else (math.nan, math.nan)
    )
    return {
        "difference": observed,
        "interval": (float(low), float(high)),
        "agree": bool(low <= 0.0 <= high or -negligible <= low <= high <= negligible),
    }


def _held_status(record, reference, tolerances: tuple[float, float]) -> str:
    """ "success" or "misaligned" of a held trial's final pose against ``reference`` (a
    (7,) final pose), as the evaluator decides it against its own."""
    pose = np.asarray(record.pose_after_motion)
    position_error = float(np.linalg.norm(pose[:3] - reference[:3]))
    angle = rotation_angle_between(pose, reference)
    aligned = position_error <= tolerances[0] and angle <= tolerances[1]
    return "success" if aligned else "misaligned"


def against_references(evaluation, references_from, tolerances) -> tuple[Counter, float]:
    """The perturbed trials' statuses of ``evaluation`` with success and misaligned
    decided against the reference trials of ``references_from`` (the same trial set,
    another protocol) instead of its own, and how far (m) the two protocols' reference
    trials ended apart at most. A variant whose reference ``references_from`` did not
    hold keeps the evaluation's own statuses."""
    own = {r.variant: np.asarray(r.pose_after_motion) for r in evaluation.records if r.is_reference}
    held = quality.HELD_STATUSES
    others = {
        r.variant: np.asarray(r.pose_after_motion)
        for r in references_from.records
        if r.is_reference and r.status in held
    }
    counts: Counter = Counter()
    for record in evaluation.records:
        if record.is_reference:
            continue
        reference = others.get(record.variant)
        status = record.status
        if status in held and reference is not None:
            status = _held_status(record, reference, tolerances)
        counts[status] += 1
    apart = [
        float(np.linalg.norm(own[v][:3] - others[v][:3]))
        for v in others
        if v in own and np.all(np.isfinite(own[v]))
    ]
    return counts, max(apart, default=0.0)


def compare(today, changed, evaluator_today, evaluator_changed, seed: int) -> dict:
    """The agreement of two evaluations of one design on the same trials.

    Success and misaligned are decided against each variant's reference trial, one
    trial whose own chaos moves its final pose like any other's: where the reference
    of one protocol ends 0.5 mm from the other's, most of its variant's trials can
    change class together. So the changed protocol's trials are classed against
    today's reference trials for the comparison (``fractions``), and its own classes
    are kept beside them (``own_fraction``).
    """
    n = today.n_trials
    e = evaluator_today.task.evaluation
    paired, references_apart = against_references(
        changed, today, (e.position_tolerance, e.angle_tolerance)
    )
    outcomes = {}
    for status in STATUSES:
        counts = [today.counts.get(status, 0), paired.get(status, 0)]
        intervals = [quality.wilson_interval(c, n) for c in counts]
        fractions = [c / n for c in counts]
        agree = (
            intervals[0][0] <= fractions[1] <= intervals[0][1]
            and intervals[1][0] <= fractions[0] <= intervals[1][1]
        )
        outcomes[status] = {
            "fractions": fractions,
            "intervals": intervals,
            "agree": agree,
            "own_fraction": changed.counts.get(status, 0) / n,
        }
    inputs = [evaluator_today.bootstrap_inputs(today), evaluator_changed.bootstrap_inputs(changed)]
    # f: the evaluator's own resamples, the same for both (they share the trial set)
    f = _paired(
        bootstrap_objectives(inputs[0], N_RESAMPLES),
        bootstrap_objectives(inputs[1], N_RESAMPLES),
        changed.objective - today.objective,
        NEGLIGIBLE["f"],
    )
    rng = np.random.default_rng(seed)
    by_variant = [np.flatnonzero(inputs[0].variants == v) for v in range(inputs[0].n_parts)]
    picks = np.array(
        [
            np.concatenate([rng.choice(g, len(g)) for g in by_variant if len(g)])
            for _ in range(N_RESAMPLES)
        ]
    )
    everything = np.arange(len(inputs[0].variants))[None]
    alignment = _paired(
        alignments(inputs[0], picks),
        alignments(inputs[1], picks),
        float(alignments(inputs[1], everything)[0] - alignments(inputs[0], everything)[0]),
        NEGLIGIBLE["A"],
    )
    medians = [_rotation_medians(e, picks) for e in (today, changed)]
    rotation = _paired(
        np.degrees(medians[0]),
        np.degrees(medians[1]),
        float(
            np.degrees(
                _rotation_medians(changed, everything)[0] - _rotation_medians(today, everything)[0]
            )
        ),
        NEGLIGIBLE["rotation_error_deg"],
    )
    return {
        "n_trials": n,
        "outcomes": outcomes,
        "references_apart": references_apart,
        "f": f,
        "A": alignment,
        "rotation_error_deg": rotation,
        "f_today": today.objective,
        "f_changed": changed.objective,
        "trial_ms_today": 1e3 * float(np.mean([r.wall_time for r in today.records])),
        "trial_ms_changed": 1e3 * float(np.mean([r.wall_time for r in changed.records])),
    }


def measure(
    change: Sequence[str],
    n_trials: int = N_TRIALS,
    n_jobs: int = 2,
    groups: Sequence[str] = ("magnet", "trapezoid"),
    log: Callable[[str], None] | None = None,
    both: Sequence[str] = (),
) -> list[dict]:
    """One row per scene: today's protocol against the one with ``change`` (task field
    overrides) on the same trials; ``both`` are overrides of both protocols (another
    engine: ``evaluation.engine=mujoco``)."""
    log = log or (lambda line: None)
    rows = []
    with Executor(n_jobs=n_jobs) as executor:
        for group, path, overrides, designs_of in scenes(n_trials):
            if group not in groups:
                continue
            task = load_task(path, [*overrides, *both])
            evaluator = Evaluator(task, executor)
            changed_task = load_task(path, [*overrides, *both, *change])
            changed = Evaluator(changed_task, executor)
            designs = designs_of(task, evaluator)
            start = time.perf_counter()
            before = evaluator.evaluate_many(list(designs.values()))
            after = changed.evaluate_many(list(designs.values()))
            log(
                f"{group}: {len(designs)} designs on both protocols, "
                f"{time.perf_counter() - start:.0f} s"
            )
            for seed, (name, today, other) in enumerate(zip(designs, before, after)):
                row = compare(today, other, evaluator, changed, seed)
                rows.append({"scene": f"{group}: {name}", **row})
    return rows


def _interval(entry: dict, scale: float = 1.0, digits: int = 4) -> str:
    low, high = (v * scale for v in entry["interval"])
    mark = "" if entry["agree"] else " **differs**"
    return (
        f"{entry['difference'] * scale:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]{mark}"
    )


def markdown_tables(rows: Sequence[dict], change: Sequence[str], both: Sequence[str] = ()) -> str:
    """The outcomes table and the paired-differences table (``both``: the overrides of
    both protocols, named in the headings)."""
    what = ", ".join(change) + (f" (both protocols with {', '.join(both)})" if both else "")
    lines = [
        f"Outcome fractions, today's protocol → with {what} (Wilson 95 % intervals; "
        "the changed protocol's trials classed against today's reference trials, and "
        "against its own where that differs):",
        "",
        "| scene | trials | " + " | ".join(STATUSES) + " | references apart (mm) |",
        "|---|---:|" + "---|" * len(STATUSES) + "---:|",
    ]
    for row in rows:
        cells = []
        for status in STATUSES:
            entry = row["outcomes"][status]
            (a, b), ((la, ha), (lb, hb)) = entry["fractions"], entry["intervals"]
            if a == b == 0:
                cells.append("0")
                continue
            mark = "" if entry["agree"] else " **differs**"
            own = entry["own_fraction"]
            own_text = f" (own references {own:.2f})" if f"{own:.2f}" != f"{b:.2f}" else ""
            cells.append(
                f"{a:.2f} [{la:.2f}, {ha:.2f}] → {b:.2f} [{lb:.2f}, {hb:.2f}]{own_text}{mark}"
            )
        apart = f"{1e3 * row['references_apart']:.3f}"
        lines.append(
            f"| {row['scene']} | {row['n_trials']} | " + " | ".join(cells) + f" | {apart} |"
        )
    lines += [
        "",
        f"Paired differences, with {what} − today's (95 % bootstrap intervals "
        f"over the same resamples of the trials):",
        "",
        "| scene | f today | Δf | ΔA | Δ median rotation error after motion (°) "
        "| wall time per trial, today → changed |",
        "|---|---:|---|---|---|---|",
    ]
    for row in rows:
        lines.append(
            f"| {row['scene']} | {row['f_today']:.3f} | {_interval(row['f'])} | "
            f"{_interval(row['A'])} | {_interval(row['rotation_error_deg'], digits=3)} | "
            f"{row['trial_ms_today']:.0f} → {row['trial_ms_changed']:.0f} ms |"
        )
    agree = sum(
        all(e["agree"] for e in row["outcomes"].values())
        and row["f"]["agree"]
        and row["A"]["agree"]
        and row["rotation_error_deg"]["agree"]
        for row in rows
    )
    lines += ["", f"{agree} of {len(rows)} scenes agree on every measure."]
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--change",
        action="append",
        required=True,
        metavar="FIELD=VALUE",
        help="the protocol change, a task field override (repeatable)",
    )
    parser.add_argument(
        "--trials", type=int, default=N_TRIALS, help="perturbed trials per scene, at least"
    )
    parser.add_argument(
        "--both",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="a task field override of both protocols, e.g. evaluation.engine=mujoco (repeatable)",
    )
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument(
        "--scenes", nargs="+", default=["magnet", "trapezoid"], choices=["magnet", "trapezoid"]
    )
    arguments = parser.parse_args(argv)
    rows = measure(
        arguments.change,
        arguments.trials,
        arguments.jobs,
        arguments.scenes,
        log=lambda line: sys.stderr.write(line + "\n"),
        both=arguments.both,
    )
    sys.stdout.write(markdown_tables(rows, arguments.change, arguments.both))


if __name__ == "__main__":
    main()
