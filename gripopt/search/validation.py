"""The validation of a run's best designs: the chosen design and the next best distinct
ones re-evaluated on a fresh trial set (:func:`validate_top_designs`).

The search picks the best of many designs on one trial set, so its f is biased upwards
(the winner's luck); the same designs on a trial set no search has seen give an honest
figure, each with its bootstrap interval, and say when the top designs cannot be told
apart. :func:`stored_evaluation` reads a design's evaluation back from the store (the
run's evaluations use it too).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from gripopt.common.perturb import SEEDLESS_GENERATORS
from gripopt.common.units import format_si
from gripopt.evaluation.evaluator import Evaluator, objective_intervals
from gripopt.evaluation.records import Evaluation, TrialRecord
from gripopt.search import optimizers
from gripopt.search.store import Store
from gripopt.task import DESIGN_VARIABLES, Design, Task

#: The fresh trial set of the validation draws from seed + this (mod 2^32): far from the
#: neighbouring seeds a user tries (1, 2, 3, ...), so it is never a set searched on.
VALIDATION_SEED_OFFSET = 1_000_003

#: How many of the best distinct designs are re-evaluated on the fresh set.
N_VALIDATED = 3


def validation_seed(seed: int) -> int:
    """Seed of the fresh trial set that validates a run searched on ``seed``."""
    return (seed + VALIDATION_SEED_OFFSET) % 2**32


def stored_evaluation(store: Store, evaluator: Evaluator, design: Design) -> Evaluation | None:
    """The evaluation of ``design`` on ``evaluator``'s trial set as the store keeps it,
    with its trials; None if it holds none (or an infeasible design's)."""
    key = evaluator.key(design)
    document = store.get_evaluation(key)
    if document is None or "infeasible" in document:
        return None
    records = tuple(TrialRecord.from_dict(t) for t in store.get_trials(key))
    return Evaluation.from_document(document, design, records)


def validate_top_designs(
    task: Task,
    evaluator: Evaluator,
    store: Store,
    history: Sequence[optimizers.Point],
    best: optimizers.Point | None = None,
) -> dict:
    """Re-evaluate the best design and the next ones on a fresh trial set.

    The search picks the best of many designs on one trial set, so its f is biased
    upwards (the winner's luck). The chosen design ``best`` (default: the highest f)
    and the next best distinct (simulated) designs, :data:`N_VALIDATED` in all, of the
    points on the whole trial set (not the auto search's fewer-trial steps) are
    evaluated again on a trial set of the same size drawn from :func:`validation_seed`;
    both figures come with a bootstrap interval (f) and a Wilson interval (S).
    Evaluations go through the store like any other. A factorial or sweep trial set is
    the same for every seed: then no fresh set is drawn, and the fresh figures are None.

    Returns
    -------
    dict
        ``fresh`` (whether a fresh set was drawn), ``seed`` and ``n_trials`` (per
        variant) of the fresh set, or ``generator`` and ``n_trials_total`` without one;
        per design ``values``, ``f_search``, ``f_search_interval``, ``S_search``,
        ``S_search_interval``, ``f_fresh``, ``f_fresh_interval``, ``S_fresh``,
        ``S_fresh_interval``; ``warnings``: the best design on a bound of a free
        variable, top designs not distinguishable (on the fresh set when there is one).
    """
    searched: dict[Design, Evaluation] = {}  # the best distinct simulated designs, in order
    keys = set()  # designs that name the same finger count once
    whole = [p for p in history if p.n_trials in (None, evaluator.n_samples)]
    ranked_points = sorted(whole, key=lambda p: (-p.objective, p.index))
    if best is not None:
        ranked_points.insert(0, best)
    for point in ranked_points:
        design = task.design.with_values(point.values)
        key = evaluator.key(design)
        if key in keys:
            continue
        keys.add(key)
        stored = stored_evaluation(store, evaluator, design)
        if stored is not None:
            searched[design] = stored
        if len(searched) == N_VALIDATED:
            break
    ranked = list(searched)
    if task.uncertainty.generator in SEEDLESS_GENERATORS:
        # A factorial or sweep set is the same for every seed: a "fresh" set would be the
        # search set again, so the search's figures are all there is, and they say so.
        intervals = objective_intervals(
            evaluator.executor, [evaluator.bootstrap_inputs(searched[d]) for d in ranked]
        )
        rows = [
            _validation_row(design, searched[design], interval, None, None)
            for design, interval in zip(ranked, intervals)
        ]
        return {
            "seed": None,
            "n_trials_total": len(evaluator.trials),
            "fresh": False,
            "generator": task.uncertainty.generator,
            "designs": rows,
            "warnings": _validation_warnings(task, rows),
        }
    fresh = Evaluator(
        task,
        evaluator.executor,
        n_trials=evaluator.n_samples,
        seed=validation_seed(evaluator.seed),
        fingers=evaluator.fingers,
        engine=evaluator.engine,
    )
    evaluations = {}
    missing = []
    for design in ranked:
        stored = stored_evaluation(store, fresh, design)
        if stored is None:
            missing.append(design)
        else:
            evaluations[design] = stored
    for design, evaluation in zip(missing, fresh.evaluate_many(missing)):
        store.put_evaluation(
            evaluation.key,
            evaluation.document(with_trials=False),
            [r.as_dict() for r in evaluation.records],
        )
        evaluations[design] = evaluation
    # Every interval at once, on the workers (idle by now): two per design.
    intervals = objective_intervals(
        evaluator.executor,
        [
            *(evaluator.bootstrap_inputs(searched[design]) for design in ranked),
            *(fresh.bootstrap_inputs(evaluations[design]) for design in ranked),
        ],
    )
    rows = [
        _validation_row(
            design, searched[design], search_interval, evaluations[design], fresh_interval
        )
        for design, search_interval, fresh_interval in zip(
            ranked, intervals[: len(ranked)], intervals[len(ranked) :]
        )
    ]
    return {
        "seed": fresh.seed,
        "n_trials": fresh.n_samples,
        "fresh": True,
        "designs": rows,
        "warnings": _validation_warnings(task, rows),
    }


def _validation_row(
    design: Design,
    searched: Evaluation,
    search_interval: tuple[float, float],
    validated: Evaluation | None,
    fresh_interval: tuple[float, float] | None,
) -> dict:
    """One design's figures on the search set and, when one was drawn, on the fresh set
    (None without one), with the bootstrap intervals of f on each."""
    row = {
        "values": design.values(),
        "f_search": searched.objective,
        "f_search_interval": list(search_interval),
        "S_search": searched.indices["S"],
        "S_search_interval": list(searched.intervals["S"]),
        "f_fresh": None,
        "f_fresh_interval": None,
        "S_fresh": None,
        "S_fresh_interval": None,
    }
    if validated is not None:
        row.update(
            {
                "f_fresh": validated.objective,
                "f_fresh_interval": list(fresh_interval),
                "S_fresh": validated.indices["S"],
                "S_fresh_interval": list(validated.intervals["S"]),
            }
        )
    return row


def _validation_warnings(task: Task, rows: list[dict]) -> list[str]:
    warnings = []
    if rows:
        for bound in task.free:
            value = rows[0]["values"][bound.name]
            variable = DESIGN_VARIABLES[bound.name]
            for limit, side, absolute in (
                (bound.lower, "lower", variable.lower),
                (bound.upper, "upper", variable.upper),
            ):
                # A bound the task chose, not the variable's own limit (w >= 0, α <= 180°).
                if limit != absolute and math.isclose(value, limit, rel_tol=1e-9, abs_tol=1e-12):
                    warnings.append(
                        f"the best design sits on the {side} bound of {bound.name} "
                        f"({format_si(limit, variable.dimension)}): the optimum may lie "
                        f"beyond it; widen finger.{bound.name}'s range"
                    )
    if len(rows) >= 2:
        fresh = rows[0]["f_fresh_interval"] is not None
        key = "f_fresh_interval" if fresh else "f_search_interval"
        best, second = rows[0][key], rows[1][key]
        if best[0] <= second[1] and second[0] <= best[1]:
            where, remedy = "the fresh trial set", "more trials (evaluation.n_trials)"
            if not fresh:
                generator = task.uncertainty.generator
                where = f"the {generator} trial set, which no other seed changes"
                remedy = (
                    "a sobol trial set (uncertainty.generator: sobol) with more trials "
                    "(evaluation.n_trials)"
                )
            warnings.append(
                f"the top designs are not distinguishable on {where} (f "
                f"[{best[0]:.3f}, {best[1]:.3f}] against [{second[0]:.3f}, {second[1]:.3f}]); "
                f"{remedy} would separate them"
            )
    return warnings
