"""The evaluator: trial specs from a task, classification, indices and the objective."""

import math

import numpy as np
import pytest

from gripopt.evaluation import quality
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import TrialResult
from gripopt.task import load_task
from tests.conftest import MAGNET

V_SLOT = dict(d=0.005, w=0.0, alpha1=math.radians(90), alpha2=math.radians(90))


@pytest.fixture(scope="module")
def magnet_evaluator():
    task = load_task(MAGNET)
    with Executor(n_jobs=2) as executor:
        yield Evaluator(task, executor, n_trials=12)


def test_reference_trial_is_the_unperturbed_grasp(magnet_evaluator):
    specs = magnet_evaluator.specs(magnet_evaluator.task.design)
    assert len(specs) == 13  # 12 perturbed + 1 reference
    reference = specs[0]
    # The disc's body frame is its centre, at the TCP; it lies flat: axis along TCP z.
    np.testing.assert_allclose(reference.object_pose[:3], 0.0, atol=1e-12)
    body_z = _rotate(reference.object_pose[3:], [0, 0, 1])
    np.testing.assert_allclose(np.abs(body_z), [0, 0, 1], atol=1e-12)
    assert reference.object_shape.kind == "cylinder"
    np.testing.assert_allclose(reference.object_shape.dimensions, (0.0075, 0.003), rtol=1e-6)


def _rotate(quaternion, vector):
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(quaternion).apply(vector)


def _result(status, position=(0, 0, 0)):
    pose = np.array([*position, 0.0, 0.0, 0.0, 1.0])
    empty = np.zeros((0, 3))
    return TrialResult(
        status=status,
        pose_after_close=pose,
        pose_after_motion=pose,
        contact_points=empty,
        contact_normals=empty,
        contact_forces=np.zeros(0),
        contact_finger=np.zeros(0, int),
        max_penetration=0.0,
        finger_opening=0.0,
        sim_time=1.0,
        n_steps=1000,
        timestep=1e-3,
        wall_time=0.0,
    )


def test_held_trials_are_success_or_misaligned_against_the_reference(magnet_evaluator):
    evaluator = magnet_evaluator
    tolerance = evaluator.task.evaluation.position_tolerance
    n = len(evaluator.trials)
    # The reference ends 0.2 mm off the TCP: alignment is judged against where it ended.
    results = [_result("held", (0.0, 0.0, 0.0002))]
    results += [_result("held", (0.0, 0.0, 0.0002 + 0.5 * tolerance))]
    results += [_result("held", (0.0, 0.0, 0.0002 + 2.0 * tolerance))]
    results += [_result("failure")] * (n - 3)
    records = evaluator.records(evaluator.trials, results)
    assert [r.status for r in records[:4]] == ["success", "success", "misaligned", "failure"]


def test_objective_is_the_weighted_geometric_mean_of_the_indices(magnet_evaluator):
    evaluation = magnet_evaluator.evaluate(magnet_evaluator.task.design.with_values(V_SLOT))
    document = evaluation.document()
    weights = magnet_evaluator.task.objective.weights.as_dict()
    weighted = {k: v for k, v in document["indices"].items() if weights[k] > 0}
    expected = math.prod(v ** weights[k] for k, v in weighted.items()) ** (
        1 / sum(weights[k] for k in weighted)
    )
    assert document["objective"] == pytest.approx(expected, rel=1e-12)
    assert document["objective"] == pytest.approx(quality.objective(weighted, weights))
    assert sum(document["counts"].values()) == document["n_trials"] == 12
    assert len(document["trials"]) == 13


def test_scoring_simulated_trials_is_what_evaluate_gives(magnet_evaluator):
    """``Evaluator.score`` is evaluate's second half, public for the measurement of the
    coordinator's cost (benchmarks/coordinator_costs.py): the same figures from the same
    trials, and other trials give other figures."""
    design = magnet_evaluator.task.design.with_values(V_SLOT)
    (scored,) = magnet_evaluator.simulate([(design, magnet_evaluator.trials)])
    scored_here = magnet_evaluator.score(design, scored)
    evaluated = magnet_evaluator.evaluate(design)
    assert scored_here.document() == evaluated.document()
    dropped = [(_result("failure"), 0.0) if i else pair for i, pair in enumerate(scored)]
    assert magnet_evaluator.score(design, dropped).indices["S"] == 0.0 < scored_here.indices["S"]
    # robustness trials only where the evaluator has a robustness set (R would go missing)
    assert magnet_evaluator.robustness_trials is None
    with pytest.raises(ValueError, match="robustness_scored"):
        magnet_evaluator.score(design, scored, robustness_scored=scored)


def test_v_cutout_aligns_better_than_flat_fingers(magnet_evaluator):
    """Issue 4: on the magnet task a V-shaped cutout has a higher A than flat fingers."""
    design = magnet_evaluator.task.design
    v_slot = magnet_evaluator.evaluate(design.with_values(V_SLOT))
    flat = magnet_evaluator.evaluate(design.with_values(dict(d=0.0, w=0.0)))
    assert v_slot.indices["A"] > flat.indices["A"] + 0.2


def test_soft_finger_w_scores_the_magnets_rim_grasp(magnet_evaluator):
    """The rim contacts resist the spin about the grip axis through the patch's
    torsional friction: the soft-finger ε is positive (measured: 0.0132 in the reference
    trial), the point-contact ε is 0, since the two contacts are antipodal and nothing
    resists a twist about the line through them (measured: one contact point per finger,
    on that line; before polyhedral contacts a stale third point gave it 0.008)."""
    flat = magnet_evaluator.task.design.with_values(dict(d=0.0, w=0.0))
    ((result, epsilon),) = magnet_evaluator.simulate([(flat, magnet_evaluator.trials)])[0][:1]
    assert result.status == "held"
    assert epsilon > 0
    # The trial is simulated with the contact model's torsional friction ...
    spec = magnet_evaluator.specs(flat)[0]
    assert spec.spinning_friction == magnet_evaluator.contact.torsional_friction > 0
    # ... and the same patch scores it; point contacts see no force closure.
    assert epsilon == pytest.approx(
        quality.ferrari_canny_epsilon(
            result.contact_points,
            result.contact_normals,
            spec.friction,
            magnet_evaluator.max_radius,
            torsional_friction=spec.spinning_friction,
        )
    )
    point = quality.ferrari_canny_epsilon(
        result.contact_points, result.contact_normals, spec.friction, magnet_evaluator.max_radius
    )
    assert epsilon > 0
    assert point == pytest.approx(0.0, abs=1e-4)
    assert magnet_evaluator.evaluate(flat).indices["W"] > 0


def test_c_says_how_it_counts_and_warns_when_coarse(magnet_evaluator):
    # 12 Sobol perturbations of x, z (±1 mm) and Rx, Ry (±5°) merged within 1 mm / 15°.
    evaluator = magnet_evaluator
    note = evaluator.coverage_note()
    assert note.startswith(f"C: {evaluator.n_approach_poses} distinct approach poses sampled")
    assert "merged within 1 mm and 15 deg" in note
    assert 1 <= evaluator.n_approach_poses <= 12
    assert ("C is coarse" in note) == (evaluator.n_approach_poses < 10)
    evaluation = evaluator.evaluate(evaluator.task.design.with_values(V_SLOT))
    assert evaluation.document()["n_approach_poses"] == evaluator.n_approach_poses


def test_evaluate_labels_s_as_the_held_fraction(capsys):
    from gripopt.cli import main

    assert main(["evaluate", str(MAGNET), "--trials", "3", "--jobs", "1"]) == 0
    printed = capsys.readouterr().out
    assert "S held fraction" in printed
    assert "S counts every held grasp: success " in printed and " + misaligned " in printed
    assert "C is coarse" in printed  # 3 approach poses
