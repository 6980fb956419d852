"""A resumable optimization run: the search of a task's design space through the store.

A run is a history of immutable points in the store. Every evaluation is keyed by the
content hash of (physics settings, object, design, trial set), so a design evaluated
before — in this run, an interrupted one or another run — costs nothing. An interrupted
run resumes by replaying the optimizer against the store: the optimizers ask for
designs as a function of the returned values only, so the replay asks for the same
designs and ends with exactly the same history as an uninterrupted run.

:func:`run_search` runs the search (for the auto search, then slices through its chosen
design) and validates its best designs on a fresh trial set
(:mod:`gripopt.search.validation`); the job (``gripopt.jobs.optimize``) writes the run
directory from the store.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime, timezone
from functools import partial
from pathlib import Path

import numpy as np

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import SEEDLESS_GENERATORS, make_rng
from gripopt.evaluation.evaluator import Evaluator, SimulationCrashError
from gripopt.evaluation.fingerprint import current_code_fingerprint
from gripopt.evaluation.quality import INDEX_NAMES
from gripopt.evaluation.records import Evaluation
from gripopt.evaluation.worker import bootstrap_samples
from gripopt.search import optimizers, race
from gripopt.search.store import Store
from gripopt.search.validation import stored_evaluation, validate_top_designs
from gripopt.task import Design, Task, path_component_problem

#: The search methods a task or the command line names: the auto search (``race``) and
#: the single-fidelity optimizers (``optimizers.METHODS``).
METHOD_NAMES = ("auto", *optimizers.METHODS)


class RunError(GripoptError, ValueError):
    """A run cannot start (nothing to optimize, output not writable, nothing to resume)."""


@dataclass(frozen=True)
class RunSummary:
    """What a finished (or interrupted) run did: the search's record, which the job's
    :class:`gripopt.jobs.optimize.RunResult` extends with the task, the history and the
    files' notes."""

    run_id: str
    run_dir: Path  #: the run directory, ``<out>/<task>/<run_id>/``
    status: str  #: "completed" or "interrupted"
    best_point: optimizers.Point | None  #: the chosen design's point (None if interrupted)
    n_points: int  #: points of the history
    n_designs_simulated: int  #: designs simulated by this run
    n_designs_reused: int  #: designs taken from the store
    n_trials_simulated: int  #: trials simulated by this run
    wall_time: float  #: s, the search, its validation and the files
    #: not simulated: outside stage 1's feasible set, not buildable, or a crashed trial
    n_designs_infeasible: int = 0
    stop_reason: str = ""  #: the optimizer's (``optimizers.Result.stop_reason``)
    zero_reasons: tuple[str, ...] = ()  #: why the best design's f = 0, if it is
    validation: dict | None = None  #: the top designs on a fresh trial set
    files: tuple[Path, ...] = ()  #: the files of the run directory written


def settings_of(task: Task, method: str) -> dict:
    """What identifies a run: the task document (after overrides), the method and the
    code that computes the numbers (a run resumes only under the code it began with)."""
    return {
        "task": json.loads(json.dumps(task.raw, default=str)),
        "method": method,
        "code": current_code_fingerprint(),
    }


def new_run_id(task: Task, settings: dict) -> str:
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    digest = hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:8]
    return f"{stamp}-{digest}"


def planned_evaluations(task: Task, method: str, start: Design | None = None) -> int:
    """The points a run records (for the progress bar, which grows its total when a run
    records more): at most, for the coordinate search; for the auto search an estimate,
    as its paired test, its last, smaller round and the designs outside the feasible set
    (which cost none of the budget, and so leave room for more) change the count.

    ``start`` is the design the search starts from (stage 1's for an SMS family; default
    the task's): the auto search's screen holds the values of each variable's axis that
    differ from it, and whether they fit decides the screen's size."""
    o, n_free = task.optimizer, len(task.free)
    start = task.design if start is None else start
    if method == "coordinate":
        return 1 + n_free * o.n_points * (o.max_passes + o.refine)
    if method == "auto":
        levels = fidelity_levels(task)
        n_shapes = 1 + len(task.variants)  # each runs its reference and the k perturbed
        # with R weighted, every step also runs the whole robustness set (Evaluator)
        robustness = n_shapes * (levels[-1] + 1) if task.objective.weights.R > 0 else 0

        def cost(k: int) -> int:  # the evaluator's trial_count at the step of k trials
            return n_shapes * (k + 1) + robustness

        budget = o.budget or DEFAULT_BUDGET_DESIGNS * cost(levels[-1])
        n_axis = sum(  # as the search clamps the start into the bounds
            float(value) != min(max(getattr(start, b.name), b.lower), b.upper)
            for b in task.free
            for value in np.linspace(b.lower, b.upper, race.AXIS_POINTS)
        )
        plan = race.plan_screen(levels, cost, budget, n_axis)
        n_rounds = max(0, budget - plan.screen_cost) // plan.round_cost
        n_slices = n_free * (o.n_points + 1) if len(levels) > 1 else 0
        return sum(plan.n_per_step) + n_rounds * plan.round_points + n_slices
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


class StoredEvaluations:
    """Designs evaluated through the store: a design stored before costs nothing, one
    that cannot be simulated (outside stage 1's feasible set, or its fingers cannot be
    built) gets f = 0 with the reason, unsimulated; the rest are simulated in one batch
    and stored with their trials. Counts what it did."""

    def __init__(
        self, task: Task, store: Store, on_trials: Callable[[int], None] | None = None
    ) -> None:
        self.task, self.store, self.on_trials = task, store, on_trials
        self.n_simulated = self.n_reused = self.n_infeasible = self.n_trials_simulated = 0

    def evaluate(
        self, evaluator: Evaluator, batch: list[dict[str, float]]
    ) -> list[tuple[float, dict]]:
        """``(objective, indices)`` of each design (values by name, SI) on ``evaluator``'s
        trial set."""
        designs = [self.task.design.with_values(values) for values in batch]
        keys = [evaluator.key(design) for design in designs]
        documents = {key: self.store.get_evaluation(key) for key in keys}
        fingers = evaluator.fingers
        reasons = {
            key: fingers.infeasibility(design)
            for design, key in zip(designs, keys)
            if not documents[key]
        }
        fingers.build_all(
            [
                design
                for design, key in zip(designs, keys)
                if key in reasons and reasons[key] is None
            ],
            evaluator.executor,
        )
        n_infeasible = 0
        for design, key in zip(designs, keys):
            reason = None
            if not documents[key]:
                reason = reasons[key] or fingers.build_problem(design)
            if reason is not None:
                # Stage 2 stays inside stage 1's feasible set, and a design whose fingers
                # cannot be built is not a crash of the search: f = 0, unsimulated.
                documents[key] = infeasible_document(design, reason)
                self.store.put_evaluation(key, documents[key], [])
                n_infeasible += 1
        # One design per missing key: designs that name the same finger are one evaluation.
        missing = {k: d for d, k in zip(designs, keys) if documents[k] is None}
        self.n_infeasible += n_infeasible
        self.n_reused += len(designs) - len(missing) - n_infeasible
        if missing:
            simulated_before = evaluator.n_trials_simulated
            try:
                evaluations = evaluator.evaluate_many(
                    list(missing.values()), progress=self.on_trials
                )
            except SimulationCrashError as crash:
                # A crashed design scores 0 with the reason, as an unbuildable one does;
                # the others' trials ran and are kept, so asking again simulates nothing.
                for key, (design, reason) in crash.crashes.items():
                    documents[key] = infeasible_document(
                        design, f"a trial crashed the simulator ({reason})", crashed=True
                    )
                    self.store.put_evaluation(key, documents[key], [])
                    del missing[key]
                self.n_infeasible += len(crash.crashes)
                evaluations = evaluator.evaluate_many(list(missing.values()))
            for evaluation in evaluations:
                document = evaluation.document(with_trials=False)
                trials = [r.as_dict() for r in evaluation.records]
                self.store.put_evaluation(evaluation.key, document, trials)
                documents[evaluation.key] = document
            self.n_simulated += len(missing)
            # The trials simulated: those an earlier fidelity step ran are reused.
            self.n_trials_simulated += evaluator.n_trials_simulated - simulated_before
        return [(documents[k]["objective"], _indices(documents[k])) for k in keys]

    def simulated(self, evaluator: Evaluator, values: dict[str, float]) -> bool:
        """Whether the design (values by name, SI), already evaluated on ``evaluator``'s
        trial set, was simulated: False outside the feasible set and for fingers that
        cannot be built; True for a design whose trial crashed the simulator."""
        document = self.store.get_evaluation(evaluator.key(self.task.design.with_values(values)))
        # A crash ran trials (and may not recur), so it costs what a simulation does.
        return "infeasible" not in document or bool(document.get("crashed"))

    def evaluation(self, evaluator: Evaluator, design: Design) -> Evaluation | None:
        """The stored simulated evaluation of ``design`` on ``evaluator``'s trial set,
        with its trials; None when it is not stored or was never simulated."""
        return stored_evaluation(self.store, evaluator, design)


#: Fidelity steps halve the trials down to no fewer than this many per variant.
MIN_FIDELITY_TRIALS = 5
#: Without ``optimizer.budget`` the auto search may use this many designs' worth of the
#: whole trial set (the magnet: 24 x 41 = 984 trials, a run of under a minute on 2 cores).
DEFAULT_BUDGET_DESIGNS = 24
#: Resamples of each paired bootstrap in the race and the ties.
N_RESAMPLES = 500


def fidelity_levels(task: Task) -> tuple[int, ...]:
    """The auto search's fidelity steps, perturbed trials per variant: the whole set,
    halved while at least ``MIN_FIDELITY_TRIALS`` remain (40: 5, 10, 20, 40). A sweep or
    factorial set is ordered by axis, so its first trials are no sample of it: one step."""
    n_trials = task.evaluation.n_trials
    if task.uncertainty.generator in SEEDLESS_GENERATORS:
        return (n_trials,)
    levels = [n_trials]
    while levels[0] // 2 >= MIN_FIDELITY_TRIALS:
        levels.insert(0, levels[0] // 2)
    return tuple(levels)


def search_budget(task: Task, evaluator: Evaluator) -> int:
    """Trials the auto search may use: ``optimizer.budget``, or by default
    ``DEFAULT_BUDGET_DESIGNS`` designs' worth of the whole trial set."""
    return task.optimizer.budget or DEFAULT_BUDGET_DESIGNS * evaluator.trial_count(1)


def preference(point: optimizers.Point) -> tuple[float, float, float]:
    """How the auto search picks among tied designs: more compact (K), then less
    material (V), then lower stress (T), each by more than ``race.PREFERENCE_TOLERANCE``
    (the race's rule); an index the family lacks (K of a cutout) is NaN and decides
    nothing."""
    return tuple(float(point.indices.get(k, math.nan)) for k in ("K", "V", "T"))


def _auto_search(
    task: Task,
    stored: StoredEvaluations,
    evaluators: dict[int, Evaluator],
    variables: list[optimizers.Variable],
    on_point,
    on_leader,
) -> optimizers.Result:
    """The auto search through the store; ``evaluators`` holds one evaluator per
    fidelity step (``Evaluator.first_trials``), the whole set's among them."""
    levels = fidelity_levels(task)

    def evaluate_at(batch: list[dict[str, float]], n_trials: int) -> list[tuple[float, dict]]:
        return stored.evaluate(evaluators[n_trials], batch)

    def resample_at(batch: list[dict[str, float]], n_trials: int) -> list[np.ndarray]:
        fidelity = evaluators[n_trials]
        inputs = []
        for values in batch:
            evaluation = stored.evaluation(fidelity, task.design.with_values(values))
            # never simulated (infeasible, unbuildable): f = 0 on every resample
            inputs.append(None if evaluation is None else fidelity.bootstrap_inputs(evaluation))
        arrays = iter(
            fidelity.executor.map(
                partial(bootstrap_samples, n_resamples=N_RESAMPLES),
                [b for b in inputs if b is not None],
            )
        )
        return [np.zeros(N_RESAMPLES) if b is None else next(arrays) for b in inputs]

    budget = search_budget(task, evaluators[levels[-1]])
    return race.auto_search(
        variables,
        evaluate_at,
        resample_at,
        levels=levels,
        trial_cost=lambda k: evaluators[k].trial_count(1),
        budget=budget,
        seed=task.evaluation.seed,
        preference=preference,
        simulated=lambda values, k: stored.simulated(evaluators[k], values),
        on_point=on_point,
        on_leader=None if on_leader is None else partial(on_leader, budget=budget),
    )


def run_search(
    task: Task,
    evaluator: Evaluator,
    store: Store,
    root: Path,
    *,
    method: str | None = None,
    resume: bool = False,
    on_point: Callable[[optimizers.Point], None] | None = None,
    on_trials: Callable[[int], None] | None = None,
    on_leader: Callable[..., None] | None = None,
) -> RunSummary:
    """Optimize the task's free design variables through the store and validate the best.

    The run's history, its best design, the ties and the validation are in the store
    when this returns (``status`` "completed"), or the history so far ("interrupted":
    a KeyboardInterrupt during the search); the job writes the files from it.

    Parameters
    ----------
    task : Task
    evaluator : Evaluator
        Runs the trials (its executor decides where).
    store : Store
        The SQLite store in the output root.
    root : Path
        Output root; the run's directory is ``root/<task>/<run-id>/``.
    method : str, optional
        Overrides ``optimizer.method``.
    resume : bool
        Continue the latest unfinished run of this task with the same settings.
    on_point, on_trials : callable, optional
        Progress callbacks: each new history point; trials finished.
    on_leader : callable, optional
        The auto search: ``on_leader(point, interval, trials_used, budget=...)`` when a
        fidelity step is decided.
    """
    method = method or task.optimizer.method
    if method not in METHOD_NAMES:
        raise RunError(f"unknown optimizer method {method!r}; accepted: {', '.join(METHOD_NAMES)}")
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
    stored = StoredEvaluations(task, store, on_trials)
    # The evaluator of each fidelity step (the auto search's; None: the whole set).
    fidelity_of: dict[int | None, Evaluator] = {None: evaluator}
    if method == "auto":
        fidelity_of.update({k: evaluator.first_trials(k) for k in fidelity_levels(task)})

    def record(point: optimizers.Point) -> None:
        design = task.design.with_values(point.values)
        store.add_run_point(
            run_id, point.index, fidelity_of[point.n_trials].key(design), point.to_dict()
        )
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

    def evaluate_batch(batch: list[dict[str, float]]) -> list[tuple[float, dict]]:
        return stored.evaluate(evaluator, batch)

    def summary(status: str, best=None, result=None, validation=None) -> RunSummary:
        best_document = (
            {}
            if best is None
            else store.get_evaluation(evaluator.key(task.design.with_values(best.values)))
        )
        return RunSummary(
            run_id=run_id,
            run_dir=run_dir,
            status=status,
            best_point=best,
            n_points=len(store.run_points(run_id)) if result is None else len(result.history),
            n_designs_simulated=stored.n_simulated,
            n_designs_reused=stored.n_reused,
            n_trials_simulated=stored.n_trials_simulated,
            wall_time=time.perf_counter() - start,
            n_designs_infeasible=stored.n_infeasible,
            stop_reason="" if result is None else result.stop_reason,
            zero_reasons=tuple(best_document.get("zero_reasons", ())),
            validation=validation,
        )

    try:
        if method == "auto":
            evaluators = {k: e for k, e in fidelity_of.items() if k is not None}
            result = _auto_search(task, stored, evaluators, variables, record, on_leader)
            if len(evaluators) > 1 and result.stop_reason != "zero_objective":
                result = dataclasses.replace(
                    result,
                    history=result.history
                    + tuple(_slices_through(task, stored, evaluators, result, record)),
                )
        else:
            options = {
                "coordinate": dict(n_points=o.n_points, max_passes=o.max_passes, refine=o.refine),
                "nelder-mead": dict(max_evaluations=o.max_evaluations),
                "differential-evolution": dict(
                    rng=make_rng(task.evaluation.seed),
                    max_generations=max(1, o.max_evaluations // 10),
                ),
            }[method]
            result = optimizers.METHODS[method](
                variables, evaluate_batch, on_point=record, **options
            )
    except KeyboardInterrupt:
        store.finish_run(run_id, {}, "interrupted")
        return summary("interrupted")
    validation = validate_top_designs(task, evaluator, store, result.history, result.best)
    best = {
        "values": result.best.values,
        "objective": result.best.objective,
        "index": result.best.index,
        "stop_reason": result.stop_reason,
        "validation": validation,
        "ties": [tie.to_dict() for tie in result.ties],
        "race": [step.to_dict() for step in result.race],
    }
    # The history is complete in the store before any file is written: a failed write
    # (disk full, permissions) loses nothing, and the files can be rebuilt from it.
    store.finish_run(run_id, best, "completed")
    return summary("completed", result.best, result, validation)


def slice_trials(task: Task) -> int:
    """Perturbed trials per variant of the auto search's slices: its first fidelity step's
    (the magnet's 5), the screen's. On 10 they cost a third more trials than the whole
    search simulates; on 5 the cliffs and ridges of f stand well above the noise."""
    return fidelity_levels(task)[0]


def _slices_through(
    task: Task,
    stored: StoredEvaluations,
    evaluators: dict[int, Evaluator],
    result: optimizers.Result,
    record: Callable[[optimizers.Point], None],
) -> list[optimizers.Point]:
    """Slices through the auto search's chosen design: ``optimizer.n_points`` values of
    each free variable over its bounds (and the chosen value), the others at the chosen
    design, on :func:`slice_trials` trials, all in one batch. Recorded as history points
    (stage ``slice d 5 trials``); they are outside the budget and never chosen. Only
    where a fidelity step cheaper than the whole set exists: a sweep or factorial set,
    one step, would pay the whole set for every slice point."""
    n_trials = slice_trials(task)
    chosen = result.best.values
    slices = []
    for bound in task.free:
        values = sorted(
            {*np.linspace(bound.lower, bound.upper, task.optimizer.n_points), chosen[bound.name]}
        )
        slices.append((bound.name, [{**chosen, bound.name: float(v)} for v in values]))
    scored = iter(
        stored.evaluate(
            evaluators[n_trials], [design for _, designs in slices for design in designs]
        )
    )
    points = []
    for name, designs in slices:
        for values in designs:
            objective, indices = next(scored)
            point = optimizers.Point(
                index=len(result.history) + len(points),
                values=values,
                objective=objective,
                indices=indices,
                stage=f"slice {name} {n_trials} trials",
                slice_variable=name,
                n_trials=n_trials,
            )
            record(point)
            points.append(point)
    return points


def infeasible_document(design: Design, reason: str, crashed: bool = False) -> dict:
    """The evaluation of a design that scores 0 unscored: outside stage 1's feasible set,
    its fingers cannot be built, or (``crashed``) a trial of it crashed the simulator;
    ``reason`` says which."""
    return {
        "design": {"family": design.family, **design.values()},
        "infeasible": reason,
        **({"crashed": True} if crashed else {}),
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
