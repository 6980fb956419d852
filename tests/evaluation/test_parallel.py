"""Determinism (docs/concepts.md): the same task and seed give bit-identical trial results in
one process, across processes, with 1 or 2 workers and on a Dask cluster."""

import json
import subprocess
import sys
import time

import pytest

from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import (
    CHUNKS_PER_WORKER,
    MAX_CHUNK,
    TAIL_SHARE,
    Executor,
    ParallelError,
    equal_chunk_sizes,
    finish_time,
)
from gripopt.task import load_task
from tests.conftest import MAGNET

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


def _doubled(chunk: list[int]) -> list[int]:
    return [2 * item for item in chunk]


@pytest.mark.parametrize("n_items", [1, 5, 6, 68, 204, 272, 1000])
@pytest.mark.parametrize("n_jobs", [1, 2, 4])
def test_chunks_cover_the_items_in_order_and_shrink_towards_the_end(n_items, n_jobs):
    executor = Executor(n_jobs=n_jobs)
    sizes = executor.chunk_sizes(n_items)
    assert sum(sizes) == n_items and min(sizes) >= 1
    assert sizes == sorted(sizes, reverse=True)
    assert max(sizes) <= MAX_CHUNK
    # The first chunks: enough for a few per worker; the last ones: single items.
    assert sizes[0] == max(1, min(MAX_CHUNK, -(-n_items // (n_jobs * CHUNKS_PER_WORKER))))
    if n_jobs == 1:  # nobody waits for the last chunk: equal ones, the fewest
        assert all(size == sizes[0] for size in sizes[:-1])
        return
    assert sizes[-1] == 1
    remaining = n_items
    for size in sizes:
        assert size <= -(-remaining // (TAIL_SHARE * n_jobs))
        remaining -= size


def test_two_workers_return_every_chunk_in_order():
    items = list(range(203))
    with Executor(n_jobs=2) as executor:
        assert executor.map(_doubled, items) == [2 * item for item in items]
        chunks = list(executor.imap(_doubled, items))
    assert [len(chunk) for chunk in chunks] == executor.chunk_sizes(len(items))


def test_equal_chunks_hold_the_rest_in_the_last():
    assert equal_chunk_sizes(204, 26) == [26] * 7 + [22]
    assert equal_chunk_sizes(6, 3) == [3, 3]
    assert equal_chunk_sizes(0, 3) == []


def test_the_finish_time_of_chunks_is_that_of_the_busiest_worker():
    # Chunks of 3, 1, 1 and 1 on two workers: 3 on one, then 1, 1, 1 on the other.
    assert finish_time([1.0, 1.0, 1.0, 1.0, 1.0, 1.0], [3, 1, 1, 1], 2) == 3.0
    assert finish_time([4.0, 1.0, 1.0, 1.0], [1, 1, 1, 1], 2) == 4.0
    assert finish_time([1.0, 1.0], [2], 3) == 2.0


def test_shrinking_chunks_keep_workers_busy_to_the_end():
    # 204 trials whose last third costs 4x: the wide fingers of a slice come last.
    costs = [1.0] * 136 + [4.0] * 68
    executor = Executor(n_jobs=2)
    ideal = sum(costs) / 2
    equal = equal_chunk_sizes(len(costs), executor.chunk_sizes(len(costs))[0])
    assert finish_time(costs, equal, 2) > 1.1 * ideal
    assert finish_time(costs, executor.chunk_sizes(len(costs)), 2) < 1.01 * ideal
