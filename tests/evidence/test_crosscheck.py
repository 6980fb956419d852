"""gripopt crosscheck: both engines on one trial set, the comparison figures, the CLI."""

import dataclasses
import json

import numpy as np
import pytest

from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.evaluation.quality import TRIAL_STATUSES
from gripopt.evidence.crosscheck import compare_evaluations, confusion_matrix
from gripopt.task import load_task
from tests.conftest import MAGNET

GROOVE = "d=7.5mm,w=0mm,alpha1=45deg,alpha2=45deg"


def test_confusion_matrix_counts_outcome_pairs():
    matrix = confusion_matrix(
        ["success", "success", "failure"], ["success", "misaligned", "failure"]
    )
    success, misaligned, failure = (
        TRIAL_STATUSES.index(s) for s in ("success", "misaligned", "failure")
    )
    assert matrix[success, success] == 1
    assert matrix[success, misaligned] == 1
    assert matrix[failure, failure] == 1
    assert matrix.sum() == 3


@pytest.fixture(scope="module")
def mujoco_evaluations():
    """The task design's MuJoCo evaluation on one worker and on two."""
    task = load_task(MAGNET)
    evaluations = []
    for n_jobs in (1, 2):
        with Executor(n_jobs=n_jobs) as executor:
            evaluations.append(
                Evaluator(task, executor, n_trials=4, engine="mujoco").evaluate(task.design)
            )
    return evaluations


def test_mujoco_evaluation_is_identical_on_one_and_two_workers(mujoco_evaluations):
    one, two = mujoco_evaluations
    assert one.key == two.key
    for a, b in zip(one.records, two.records, strict=True):
        assert dataclasses.replace(a, wall_time=0) == dataclasses.replace(b, wall_time=0)


def test_an_engine_compared_with_itself_agrees_perfectly(mujoco_evaluations):
    evaluation = mujoco_evaluations[0]
    result = compare_evaluations(evaluation.design, {"pybullet": evaluation, "mujoco": evaluation})
    assert result.agreement == 1.0
    assert result.held_agreement == 1.0
    assert result.kappa == 1.0
    assert result.confusion.sum() == evaluation.n_trials
    assert result.position_difference == (0.0, 0.0)


def test_the_engine_is_part_of_the_evaluation_key(mujoco_evaluations):
    task = load_task(MAGNET)
    with Executor(n_jobs=1) as executor:
        pybullet = Evaluator(task, executor, n_trials=4)
    assert pybullet.key(task.design) != mujoco_evaluations[0].key
    assert "mujoco" in json.dumps(Evaluator(task, executor, n_trials=4, engine="mujoco").physics)


def test_crosscheck_writes_the_report_and_every_figure(tmp_path, capsys):
    out = tmp_path / "cc"
    figures = tmp_path / "cc.json"
    code = main(
        [
            "crosscheck",
            str(MAGNET),
            "--design",
            GROOVE,
            "--trials",
            "2",
            "--slice",
            "d",
            "--set",
            "optimizer.n_points=2",
            "--jobs",
            "1",
            "--out",
            str(out),
            "--json",
            str(figures),
        ]
    )
    assert code == 0
    report = (out / "report.html").read_text()
    assert report.count("data:image/png") == 2
    assert f"--design {GROOVE}" in report and "--slice d" in report  # how to reproduce it
    document = json.loads(figures.read_text())
    (design,) = document["designs"]
    assert design["n_trials"] == 2
    assert 0.0 <= design["agreement"] <= design["held_agreement"] <= 1.0
    assert set(design["engines"]) == {"pybullet", "mujoco"}
    for engine in design["engines"].values():
        assert set(engine["indices"]) == set("SCAWRTVK")
        assert engine["wall_time_s"] > 0
    assert np.sum(design["confusion"]["rows_pybullet_columns_mujoco"]) == 2
    assert document["slice"]["variable"] == "d"
    assert len(document["slice"]["objective"]["mujoco"]) == 2
    assert "agreement" in capsys.readouterr().out


def test_crosscheck_rejects_a_slice_of_no_free_variable(tmp_path, capsys):
    code = main(
        ["crosscheck", str(MAGNET), "--trials", "1", "--slice", "B", "--out", str(tmp_path / "cc")]
    )
    assert code == 2
    assert "not a free design variable" in capsys.readouterr().err


PIN = MAGNET.parent / "pin.yaml"
TRAPEZOID = MAGNET.parent / "trapezoid_eol.yaml"


def test_crosscheck_of_several_tasks_totals_all_their_trials(tmp_path, capsys):
    out, figures = tmp_path / "cc", tmp_path / "cc.json"
    code = main(
        [
            "crosscheck",
            str(MAGNET),
            str(PIN),
            "--design",
            GROOVE,
            "--trials",
            "2",
            "--jobs",
            "1",
            "--out",
            str(out),
            "--json",
            str(figures),
        ]
    )
    assert code == 0
    printed = capsys.readouterr().out
    document = json.loads(figures.read_text())
    assert set(document["tasks"]) == {"magnet", "pin"}
    agreeing = trials = 0
    for name, task_document in document["tasks"].items():
        (design,) = task_document["designs"]  # the one design goes to both cutout tasks
        matrix = np.array(design["confusion"]["rows_pybullet_columns_mujoco"])
        agreeing, trials = agreeing + int(np.trace(matrix)), trials + int(matrix.sum())
        assert (out / name / "report.html").is_file()
        assert f"task: {name}" in printed
    assert trials == 2 * 2  # 2 perturbed trials of each task (references not compared)
    assert (document["n_agreeing"], document["n_trials"]) == (agreeing, trials)
    assert document["total_agreement"] == pytest.approx(agreeing / trials)
    assert (
        f"all tasks ({trials} trials): agreement {agreeing / trials:.3f} "
        f"({agreeing} of {trials}: magnet "
    ) in printed


def test_a_design_that_fits_none_of_the_tasks_is_an_error(tmp_path, capsys):
    code = main(
        [
            "crosscheck",
            str(MAGNET),
            str(PIN),
            "--design",
            "B=12mm,t=5mm",
            "--trials",
            "1",
            "--out",
            str(tmp_path / "cc"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "fits none of the tasks" in err and "magnet:" in err and "pin:" in err


def test_a_slice_takes_one_task(tmp_path, capsys):
    code = main(
        [
            "crosscheck",
            str(MAGNET),
            str(PIN),
            "--slice",
            "d",
            "--trials",
            "1",
            "--out",
            str(tmp_path / "cc"),
        ]
    )
    assert code == 2 and "--slice takes one task" in capsys.readouterr().err
