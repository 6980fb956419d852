"""The default search (``optimizer.method: auto``): screen, race, refine, call ties.

The objective f of a finger design is rough (narrow ridges with cliffs to 0, where a
cutout cages the part at the end stop or its walls self-lock) and noisy (a 0.1 µm
change of a design moves f by about 0.01). A search that walks it coordinate by
coordinate misses a diagonal ridge; a search that takes the highest f ranks noise. So:

1. **Screen.** A scrambled Sobol set of designs over the whole box (seeded from the
   task), the start design and 3 values of each variable through it (what a coordinate
   search's first pass sees), each on the *first* trials of the task's trial set.
   Every design sees the same trials (common random numbers), so differences between
   designs are not differences of luck.
2. **Race** (successive halving with paired elimination). At each fidelity step the
   best third by f go on to twice the trials, up to the whole set; on the way a design
   leaves as soon as a *paired* interval of f(design) - f(leader), over the trials
   both ran (the bootstrap's error of the difference), lies wholly below 0.
3. **Refine.** Rounds of the same race in a box around the best design on the whole
   set, half as wide each round, while the budget lasts: a Sobol set of 16 designs in
   the box (the last round as many as fit, down to 4), raced up to the whole set. A
   design outside the feasible set costs nothing, so rounds that simulate nothing end
   the refinement after ``MAX_EMPTY_ROUNDS`` in a row.
   Only designs that reach the whole set can be chosen, and every step is a batch of
   designs that runs in parallel (a simplex method asks for one design at a time, and
   two workers then idle half the time).
4. **Ties.** Every design run on the whole set whose paired interval against the
   highest f contains 0 ties with it. The run picks among the ties by the caller's
   ``preference`` (gripopt: more compact K, then less material V, then lower stress T;
   values within ``PREFERENCE_TOLERANCE`` are equal, and the highest f decides what
   the preferences leave) and lists them with their intervals.

The algorithm sees designs only through two callables, so it runs on a synthetic
objective in the tests as on the simulator in a run:

- ``evaluate_at(designs, n_trials)`` returns ``(objective, indices)`` per design on the
  first ``n_trials`` perturbed trials (per variant) of the one trial set;
- ``resample_at(designs, n_trials)`` returns per design the objective recomputed on each
  of the same bootstrap resamples of those trials — the same resamples for every design
  (so the difference of two designs' arrays is the paired bootstrap of their difference).

Like the other methods it asks for designs as a function of the returned values only
(no clock, no global random state): a replay against a store of the evaluations already
made asks for the same designs and ends with the same history, bit for bit.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gripopt.search.optimizers import (
    CACHE_DECIMALS,
    OnPoint,
    Point,
    Result,
    Variable,
    _append_points,
    _check_int,
    _check_variables,
    _checked_results,
)

__all__ = [
    "ETA",
    "EvaluateAt",
    "RaceStep",
    "ResampleAt",
    "Simulated",
    "Tie",
    "auto_search",
    "plan_screen",
]

#: Successive halving keeps the best 1/ETA of the designs at each fidelity step.
ETA = 3
#: The share of the budget the global screen's race may take; refinement rounds get the
#: rest.
SCREEN_SHARE = 0.5
#: Screens have 2^m designs (a Sobol set's balanced sizes), at least this many, beside
#: AXIS_POINTS values of each variable through the start.
MIN_SCREEN = 8
AXIS_POINTS = 3
#: Designs of each refinement round (a power of two); the last round has as many as the
#: budget leaves room for, down to MIN_LOCAL.
N_LOCAL = 16
MIN_LOCAL = 4
#: Half-width of the first refinement box, as a fraction of each span; each further
#: round divides it by SHRINK. The magnet's screen, 16 designs in 4 variables, is spaced
#: ~0.5 of each span (16^(-1/4)), so the first box reaches 0.4 of the way to the screen's
#: next design. Measured on the magnet's five seeds (docs/search.md, "Measured"): with
#: 0.2 the chosen designs score f 0.7681 on average on the fresh sets, with 0.15 0.7670
#: and with 0.25 0.7615; on the bundled trial set 0.2 comes within 0.003 of the dense
#: grid's best, 0.15 within 0.015.
LOCAL_WIDTH = 0.2
SHRINK = 2.0
#: The paired test drops designs only from this many trials per variant on: on fewer, a
#: bootstrap under-states the spread and the first trials are a small sample of the set
#: (a dowel-pin design scored f 0.82 on 5 trials and 0.51 on 10), so the best-third cut
#: alone decides.
MIN_PAIRED_TRIALS = 20
#: Each step keeps at least this many designs (the best-third cut of a small race).
MIN_KEPT = 2
#: Consecutive refinement rounds that simulate nothing (every design outside the feasible
#: set, or already evaluated) that end the refinement although budget is left: each
#: round's box is smaller and its Sobol set new, so one empty round may be followed by a
#: feasible one, but rounds that cost nothing would otherwise go on for ever.
MAX_EMPTY_ROUNDS = 3
#: Preference values of tied designs closer than this are equal (the indices are in
#: [0, 1]): a tie is then decided by the next preference, and finally by the highest f.
PREFERENCE_TOLERANCE = 0.01
#: Central level of the paired intervals (two-sided).
LEVEL = 0.95
#: Sobol stream of the screen, apart from the trial set's streams of the same seed;
#: refinement round r draws from stream + r.
SCREEN_STREAM = 0x5C4EE7

#: Evaluates designs (name → SI value) on the first ``n_trials`` perturbed trials per
#: variant; returns ``(objective, indices)`` per design, in order.
EvaluateAt = Callable[[list[dict[str, float]], int], list[tuple[float, dict[str, Any]]]]
#: Whether a design evaluated on the first ``n_trials`` trials was simulated: one that
#: was not (outside the feasible set, its fingers cannot be built) costs no trials.
Simulated = Callable[[dict[str, float], int], bool]
#: Per design, the objective on each of the common bootstrap resamples of the first
#: ``n_trials`` trials: a (n_resamples,) array, the same resamples for every design.
ResampleAt = Callable[[list[dict[str, float]], int], list[np.ndarray]]


@dataclass(frozen=True)
class RaceStep:
    """One design at one fidelity step of the race, for the race figure.

    Parameters
    ----------
    round : str
        ``"screen"`` or ``"refine r"``.
    n_trials : int
        Perturbed trials per variant at this step.
    index : int
        The design's point in the history at this step.
    objective : float
        f at this step.
    interval : (float, float) or None
        Bootstrap interval of f at this step (``LEVEL``); None for a design dropped
        without a comparison (f = 0, or outside the best third).
    difference : (float, float) or None
        Paired interval of f(design) - f(leader) at this step; None for the leader.
    outcome : str
        ``"leader"``, ``"advanced"``, ``"dropped: worse than the leader"`` (the paired
        interval lies below 0), ``"dropped: not in the best third"``, ``"dropped: f = 0"``
        or ``"finalist"`` (on the whole set).
    """

    round: str
    n_trials: int
    index: int
    objective: float
    interval: tuple[float, float] | None
    difference: tuple[float, float] | None
    outcome: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "round": self.round,
            "n_trials": self.n_trials,
            "index": self.index,
            "objective": self.objective,
            "interval": None if self.interval is None else list(self.interval),
            "difference": None if self.difference is None else list(self.difference),
            "outcome": self.outcome,
        }


@dataclass(frozen=True)
class Tie:
    """A design on the whole trial set that the paired comparison cannot separate from
    the highest f found.

    Parameters
    ----------
    index : int
        Its first point in the history on the whole set.
    objective : float
        Its f.
    difference : (float, float)
        Paired interval of f(design) - f(highest); (0, 0) for the highest itself.
    """

    index: int
    objective: float
    difference: tuple[float, float]

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "objective": self.objective,
            "difference": list(self.difference),
        }


@dataclass(frozen=True)
class ScreenPlan:
    """How a budget is spent (:func:`plan_screen`): the global screen's size, the designs
    at each of its fidelity steps (at most: the paired test may leave fewer), its cost,
    the cost (trials) and the points of one refinement round of ``N_LOCAL`` designs, and
    whether the start's axes are in the screen."""

    n_screen: int
    n_per_step: tuple[int, ...]
    screen_cost: int
    round_cost: int
    round_points: int
    with_axes: bool = True


def _race_counts(n_designs: int, n_levels: int) -> tuple[int, ...]:
    counts = [n_designs]
    for _ in range(n_levels - 1):
        counts.append(min(counts[-1], max(MIN_KEPT, math.ceil(counts[-1] / ETA))))
    return tuple(counts)


def _race_cost(n_designs: int, levels: Sequence[int], trial_cost: Callable[[int], int]) -> int:
    return sum(n * trial_cost(k) for n, k in zip(_race_counts(n_designs, len(levels)), levels))


def plan_screen(
    levels: Sequence[int], trial_cost: Callable[[int], int], budget: int, n_axis: int = 0
) -> ScreenPlan:
    """The largest global screen — a Sobol set of 2^m designs (at least ``MIN_SCREEN``)
    beside ``n_axis`` designs on the start's axes — whose race takes at most
    ``SCREEN_SHARE`` of ``budget`` (trials). The axes are left out
    (``with_axes=False``) where even the smallest screen with them would take more."""
    with_axes = _race_cost(MIN_SCREEN + n_axis, levels, trial_cost) <= SCREEN_SHARE * budget
    n_axis = n_axis if with_axes else 0
    n_screen = MIN_SCREEN
    while _race_cost(2 * n_screen + n_axis, levels, trial_cost) <= SCREEN_SHARE * budget:
        n_screen *= 2
    return ScreenPlan(
        n_screen,
        _race_counts(n_screen + n_axis, len(levels)),
        _race_cost(n_screen + n_axis, levels, trial_cost),
        _race_cost(N_LOCAL, levels, trial_cost),
        sum(_race_counts(N_LOCAL, len(levels))),
        with_axes,
    )


class _Race:
    """The history of an auto run: points at every fidelity, one cache per fidelity."""

    def __init__(
        self,
        variables: tuple[Variable, ...],
        evaluate_at: EvaluateAt,
        resample_at: ResampleAt,
        trial_cost: Callable[[int], int],
        simulated: Simulated | None,
        on_point: OnPoint | None,
    ):
        self.variables = variables
        self.names = tuple(v.name for v in variables)
        self.evaluate_at, self.resample_at = evaluate_at, resample_at
        self.trial_cost = trial_cost
        self.simulated = simulated
        self.on_point = on_point
        self.history: list[Point] = []
        self.cache: dict[tuple[int, tuple[float, ...]], tuple[dict, float, dict]] = {}
        self.resamples: dict[tuple[int, tuple[float, ...]], np.ndarray] = {}
        self.n_evaluations = 0
        self.n_trials_used = 0

    def key(self, values: dict[str, float]) -> tuple[float, ...]:
        # + 0.0 folds -0.0 into 0.0 so the two zeros are one design
        return tuple(round(float(values[name]), CACHE_DECIMALS) + 0.0 for name in self.names)

    def evaluate(
        self, designs: Sequence[dict[str, float]], n_trials: int, stage: str
    ) -> list[Point]:
        """Evaluate designs at ``n_trials`` (new ones in one batch) and record points."""
        keys = [self.key(d) for d in designs]
        missing: dict[tuple[float, ...], dict[str, float]] = {}
        for key, design in zip(keys, designs):
            if (n_trials, key) not in self.cache and key not in missing:
                missing[key] = {name: float(design[name]) for name in self.names}
        if missing:
            requested = list(missing.values())
            returned = self.evaluate_at([dict(v) for v in requested], n_trials)
            checked = _checked_results(returned, requested, "evaluate_at")
            for key, values, (objective, indices) in zip(missing, requested, checked):
                self.cache[(n_trials, key)] = (values, objective, indices)
            self.n_evaluations += len(requested)
            # A design never simulated (outside the feasible set) costs nothing.
            n_costly = sum(
                1
                for values in requested
                if self.simulated is None or self.simulated(dict(values), n_trials)
            )
            self.n_trials_used += n_costly * self.trial_cost(n_trials)
        return _append_points(
            self.history,
            self.on_point,
            [self.cache[(n_trials, key)] for key in keys],
            stage=stage,
            n_trials=n_trials,
        )

    def on_whole_set(self, full: int) -> list[Point]:
        """The first point of each design evaluated on the whole set."""
        return _distinct([p for p in self.history if p.n_trials == full], self)

    def resampled(self, points: Sequence[Point], n_trials: int) -> list[np.ndarray]:
        """The bootstrap arrays of ``points`` at ``n_trials`` (each design once)."""
        keys = [self.key(p.values) for p in points]
        missing = {}
        for key, point in zip(keys, points):
            if (n_trials, key) not in self.resamples:
                missing.setdefault(key, dict(point.values))
        if missing:
            arrays = self.resample_at(list(missing.values()), n_trials)
            for key, array in zip(missing, arrays):
                self.resamples[(n_trials, key)] = np.asarray(array, dtype=float)
        return [self.resamples[(n_trials, key)] for key in keys]


def _interval(samples: np.ndarray) -> tuple[float, float]:
    """Percentile interval of a design's bootstrapped f (what the reports show)."""
    tail = 50.0 * (1.0 - LEVEL)
    low, high = np.percentile(samples, [tail, 100.0 - tail])
    return float(low), float(high)


def _paired(
    point: Point, samples: np.ndarray, leader: Point, leader_samples: np.ndarray
) -> tuple[float, float]:
    """Interval of f(point) - f(leader): the observed difference ± z times the standard
    error of the paired bootstrap differences.

    Not the differences' percentiles: A rests on the spread of the final poses, so a
    design whose f is low because of a few stray trials has resamples without them in
    which it scores like the leader. Its bootstrap of the difference has a long tail up
    to 0 (measured on the magnet: f 0.238 against 0.760, percentiles [-0.62, +0.013]),
    which would call it a tie; centred on the observed difference it is none.
    """
    z = statistics.NormalDist().inv_cdf(0.5 + LEVEL / 2)
    difference = point.objective - leader.objective
    error = float(np.std(samples - leader_samples, ddof=1)) if len(samples) > 1 else 0.0
    return difference - z * error, difference + z * error


def _distinct(points: Sequence[Point], race: _Race) -> list[Point]:
    """The first point of each design, in order."""
    seen, distinct = set(), []
    for point in points:
        key = race.key(point.values)
        if key not in seen:
            seen.add(key)
            distinct.append(point)
    return distinct


def _ranked(points: Sequence[Point]) -> list[Point]:
    # highest f first; equal f → the earlier point
    return sorted(points, key=lambda p: (-p.objective, p.index))


def auto_search(
    variables: Sequence[Variable],
    evaluate_at: EvaluateAt,
    resample_at: ResampleAt,
    *,
    levels: Sequence[int],
    trial_cost: Callable[[int], int],
    budget: int,
    seed: int,
    preference: Callable[[Point], tuple] | None = None,
    simulated: Simulated | None = None,
    on_point: OnPoint | None = None,
    on_leader: Callable[[Point, tuple[float, float], int], None] | None = None,
) -> Result:
    """Screen, race, refine and call ties (the module's docstring says how).

    Parameters
    ----------
    variables : sequence of Variable
        Free design variables; each ``start`` is the screen's first design.
    evaluate_at : EvaluateAt
        Called with the designs new to the run at a fidelity, in batches.
    resample_at : ResampleAt
        Called with designs already evaluated at that fidelity.
    levels : sequence of int
        Fidelity steps, perturbed trials per variant, increasing; the last is the whole
        trial set (one step: no race, every design runs on the whole set).
    trial_cost : callable
        Trials simulated for one design at a fidelity (references and variants counted).
    budget : int
        Trials the run may use (designs answered from a store count too: the designs a
        run asks for must not depend on what is stored). The global screen's race
        always runs; refinement rounds start while one more fits.
    seed : int
        Seeds the Sobol sets of the screen and the refinement rounds.
    preference : callable, optional
        Orders the tied designs, higher preferred, entry by entry (a tuple of floats;
        values within ``PREFERENCE_TOLERANCE`` are equal; NaN ranks lowest). What the
        entries leave equal, and a run without it, the highest f decides.
    simulated : callable, optional
        ``simulated(design, n_trials)``, asked after ``evaluate_at``: False for a design
        that was never simulated (outside the feasible set), which then costs nothing
        of the budget. Without it every design costs ``trial_cost``. (Feasibility is a
        function of the design alone, so the designs asked for still do not depend on
        what a store holds.)
    on_point : callable, optional
        Called with each new point of the history.
    on_leader : callable, optional
        ``on_leader(point, interval, trials_used)`` when a fidelity step is decided
        (its leader) and at the end (the chosen design), with the bootstrap interval of
        its f and the trials used so far.

    Returns
    -------
    Result
        ``best`` is the chosen design among the ties (its first point on the whole set);
        ``ties`` lists the tied designs, the highest f first; ``race`` every contender's
        f and intervals per step; ``stop_reason`` "budget" (the refinement rounds used
        what the budget allows), "no_feasible_refinement" (``MAX_EMPTY_ROUNDS`` rounds in
        a row simulated nothing, budget left) or "zero_objective" (every screened design
        scored f = 0).
    """
    function = "auto_search"
    variables = _check_variables(variables, function)
    budget = _check_int(budget, "budget", function, 1)
    levels = tuple(_check_int(k, "levels", function, 1) for k in levels)
    if not levels or list(levels) != sorted(set(levels)):
        raise ValueError(
            f"The 'levels' parameter of {function} must be a non-empty, strictly "
            f"increasing sequence of int. Got {levels!r} instead."
        )
    full = levels[-1]
    race = _Race(variables, evaluate_at, resample_at, trial_cost, simulated, on_point)
    lowers = np.array([v.lower for v in variables])
    uppers = np.array([v.upper for v in variables])
    steps: list[RaceStep] = []

    def sobol(n_designs: int, stream: int) -> np.ndarray:
        from scipy.stats import qmc

        sampler = qmc.Sobol(
            d=len(variables),
            scramble=True,
            rng=np.random.default_rng(np.random.SeedSequence([seed, stream])),
        )
        return sampler.random_base2(int(math.log2(n_designs)))

    def as_designs(rows: np.ndarray) -> list[dict[str, float]]:
        return [dict(zip(race.names, (float(x) for x in row))) for row in rows]

    # 1. The global screen: the start design, the start's axes (what a coordinate search's
    # first pass sees), then a Sobol set (2^m designs with the start).
    start = {v.name: v.start for v in variables}
    axes = _axis_designs(variables)
    plan = plan_screen(levels, trial_cost, budget, len(axes))
    if not plan.with_axes:
        axes = []
    unit = sobol(plan.n_screen, SCREEN_STREAM)[: plan.n_screen - 1]
    designs = [start, *axes, *as_designs(lowers + unit * (uppers - lowers))]
    screened = _distinct(race.evaluate(designs, levels[0], f"screen {levels[0]} trials"), race)
    if all(p.objective == 0 for p in screened):
        return Result(
            best=screened[0],
            history=tuple(race.history),
            n_evaluations=race.n_evaluations,
            stop_reason="zero_objective",
        )
    _race_round(race, screened, levels, "screen", steps, on_leader)

    # 2. Refinement rounds around the best design on the whole set, while one fits: of
    # N_LOCAL designs, or the largest power of two down to MIN_LOCAL that fits the rest.
    round_number = empty_rounds = 0
    stop_reason = "budget"
    while True:
        n_local = N_LOCAL
        while (
            n_local > MIN_LOCAL
            and race.n_trials_used + _race_cost(n_local, levels, trial_cost) > budget
        ):
            n_local //= 2
        if race.n_trials_used + _race_cost(n_local, levels, trial_cost) > budget:
            break
        round_number += 1
        center = np.array([_ranked(race.on_whole_set(full))[0].values[n] for n in race.names])
        half = LOCAL_WIDTH / SHRINK ** (round_number - 1) * (uppers - lowers)
        low = np.maximum(lowers, center - half)
        high = np.minimum(uppers, center + half)
        unit = sobol(n_local, SCREEN_STREAM + round_number)
        name = f"refine {round_number}"
        used_before = race.n_trials_used
        local = _distinct(
            race.evaluate(
                as_designs(low + unit * (high - low)), levels[0], f"{name} {levels[0]} trials"
            ),
            race,
        )
        _race_round(race, local, levels, name, steps, on_leader)
        empty_rounds = empty_rounds + 1 if race.n_trials_used == used_before else 0
        if empty_rounds == MAX_EMPTY_ROUNDS:
            stop_reason = "no_feasible_refinement"
            break

    # 3. Ties with the highest f on the whole set, and the preferred one among them.
    ranked = _ranked(race.on_whole_set(full))
    highest = ranked[0]
    arrays = race.resampled(ranked, full)
    ties = [Tie(highest.index, highest.objective, (0.0, 0.0))]
    for point, array in zip(ranked[1:], arrays[1:]):
        difference = _paired(point, array, highest, arrays[0])
        if point.objective > 0 and difference[1] >= 0:
            ties.append(Tie(point.index, point.objective, difference))
    chosen = highest
    if preference is not None:
        chosen = _preferred([race.history[t.index] for t in ties], preference)
    if on_leader is not None:
        on_leader(chosen, _interval(race.resampled([chosen], full)[0]), race.n_trials_used)
    return Result(
        best=chosen,
        history=tuple(race.history),
        n_evaluations=race.n_evaluations,
        stop_reason=stop_reason,
        ties=tuple(ties),
        race=tuple(steps),
    )


def _race_round(
    race: _Race,
    alive: list[Point],
    levels: Sequence[int],
    name: str,
    steps: list[RaceStep],
    on_leader,
) -> None:
    """Race designs already evaluated at ``levels[0]`` up to the whole set: at each step
    the best third (f > 0) goes on, minus those the paired test puts below the leader;
    every design's fate is appended to ``steps``."""
    for position, n_trials in enumerate(levels):
        if position > 0:
            alive = race.evaluate([p.values for p in alive], n_trials, f"{name} {n_trials} trials")
        is_last = position == len(levels) - 1
        ranked = [p for p in _ranked(alive) if p.objective > 0] or _ranked(alive)[:1]
        n_keep = len(ranked) if is_last else max(MIN_KEPT, math.ceil(len(alive) / ETA))
        contenders = ranked[:n_keep]
        arrays = race.resampled(contenders, n_trials)
        leader = contenders[0]
        kept = [leader]
        steps.append(
            _fate(
                name,
                n_trials,
                leader,
                _interval(arrays[0]),
                outcome="finalist" if is_last else "leader",
            )
        )
        for point, array in zip(contenders[1:], arrays[1:]):
            difference = _paired(point, array, leader, arrays[0])
            if n_trials >= MIN_PAIRED_TRIALS and difference[1] < 0:
                outcome = "dropped: worse than the leader"
            else:
                outcome = "finalist" if is_last else "advanced"
                kept.append(point)
            steps.append(
                _fate(name, n_trials, point, _interval(array), difference, outcome=outcome)
            )
        for point in ranked[n_keep:]:
            steps.append(_fate(name, n_trials, point, outcome="dropped: not in the best third"))
        for point in alive:
            if point.objective == 0 and point is not leader:
                # recorded as 0.0, whatever the sign of a zero f
                steps.append(
                    RaceStep(name, n_trials, point.index, 0.0, None, None, "dropped: f = 0")
                )
        if on_leader is not None:
            on_leader(leader, _interval(arrays[0]), race.n_trials_used)
        alive = kept


def _fate(
    name: str,
    n_trials: int,
    point: Point,
    interval: tuple[float, float] | None = None,
    difference: tuple[float, float] | None = None,
    *,
    outcome: str,
) -> RaceStep:
    """The race figure's record of ``point`` at a step of round ``name``."""
    return RaceStep(name, n_trials, point.index, point.objective, interval, difference, outcome)


def _axis_designs(variables: Sequence[Variable]) -> list[dict[str, float]]:
    """``AXIS_POINTS`` evenly spaced values of each variable, the others at the start
    (the start itself left out): on a task whose best design lies on an axis through
    the start, the screen then sees it as the coordinate search's first pass does (the
    dowel pin: f 0.831 at d 5 mm, w 1.25 mm, α 90°/60°, off every design of a Sobol
    screen of 32)."""
    start = {v.name: v.start for v in variables}
    designs = []
    for variable in variables:
        for value in np.linspace(variable.lower, variable.upper, AXIS_POINTS):
            if float(value) != variable.start:
                designs.append({**start, variable.name: float(value)})
    return designs


def _preferred(candidates: Sequence[Point], preference: Callable[[Point], tuple]) -> Point:
    """The tie a user prefers: by each entry of ``preference`` in turn, only the candidates
    within ``PREFERENCE_TOLERANCE`` of the best value stay (a NaN entry, an index the
    family lacks, decides nothing); among those left the highest f, then the earliest.

    Lexicographic with a tolerance: the magnet's ties differ in V by 0.0007 (of 0.506),
    no saving of material a user would trade f for, and choosing on it took a tie of
    f 0.7516 over one of 0.7571 (0.7492 against 0.7706 on a fresh set)."""

    def missing(value) -> bool:
        return isinstance(value, float) and math.isnan(value)

    keys = {p.index: preference(p) for p in candidates}
    remaining = list(candidates)
    for position in range(len(keys[remaining[0].index])):
        numbers = [
            keys[p.index][position] for p in remaining if not missing(keys[p.index][position])
        ]
        if numbers:
            best = max(numbers)
            remaining = [
                p
                for p in remaining
                if not missing(keys[p.index][position])
                and keys[p.index][position] >= best - PREFERENCE_TOLERANCE
            ]
    return max(remaining, key=lambda p: (p.objective, -p.index))
