"""The bootstrap of f computed for all resamples at once (``worker.bootstrap_objectives``)
against the definition, one resample at a time, through the quality indices' own
functions (scipy's rotations for A)."""

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from gripopt.evaluation import quality, worker
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task
from tests.conftest import MAGNET

N_RESAMPLES = 200


def one_at_a_time(b: worker.BootstrapInputs, n_resamples: int) -> np.ndarray:
    """f of each resample by the definitions: success_index, coverage_index,
    alignment_index per variant (mean over the variants), wrench_index, objective."""
    is_success = np.array([s == "success" for s in b.statuses])
    objectives = []
    for picked in worker.bootstrap_picks(b, n_resamples):
        held = picked[b.is_held[picked]]
        indices = {}
        if "S" in b.weights:
            indices["S"] = quality.success_index([b.statuses[i] for i in picked]).S
        if "C" in b.weights:
            indices["C"] = quality.coverage_index(
                b.approach[picked], is_success[picked], *b.coverage_radii
            )
        if "A" in b.weights:
            indices["A"] = float(
                np.mean(
                    [
                        worker.poses_alignment(
                            b.final_poses[held[b.variants[held] == v]],
                            b.axes_perturbed,
                            b.expected_sigma,
                        )
                        for v in range(b.n_parts)
                    ]
                )
            )
        if "W" in b.weights:
            indices["W"] = quality.wrench_index([b.epsilons[i] for i in held])
        indices.update(b.fixed)
        usable = {k: v for k, v in indices.items() if k in b.weights and not math.isnan(v)}
        objectives.append(quality.objective(usable, {k: b.weights[k] for k in usable}))
    return np.array(objectives)


def synthetic_inputs(axes_perturbed, weights, n_parts=3, n_trials=30, seed=0):
    """Trials of ``n_parts`` variants with every status, tilted final poses (a few
    degrees, some beyond 180° of quaternion sign) and ε between 0 and 0.3."""
    rng = np.random.default_rng(seed)
    statuses = tuple(
        rng.choice(["success", "misaligned", "failure", "interference", "invalid"], n_trials)
    )
    is_held = np.array([s in quality.HELD_STATUSES for s in statuses])
    quats = Rotation.from_rotvec(rng.normal(0, 0.05, (n_trials, 3))).as_quat()
    quats[::4] *= -1  # the same rotations, the other sign
    poses = np.column_stack([rng.normal(0, 1e-3, (n_trials, 3)), quats])
    poses[~is_held] = np.nan
    return worker.BootstrapInputs(
        objective=0.5,
        seed=7,
        variants=rng.integers(0, n_parts, n_trials),
        n_parts=n_parts,
        approach=rng.normal(0, 1e-3, (n_trials, 6)),
        statuses=statuses,
        is_held=is_held,
        final_poses=poses,
        epsilons=tuple(np.where(is_held, rng.uniform(0, 0.3, n_trials), 0.0)),
        fixed={"T": 0.9, "V": 0.5},
        weights=weights,
        coverage_radii=(1e-3, math.radians(15)),
        axes_perturbed=np.asarray(axes_perturbed, bool),
        expected_sigma=np.array([1e-3, 1e-3, 1e-3, 0.05, 0.05, 0.05]),
    )


@pytest.mark.parametrize(
    "axes_perturbed",
    [
        [1, 0, 1, 1, 1, 0],  # the magnet's: x, z, Rx, Ry
        [1, 1, 1, 0, 0, 0],  # translations only
        [0, 0, 0, 1, 1, 1],  # rotations only
        [0, 0, 0, 0, 0, 0],  # no perturbation: A is 1 wherever a trial is held
    ],
)
@pytest.mark.parametrize(
    "weights",
    [
        {"S": 0.1, "A": 1.0, "W": 0.1, "T": 0.01, "V": 0.01},
        {"S": 1.0, "C": 0.5, "A": 1.0},
    ],
)
def test_all_resamples_at_once_equal_the_definition(axes_perturbed, weights):
    b = synthetic_inputs(axes_perturbed, weights)
    np.testing.assert_allclose(
        worker.bootstrap_objectives(b, N_RESAMPLES), one_at_a_time(b, N_RESAMPLES), atol=1e-12
    )


def test_a_variant_with_fewer_than_two_held_poses_in_a_resample_counts_as_unaligned():
    # Variant 1 holds one trial (position 3). A resample that picks it once or not at all
    # has fewer than two held poses there, so that variant's A is 0 (alignment_index's
    # rule); one that picks it twice has two equal poses, A 1. A is the variants' mean.
    b = synthetic_inputs([1, 0, 1, 1, 1, 0], {"S": 0.1, "A": 1.0}, n_parts=2, n_trials=6)
    poses = np.full((6, 7), np.nan)
    poses[:4] = np.column_stack(
        [
            np.zeros((4, 3)),
            Rotation.from_rotvec([[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0], [0, 0, 0.03]]).as_quat(),
        ]
    )
    b = worker.BootstrapInputs(
        **{
            **b.__dict__,
            "variants": np.array([0, 0, 0, 1, 1, 1]),
            "statuses": ("success",) * 4 + ("failure", "failure"),
            "is_held": np.array([True, True, True, True, False, False]),
            "final_poses": poses,
        }
    )
    picks = worker.bootstrap_picks(b, N_RESAMPLES)
    first = [
        worker.poses_alignment(poses[row[row < 3]], b.axes_perturbed, b.expected_sigma)
        for row in picks
    ]
    twice = (picks == 3).sum(axis=1) >= 2
    assert twice.any() and not twice.all()
    np.testing.assert_allclose(
        worker.alignments(b, picks), (np.array(first) + twice) / 2, atol=1e-12
    )
    np.testing.assert_allclose(
        worker.bootstrap_objectives(b, N_RESAMPLES), one_at_a_time(b, N_RESAMPLES), atol=1e-12
    )


def test_the_magnets_evaluation_resamples_as_the_definition():
    task = load_task(MAGNET, ["evaluation.n_trials=12"])
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        evaluation = evaluator.evaluate(task.design.with_values({"d": 5e-3}))
        b = evaluator.bootstrap_inputs(evaluation)
    resampled = worker.bootstrap_objectives(b, N_RESAMPLES)
    np.testing.assert_allclose(resampled, one_at_a_time(b, N_RESAMPLES), atol=1e-12)
    assert resampled.std() > 0  # the resamples differ: the test compares something
    # Every trial once is the evaluation itself.
    everything = np.arange(len(b.statuses))[None]
    assert worker.alignments(b, everything)[0] == pytest.approx(evaluation.indices["A"], abs=1e-12)
