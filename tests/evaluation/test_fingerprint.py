"""The evaluation key follows the code: a change to a simulator source file makes new keys,
and the runs a store holds say whether this code made them."""

import shutil

from gripopt.evaluation import fingerprint
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.runs import RunsResult, is_current_code
from gripopt.task import load_task
from tests.conftest import MAGNET


def _copy_of_the_package(tmp_path):
    copy = tmp_path / "gripopt"
    for name in fingerprint.FINGERPRINTED:
        shutil.copytree(fingerprint.PACKAGE / name, copy / name)
    return copy


def test_the_fingerprint_is_the_source_of_the_code_that_computes_the_numbers(tmp_path):
    copy = _copy_of_the_package(tmp_path)
    assert fingerprint.code_fingerprint(copy) == fingerprint.current_code_fingerprint()
    (copy / "sim" / "trial.py").write_text((copy / "sim" / "trial.py").read_text() + "\n#\n")
    assert fingerprint.code_fingerprint(copy) != fingerprint.current_code_fingerprint()
    # a file of another subpackage (the task, the jobs) is not part of it
    changed = fingerprint.code_fingerprint(copy)
    (copy / "jobs").mkdir()
    (copy / "jobs" / "x.py").write_text("x = 1\n")
    assert fingerprint.code_fingerprint(copy) == changed


def test_a_change_to_a_simulator_source_file_changes_the_evaluation_key(tmp_path, monkeypatch):
    task = load_task(MAGNET, ["evaluation.n_trials=2"])
    with Executor(n_jobs=1) as executor:
        before = Evaluator(task, executor).key(task.design)
        copy = _copy_of_the_package(tmp_path)
        (copy / "sim" / "world.py").write_text(
            (copy / "sim" / "world.py").read_text() + "\n# a physics fix\n"
        )
        monkeypatch.setattr(fingerprint, "PACKAGE", copy)
        monkeypatch.setattr(
            fingerprint.code_fingerprint, "__defaults__", (copy, fingerprint.FINGERPRINTED)
        )
        fingerprint.current_code_fingerprint.cache_clear()
        try:
            after = Evaluator(task, executor).key(task.design)
        finally:
            fingerprint.current_code_fingerprint.cache_clear()
    assert after != before


def test_runs_made_by_other_code_are_marked():
    current = {"settings": {"code": fingerprint.current_code_fingerprint()}}
    older = {"settings": {"code": "0" * 64}}
    assert is_current_code(current) and not is_current_code(older)
    assert not is_current_code({"settings": {}})  # from before fingerprints were recorded
    rows = [
        {
            "run_id": f"r{i}",
            "task": "magnet",
            "date": "2026-12-24T00:00:00",
            "method": "auto",
            "status": "completed",
            "best_objective": 0.5,
            "n_points": 3,
            "run_dir": f"/runs/r{i}",
            **run,
        }
        for i, run in enumerate((current, older))
    ]
    listed = RunsResult(store=MAGNET, runs=tuple(rows))
    first, second = listed.summary().splitlines()[1:3]
    assert not first.endswith("*") and second.endswith(" *")
    assert "made by other code" in listed.summary()
    assert [row["is_current_code"] for row in listed.tables()["runs"]] == [True, False]
