"""Search a box of design variables for the design with the highest objective f.

Three methods share one contract (``METHODS``):

- ``coordinate_search`` — the cutout paper's simplified coordinate descent: one slice of
  the parameter space per variable, move to the best point of the slice, repeat
  (cutout-pose-uncertainty paper, §3.2 and Fig. 4);
- ``nelder_mead`` — ``scipy.optimize.minimize(method="Nelder-Mead")`` on -f;
- ``differential_evolution`` — ``scipy.optimize.differential_evolution`` on -f, one
  generation per batch.

Every method hands designs to an ``evaluate_batch`` callable as whole batches (a slice, a
simplex, a population) so the caller can run them in parallel, and records every design
it asked about as an immutable ``Point`` in a history. The sequence of
requested designs depends only on the inputs and on the values ``evaluate_batch``
returns — no wall clock, no global random state — so a run interrupted part-way and
replayed against a store of the evaluations already made requests the same designs and
ends with exactly the same history. ``KeyboardInterrupt`` raised inside
``evaluate_batch`` propagates unchanged.

Within one run a design already evaluated (same values after rounding to
``CACHE_DECIMALS`` decimals, in SI units) is not sent to ``evaluate_batch`` again: the
new request is still recorded as a point, with the values, objective and indices of the
design that was evaluated, so every point's values name a design the caller evaluated.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.optimize

__all__ = [
    "CACHE_DECIMALS",
    "METHODS",
    "EvaluateBatch",
    "OnPoint",
    "Point",
    "Result",
    "Variable",
    "coordinate_search",
    "differential_evolution",
    "nelder_mead",
]

#: Design values are rounded to this many decimals (SI units) to decide whether a design
#: was already evaluated in this run: 1e-12 m is far below any printable feature, and
#: 1e-12 rad far below any meaningful angle.
CACHE_DECIMALS = 12

#: Initial Nelder–Mead simplex edge, as a fraction of each variable's span. Large enough
#: that a simulated (noisy, plateau-ridden) objective differs between the vertices.
_SIMPLEX_STEP = 0.1
#: Nelder–Mead stops when the simplex is smaller than this fraction of every span and the
#: objective differs by less than ``_NELDER_MEAD_FATOL`` across it.
_NELDER_MEAD_XATOL = 1e-3
_NELDER_MEAD_FATOL = 1e-4


@dataclass(frozen=True)
class Variable:
    """One free design variable and its box bounds.

    Parameters
    ----------
    name : str
        Name of the design variable, e.g. ``"d"``.
    lower, upper : float, SI units
        Bounds of the search, ``lower < upper``.
    start : float, SI units
        Starting value, ``lower <= start <= upper``.
    """

    name: str
    lower: float
    upper: float
    start: float

    def __post_init__(self) -> None:
        for attribute in ("lower", "upper", "start"):
            value = getattr(self, attribute)
            if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(
                value, bool
            ):
                raise TypeError(
                    f"The '{attribute}' of variable '{self.name}' must be a float. "
                    f"Got {value!r} instead."
                )
            if not math.isfinite(value):
                raise ValueError(
                    f"The '{attribute}' of variable '{self.name}' must be finite. "
                    f"Got {value!r} instead."
                )
            object.__setattr__(self, attribute, float(value))
        if not self.lower < self.upper:
            raise ValueError(
                f"The bounds of variable '{self.name}' must satisfy lower < upper. "
                f"Got lower={self.lower!r}, upper={self.upper!r} instead."
            )
        if not self.lower <= self.start <= self.upper:
            raise ValueError(
                f"The 'start' of variable '{self.name}' must be a float in the range "
                f"[{self.lower!r}, {self.upper!r}]. Got {self.start!r} instead."
            )


@dataclass(frozen=True)
class Point:
    """One evaluated design in the history of a run.

    The dictionaries are copies owned by the point; treat them as read-only. (They are
    plain dicts rather than read-only mappings so that ``dataclasses.asdict``, ``copy``
    and ``pickle`` keep working.)

    Parameters
    ----------
    index : int
        Position in the history, from 0.
    values : dict[str, float], SI units
        The design that was evaluated: every free variable by name, in the order of the
        variables given to the optimizer.
    objective : float
        Objective f of the design, in [0, 1], higher is better.
    indices : dict[str, Any]
        Whatever the evaluator returned besides f (S, A, W, ...); may be empty.
    stage : str
        Which step of the method asked for the design, e.g. ``"coordinate pass 1 d"``,
        ``"nelder-mead"``, ``"de generation 3"``.
    slice_variable : str or None
        For coordinate-search slices, the variable varied in the slice; else None.
    n_trials : int or None
        The fidelity of the evaluation: perturbed trials per variant, the first ones of
        the trial set (the auto search's screen and race); None for the whole set.
    """

    index: int
    values: dict[str, float]
    objective: float
    indices: dict[str, Any] = field(default_factory=dict)
    stage: str = ""
    slice_variable: str | None = None
    n_trials: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "index", int(self.index))
        object.__setattr__(self, "values", {k: float(v) for k, v in self.values.items()})
        object.__setattr__(self, "objective", float(self.objective))
        object.__setattr__(self, "indices", dict(self.indices))

    def to_dict(self) -> dict[str, Any]:
        """The point as a JSON-ready dict (the form the store keeps)."""
        return {
            "index": self.index,
            "values": dict(self.values),
            "objective": self.objective,
            "indices": dict(self.indices),
            "stage": self.stage,
            "slice_variable": self.slice_variable,
            "n_trials": self.n_trials,
        }

    @classmethod
    def from_dict(cls, document: dict[str, Any]) -> Point:
        """Rebuild a point from ``to_dict`` output."""
        return cls(
            index=document["index"],
            values=document["values"],
            objective=document["objective"],
            indices=document.get("indices", {}),
            stage=document.get("stage", ""),
            slice_variable=document.get("slice_variable"),
            n_trials=document.get("n_trials"),
        )


@dataclass(frozen=True)
class Result:
    """Outcome of one optimization run.

    Parameters
    ----------
    best : Point
        The chosen design. For coordinate search, the first point of the history at the
        design the search ended on; for the scipy methods, the point with the highest
        objective (ties → the earliest).
    history : tuple of Point
        Every design the method asked about, in order (``history[i].index == i``).
    n_evaluations : int
        Number of designs handed to ``evaluate_batch`` (designs repeated within the run
        are not counted; designs the caller answered from its own store are).
    stop_reason : str
        ``"converged"``, ``"max_passes"`` (coordinate search), ``"max_evaluations"``
        (Nelder–Mead), ``"max_generations"`` (differential evolution) or
        ``"zero_objective"``: every design of the start and the first slice, simplex or
        population scored f = 0, so the search stopped instead of wandering on a flat
        landscape. The auto search (``race.auto_search``) has reasons of its own.
    ties : tuple of race.Tie
        The auto search: the designs the paired comparison cannot separate from the
        highest f, that one first; empty for the other methods.
    race : tuple of race.RaceStep
        The auto search: every contender's f and intervals per fidelity step.
    """

    best: Point
    history: tuple[Point, ...]
    n_evaluations: int
    stop_reason: str
    ties: tuple = ()
    race: tuple = ()


#: Evaluates designs (name → SI value) and returns ``(objective, indices)`` for each, in
#: order. Called with whole slices / simplices / populations so it can run them in
#: parallel.
EvaluateBatch = Callable[[list[dict[str, float]]], list[tuple[float, dict[str, Any]]]]
#: Called with each new point as it is appended to the history (persist it, show progress).
OnPoint = Callable[[Point], None]


class _BudgetExhausted(Exception):
    """Raised inside a scipy objective to stop at the evaluation budget."""


class _FlatObjective(Exception):
    """Every design of the first batch scored f = 0: nothing to climb (see ``_Run``)."""


def _check_int(value: Any, name: str, function: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(
            f"The '{name}' parameter of {function} must be an int in the range "
            f"[{low}, inf). Got {value!r} instead."
        )
    return int(value)


def _check_variables(variables: Sequence[Variable], function: str) -> tuple[Variable, ...]:
    variables = tuple(variables)
    if not variables:
        raise ValueError(
            f"The 'variables' parameter of {function} must be a non-empty sequence of "
            "Variable. Got an empty sequence instead."
        )
    for variable in variables:
        if not isinstance(variable, Variable):
            raise TypeError(
                f"The 'variables' parameter of {function} must be a sequence of Variable. "
                f"Got {variable!r} instead."
            )
    names = [variable.name for variable in variables]
    duplicates = sorted({name for name in names if names.count(name) > 1})
    if duplicates:
        raise ValueError(
            f"The 'variables' parameter of {function} must have unique names. "
            f"Got duplicates {duplicates} instead."
        )
    return variables


def _checked_results(
    returned: Sequence[tuple[float, Any]], requested: Sequence[dict[str, float]], name: str
) -> list[tuple[float, dict]]:
    """``(objective, indices)`` per requested design as the evaluation callable ``name``
    returned them, checked: one per design, every objective finite."""
    returned = list(returned)
    if len(returned) != len(requested):
        raise ValueError(
            f"{name} must return one (objective, indices) per design. Got "
            f"{len(returned)} results for {len(requested)} designs instead."
        )
    checked = []
    for values, (objective, indices) in zip(requested, returned):
        objective = float(objective)
        if not math.isfinite(objective):
            raise ValueError(
                f"{name} must return a finite objective. Got {objective!r} for the "
                f"design {values} instead."
            )
        checked.append((objective, dict(indices or {})))
    return checked


def _append_points(
    history: list[Point],
    on_point: OnPoint | None,
    evaluated: Sequence[tuple[dict[str, float], float, dict]],
    **fields: Any,
) -> list[Point]:
    """A point per ``(values, objective, indices)`` appended to ``history`` (numbered in
    turn, ``fields`` such as its stage on each) and passed to ``on_point``."""
    points = []
    for values, objective, indices in evaluated:
        point = Point(
            index=len(history), values=values, objective=objective, indices=indices, **fields
        )
        history.append(point)
        points.append(point)
        if on_point is not None:
            on_point(point)
    return points


class _Run:
    """The history of one run being built: evaluation, in-run cache, points, budget."""

    def __init__(
        self,
        variables: tuple[Variable, ...],
        evaluate_batch: EvaluateBatch,
        on_point: OnPoint | None,
        max_evaluations: int | None = None,
        zero_stop_after: int | None = None,
    ) -> None:
        self.variables = variables
        # Once this many points are in the history and every one has f = 0 (the start
        # and the first slice, simplex or population), the landscape is flat: stop
        # rather than spend the budget on it.
        self.zero_stop_after = zero_stop_after
        self.names = tuple(variable.name for variable in variables)
        self.evaluate_batch = evaluate_batch
        self.on_point = on_point
        self.max_evaluations = max_evaluations
        self.history: list[Point] = []
        self.n_evaluations = 0
        # cache key → (values, objective, indices) of the design that was evaluated
        self.cache: dict[tuple[float, ...], tuple[dict[str, float], float, dict]] = {}

    def key(self, values: Sequence[float]) -> tuple[float, ...]:
        # + 0.0 folds -0.0 into 0.0 so the two zeros are one design
        return tuple(round(float(value), CACHE_DECIMALS) + 0.0 for value in values)

    def evaluate(
        self,
        designs: Sequence[Sequence[float]],
        stage: str,
        slice_variable: str | None = None,
    ) -> list[Point]:
        """Evaluate designs (values in variable order) and append them to the history.

        Designs new to this run are sent to ``evaluate_batch`` in one call, each distinct
        design once; the others come from the cache. The points are appended in the
        order of ``designs``.
        """
        keys = [self.key(design) for design in designs]
        missing: dict[tuple[float, ...], dict[str, float]] = {}
        for key, design in zip(keys, designs, strict=True):
            if key not in self.cache and key not in missing:
                missing[key] = {name: float(v) for name, v in zip(self.names, design, strict=True)}
        if missing:
            if (
                self.max_evaluations is not None
                and self.n_evaluations + len(missing) > self.max_evaluations
            ):
                raise _BudgetExhausted
            requested = list(missing.values())
            returned = self.evaluate_batch([dict(values) for values in requested])
            checked = _checked_results(returned, requested, "evaluate_batch")
            for key, values, (objective, indices) in zip(missing, requested, checked):
                self.cache[key] = (values, objective, indices)
            self.n_evaluations += len(requested)
        points = _append_points(
            self.history,
            self.on_point,
            [self.cache[key] for key in keys],
            stage=stage,
            slice_variable=slice_variable,
        )
        if (
            self.zero_stop_after is not None
            and len(self.history) >= self.zero_stop_after
            and all(point.objective == 0 for point in self.history)
        ):
            raise _FlatObjective
        return points

    def best_point(self) -> Point:
        # max() keeps the first of equal maxima: ties → the earliest point
        return max(self.history, key=lambda point: point.objective)

    def result(self, best: Point, stop_reason: str) -> Result:
        return Result(
            best=best,
            history=tuple(self.history),
            n_evaluations=self.n_evaluations,
            stop_reason=stop_reason,
        )


def _refine_grid(variable: Variable, center: float, span: float, n_points: int) -> np.ndarray:
    """Grid of ``n_points`` over ``span`` centred on ``center``, shifted inside the bounds.

    Shifting (rather than clipping) keeps the points distinct and evenly spaced when the
    optimum sits near a bound.
    """
    low = min(max(center - span / 2, variable.lower), variable.upper - span)
    return np.linspace(low, low + span, n_points)


def coordinate_search(
    variables: Sequence[Variable],
    evaluate_batch: EvaluateBatch,
    *,
    n_points: int = 5,
    max_passes: int = 3,
    refine: int = 0,
    on_point: OnPoint | None = None,
) -> Result:
    """Coordinate descent by slices of the parameter space (cutout paper, §3.2, Fig. 4).

    The start design is evaluated first. Then, for each variable in the given order, f is
    evaluated on a slice — ``numpy.linspace(lower, upper, n_points)`` for that variable,
    the others fixed at the current design — and the search moves to the best point of
    the slice. The current design is kept when no grid point is strictly better (so a
    start value off the grid survives when it beats the whole slice); among equal grid
    maxima the lowest grid value wins. Passes over all variables repeat until a pass
    moves no variable (``"converged"``) or ``max_passes`` passes were made
    (``"max_passes"``).

    Then ``refine`` rounds each make one more pass with a finer grid of ``n_points``
    around the current value: round r spans ``(upper - lower) / 2**r``, shifted to stay
    inside the bounds. Refinement does not change ``stop_reason``.

    Every slice is recorded completely in the history, also when some of its designs
    were evaluated before (they are then not evaluated again).

    Parameters
    ----------
    variables : sequence of Variable
        Free design variables, in the order the slices visit them.
    evaluate_batch : EvaluateBatch
        Called with the designs of one slice that are new to this run.
    n_points : int, default 5
        Grid points per slice, >= 2.
    max_passes : int, default 3
        Passes over all variables, >= 1.
    refine : int, default 0
        Refinement rounds after the passes, >= 0.
    on_point : callable, optional
        Called with each new point of the history.

    Returns
    -------
    Result
        ``best`` is the design the search ended on (its first occurrence in the history).
    """
    function = "coordinate_search"
    variables = _check_variables(variables, function)
    n_points = _check_int(n_points, "n_points", function, 2)
    max_passes = _check_int(max_passes, "max_passes", function, 1)
    refine = _check_int(refine, "refine", function, 0)
    run = _Run(variables, evaluate_batch, on_point, zero_stop_after=1 + n_points)

    current = [variable.start for variable in variables]
    (current_point,) = run.evaluate([current], "coordinate start")

    def search_slice(position: int, grid: np.ndarray, stage: str) -> bool:
        """Evaluate one slice and move along it; True when the variable moved."""
        nonlocal current, current_point
        variable = variables[position]
        designs = []
        for value in grid:
            design = list(current)
            design[position] = float(value)
            designs.append(design)
        points = run.evaluate(designs, stage, slice_variable=variable.name)
        # strictly better than the current design; first of equals = lowest grid value
        best = max(points, key=lambda point: point.objective)
        if best.objective <= current_point.objective:
            return False
        current = [best.values[name] for name in run.names]
        current_point = best
        return True

    stop_reason = "max_passes"
    try:
        for pass_number in range(1, max_passes + 1):
            is_moved = False
            for position, variable in enumerate(variables):
                grid = np.linspace(variable.lower, variable.upper, n_points)
                stage = f"coordinate pass {pass_number} {variable.name}"
                is_moved |= search_slice(position, grid, stage)
            if not is_moved:
                stop_reason = "converged"
                break

        for round_number in range(1, refine + 1):
            for position, variable in enumerate(variables):
                span = (variable.upper - variable.lower) / 2**round_number
                grid = _refine_grid(variable, current[position], span, n_points)
                search_slice(position, grid, f"coordinate refine {round_number} {variable.name}")
    except _FlatObjective:
        stop_reason = "zero_objective"

    final_key = run.key(current)
    best = next(point for point in run.history if run.key(point.values.values()) == final_key)
    return run.result(best, stop_reason)


def nelder_mead(
    variables: Sequence[Variable],
    evaluate_batch: EvaluateBatch,
    *,
    max_evaluations: int = 60,
    step: float = _SIMPLEX_STEP,
    on_point: OnPoint | None = None,
) -> Result:
    """Nelder–Mead simplex search on -f within the bounds.

    Runs ``scipy.optimize.minimize(method="Nelder-Mead", bounds=...)`` on the variables
    scaled to [0, 1] (so one simplex shape suits metres and radians alike). The initial
    simplex — the start and one vertex ``step`` of the span away along each variable,
    stepped inward at the upper bound — is evaluated as one batch; the later steps of the
    method are sequential by nature and go one design per batch.

    Parameters
    ----------
    variables : sequence of Variable
        Free design variables.
    evaluate_batch : EvaluateBatch
        Called with the designs new to this run.
    max_evaluations : int, default 60
        Designs handed to ``evaluate_batch`` at most, >= number of variables + 1 (the
        initial simplex). Reaching it stops the search (``"max_evaluations"``).
    step : float, default 0.1
        Edge of the initial simplex as a fraction of each variable's span, in (0, 1).
    on_point : callable, optional
        Called with each new point of the history.

    Returns
    -------
    Result
        ``best`` is the point with the highest objective (ties → the earliest).
    """
    function = "nelder_mead"
    variables = _check_variables(variables, function)
    n_variables = len(variables)
    max_evaluations = _check_int(max_evaluations, "max_evaluations", function, n_variables + 1)
    if not 0.0 < step < 1.0:
        raise ValueError(
            f"The 'step' parameter of {function} must be a float in the range "
            f"(0, 1). Got {step!r} instead."
        )
    run = _Run(
        variables,
        evaluate_batch,
        on_point,
        max_evaluations=max_evaluations,
        zero_stop_after=n_variables + 1,
    )
    lowers = np.array([variable.lower for variable in variables])
    spans = np.array([variable.upper - variable.lower for variable in variables])

    def values_from_unit(unit: np.ndarray) -> list[float]:
        return [float(v) for v in np.clip(lowers + unit * spans, lowers, lowers + spans)]

    start = np.array([(variable.start - variable.lower) for variable in variables]) / spans
    simplex = np.tile(start, (n_variables + 1, 1))
    for position in range(n_variables):
        edge = step if start[position] + step <= 1.0 else -step
        simplex[position + 1, position] += edge
    stage = "nelder-mead"
    try:
        run.evaluate([values_from_unit(vertex) for vertex in simplex], stage)
    except _FlatObjective:
        return run.result(run.best_point(), "zero_objective")
    # scipy asks for the vertices once more; those requests are already in the history
    pending = [run.key(values_from_unit(vertex)) for vertex in simplex]

    def negative_objective(unit: np.ndarray) -> float:
        values = values_from_unit(unit)
        key = run.key(values)
        if key in pending:
            pending.remove(key)
            return -run.cache[key][1]
        (point,) = run.evaluate([values], stage)
        return -point.objective

    stop_reason = "converged"
    try:
        scipy.optimize.minimize(
            negative_objective,
            start,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * n_variables,
            options={
                "initial_simplex": simplex,
                "xatol": _NELDER_MEAD_XATOL,
                "fatol": _NELDER_MEAD_FATOL,
                # the budget counts evaluations, enforced by _Run; scipy's own count
                # includes in-run cache hits, so it only guards against endless loops
                "maxfev": 100 * max_evaluations,
                "maxiter": 100 * max_evaluations,
            },
        )
    except _BudgetExhausted:
        stop_reason = "max_evaluations"
    return run.result(run.best_point(), stop_reason)


def differential_evolution(
    variables: Sequence[Variable],
    evaluate_batch: EvaluateBatch,
    *,
    rng: np.random.Generator,
    popsize: int = 5,
    max_generations: int = 10,
    on_point: OnPoint | None = None,
) -> Result:
    """Differential evolution on -f within the bounds, one generation per batch.

    Runs ``scipy.optimize.differential_evolution`` with ``vectorized=True`` and
    ``updating="deferred"`` (so the initial population and every generation are one
    batch each), ``polish=False`` (a gradient polish of a simulated objective wastes
    evaluations) and the start design as the first member of the initial population.

    Parameters
    ----------
    variables : sequence of Variable
        Free design variables.
    evaluate_batch : EvaluateBatch
        Called with the designs of each generation that are new to this run.
    rng : numpy.random.Generator
        The only source of randomness. To replay an interrupted run, pass a generator
        made from the same seed.
    popsize : int, default 5
        scipy's population multiplier: each generation has
        ``max(5, popsize * len(variables))`` designs.
    max_generations : int, default 10
        Generations after the initial population, >= 1 (``"max_generations"`` when
        reached; ``"converged"`` when scipy's population-spread test stops it earlier).
    on_point : callable, optional
        Called with each new point of the history.

    Returns
    -------
    Result
        ``best`` is the point with the highest objective (ties → the earliest).
    """
    function = "differential_evolution"
    variables = _check_variables(variables, function)
    if not isinstance(rng, np.random.Generator):
        raise TypeError(
            f"The 'rng' parameter of {function} must be a numpy.random.Generator "
            f"(see make_rng). Got {rng!r} instead."
        )
    popsize = _check_int(popsize, "popsize", function, 1)
    max_generations = _check_int(max_generations, "max_generations", function, 1)
    n_members = max(5, popsize * len(variables))
    run = _Run(variables, evaluate_batch, on_point, zero_stop_after=n_members)
    generation = 0

    def negative_objectives(population: np.ndarray) -> np.ndarray:
        # population : (n_variables, n_members), as scipy's vectorized mode passes it
        nonlocal generation
        designs = []
        for member in population.T:
            designs.append(
                [
                    float(min(max(value, variable.lower), variable.upper))
                    for value, variable in zip(member, variables, strict=True)
                ]
            )
        points = run.evaluate(designs, f"de generation {generation}")
        generation += 1
        return -np.array([point.objective for point in points])

    try:
        result = scipy.optimize.differential_evolution(
            negative_objectives,
            bounds=[(variable.lower, variable.upper) for variable in variables],
            x0=np.array([variable.start for variable in variables]),
            rng=rng,
            popsize=popsize,
            maxiter=max_generations,
            polish=False,
            vectorized=True,
            updating="deferred",
        )
    except _FlatObjective:
        return run.result(run.best_point(), "zero_objective")
    stop_reason = "converged" if result.success else "max_generations"
    return run.result(run.best_point(), stop_reason)


#: The optimizers by the name a task file or the CLI uses.
METHODS: dict[str, Callable[..., Result]] = {
    "coordinate": coordinate_search,
    "nelder-mead": nelder_mead,
    "differential-evolution": differential_evolution,
}
