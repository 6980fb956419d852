"""The auto search (screen, race, refine, ties) on synthetic objectives with a known best
and Gaussian per-trial noise: no simulator, so it can be run for many noise seeds."""

import hashlib
import math

import numpy as np
import pytest

from gripopt.search import race
from gripopt.search.optimizers import Variable

N_TRIALS = 40
LEVELS = (5, 10, 20, 40)
N_RESAMPLES = 400


class Synthetic:
    """f(design) on a trial set: the mean over its first k trials of true(design) plus
    noise, part of it common to every design on a trial (common random numbers) and part
    the design's own. ``resample_at`` uses the same resamples for every design."""

    def __init__(self, true, sigma, noise_seed, common_share=0.5):
        self.true, self.sigma = true, sigma
        self.noise_seed = noise_seed
        self.common = np.random.default_rng([noise_seed, 1]).standard_normal(N_TRIALS)
        self.common_share = common_share
        self.n_evaluated = 0

    def trials(self, design):
        text = repr(tuple(round(design[k], 12) for k in sorted(design)))
        own_seed = int(hashlib.sha256(text.encode()).hexdigest()[:8], 16)
        own = np.random.default_rng([self.noise_seed, own_seed]).standard_normal(N_TRIALS)
        a = math.sqrt(self.common_share)
        noise = a * self.common + math.sqrt(1 - self.common_share) * own
        return self.true(design) + self.sigma * noise

    def evaluate_at(self, designs, n_trials):
        self.n_evaluated += len(designs)
        out = []
        for design in designs:
            f = float(np.mean(self.trials(design)[:n_trials]))
            out.append((max(f, 0.0) if self.true(design) > 0 else 0.0, {"x": design["x"]}))
        return out

    def resample_at(self, designs, n_trials):
        picks = np.random.default_rng([7, n_trials]).integers(0, n_trials, (N_RESAMPLES, n_trials))
        return [self.trials(design)[:n_trials][picks].mean(axis=1) for design in designs]


def peak(design):
    """A narrow diagonal ridge with its top 0.8 at (0.7, 0.3), and a cliff to 0 for
    x < 0.15 (where a cutout would cage the part)."""
    x, y = design["x"], design["y"]
    if x < 0.15:
        return 0.0
    along, across = (x - 0.7) + (y - 0.3), (x - 0.7) - (y - 0.3)
    return 0.8 - 0.3 * along**2 - 4.0 * across**2


VARIABLES = [Variable("x", 0.0, 1.0, 0.0), Variable("y", 0.0, 1.0, 0.5)]


def cost(n_trials):
    return n_trials + 1


def run(objective, budget=1200, seed=1, preference=None):
    return race.auto_search(
        VARIABLES,
        objective.evaluate_at,
        objective.resample_at,
        levels=LEVELS,
        trial_cost=cost,
        budget=budget,
        seed=seed,
        preference=preference,
    )


def test_the_true_best_wins_at_the_stated_rate():
    # The noise of f on the whole set: sigma / sqrt(40) = 0.0047. The chosen design's
    # true f is within 0.02 (about 4 of those) of the true best in at least 18 of 20
    # noise seeds: the stated rate of the race (90 %).
    hits = 0
    for noise_seed in range(20):
        objective = Synthetic(peak, sigma=0.03, noise_seed=noise_seed)
        result = run(objective, seed=noise_seed)
        hits += peak(result.best.values) >= 0.8 - 0.02
    assert hits >= 18


def test_the_budget_is_kept_and_every_step_is_on_the_record():
    objective = Synthetic(peak, sigma=0.03, noise_seed=3)
    result = run(objective, budget=1200)
    used = sum(
        cost(p.n_trials)
        for p in {(p.n_trials, tuple(p.values.values())): p for p in result.history}.values()
    )
    assert used <= 1200
    assert {p.n_trials for p in result.history} == set(LEVELS)
    assert result.best.n_trials == N_TRIALS
    for name in {step.round for step in result.race}:
        steps = [step.n_trials for step in result.race if step.round == name]
        assert steps == sorted(steps) and steps[-1] == N_TRIALS
    assert result.stop_reason == "budget"
    assert any(step.round == "refine 1" for step in result.race)


def test_designs_outside_the_feasible_set_cost_none_of_the_budget():
    # x < 0.4 is infeasible, 40 % of the box (never simulated, f = 0, as stage 1 or an
    # unbuildable finger would make it): those designs cost nothing, so the same budget
    # buys more simulated designs, and what is simulated still keeps to the budget.
    def fenced(design):
        return peak(design) if design["x"] >= 0.4 else 0.0

    def simulated(design, n_trials):
        return design["x"] >= 0.4

    def costly(result):
        return {
            (p.n_trials, tuple(p.values.values())): p
            for p in result.history
            if simulated(p.values, p.n_trials)
        }.values()

    counted = run(Synthetic(fenced, sigma=0.03, noise_seed=3), budget=1200, seed=3)
    objective = Synthetic(fenced, sigma=0.03, noise_seed=3)
    free = race.auto_search(
        VARIABLES,
        objective.evaluate_at,
        objective.resample_at,
        levels=LEVELS,
        trial_cost=cost,
        budget=1200,
        seed=3,
        simulated=simulated,
    )
    assert sum(not simulated(p.values, p.n_trials) for p in free.history) >= 5
    assert sum(cost(p.n_trials) for p in costly(free)) <= 1200
    assert len(costly(free)) > len(costly(counted))
    assert fenced(free.best.values) >= 0.8 - 0.02


def test_refinement_ends_when_rounds_simulate_nothing():
    # Only the start is feasible: every refinement round around it is free, and without
    # an end the rounds would go on for ever.
    def only_start(design):
        return 0.5 if (design["x"], design["y"]) == (0.0, 0.5) else 0.0

    def simulated(design, n_trials):
        return only_start(design) > 0

    objective = Synthetic(only_start, sigma=0.01, noise_seed=1)
    result = race.auto_search(
        VARIABLES,
        objective.evaluate_at,
        objective.resample_at,
        levels=LEVELS,
        trial_cost=cost,
        budget=1200,
        seed=1,
        simulated=simulated,
    )
    assert result.best.values == {"x": 0.0, "y": 0.5}
    assert {step.round for step in result.race} == {
        "screen",
        *(f"refine {r + 1}" for r in range(race.MAX_EMPTY_ROUNDS)),
    }
    assert result.stop_reason == "no_feasible_refinement"


def test_the_search_replays_bit_for_bit():
    first = run(Synthetic(peak, sigma=0.03, noise_seed=5))
    second = run(Synthetic(peak, sigma=0.03, noise_seed=5))
    assert [p.to_dict() for p in first.history] == [p.to_dict() for p in second.history]
    assert first.best == second.best and first.ties == second.ties


def plateau(design):
    """f = 0.7 wherever x >= 0.5: every design there is equally good."""
    return 0.7 if design["x"] >= 0.5 else 0.7 - 0.5 * (0.5 - design["x"])


def test_ties_are_declared_where_the_gap_is_below_the_noise_and_broken_by_preference():
    objective = Synthetic(plateau, sigma=0.05, noise_seed=2)
    result = run(objective, preference=lambda p: (-p.values["y"],))
    assert len(result.ties) >= 2
    tied = [result.history[t.index] for t in result.ties]
    # every tie is on the plateau or within the noise of it (0.05 / sqrt(40) ~ 0.008)
    assert all(plateau(p.values) >= 0.7 - 0.03 for p in tied)
    for tie in result.ties:
        assert tie.difference[0] <= 0 <= tie.difference[1] or tie.difference == (0.0, 0.0)
    # the preferred tie (lowest y) is chosen, not the highest f
    assert result.best.values["y"] == min(p.values["y"] for p in tied)


def test_no_ties_where_the_gap_is_far_above_the_noise():
    objective = Synthetic(peak, sigma=0.002, noise_seed=4)
    result = run(objective)
    for tie in result.ties:
        design = result.history[tie.index].values
        # a tie is a design whose true gap to the highest f found is within the noise
        assert peak(result.history[result.ties[0].index].values) - peak(design) < 0.01


def test_a_flat_landscape_stops_after_the_screen():
    objective = Synthetic(lambda d: 0.0, sigma=0.01, noise_seed=1)
    result = run(objective)
    assert result.stop_reason == "zero_objective"
    assert {p.n_trials for p in result.history} == {LEVELS[0]}


def test_one_level_screens_on_the_whole_set():
    objective = Synthetic(peak, sigma=0.03, noise_seed=1)
    result = race.auto_search(
        VARIABLES,
        objective.evaluate_at,
        objective.resample_at,
        levels=(N_TRIALS,),
        trial_cost=cost,
        budget=1200,
        seed=1,
    )
    assert {p.n_trials for p in result.history} == {N_TRIALS}


def test_the_screen_is_sized_by_the_budget():
    plan = race.plan_screen(LEVELS, cost, 1200)
    assert plan.n_screen & (plan.n_screen - 1) == 0  # a power of two
    assert plan.screen_cost <= race.SCREEN_SHARE * 1200 or plan.n_screen == race.MIN_SCREEN
    assert plan.n_per_step[0] == plan.n_screen and plan.n_per_step[-1] >= 1
    bigger = race.plan_screen(LEVELS, cost, 4800)
    assert bigger.n_screen > plan.n_screen


@pytest.mark.parametrize("levels", [(), (10, 5), (5, 5)])
def test_bad_levels_are_refused(levels):
    objective = Synthetic(peak, sigma=0.03, noise_seed=1)
    with pytest.raises(ValueError, match="levels"):
        race.auto_search(
            VARIABLES,
            objective.evaluate_at,
            objective.resample_at,
            levels=levels,
            trial_cost=cost,
            budget=100,
            seed=1,
        )


def test_the_screen_keeps_to_the_budget_without_the_axes_where_they_do_not_fit():
    variables = [Variable(name, 0.0, 1.0, 0.5) for name in ("x", "y", "a", "b", "c", "e")]
    objective = Synthetic(lambda d: 0.5 + 0.1 * d["a"], sigma=0.01, noise_seed=1)  # 12 axes
    result = race.auto_search(
        variables,
        objective.evaluate_at,
        objective.resample_at,
        levels=(N_TRIALS,),
        trial_cost=cost,
        budget=13 * cost(N_TRIALS),
        seed=1,
    )
    screened = [p for p in result.history if p.stage.startswith("screen")]
    assert len(screened) == race.MIN_SCREEN  # the Sobol set alone
    used = {tuple(p.values.values()) for p in result.history}
    assert len(used) * cost(N_TRIALS) <= 13 * cost(N_TRIALS)


def _tied(index, objective, **indices):
    from gripopt.search.optimizers import Point

    return Point(
        index=index,
        values={"x": float(index)},
        objective=objective,
        indices=indices,
        stage="test",
        n_trials=N_TRIALS,
    )


def _by_k_then_v(point):
    return tuple(float(point.indices.get(k, math.nan)) for k in ("K", "V"))


def test_preferences_closer_than_the_tolerance_leave_the_choice_to_f():
    # V 0.5064 against 0.5057: no saving a user trades f for; the higher f is chosen
    ties = [_tied(0, 0.7571, V=0.5057), _tied(1, 0.7516, V=0.5064)]
    assert race._preferred(ties, _by_k_then_v).index == 0
    # a real saving of material (0.05) is preferred over f within the tie
    ties = [_tied(0, 0.7571, V=0.50), _tied(1, 0.7516, V=0.55)]
    assert race._preferred(ties, _by_k_then_v).index == 1


def test_each_preference_decides_in_turn_and_a_missing_index_decides_nothing():
    ties = [
        _tied(0, 0.40, K=1.0, V=0.80),
        _tied(1, 0.39, K=0.995, V=0.90),
        _tied(2, 0.41, K=0.90, V=0.99),
    ]
    # K: 0 and 1 equal within the tolerance, 2 is less compact; then V decides: 1
    assert race._preferred(ties, _by_k_then_v).index == 1
    # no K anywhere (a cutout): V alone decides
    ties = [_tied(0, 0.40, V=0.80), _tied(1, 0.39, V=0.90)]
    assert race._preferred(ties, _by_k_then_v).index == 1
    # a design that lacks an index others have ranks below them on it
    ties = [_tied(0, 0.45, V=0.80), _tied(1, 0.39, K=0.5, V=0.80)]
    assert race._preferred(ties, _by_k_then_v).index == 1
