"""``optimize``: one optimization run of a task: store-backed evaluation, resume, and its
outputs. The job :func:`optimize` (the ``gripopt optimize`` command) returns a
:class:`RunResult`; :func:`run_optimization` is the run on a given evaluator and store.

A run is a history of immutable points in the store. Every evaluation is
keyed by the content hash of (physics settings, object, design, trial set), so a design
evaluated before — in this run, an interrupted one or another run — costs nothing. An
interrupted run resumes by replaying the optimizer against the store: the optimizers
ask for designs as a function of the returned values only, so the replay asks for the
same designs and ends with exactly the same history as an uninterrupted run.

Outputs (docs/decisions.md) are rebuilt from the store by :func:`write_outputs`, which is also
what ``gripopt report RUN_DIR`` calls.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import math
import os
import shlex
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path

from gripopt.common.files import write_bytes_atomic, write_text_atomic
from gripopt.common.perturb import SEEDLESS_GENERATORS, make_rng
from gripopt.common.units import display_unit, format_si, format_si_exact
from gripopt.evaluation.evaluator import (
    Evaluation,
    Evaluator,
    TrialRecord,
    objective_intervals,
    trials_csv,
)
from gripopt.evaluation.quality import INDEX_LABELS, INDEX_NAMES
from gripopt.jobs._base import (
    STL_UNIT_NAMES,
    JobError,
    JobResult,
    Progress,
    ProgressCounter,
    check_units,
    check_writable,
    make_executor,
    resolve_task,
    warn,
    warn_limits,
)
from gripopt.search import optimizers
from gripopt.search.store import Store
from gripopt.task import (
    DESIGN_VARIABLES,
    STAGE1_FAMILIES,
    Design,
    Task,
    path_component_problem,
    to_yaml,
)

RESOLVED_TASK = "task.resolved.yaml"


class RunError(ValueError):
    """A run cannot start (nothing to optimize, output not writable, nothing to resume)."""


@dataclass(frozen=True)
class RunSummary:
    """What a finished (or interrupted) run did."""

    run_id: str
    run_dir: Path
    status: str  # "completed" | "interrupted"
    best: optimizers.Point | None
    n_points: int
    n_evaluations_simulated: int
    n_evaluations_reused: int
    n_trials_simulated: int
    wall_time: float  # s
    n_evaluations_infeasible: int = 0  # outside stage 1's feasible set, or not buildable
    stop_reason: str = ""  # the optimizer's (optimizers.Result.stop_reason)
    zero_reasons: tuple[str, ...] = ()  # why the best design's f = 0, if it is
    validation: dict | None = None  # validate_top_designs: the top designs on a fresh set
    files: tuple[Path, ...] = ()  # the files of the run directory written


def settings_of(task: Task, method: str) -> dict:
    """What identifies a run: the task document (after overrides) and the method."""
    return {"task": json.loads(json.dumps(task.raw, default=str)), "method": method}


def new_run_id(task: Task, settings: dict) -> str:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:8]
    return f"{stamp}-{digest}"


def planned_evaluations(task: Task, method: str) -> int:
    """An upper bound of the points a run records (for the progress bar)."""
    o, n_free = task.optimizer, len(task.free)
    if method == "coordinate":
        return 1 + n_free * o.n_points * (o.max_passes + o.refine)
    return o.max_evaluations


def check_output_root(root: Path) -> None:
    try:
        root.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise RunError(f"cannot create the output directory {root}: {error.strerror}") from None
    probe = root / ".gripopt-write-test"
    try:
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise RunError(f"the output directory {root} is not writable ({error.strerror})") from None


def run_optimization(
    task: Task,
    evaluator: Evaluator,
    store: Store,
    root: Path,
    *,
    method: str | None = None,
    resume: bool = False,
    on_point: Callable[[optimizers.Point], None] | None = None,
    on_trials: Callable[[int], None] | None = None,
    units: str = "mm",
) -> RunSummary:
    """Optimize the task's free design variables and write the run's outputs.

    Parameters
    ----------
    task : Task
    evaluator : Evaluator
        Runs the trials (its executor decides where).
    store : Store
        The SQLite store in the output root.
    root : Path
        Output root; the run writes ``root/<task>/<run-id>/``.
    method : str, optional
        Overrides ``optimizer.method``.
    resume : bool
        Continue the latest unfinished run of this task with the same settings.
    on_point, on_trials : callable, optional
        Progress callbacks: each new history point; trials finished.
    units : {"mm", "m"}
        Unit of the finger STLs (mm: what slicers read).
    """
    method = method or task.optimizer.method
    if method not in optimizers.METHODS:
        raise RunError(
            f"unknown optimizer method {method!r}; accepted: {', '.join(optimizers.METHODS)}"
        )
    if not task.free:
        raise RunError(
            f"{task.source}: the {task.design.family!r} finger has no free design variable; "
            "give at least one variable as {min, max} in the finger section, e.g. "
            "finger.d: {min: 0 mm, max: 10 mm}"
        )
    settings = settings_of(task, method)
    run_id = _resumable_run(store, task, settings) if resume else None
    if resume and run_id is None:
        raise RunError(
            f"nothing to resume: no unfinished run of task {task.name!r} with these settings "
            f"in {store.path}"
        )
    runs_dir = root.resolve() / task.name
    if run_id is None:
        run_id = store.create_run(new_run_id(task, settings), task.name, method, settings, runs_dir)
    else:
        problem = path_component_problem(run_id)
        if problem:  # ids are made by gripopt; this one was not
            raise RunError(f"{store.path}: run id {run_id!r} {problem}; it cannot be resumed")
        store.start_run(run_id, task.name, method, settings, str(runs_dir / run_id))
    run_dir = runs_dir / run_id

    start = time.perf_counter()
    counts = {"simulated": 0, "reused": 0, "infeasible": 0}

    def evaluate_batch(batch: list[dict[str, float]]) -> list[tuple[float, dict]]:
        designs = [task.design.with_values(values) for values in batch]
        keys = [evaluator.key(design) for design in designs]
        documents = {key: store.get_evaluation(key) for key in keys}
        fingers = evaluator.fingers
        reasons = {key: fingers.infeasibility(design)
                   for design, key in zip(designs, keys) if not documents[key]}
        fingers.build_all([design for design, key in zip(designs, keys)
                           if key in reasons and reasons[key] is None], evaluator.executor)
        n_infeasible = 0
        for design, key in zip(designs, keys):
            reason = None
            if not documents[key]:
                reason = reasons[key] or fingers.build_problem(design)
            if reason is not None:
                # Stage 2 stays inside stage 1's feasible set, and a design whose fingers
                # cannot be built is not a crash of the search: f = 0, unsimulated.
                documents[key] = infeasible_document(design, reason)
                store.put_evaluation(key, documents[key], [])
                n_infeasible += 1
        # One design per missing key: designs that name the same finger are one evaluation.
        missing = {k: d for d, k in zip(designs, keys) if documents[k] is None}
        counts["infeasible"] += n_infeasible
        counts["reused"] += len(designs) - len(missing) - n_infeasible
        if missing:
            evaluations = evaluator.evaluate_many(list(missing.values()), progress=on_trials)
            for evaluation in evaluations:
                document = evaluation.document(with_trials=False)
                trials = [r.as_dict() for r in evaluation.records]
                store.put_evaluation(evaluation.key, document, trials)
                documents[evaluation.key] = document
            counts["simulated"] += len(missing)
        return [(documents[k]["objective"], _indices(documents[k])) for k in keys]

    def record(point: optimizers.Point) -> None:
        design = task.design.with_values(point.values)
        store.add_run_point(run_id, point.index, evaluator.key(design), point.to_dict())
        if on_point is not None:
            on_point(point)

    # Stage 2 starts from stage 1's (B*, t*) where the family has a stage 1.
    start_design = evaluator.fingers.stage1_design(task.design) or task.design
    variables = [
        optimizers.Variable(
            b.name, b.lower, b.upper, min(max(getattr(start_design, b.name), b.lower), b.upper)
        )
        for b in task.free
    ]
    o = task.optimizer
    options = {
        "coordinate": dict(n_points=o.n_points, max_passes=o.max_passes, refine=o.refine),
        "nelder-mead": dict(max_evaluations=o.max_evaluations),
        "differential-evolution": dict(
            rng=make_rng(task.evaluation.seed), max_generations=max(1, o.max_evaluations // 10)
        ),
    }[method]
    try:
        result = optimizers.METHODS[method](variables, evaluate_batch, on_point=record, **options)
    except KeyboardInterrupt:
        store.finish_run(run_id, {}, "interrupted")
        return RunSummary(
            run_id,
            run_dir,
            "interrupted",
            None,
            len(store.run_points(run_id)),
            counts["simulated"],
            counts["reused"],
            evaluator.n_trials_simulated,
            time.perf_counter() - start,
            counts["infeasible"],
        )
    best = {
        "values": result.best.values,
        "objective": result.best.objective,
        "index": result.best.index,
        "stop_reason": result.stop_reason,
        "validation": validate_top_designs(task, evaluator, store, result.history),
    }
    wall_time = time.perf_counter() - start
    # The history is complete in the store before any file is written: a failed write
    # (disk full, permissions) loses nothing, and the files can be rebuilt from it.
    store.finish_run(run_id, best, "completed")
    try:
        files = write_outputs(store, run_id, task, evaluator, wall_time=wall_time, units=units)
    except OSError as error:
        rebuild = (
            f"rebuild them with 'gripopt report {run_dir}'"
            if (run_dir / RESOLVED_TASK).is_file()
            else "run the same optimization again: every evaluation comes from the store"
        )
        raise RunError(
            f"run {run_id} is complete in the store {store.path}, but its files could not be "
            f"written ({error.strerror}: {error.filename}); free the space or fix the "
            f"permissions, then {rebuild}"
        ) from None
    best_document = store.get_evaluation(
        evaluator.key(task.design.with_values(result.best.values))
    )
    return RunSummary(
        run_id,
        run_dir,
        "completed",
        result.best,
        len(result.history),
        counts["simulated"],
        counts["reused"],
        evaluator.n_trials_simulated,
        wall_time,
        counts["infeasible"],
        result.stop_reason,
        tuple(best_document.get("zero_reasons", ())),
        best["validation"],
        tuple(files),
    )


#: The fresh trial set of the validation draws from seed + this (mod 2^32): far from the
#: neighbouring seeds a user tries (1, 2, 3, ...), so it is never a set searched on.
VALIDATION_SEED_OFFSET = 1_000_003

#: How many of the best distinct designs are re-evaluated on the fresh set.
N_VALIDATED = 3


def validation_seed(seed: int) -> int:
    """Seed of the fresh trial set that validates a run searched on ``seed``."""
    return (seed + VALIDATION_SEED_OFFSET) % 2**32


def _stored_evaluation(store: Store, evaluator: Evaluator, design: Design) -> Evaluation | None:
    key = evaluator.key(design)
    document = store.get_evaluation(key)
    if document is None or "infeasible" in document:
        return None
    records = tuple(TrialRecord.from_dict(t) for t in store.get_trials(key))
    return Evaluation.from_document(document, design, records)


def validate_top_designs(
    task: Task, evaluator: Evaluator, store: Store, history: Sequence[optimizers.Point]
) -> dict:
    """Re-evaluate the best design and the next ones on a fresh trial set.

    The search picks the best of many designs on one trial set, so its f is biased
    upwards (the winner's luck). The :data:`N_VALIDATED` best distinct (simulated)
    designs are evaluated again on a trial set of the same size drawn from
    :func:`validation_seed`; both figures come with a bootstrap interval (f) and a
    Wilson interval (S). Evaluations go through the store like any other. A factorial or
    sweep trial set is the same for every seed: then no fresh set is drawn, and the
    fresh figures are None.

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
    for point in sorted(history, key=lambda p: (-p.objective, p.index)):
        design = task.design.with_values(point.values)
        key = evaluator.key(design)
        if key in keys:
            continue
        keys.add(key)
        stored = _stored_evaluation(store, evaluator, design)
        if stored is not None:
            searched[design] = stored
        if len(searched) == N_VALIDATED:
            break
    ranked = list(searched)
    if task.uncertainty.generator in SEEDLESS_GENERATORS:
        # A factorial or sweep set is the same for every seed: a "fresh" set would be the
        # search set again, so the search's figures are all there is, and they say so.
        intervals = objective_intervals(
            evaluator.executor, [evaluator.bootstrap_inputs(searched[d]) for d in ranked])
        rows = [_validation_row(design, searched[design], interval, None, None)
                for design, interval in zip(ranked, intervals)]
        return {"seed": None, "n_trials_total": len(evaluator.trials), "fresh": False,
                "generator": task.uncertainty.generator, "designs": rows,
                "warnings": _validation_warnings(task, rows)}
    fresh = Evaluator(task, evaluator.executor, n_trials=evaluator.n_samples,
                      seed=validation_seed(evaluator.seed), fingers=evaluator.fingers,
                      engine=evaluator.engine)
    evaluations = {}
    missing = []
    for design in ranked:
        stored = _stored_evaluation(store, fresh, design)
        if stored is None:
            missing.append(design)
        else:
            evaluations[design] = stored
    for design, evaluation in zip(missing, fresh.evaluate_many(missing)):
        store.put_evaluation(evaluation.key, evaluation.document(with_trials=False),
                             [r.as_dict() for r in evaluation.records])
        evaluations[design] = evaluation
    # Every interval at once, on the workers (idle by now): two per design.
    intervals = objective_intervals(evaluator.executor, [
        *(evaluator.bootstrap_inputs(searched[design]) for design in ranked),
        *(fresh.bootstrap_inputs(evaluations[design]) for design in ranked),
    ])
    rows = [
        _validation_row(design, searched[design], search_interval, evaluations[design],
                        fresh_interval)
        for design, search_interval, fresh_interval in zip(
            ranked, intervals[: len(ranked)], intervals[len(ranked) :])
    ]
    return {"seed": fresh.seed, "n_trials": fresh.n_samples, "fresh": True, "designs": rows,
            "warnings": _validation_warnings(task, rows)}


def _validation_row(
    design: Design, searched: Evaluation, search_interval: tuple[float, float],
    validated: Evaluation | None, fresh_interval: tuple[float, float] | None,
) -> dict:
    """One design's figures on the search set and, when one was drawn, on the fresh set
    (None without one), with the bootstrap intervals of f on each."""
    row = {
        "values": design.values(),
        "f_search": searched.objective,
        "f_search_interval": list(search_interval),
        "S_search": searched.indices["S"],
        "S_search_interval": list(searched.intervals["S"]),
        "f_fresh": None, "f_fresh_interval": None, "S_fresh": None, "S_fresh_interval": None,
    }
    if validated is not None:
        row.update({
            "f_fresh": validated.objective,
            "f_fresh_interval": list(fresh_interval),
            "S_fresh": validated.indices["S"],
            "S_fresh_interval": list(validated.intervals["S"]),
        })
    return row


def _validation_warnings(task: Task, rows: list[dict]) -> list[str]:
    warnings = []
    if rows:
        for bound in task.free:
            value = rows[0]["values"][bound.name]
            variable = DESIGN_VARIABLES[bound.name]
            for limit, side, absolute in ((bound.lower, "lower", variable.lower),
                                          (bound.upper, "upper", variable.upper)):
                # A bound the task chose, not the variable's own limit (w >= 0, α <= 180°).
                if limit != absolute and math.isclose(value, limit, rel_tol=1e-9,
                                                      abs_tol=1e-12):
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
                remedy = ("a sobol trial set (uncertainty.generator: sobol) with more trials "
                          "(evaluation.n_trials)")
            warnings.append(
                f"the top designs are not distinguishable on {where} (f "
                f"[{best[0]:.3f}, {best[1]:.3f}] against [{second[0]:.3f}, {second[1]:.3f}]); "
                f"{remedy} would separate them"
            )
    return warnings


def infeasible_document(design: Design, reason: str) -> dict:
    """The evaluation of a design that is never simulated: outside stage 1's feasible set,
    or its fingers cannot be built (``reason`` says which)."""
    return {
        "design": {"family": design.family, **design.values()},
        "infeasible": reason,
        "counts": {},
        "fractions": {},
        "n_trials": 0,
        "indices": {k: None for k in INDEX_NAMES},
        "intervals": {},
        "objective": 0.0,
        "zero_reasons": [f"not simulated: {reason}"],
    }


def _ordered(indices: dict) -> list[tuple[str, float | None]]:
    """Indices in the papers' order S C A W R T V K (the store keeps JSON keys sorted)."""
    return [(k, indices[k]) for k in INDEX_NAMES if k in indices]


def _indices(document: dict) -> dict[str, float]:
    """The indices of a stored evaluation in the usual order S C A W R T V K."""
    return {k: (math.nan if v is None else v) for k, v in _ordered(document["indices"])}


def _resumable_run(store: Store, task: Task, settings: dict) -> str | None:
    candidates = [
        run
        for run in store.runs()
        if run["task"] == task.name and run["settings"] == settings and run["status"] != "completed"
    ]
    return candidates[-1]["run_id"] if candidates else None


# ---------------------------------------------------------------------------------------
# Outputs


def resolved_task_document(task: Task, run_dir: Path) -> dict:
    """The task document after overrides, its mesh paths relative to ``run_dir``.

    Relative paths keep a run directory loadable when the whole tree moves (a clone of
    the repository, a copied results folder); a mesh the task named by an absolute path
    stays absolute, so the run directory alone can move too.
    """
    document = json.loads(json.dumps(task.raw, default=str))
    obj = document.setdefault("object", {})
    base = task.source.parent.resolve()

    def relative(mesh: str) -> str:
        if Path(mesh).is_absolute():
            return mesh
        return os.path.relpath((base / mesh).resolve(), run_dir.resolve())

    obj["mesh"] = relative(task.object.mesh)
    if task.object.variants:
        obj["variants"] = [relative(p) for p in task.object.variants]
    document["name"] = task.name
    return document


def best_fragment(design: Design, document: dict, validation: dict | None = None) -> str:
    """``best.yaml``: a task-file fragment (``finger:``) that ``evaluate --design`` accepts,
    with the search's and the validation's figures as comments. The values read back
    bit for bit: the physics is sensitive to 0.1 µm, and a rounded design would not
    reproduce the run's figures."""
    finger = {"family": design.family}
    for name, value in design.values().items():
        finger[name] = format_si_exact(value, DESIGN_VARIABLES[name].dimension)
    header = [
        "# Best design of the run; merge into a task file or pass to",
        "#   gripopt evaluate TASK --design best.yaml",
        f"# objective f = {document['objective']:.4f}",
        "# indices: "
        + ", ".join(f"{k} {v:.3f}" for k, v in _ordered(document["indices"]) if v is not None),
    ]
    header += [f"# {line}" for line in validation_lines(validation)]
    return "\n".join(header) + "\n" + to_yaml({"finger": finger})


def validation_lines(validation: dict | None) -> list[str]:
    """The validation of a run's best design, and its warnings, as sentences."""
    if not validation or not validation.get("designs"):
        return []
    best = validation["designs"][0]
    if best["f_fresh"] is None:
        lines = [
            f"validated on the search set only: the {validation['generator']} trial set is "
            f"the same for every seed, so no fresh set can be drawn; f {best['f_search']:.4f} "
            f"{_interval_text(best['f_search_interval'])}, S {best['S_search']:.3f} "
            f"{_interval_text(best['S_search_interval'])} ({validation['n_trials_total']} "
            "trials: the perturbed ones and each variant's reference)"
        ]
        return lines + [f"warning: {text}" for text in validation.get("warnings", ())]
    lines = [
        f"validated: f on the search set {best['f_search']:.4f} "
        f"{_interval_text(best['f_search_interval'])}, on a fresh set (seed "
        f"{validation['seed']}, {validation['n_trials']} trials per variant) "
        f"{best['f_fresh']:.4f} {_interval_text(best['f_fresh_interval'])}; S on the fresh "
        f"set {best['S_fresh']:.3f} {_interval_text(best['S_fresh_interval'])}"
    ]
    return lines + [f"warning: {text}" for text in validation.get("warnings", ())]


def history_rows(
    points: list[dict], variables: list[str], zero_reasons: dict[str, list[str]]
) -> list[dict]:
    """One row per point; ``zero_reasons`` maps an evaluation key to why its f = 0."""
    rows = []
    for entry in points:
        point = entry["point"]
        row = {"index": point["index"], "stage": point["stage"]}
        for name in variables:  # display units, named in the header as trials.csv does
            unit, size = display_unit(DESIGN_VARIABLES[name].dimension)
            row[f"{name}_{unit}"] = point["values"][name] / size
        row["objective"] = point["objective"]
        row.update(dict(_ordered(point["indices"])))
        row["why f = 0"] = "; ".join(zero_reasons.get(entry["key"], ()))
        rows.append(row)
    return rows


def run_history(store: Store, run_id: str, task: Task, points: list[dict] | None = None
                ) -> list[dict]:
    """The rows of a run's ``history.csv``: one per point, with why f = 0 where it is."""
    points = store.run_points(run_id) if points is None else points
    zero_reasons = {}
    for entry in points:
        if entry["point"]["objective"] == 0 and entry["key"] not in zero_reasons:
            evaluation = store.get_evaluation(entry["key"]) or {}
            zero_reasons[entry["key"]] = evaluation.get("zero_reasons", [])
    return history_rows(points, [b.name for b in task.free], zero_reasons)


def write_outputs(
    store: Store,
    run_id: str,
    task: Task,
    evaluator: Evaluator,
    wall_time: float | None = None,
    units: str = "mm",
    run_dir: Path | None = None,
) -> list[Path]:
    """(Re)build every file of a run directory from the store (finger STLs in ``units``)
    into the run's directory, or ``run_dir``; returns the paths written."""
    from gripopt.evaluation.fingers import write_fingers
    from gripopt.report import html, plots

    run = store.get_run(run_id)
    run_dir = Path(run["run_dir"] if run_dir is None else run_dir)
    points = store.run_points(run_id)
    best_entry = max(points, key=lambda e: (e["point"]["objective"], -e["point"]["index"]))
    if run.get("best") and run["best"].get("index") is not None:
        best_entry = points[run["best"]["index"]]
    best_point = best_entry["point"]
    design = task.design.with_values(best_point["values"])
    document = store.get_evaluation(best_entry["key"])
    trials = store.get_trials(best_entry["key"])

    write_text_atomic(run_dir / RESOLVED_TASK, to_yaml(resolved_task_document(task, run_dir)))
    validation = (run.get("best") or {}).get("validation")
    write_text_atomic(run_dir / "best.yaml", best_fragment(design, document, validation))
    geometry = evaluator.geometry(design)
    finger_files = write_fingers(
        geometry, design, task.gripper, run_dir / "fingers", run_dir, units=units
    )
    written = [run_dir / RESOLVED_TASK, run_dir / "best.yaml"]
    written += [run_dir / "fingers" / name for name in finger_files[:-1]]
    written.append(run_dir / finger_files[-1])  # gripper.urdf
    stage_images, stage_rows = [], []
    if design.family in STAGE1_FAMILIES:
        from gripopt.jobs.sms import write_stage1

        stage = evaluator.fingers.stage
        pictures = write_stage1(stage, run_dir)
        written += [run_dir / "selection.json", *(run_dir / "plots" / name for name in pictures)]
        stage_images = [
            ("Stage 1: A(B, t) and the feasible set (SMS paper §3.3)", pictures["feasibility.png"]),
            ("Stage 1: the part, its variants and the SMS envelope", pictures["envelope.png"]),
        ]
        sel = stage.selection
        stage_rows = [
            (
                "stage 1 (SMS selection)",
                f"B* = {sel.B * 1e3:.2f} mm, t* = {sel.t * 1e3:.2f} mm, "
                f"A* = {sel.A * 1e6:.1f} mm² ≥ Amin {sel.Amin * 1e6:.1f} mm², "
                f"H = {sel.H * 1e3:.2f} mm",
            ),
            ("stage 2", "coordinate search of (B, t) by the simulated objective, from (B*, t*)"),
        ]
    rows = run_history(store, run_id, task, points)
    write_text_atomic(run_dir / "history.csv", _csv(rows))
    write_text_atomic(run_dir / "trials.csv", trials_csv(trials))

    variables = [
        {
            "name": b.name,
            "lower": b.lower,
            "upper": b.upper,
            "dimension": DESIGN_VARIABLES[b.name].dimension,
        }
        for b in task.free
    ]
    weights = task.objective.weights.as_dict()
    slices = plots.slices_data(
        [e["point"] for e in points], variables, weights, best_point["values"]
    )
    slices_png = plots.figure_png_bytes(plots.plot_slices(slices))
    history_png = plots.figure_png_bytes(
        plots.plot_history(plots.history_data([e["point"] for e in points])).figure
    )
    write_bytes_atomic(run_dir / "plots" / "slices.png", slices_png)
    write_bytes_atomic(run_dir / "plots" / "history.png", history_png)
    grasp_png, finger_png = _best_design_pictures(task, evaluator, design, geometry)
    write_bytes_atomic(run_dir / "plots" / "grasp.png", grasp_png)
    write_bytes_atomic(run_dir / "plots" / "finger.png", finger_png)

    report = {
        "title": f"gripopt — {task.name}: {design.family} fingers",
        "summary": [
            ("task", str(task.source)),
            (
                "part",
                f"{task.part.path.name}, {format_si(task.object.mass, 'mass')}, "
                f"μ = {task.object.friction:g}, nominal + {len(task.variants)} variant(s)",
            ),
            (
                "gripper",
                f"stroke {format_si(task.gripper.stroke, 'length')}, "
                f"force {task.gripper.max_force:g} N",
            ),
            (
                "grasp",
                "position "
                + ", ".join(format_si(v, "length") for v in task.grasp.position)
                + "; rotation "
                + ", ".join(format_si(v, "angle") for v in task.grasp.rotation)
                + (" (planned: grasp: auto)" if "planning_seed" in (task.raw.get("grasp") or {})
                   else ""),
            ),
            ("finger family", design.family),
            ("method", run["method"]),
            ("seed", str(evaluator.seed)),
            (
                "trials per evaluation",
                f"{document['n_trials']} perturbed + {len(evaluator.parts)} reference",
            ),
            ("evaluations", str(len(points))),
            ("run", run_id),
        ]
        + stage_rows
        + [("coverage", evaluator.coverage_note())]
        + [("validation", line) for line in validation_lines(validation)]
        + [("warning", text) for text in evaluator.fingers.stage1_bound_warnings()]
        + [("why f = 0", text) for text in document.get("zero_reasons", ())]
        + (
            [("stopped early", "every design of the first slice scored f = 0")]
            if (run.get("best") or {}).get("stop_reason") == "zero_objective"
            else []
        )
        + ([("wall time", f"{wall_time:.1f} s")] if wall_time is not None else []),
        "best": [
            (name, format_si(value, DESIGN_VARIABLES[name].dimension))
            for name, value in design.values().items()
        ],
        "indices": _index_rows(document, weights),
        "images": [
            ("The best fingers holding the part at the reference grasp, after the lift "
             "(side view along the finger width; oblique view from above)", grasp_png),
            ("The best finger, cut through its middle (y = 0), its design variables "
             "labelled", finger_png),
        ]
        + stage_images
        + [
            ("Slices of the design space (cutout paper, Fig. 4)", slices_png),
            ("Objective of every evaluation", history_png),
        ],
        "history": rows,
        "history_columns": list(rows[0]) if rows else [],
        "files": [
            *(
                (f"fingers/{name}", f"printable finger part, STL in {STL_UNIT_NAMES[units]}")
                for name in finger_files[:-1]
            ),
            ("", f"finger volume {format_si(geometry.volume, 'volume')} each"),
            ("gripper.urdf", "two-finger gripper with these fingers (SI, meshes scaled)"),
            ("best.yaml", "the best design as a task-file fragment"),
            ("history.csv", "every evaluation with all indices"),
            ("trials.csv", "every trial of the best design"),
        ],
        "reproduce": f"gripopt optimize {run_dir / RESOLVED_TASK}",
    }
    html.write_report(report, run_dir / "report.html")
    written += [run_dir / name for name in ("history.csv", "trials.csv")]
    written += [run_dir / "plots" / name
                for name in ("slices.png", "history.png", "grasp.png", "finger.png")]
    return [*written, run_dir / "report.html"]


def _best_design_pictures(task: Task, evaluator: Evaluator, design: Design, geometry):
    """PNGs of the best fingers holding the part (the reference trial, rendered at its
    end: what was scored) and of the finger's section with its design variables."""
    from gripopt.evaluation.fingers import finger_meshes
    from gripopt.report import finger_figure, plots
    from gripopt.report.animation import png_bytes
    from gripopt.sim import render_trial

    reference = evaluator.specs(design)[0]  # variant 0's unperturbed trial
    size = max(part.max_radius for part in evaluator.parts)
    frames = render_trial(reference, n_frames=2, size=(360, 270),
                          camera_distance=max(0.06, 12 * size))
    parts = {"left.stl": "finger", "left_base.stl": "base", "left_insert.stl": "insert"}
    meshes = {parts[name]: mesh for name, mesh in finger_meshes(geometry).items()
              if name in parts}
    section = finger_figure.finger_section_data(
        meshes,
        tuple(design.describe().split(", ")),
        finger_figure.slot_of(design.values(), design.family, task.finger.cut_position),
        f"{design.family} finger (left), section at y = 0",
    )
    figure = finger_figure.plot_finger_section(section).figure
    return png_bytes(frames[-1]), plots.figure_png_bytes(figure)


def _index_rows(document: dict, weights: dict[str, float]) -> list[tuple[str, str, str, str]]:
    """The report's index table: S C A W R T V K, S's held grasps split into success and
    misaligned, and f."""
    rows = []
    for k, v in _ordered(document["indices"]):
        rows.append((f"{k} {INDEX_LABELS[k]}", "n/a" if v is None else f"{v:.3f}",
                     f"{weights[k]:g}", _interval_text(document["intervals"].get(k))))
        if k == "S":
            rows += [(f"  of which {status}", f"{document['fractions'][status]:.3f}", "", "")
                     for status in ("success", "misaligned")
                     if status in document.get("fractions", {})]
    return rows + [("objective f", f"{document['objective']:.4f}", "", "")]


def _interval_text(interval) -> str:
    return f"[{interval[0]:.3f}, {interval[1]:.3f}]" if interval else ""


def _csv(rows: list[dict]) -> str:
    if not rows:
        return ""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


# ---------------------------------------------------------------------------------------
# The job


def rebuild_outputs(
    store_path: Path,
    run_id: str,
    task: Task,
    run_dir: Path | None = None,
    *,
    units: str = "mm",
    wall_time: float | None = None,
) -> list[Path]:
    """Rebuild a run's files from the store into its directory, or ``run_dir``: what
    ``gripopt report`` does (the trials come from the store; only the best design's
    reference trial is rendered again)."""
    from gripopt.evaluation.parallel import Executor

    with Store(store_path) as store, Executor(n_jobs=1) as executor:
        return write_outputs(store, run_id, task, Evaluator(task, executor),
                             wall_time=wall_time, units=units, run_dir=run_dir)


@dataclass(frozen=True, repr=False)
class RunResult(JobResult):
    """One optimization run: its best design, the history, the validation and its files."""

    run_id: str
    run_dir: Path  #: the run directory, ``<out>/<task>/<run_id>/``
    status: str  #: "completed" or "interrupted"
    task: Task  #: the task searched (after overrides)
    best: Design | None  #: the best design (None for an interrupted run)
    objective: float | None  #: its objective f on the search's trial set, in [0, 1]
    indices: dict  #: its indices S C A W R T V K (nan where not defined)
    history: tuple[dict, ...]  #: the rows of ``history.csv``, one per point
    validation: dict | None  #: the top designs on a fresh trial set (validate_top_designs)
    stop_reason: str  #: why the optimizer stopped ("zero_objective": f = 0 everywhere)
    zero_reasons: tuple[str, ...]  #: why the best design's f = 0, if it is
    n_points: int  #: points of the history
    n_designs_simulated: int  #: designs simulated by this run
    n_designs_reused: int  #: designs taken from the store
    n_designs_infeasible: int  #: not simulated: outside stage 1's feasible set or not buildable
    n_trials_simulated: int  #: trials simulated by this run
    wall_time: float  #: s, the search, its validation and the files
    store: Path  #: the output root holding ``gripopt.sqlite``
    units: str  #: unit of the finger STLs
    files: tuple[Path, ...] = ()  #: the files of the run directory written
    resume_command: str = ""  #: the command that continues an interrupted run

    @property
    def f(self) -> float | None:
        """The best design's objective f (same as ``objective``)."""
        return self.objective

    @property
    def is_completed(self) -> bool:
        """True when the run finished (not interrupted)."""
        return self.status == "completed"

    def summary(self) -> str:
        lines = [
            f"run {self.run_id}: {self.status}, {self.n_points} points, "
            f"{self.n_designs_simulated} designs simulated "
            f"({self.n_trials_simulated} trials), {self.n_designs_reused} taken from the store, "
            + (
                f"{self.n_designs_infeasible} not simulated (outside the SMS feasible set or "
                "not buildable, history.csv says which), "
                if self.n_designs_infeasible
                else ""
            )
            + f"{self.wall_time:.1f} s"
        ]
        if not self.is_completed:
            return lines[0]
        lines.append(f"best: {self.best.describe()}  f = {self.objective:.4f}")
        lines.append(
            "indices: " + ", ".join(f"{k} {v:.3f}" for k, v in self.indices.items() if v == v)
        )
        lines += validation_lines(self.validation)
        if self.stop_reason == "zero_objective":
            lines.append(
                "stopped early: the start and every design of the first slice scored f = 0"
            )
        lines += [f"why f = 0: {reason}" for reason in self.zero_reasons]
        lines.append(f"results: {self.run_dir}/report.html")
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        """``history``: every point (as ``history.csv``); ``validation``: the top designs
        on the search's and on a fresh trial set (design values in display units; the
        fresh figures None where no seed changes the set: factorial, sweep)."""
        rows = []
        for rank, row in enumerate((self.validation or {}).get("designs", ()), 1):
            entry = {"rank": rank}
            for name, value in row["values"].items():
                unit, size = display_unit(DESIGN_VARIABLES[name].dimension)
                entry[f"{name}_{unit}"] = value / size
            for key in ("f_search", "f_fresh", "S_fresh"):
                # None on a trial set no seed changes (factorial, sweep): no fresh set.
                low, high = row[f"{key}_interval"] or (None, None)
                entry.update({key: row[key], f"{key}_low": low, f"{key}_high": high})
            rows.append(entry)
        return {"history": [dict(row) for row in self.history], "validation": rows}

    def write(self, out) -> list[Path]:
        """Write the run directory's files (best fingers, ``gripper.urdf``, ``best.yaml``,
        ``history.csv``, ``trials.csv``, plots, ``report.html``) into ``out``, rebuilt
        from the store; returns their paths."""
        if not self.is_completed:
            raise JobError(
                f"run {self.run_id} was interrupted: it has no files yet; continue it with "
                f"{self.resume_command}"
            )
        out = check_writable(Path(out))
        return rebuild_outputs(self.store, self.run_id, self.task, out, units=self.units,
                               wall_time=self.wall_time)


def optimize(
    task,
    *,
    method: str | None = None,
    out=None,
    resume: bool = False,
    units: str = "mm",
    overrides=(),
    engine: str | None = None,
    jobs: int | None = None,
    backend: str = "loky",
    scheduler: str | None = None,
    progress: Progress | None = None,
    on_point: Callable[[optimizers.Point, int], None] | None = None,
) -> RunResult:
    """Search the free design variables of the task's finger family and write the run.

    Every evaluation goes through the store ``<out>/gripopt.sqlite``: a design evaluated
    before (in this run, an interrupted one or another run) is not simulated again. The
    run writes ``<out>/<task>/<run-id>/``: the best fingers (STL, URDF), ``best.yaml``,
    ``history.csv``, ``trials.csv``, plots and ``report.html``. The best designs are
    validated on a fresh trial set. A Ctrl-C (KeyboardInterrupt) during the search ends
    the run as "interrupted" (``resume=True`` continues it to the same result).

    Parameters
    ----------
    task : Task or path
        The task, or its YAML file; it needs at least one free design variable
        (``finger.d: {min: 0 mm, max: 10 mm}``).
    method : {"coordinate", "nelder-mead", "differential-evolution"}, optional
        The search method (default the task's ``optimizer.method``).
    out : path, optional
        Output root holding the store and the run directories (default the task's
        output).
    resume : bool
        Continue the latest unfinished run of this task with the same settings.
    units : {"mm", "m"}
        Unit of the finger STLs (mm is what slicers read); the URDF stays in SI.
    overrides : sequence of str
        Task field overrides, e.g. ``["evaluation.n_trials=20", "gripper.max_force=5 N"]``.
    engine : {"pybullet", "mujoco"}, optional
        Physics engine of the trials (default the task's ``evaluation.engine``).
    jobs : int, optional
        Worker processes (default all cores; at most 4 per core).
    backend : {"loky", "dask"}
        Where the workers run; ``"dask"`` with ``scheduler``, e.g. ``"tcp://HOST:8786"``.
    scheduler : str, optional
        The Dask scheduler's address.
    progress : callable, optional
        ``progress("points", done, total)`` after each point of the history; ``total``
        is an upper bound of the points (a search may stop before it).
    on_point : callable, optional
        ``on_point(point, n_trials)`` with each new history point
        (:class:`~gripopt.search.optimizers.Point`: ``index``, ``stage``, ``values`` in
        m and rad, ``objective``, ``indices``) and the trials simulated so far; called
        before ``progress``.

    Returns
    -------
    RunResult
        The best design, its f and indices, the history, the validation, the counts and
        the files written (``status`` "interrupted" after a Ctrl-C: then no files).

    Examples
    --------
    >>> import gripopt
    >>> run = gripopt.optimize("tasks/magnet.yaml", method="coordinate", jobs=2,
    ...                        overrides=["evaluation.n_trials=10"], out="results")
    >>> run.best.describe(), run.f  # lengths in mm, angles in degrees; f in [0, 1]
    """
    from gripopt.task import Optimizer, declared_field, option_value

    option_value("--method", method, declared_field(Optimizer, "method"))
    check_units(units)
    given = task
    task = resolve_task(task, overrides, engine)
    root = Path(out) if out else task.output
    check_output_root(root)
    # The same settings, or the resumed run would not be this one (it resumes by them).
    source = given.source if isinstance(given, Task) else given
    resume_command = shlex.join([
        "gripopt", "optimize", str(source), "--resume",
        *(["--out", str(out)] if out else []),
        *(["--method", method] if method else []),
        *(["--engine", engine] if engine else []),
        *(argument for override in overrides for argument in ("--set", override)),
    ])
    with make_executor(jobs, backend, scheduler) as executor, Store(root) as store:
        evaluator = Evaluator(task, executor)
        if task.free:
            warn_limits(evaluator, evaluator.fingers.stage1_design(task.design) or task.design)
            for warning in evaluator.fingers.stage1_bound_warnings():
                warn(warning)
        total = planned_evaluations(task, method or task.optimizer.method) if task.free else 0
        counter = ProgressCounter(progress, "points", total)

        def point_seen(point: optimizers.Point) -> None:
            if on_point is not None:
                on_point(point, evaluator.n_trials_simulated)
            counter.update()

        summary = run_optimization(
            task, evaluator, store, root, method=method, resume=resume, units=units,
            on_point=point_seen,
        )
        history = tuple(run_history(store, summary.run_id, task))
    best = summary.best
    return RunResult(
        run_id=summary.run_id,
        run_dir=summary.run_dir,
        status=summary.status,
        task=task,
        best=None if best is None else task.design.with_values(best.values),
        objective=None if best is None else best.objective,
        indices={} if best is None else dict(best.indices),
        history=history,
        validation=summary.validation,
        stop_reason=summary.stop_reason,
        zero_reasons=summary.zero_reasons,
        n_points=summary.n_points,
        n_designs_simulated=summary.n_evaluations_simulated,
        n_designs_reused=summary.n_evaluations_reused,
        n_designs_infeasible=summary.n_evaluations_infeasible,
        n_trials_simulated=summary.n_trials_simulated,
        wall_time=summary.wall_time,
        store=root,
        units=units,
        files=summary.files,
        resume_command=resume_command,
    )
