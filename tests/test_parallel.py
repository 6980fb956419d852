"""Determinism (docs/concepts.md): the same task and seed give bit-identical trial results in
one process, across processes, with 1 or 2 workers and on a Dask cluster."""

import json
import subprocess
import sys
import time

import pytest

from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor, ParallelError
from gripopt.task import load_task

from .conftest import MAGNET

N_TRIALS = 6


def _fingerprint(evaluation) -> list[dict]:
    """Every recorded field of every trial except the wall time."""
    rows = []
    for record in evaluation.records:
        row = record.as_dict()
        row.pop("wall_time")
        rows.append(row)
    return rows


@pytest.fixture(scope="module")
def task():
    return load_task(MAGNET)


@pytest.fixture(scope="module")
def in_process(task):
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=N_TRIALS)
        return _fingerprint(evaluator.evaluate(task.design)), evaluator


def test_same_result_twice_in_one_process(task, in_process):
    reference, evaluator = in_process
    assert _fingerprint(evaluator.evaluate(task.design)) == reference


def test_same_result_with_two_workers(task, in_process):
    with Executor(n_jobs=2) as executor:
        evaluation = Evaluator(task, executor, n_trials=N_TRIALS).evaluate(task.design)
    assert _fingerprint(evaluation) == in_process[0]


def test_same_result_in_another_process(tmp_path, in_process):
    out = tmp_path / "eval.json"
    subprocess.run(
        [
            sys.executable,
            "-m",
            "gripopt.cli",
            "evaluate",
            str(MAGNET),
            "--trials",
            str(N_TRIALS),
            "--jobs",
            "1",
            "--json",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    trials = json.loads(out.read_text())["trials"]
    for trial in trials:
        trial.pop("wall_time")
    # JSON turns tuples into lists; compare through the same encoding.
    assert trials == json.loads(json.dumps(in_process[0]))


def test_same_result_on_a_dask_cluster(task, in_process):
    import distributed  # in the test extra

    with (
        distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            host="127.0.0.1",
            dashboard_address=None,
            processes=True,
        ) as cluster,
        Executor(backend="dask", scheduler=cluster.scheduler_address) as executor,
    ):
        evaluation = Evaluator(task, executor, n_trials=N_TRIALS).evaluate(task.design)
    assert _fingerprint(evaluation) == in_process[0]


def test_unreachable_scheduler_is_a_clear_error_within_10_s():
    start = time.monotonic()
    with pytest.raises(ParallelError, match="cannot reach the Dask scheduler"):
        Executor(backend="dask", scheduler="tcp://127.0.0.1:9", connect_timeout=3)
    assert time.monotonic() - start < 10


def test_bad_parallel_arguments_exit_2(capsys):
    for argv, fragment in (
        (["evaluate", str(MAGNET), "--backend", "spark"], "unknown backend 'spark'"),
        (["evaluate", str(MAGNET), "--trials", "0"], "--trials must be in the range [1, 100000]"),
        (["evaluate", str(MAGNET), "--jobs", "0"], "--jobs must be in the range [1, inf]"),
        (
            ["evaluate", str(MAGNET), "--backend", "dask", "--scheduler", "tcp://127.0.0.1:9"],
            "cannot reach the Dask scheduler",
        ),
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert fragment in err and "Traceback" not in err
