"""When f = 0, gripopt says why; SMS tasks are evaluated where stage 1 put them."""

import math
from pathlib import Path

import pytest

from gripopt.cli import main
from gripopt.evaluation.fingers import FingerBuilder
from gripopt.evaluation.quality import zero_index_reasons
from gripopt.search import race
from gripopt.task import load_task
from tests.conftest import MAGNET

TASKS = Path(__file__).resolve().parents[2] / "tasks"
TRAPEZOID = TASKS / "trapezoid_eol.yaml"
FAST_SMS = [
    "evaluation.motion_distance=0 mm",
    "evaluation.hold_time=0.05 s",
    "sms.grid_points=6",
    "uncertainty.bounds.Rz=0 deg",
    "uncertainty.bounds.Ry=0 deg",
]


def _sets(overrides):
    return [a for o in overrides for a in ("--set", o)]


def test_each_zero_index_gets_its_reason_with_the_raw_quantity_and_the_limit():
    indices = {"S": 1.0, "A": 0.0, "W": 0.4, "T": 0.9, "V": 0.0, "C": 0.0}
    weights = {"S": 0.1, "A": 1.0, "W": 0.1, "T": 0.01, "V": 0.01, "C": 0.0}
    reasons = zero_index_reasons(
        indices, weights, {"volume": "246 cm^3", "volume_limit": "200 cm^3"}
    )
    assert len(reasons) == 2  # C is 0 but unweighted: it does not zero f
    assert reasons[0].startswith("A = 0: ")
    assert reasons[1].startswith(
        "V = 0: finger volume 246 cm^3 (both fingers) ≥ "
        "objective.volume_limit 200 cm^3; raise the limit"
    )
    assert zero_index_reasons({"A": 0.5}, {"A": 1.0}, {}) == ()


def test_evaluate_explains_a_volume_limit_that_zeroes_f(capsys):
    # Two flat-ish 25 x 20 x 100 mm fingers hold ~100 cm^3: a 50 cm^3 limit zeroes V.
    args = [
        "evaluate",
        str(MAGNET),
        "--trials",
        "2",
        "--jobs",
        "1",
        "--set",
        "objective.volume_limit=50 cm^3",
    ]
    assert main(args) == 0
    captured = capsys.readouterr()
    # said before any trial is simulated ...
    assert "warning: f will be 0" in captured.err and "V = 0: finger volume" in captured.err
    # ... and with the result
    assert "objective f       0.000" in captured.out
    why = [line for line in captured.out.splitlines() if line.startswith("why f = 0: ")]
    assert len(why) == 1
    assert "V = 0: finger volume" in why[0] and "≥ objective.volume_limit 50 cm^3" in why[0]


def test_evaluate_json_carries_the_reasons(tmp_path):
    out = tmp_path / "e.json"
    assert (
        main(
            [
                "evaluate",
                str(MAGNET),
                "--trials",
                "2",
                "--jobs",
                "1",
                "--json",
                str(out),
                "--set",
                "objective.volume_limit=50 cm^3",
            ]
        )
        == 0
    )
    import json

    document = json.loads(out.read_text())
    assert document["objective"] == 0.0
    assert document["zero_reasons"][0].startswith("V = 0: ")


@pytest.mark.parametrize("method", ["coordinate", "auto"])
def test_an_optimization_on_a_flat_zero_objective_stops_after_the_first_batch(
    tmp_path, capsys, method
):
    args = [
        "optimize",
        str(MAGNET),
        "--out",
        str(tmp_path),
        "--jobs",
        "1",
        "--method",
        method,
        *_sets(["objective.volume_limit=50 cm^3", "evaluation.n_trials=2"]),
    ]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "stopped early" in printed
    assert "why f = 0: V = 0" in printed
    run_dir = next((tmp_path / "magnet").iterdir())
    history = (run_dir / "history.csv").read_text().splitlines()
    if method == "coordinate":
        n_points = load_task(MAGNET).optimizer.n_points
        assert len(history) == 1 + 1 + n_points  # header, the start, the first slice
    else:  # the screen (the start, its axes, a Sobol set), then nothing
        assert len(history) - 1 >= race.MIN_SCREEN
        assert all(",screen 2 trials," in line for line in history[1:])
    assert "why f = 0" in history[0] and "V = 0: finger volume" in history[1]
    report = (run_dir / "report.html").read_text()
    assert "stopped early" in report and "V = 0: finger volume" in report


def test_evaluate_on_an_sms_task_starts_from_stage_1(capsys):
    task = load_task(TRAPEZOID, FAST_SMS)
    selection = FingerBuilder(task).stage.selection
    args = ["evaluate", str(TRAPEZOID), "--trials", "1", "--jobs", "2", *_sets(FAST_SMS)]
    assert main(args) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("design: stage 1's most compact feasible")
    start = task.design.with_values({"B": selection.B, "t": selection.t})
    assert start.describe() in lines[0]
    assert not math.isclose(selection.B, task.design.B)  # not the task's midpoints


@pytest.mark.parametrize("bound", ["lower", "upper"])
def test_a_stage_1_choice_on_its_grid_bound_is_warned(bound, tmp_path, capsys):
    # B from 30 mm: the most compact feasible width is the grid's smallest, 30 mm.
    # t up to 1 mm: too shallow for Amin, so the choice sits at the deepest cell.
    override = (
        "finger.B={min: 30 mm, max: 40 mm}"
        if bound == "lower"
        else "finger.t={min: 0.5 mm, max: 4 mm}"
    )
    task = load_task(TRAPEZOID, [*FAST_SMS, override])
    builder = FingerBuilder(task)
    warnings = builder.stage1_bound_warnings()
    name = "B" if bound == "lower" else "t"
    assert any(
        w.startswith(f"stage 1's {name}* = ") and f"the {bound} bound" in w for w in warnings
    ), warnings
    assert main(["sms", str(TRAPEZOID), "--out", str(tmp_path), *_sets([*FAST_SMS, override])]) == 0
    assert f"warning: stage 1's {name}*" in capsys.readouterr().err


def test_the_bundled_tasks_start_inside_their_limits():
    for path in (MAGNET, TRAPEZOID):
        task = load_task(path)
        from gripopt.evaluation.evaluator import Evaluator
        from gripopt.evaluation.parallel import Executor

        with Executor(n_jobs=1) as executor:
            evaluator = Evaluator(task, executor, n_trials=1)
            start = evaluator.fingers.stage1_design(task.design) or task.design
            assert evaluator.limit_reasons(start) == ()
