"""Tests of gripopt.search.optimizers on synthetic objectives (no simulator)."""

import math

import numpy as np
import pytest

from gripopt.search.optimizers import (
    METHODS,
    Point,
    Variable,
    coordinate_search,
    differential_evolution,
    nelder_mead,
)

OPTIMUM = {"x": 0.3, "y": 0.7}


def plateau(design):
    """A Gaussian peak at (0.3, 0.7), cut to a flat f = 0 plateau where it is below 0.2."""
    r2 = (design["x"] - 0.3) ** 2 + (design["y"] - 0.7) ** 2
    f = math.exp(-r2 / 0.02)
    return f if f >= 0.2 else 0.0


def bowl(design):
    """A smooth bowl, maximal (f = 1) at (0.3, 0.7), with S and A as extra indices."""
    r2 = (design["x"] - 0.3) ** 2 + (design["y"] - 0.7) ** 2
    return math.exp(-r2 / 0.1)


def coupled(design):
    """A tilted ridge: the best x depends on y, so coordinate search needs several passes."""
    u = design["x"] - 0.3
    v = design["y"] - 0.7
    return math.exp(-(u * u + v * v + 1.6 * u * v) / 0.1)


class Evaluator:
    """An evaluate_batch over a design → f function that records what it was asked."""

    def __init__(self, function):
        self.function = function
        self.batches = []

    def __call__(self, designs):
        self.batches.append([dict(design) for design in designs])
        return [(self.function(d), {"S": 1.0, "A": self.function(d)}) for d in designs]

    @property
    def designs(self):
        return [design for batch in self.batches for design in batch]


def key(values):
    return tuple(sorted(values.items()))


def square(start=(0.5, 0.5)):
    return [Variable("x", 0.0, 1.0, start[0]), Variable("y", 0.0, 1.0, start[1])]


# --- coordinate search -----------------------------------------------------------------


def test_coordinate_search_finds_the_peak_from_a_plateau_start():
    # start on the f = 0 plateau; the x slice through y = 0.7 reaches the peak
    assert plateau({"x": 0.5, "y": 0.7}) == 0.0
    result = coordinate_search(square((0.5, 0.7)), Evaluator(plateau), n_points=11)
    assert result.best.values == {"x": pytest.approx(0.3, abs=1e-15), "y": pytest.approx(0.7)}
    assert result.best.objective == pytest.approx(1.0)
    assert result.stop_reason == "converged"
    # pass 1 moves x, pass 2 moves nothing and stops
    assert result.history[-1].stage == "coordinate pass 2 y"


def test_coordinate_search_records_complete_slices():
    n_points = 5
    result = coordinate_search(
        square((0.9, 0.1)), Evaluator(coupled), n_points=n_points, max_passes=3
    )
    history = result.history
    assert [point.index for point in history] == list(range(len(history)))
    assert history[0].stage == "coordinate start"
    assert history[0].values == {"x": 0.9, "y": 0.1}
    assert history[0].slice_variable is None
    assert history[0].indices == {"S": 1.0, "A": coupled({"x": 0.9, "y": 0.1})}
    slices = [history[i : i + n_points] for i in range(1, len(history), n_points)]
    assert len(history) == 1 + len(slices) * n_points
    grid = np.linspace(0.0, 1.0, n_points)
    current = dict(history[0].values)
    for number, points in enumerate(slices):
        name = "xy"[number % 2]
        other = "yx"[number % 2]
        assert {point.stage for point in points} == {f"coordinate pass {number // 2 + 1} {name}"}
        assert {point.slice_variable for point in points} == {name}
        assert [point.values[name] for point in points] == list(grid)
        assert {point.values[other] for point in points} == {current[other]}
        best = max(points, key=lambda point: point.objective)
        if best.objective > coupled(current):
            current = dict(best.values)
    assert result.best.values == current


def test_coordinate_search_stops_when_no_variable_moves():
    # the start is the peak, on both grids: no slice point is strictly better
    result = coordinate_search(square((0.3, 0.7)), Evaluator(plateau), n_points=11)
    assert result.stop_reason == "converged"
    assert len(result.history) == 1 + 2 * 11
    assert result.best.index == 0
    assert result.best.values == {"x": 0.3, "y": 0.7}


def test_every_search_stops_on_a_flat_zero_objective():
    # The start and the first slice lie on the f = 0 plateau: the search stops there
    # instead of spending its budget (the caller explains why f = 0).
    evaluator = Evaluator(plateau)
    result = coordinate_search(square((0.9, 0.1)), evaluator, n_points=11)
    assert result.stop_reason == "zero_objective"
    assert len(result.history) == 1 + 11
    assert all(point.objective == 0 for point in result.history)
    assert result.best.values == {"x": 0.9, "y": 0.1}
    simplex = nelder_mead(square((0.9, 0.1)), Evaluator(plateau), max_evaluations=30)
    assert simplex.stop_reason == "zero_objective"
    assert len(simplex.history) == 3
    flat = differential_evolution(
        square((0.9, 0.1)),
        Evaluator(lambda design: 0.0),
        rng=np.random.default_rng(0),
        max_generations=5,
    )
    assert flat.stop_reason == "zero_objective"
    assert len(flat.history) == 10  # the initial population of 5 x 2 variables
    # One positive design anywhere in the first slice keeps the search going.
    moved = coordinate_search(square((0.9, 0.7)), Evaluator(plateau), n_points=11)
    assert moved.stop_reason != "zero_objective"
    assert moved.best.objective > 0


def test_coordinate_search_ties_keep_the_current_value_then_the_lowest_grid_value():
    def step(design):
        return 1.0 if 0.35 <= design["x"] <= 0.65 else 0.0

    from_plateau = coordinate_search(square((0.0, 0.5)), Evaluator(step), n_points=11)
    assert from_plateau.best.values["x"] == pytest.approx(0.4)  # lowest of 0.4, 0.5, 0.6
    on_top = coordinate_search(square((0.6, 0.5)), Evaluator(step), n_points=11)
    assert on_top.best.values["x"] == 0.6
    assert on_top.best.index == 0


def test_coordinate_search_keeps_an_off_grid_start_better_than_its_slice():
    def peak(design):
        return math.exp(-((design["x"] - 0.33) ** 2) / 0.001)

    variables = [Variable("x", 0.0, 1.0, 0.33)]
    result = coordinate_search(variables, Evaluator(peak), n_points=5)
    assert result.best.index == 0
    assert result.best.values == {"x": 0.33}
    assert result.stop_reason == "converged"


def test_coordinate_search_repeats_passes_until_nothing_moves_or_max_passes():
    # along the tilted ridge each pass moves a little: four passes, the last moves nothing
    variables = square((0.9, 0.1))
    result = coordinate_search(variables, Evaluator(coupled), n_points=11, max_passes=10)
    assert result.stop_reason == "converged"
    assert result.history[-1].stage == "coordinate pass 4 y"
    assert result.best.values == {"x": 0.5, "y": 0.5}
    capped = coordinate_search(variables, Evaluator(coupled), n_points=11, max_passes=1)
    assert capped.stop_reason == "max_passes"
    assert len(capped.history) == 1 + 2 * 11
    assert capped.best.objective < result.best.objective


def test_coordinate_search_refine_halves_the_span_each_round():
    def peak(design):
        return math.exp(-((design["x"] - 0.33) ** 2 + (design["y"] - 0.94) ** 2) / 0.01)

    coarse = coordinate_search(square(), Evaluator(peak), n_points=5)
    refined = coordinate_search(square(), Evaluator(peak), n_points=5, refine=3)
    assert refined.best.objective > coarse.best.objective
    assert refined.history[: len(coarse.history)] == coarse.history
    for round_number in (1, 2, 3):
        for name in "xy":
            stage = f"coordinate refine {round_number} {name}"
            grid = [p.values[name] for p in refined.history if p.stage == stage]
            assert len(grid) == 5
            assert grid[-1] - grid[0] == pytest.approx(1.0 / 2**round_number)
            assert grid[0] >= 0.0 and grid[-1] <= 1.0  # near y = 1 the grid shifts inside
    assert refined.best.values["x"] == pytest.approx(0.33, abs=1 / 64)
    assert refined.best.values["y"] == pytest.approx(0.94, abs=1 / 64)


def test_in_run_cache_sends_each_design_once():
    evaluator = Evaluator(coupled)
    result = coordinate_search(square(), evaluator, n_points=5, max_passes=3, refine=2)
    requested = [key(design) for design in evaluator.designs]
    assert len(requested) == len(set(requested))
    assert result.n_evaluations == len(requested)
    assert set(requested) == {key(point.values) for point in result.history}
    assert result.n_evaluations < len(result.history)  # repeats were recorded, not re-sent


def test_on_point_sees_every_point_in_order():
    seen = []
    result = coordinate_search(square(), Evaluator(coupled), n_points=5, on_point=seen.append)
    assert tuple(seen) == result.history


# --- scipy methods ---------------------------------------------------------------------


def inside(result, variables):
    return all(
        v.lower <= point.values[v.name] <= v.upper for point in result.history for v in variables
    )


def test_nelder_mead_finds_the_bowl_optimum_inside_the_bounds():
    variables = square((0.8, 0.2))
    result = nelder_mead(variables, Evaluator(bowl), max_evaluations=100)
    assert result.best.objective > bowl({"x": 0.8, "y": 0.2})
    assert result.best.values["x"] == pytest.approx(0.3, abs=0.02)
    assert result.best.values["y"] == pytest.approx(0.7, abs=0.02)
    assert inside(result, variables)
    assert result.history[0].values == {"x": 0.8, "y": 0.2}


def test_nelder_mead_stays_inside_bounds_when_the_optimum_is_outside():
    variables = [Variable("x", 0.0, 0.2, 0.1), Variable("y", 0.5, 1.0, 0.9)]
    result = nelder_mead(variables, Evaluator(bowl), max_evaluations=80)
    assert inside(result, variables)
    assert result.best.values["x"] == pytest.approx(0.2, abs=0.01)
    assert result.best.values["y"] == pytest.approx(0.7, abs=0.02)


def test_nelder_mead_respects_the_evaluation_budget():
    evaluator = Evaluator(bowl)
    result = nelder_mead(square((0.9, 0.1)), evaluator, max_evaluations=10)
    assert result.stop_reason == "max_evaluations"
    assert result.n_evaluations == len(evaluator.designs) <= 10
    assert len(evaluator.batches[0]) == 3  # the initial simplex is one batch


def test_differential_evolution_finds_the_bowl_optimum_one_batch_per_generation():
    variables = square((0.9, 0.1))
    evaluator = Evaluator(bowl)
    result = differential_evolution(
        variables, evaluator, rng=np.random.default_rng(3), popsize=5, max_generations=20
    )
    assert result.best.values["x"] == pytest.approx(0.3, abs=0.05)
    assert result.best.values["y"] == pytest.approx(0.7, abs=0.05)
    assert inside(result, variables)
    assert result.history[0].values == pytest.approx({"x": 0.9, "y": 0.1})  # x0 is member 0
    generations = [p.stage for p in result.history]
    assert generations[:10] == ["de generation 0"] * 10  # max(5, popsize * 2) members
    assert len(evaluator.batches) == len(set(generations))


def test_methods_table():
    assert {
        "coordinate": coordinate_search,
        "nelder-mead": nelder_mead,
        "differential-evolution": differential_evolution,
    } == METHODS


# --- determinism and resume by replay --------------------------------------------------

RUNS = {
    "coordinate": lambda evaluate: coordinate_search(
        square((0.9, 0.1)), evaluate, n_points=5, max_passes=3, refine=1
    ),
    "nelder-mead": lambda evaluate: nelder_mead(square((0.9, 0.1)), evaluate, max_evaluations=40),
    "differential-evolution": lambda evaluate: differential_evolution(
        square(), evaluate, rng=np.random.default_rng(11), popsize=3, max_generations=5
    ),
}


@pytest.mark.parametrize("method", sorted(RUNS))
def test_same_inputs_give_the_same_history(method):
    first = RUNS[method](Evaluator(coupled))
    second = RUNS[method](Evaluator(coupled))
    assert first.history == second.history
    assert first == second


@pytest.mark.parametrize("method", sorted(RUNS))
@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.7])
def test_an_interrupted_run_resumed_by_replay_ends_with_the_same_history(method, fraction):
    uninterrupted = RUNS[method](Evaluator(coupled))
    n_interrupt = int(fraction * uninterrupted.n_evaluations)

    persisted = {}  # design → (f, indices): the caller's store

    def interrupted(designs):
        results = []
        for design in designs:
            if len(persisted) == n_interrupt:
                raise KeyboardInterrupt
            persisted[key(design)] = (coupled(design), {"S": 1.0})
            results.append(persisted[key(design)])
        return results

    with pytest.raises(KeyboardInterrupt):
        RUNS[method](interrupted)
    assert len(persisted) == n_interrupt

    missing = []

    def replay(designs):
        results = []
        for design in designs:
            if key(design) not in persisted:
                missing.append(key(design))
                persisted[key(design)] = (coupled(design), {"S": 1.0})
            results.append(persisted[key(design)])
        return results

    resumed = RUNS[method](replay)
    assert resumed.history == tuple(
        Point(p.index, p.values, p.objective, {"S": 1.0}, p.stage, p.slice_variable)
        for p in uninterrupted.history
    )
    assert resumed.best.values == uninterrupted.best.values
    assert resumed.stop_reason == uninterrupted.stop_reason
    assert len(missing) == uninterrupted.n_evaluations - n_interrupt
    all_designs = {key(point.values) for point in uninterrupted.history}
    assert set(missing) == all_designs - set(list(persisted)[:n_interrupt])


# --- contract and validation -----------------------------------------------------------


def test_point_round_trips_through_a_dict():
    point = Point(3, {"x": 0.1}, 0.5, {"S": 0.9}, "coordinate pass 1 x", "x")
    assert Point.from_dict(point.to_dict()) == point


def test_variable_rejects_a_start_outside_the_bounds():
    with pytest.raises(ValueError, match=r"'start' of variable 'd' must be a float in the range"):
        Variable("d", 0.0, 0.01, 0.02)
    with pytest.raises(ValueError, match="lower < upper"):
        Variable("d", 0.01, 0.01, 0.01)


def test_invalid_parameters_name_the_parameter_and_the_range():
    message = (
        r"The 'n_points' parameter of coordinate_search must be an int in the range "
        r"\[2, inf\). Got 1 instead."
    )
    with pytest.raises(ValueError, match=message):
        coordinate_search(square(), Evaluator(bowl), n_points=1)
    with pytest.raises(ValueError, match="unique names"):
        coordinate_search(square() + square(), Evaluator(bowl))
    with pytest.raises(ValueError, match="'max_evaluations' parameter of nelder_mead"):
        nelder_mead(square(), Evaluator(bowl), max_evaluations=2)
    with pytest.raises(TypeError, match="numpy.random.Generator"):
        differential_evolution(square(), Evaluator(bowl), rng=0)


def test_an_evaluator_returning_the_wrong_number_of_results_is_an_error():
    with pytest.raises(ValueError, match="one \\(objective, indices\\) per design"):
        coordinate_search(square(), lambda designs: [(0.5, {})])


def test_a_non_finite_objective_is_an_error():
    with pytest.raises(ValueError, match="finite objective"):
        coordinate_search(square(), lambda designs: [(math.nan, {})] * len(designs))
