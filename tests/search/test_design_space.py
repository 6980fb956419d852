"""One design space: (B, t, d, w, α1, α2) of the sms_cutout finger, K against stage 1."""

import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import gripopt
from gripopt import WorkerOptions
from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.task import TaskError, load_task
from tests.conftest import MAGNET

TASKS = Path(__file__).resolve().parents[2] / "tasks"
HYBRID = TASKS / "trapezoid_eol_hybrid.yaml"
TRAPEZOID = TASKS / "trapezoid_eol.yaml"
# No motion sequence, two perturbed axes (2^2 = 4 factorial poses per variant), a
# coarse stage-1 grid: the physics of the bundled task at a fraction of its cost.
FAST = [
    "evaluation.motion_distance=0 mm",
    "evaluation.hold_time=0.05 s",
    "sms.grid_points=6",
    "uncertainty.bounds.Rz=0 deg",
    "uncertainty.bounds.Ry=0 deg",
]


@pytest.fixture(scope="module")
def hybrid():
    task = load_task(HYBRID, FAST)
    with Executor(n_jobs=2) as executor:
        yield Evaluator(task, executor)


def _same(a, b) -> bool:
    """Every field of two TrialResults but the wall time, bit for bit."""
    for f in dataclasses.fields(a):
        x, y = np.asarray(getattr(a, f.name)), np.asarray(getattr(b, f.name))
        if f.name != "wall_time" and not np.array_equal(x, y, equal_nan=x.dtype.kind == "f"):
            return False
    return True


def test_sms_cutout_with_a_depth_0_slot_is_the_sms_finger(hybrid):
    start = hybrid.fingers.stage1_design(hybrid.task.design)
    flat_slot = start.with_values({"d": 0.0})
    plain = type(start)("sms", B=start.B, t=start.t)
    assert hybrid.geometry(flat_slot).volume == hybrid.geometry(plain).volume
    references = [i for i, is_ref in enumerate(hybrid.trials.is_reference) if is_ref]
    results = hybrid.simulate([(flat_slot, hybrid.trials), (plain, hybrid.trials)])
    for i in references:
        assert _same(results[0][i][0], results[1][i][0])
    # A slot 1 mm deep is another finger: less base material.
    slotted = start.with_values({"d": 1e-3, "w": 0.0})
    assert hybrid.geometry(slotted).volume < hybrid.geometry(plain).volume


def test_slotless_designs_are_one_finger_keyed_and_simulated_once():
    # d = 0 leaves no slot, so w, α1 and α2 shape nothing: a coordinate search that
    # slices them at d = 0 asks for the same finger again and must not simulate it.
    task = load_task(MAGNET)
    slotless = task.design.with_values({"d": 0.0, "w": 0.0})
    same_finger = slotless.with_values({"w": 2e-3, "alpha1": 1.0, "alpha2": 2.0})
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=2)
        assert evaluator.key(slotless) == evaluator.key(same_finger)
        first, second = evaluator.evaluate_many([slotless, same_finger])
        assert evaluator.n_trials_simulated == evaluator.trial_count(1)
    assert first.objective == second.objective
    assert second.design == same_finger  # each evaluation keeps the design asked for
    assert evaluator.geometry(slotless) is evaluator.geometry(same_finger)
    # With a slot, w is a variable again.
    slot = task.design.with_values({"d": 1e-3, "w": 0.0})
    assert evaluator.key(slot) != evaluator.key(slot.with_values({"w": 2e-3}))


def test_a_search_at_d_0_simulates_the_slotless_finger_once(tmp_path):
    # The coordinate search over (w, α1, α2) with d fixed at 0: 1 start + 3 slices of 3
    # points, all the same finger.
    run = gripopt.optimize(
        MAGNET,
        out=tmp_path,
        workers=WorkerOptions(jobs=1),
        overrides=[
            "finger.d=0 mm",
            "evaluation.n_trials=2",
            "optimizer.method=coordinate",
            "optimizer.n_points=3",
            "optimizer.max_passes=1",
            "finger.B=25 mm",
        ],
    )
    assert run.n_points == 1 + 3 * 3
    # The 6 new points of the slices are that finger again: taken from the store.
    assert (run.n_designs_simulated, run.n_designs_reused) == (1, 6)
    with open(run.run_dir / "history.csv", newline="") as file:
        rows = list(csv.DictReader(file))
    assert len({row["w_mm"] for row in rows}) == 3
    assert len({row["objective"] for row in rows}) == 1


def test_compactness_is_1_at_stage_1s_selection_and_less_for_bulkier_fingers(hybrid):
    start = hybrid.fingers.stage1_design(hybrid.task.design).with_values({"d": 0.0})
    bulkier = start.with_values({"B": start.B + 5e-3})
    at_start, wider = hybrid.evaluate_many([start, bulkier])
    assert at_start.indices["K"] == 1.0
    expected = (start.B**2 + start.t**2) / (bulkier.B**2 + bulkier.t**2)
    assert wider.indices["K"] == pytest.approx(expected)
    assert wider.indices["K"] < 1.0


def test_compactness_is_not_defined_for_flat_and_cutout_fingers(write_task, magnet_document):
    task = load_task(MAGNET)
    with Executor(n_jobs=1) as executor:
        evaluation = Evaluator(task, executor, n_trials=1).evaluate(task.design)
    assert math.isnan(evaluation.indices["K"])
    assert evaluation.document()["indices"]["K"] is None
    magnet_document["objective"]["weights"]["K"] = 0.1
    with pytest.raises(TaskError, match="no compactness index") as error:
        load_task(write_task(magnet_document))
    assert "objective.weights.K" in str(error.value)


def test_sms_family_tasks_weight_compactness_by_default():
    stated = load_task(TRAPEZOID)
    assert stated.objective.weights.K == 0.1  # the task file's own value
    unstated = load_task(TRAPEZOID, ["objective.weights={S: 0.1, A: 1}"])
    assert unstated.objective.weights.K == 0.1
    zero = load_task(TRAPEZOID, ["objective.weights.K=0"])
    assert zero.objective.weights.K == 0.0


def test_sms_cutout_frees_all_six_variables_in_the_declared_order():
    task = load_task(HYBRID)
    assert [b.name for b in task.free] == ["B", "t", "d", "w", "alpha1", "alpha2"]
    fixed = load_task(HYBRID, ["finger.alpha1=45 deg", "finger.B=20 mm"])
    assert [b.name for b in fixed.free] == ["t", "d", "w", "alpha2"]
    assert fixed.design.alpha1 == pytest.approx(math.radians(45))


@pytest.mark.slow
def test_a_six_variable_optimization_runs_end_to_end_and_repeats_bit_for_bit(tmp_path, capsys):
    # The nominal part alone: the six slices and the repeat are what is tested here; the
    # variants' physics is tested with the other part-shaped tests.
    overrides = [*FAST, "optimizer.method=coordinate", "optimizer.n_points=2", "object.variants=[]"]
    sets = [a for o in overrides for a in ("--set", o)]
    for out in ("first", "second"):
        assert main(["optimize", str(HYBRID), "--out", str(tmp_path / out), *sets]) == 0
    histories = []
    for out in ("first", "second"):
        run_dir = next((tmp_path / out / "trapezoid_eol_hybrid").iterdir())
        histories.append((run_dir / "history.csv").read_text())
        assert (run_dir / "plots" / "slices.png").is_file()
    assert histories[0] == histories[1]
    header = histories[0].splitlines()[0].split(",")
    assert {"B_mm", "t_mm", "d_mm", "w_mm", "alpha1_deg", "alpha2_deg"} <= set(header)
    # Every variable was sliced: 1 start + 6 slices of 2 points.
    assert len(histories[0].splitlines()) == 1 + 1 + 6 * 2
