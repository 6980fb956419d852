"""Trial sets (docs/concepts.md): generators, common random numbers, references."""

import numpy as np
import pytest

from gripopt.common.perturb import TRUNCATION, make_rng, perturbations, trial_set

BOUNDS = np.array([1e-3, 0.0, 2e-3, 0.05, 0.0, 0.0])


@pytest.mark.parametrize("generator", ["sobol", "random"])
@pytest.mark.parametrize("distribution", ["uniform", "gaussian"])
def test_random_generators_respect_bounds_and_fixed_axes(generator, distribution):
    deltas = perturbations(generator, BOUNDS, distribution, 256, make_rng(3))
    assert deltas.shape == (256, 6)
    assert np.all(deltas[:, [1, 4, 5]] == 0)
    limit = BOUNDS * (1 if distribution == "uniform" else TRUNCATION)
    assert np.all(np.abs(deltas) <= limit + 1e-15)
    spread = deltas[:, [0, 2, 3]].std(axis=0)
    expected = BOUNDS[[0, 2, 3]] / (np.sqrt(3) if distribution == "uniform" else 1)
    np.testing.assert_allclose(spread, expected, rtol=0.15)


def test_sobol_spreads_more_evenly_than_random():
    """Quasi-random points have lower discrepancy: their mean is closer to 0."""
    errors = {}
    for generator in ("sobol", "random"):
        means = [
            np.abs(perturbations(generator, BOUNDS, "uniform", 64, make_rng(s)).mean(axis=0)[0])
            for s in range(20)
        ]
        errors[generator] = np.mean(means)
    assert errors["sobol"] < errors["random"] / 2


def test_sweep_moves_one_axis_at_a_time():
    deltas = perturbations("sweep", BOUNDS, "uniform", 0, make_rng(0), sweep_points=5)
    assert deltas.shape == (15, 6)  # 3 perturbed axes × 5 offsets
    assert np.all(np.count_nonzero(deltas, axis=1) <= 1)
    np.testing.assert_allclose(deltas[:5, 0], np.linspace(-1e-3, 1e-3, 5))


def test_factorial_takes_every_sign_combination():
    # The SMS paper: y = ±1 mm, a, b, c = ±2°: 2^4 = 16 poses.
    bounds = np.array([0, 1e-3, 0, *np.radians([2, 2, 2])])
    deltas = perturbations("factorial", bounds, "uniform", 0, make_rng(0))
    assert deltas.shape == (16, 6)
    assert len({tuple(row) for row in deltas}) == 16
    np.testing.assert_allclose(np.abs(deltas[:, 1:]), np.tile(bounds[1:], (16, 1)))


def test_trial_set_repeats_the_perturbations_for_every_variant():
    trials = trial_set(3, "sobol", BOUNDS, "uniform", 8, seed=5)
    assert len(trials) == 3 * 9
    assert trials.is_reference.sum() == 3
    per_variant = trials.deltas.reshape(3, 9, 6)
    assert np.all(per_variant == per_variant[0])  # common random numbers across variants
    assert np.all(per_variant[:, 0] == 0)  # each variant starts with its reference
    np.testing.assert_array_equal(trials.variants, np.repeat([0, 1, 2], 9))


def test_same_seed_same_set_other_seed_other_set():
    a = trial_set(1, "sobol", BOUNDS, "uniform", 8, seed=5)
    b = trial_set(1, "sobol", BOUNDS, "uniform", 8, seed=5)
    c = trial_set(1, "sobol", BOUNDS, "uniform", 8, seed=6)
    assert a.digest() == b.digest() != c.digest()
    np.testing.assert_array_equal(a.deltas, b.deltas)


def test_robustness_set_is_scaled_and_drawn_separately():
    nominal = trial_set(1, "random", BOUNDS, "uniform", 64, seed=5)
    scaled = trial_set(1, "random", BOUNDS, "uniform", 64, seed=5, scale=2.0)
    np.testing.assert_allclose(scaled.bounds, 2 * BOUNDS)
    assert np.abs(scaled.deltas[:, 0]).max() > 1e-3  # reaches beyond the nominal bound
    assert not np.allclose(scaled.deltas, 2 * nominal.deltas)  # its own stream
