"""Tests of gripopt.search.store: content hashes, evaluations, trials and run histories."""

import ast
import hashlib
import json
import os
import sqlite3
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

import gripopt.search.store
from gripopt.search.store import FILE_NAME, Store, StoreError, content_hash

DOCUMENT = {
    "design": {"d": 0.001, "w": 0.0024},
    "seed": 7,
    "name": "magnet",
    "trials": [1, 2.5, None, True],
}
DOCUMENT_HASH = "0ec3ce14ca4a8be4b452e1b2031dcf2cef1b0f8f4f23b62fba8a849cae5a5fee"


# --- content_hash ----------------------------------------------------------------------


def test_content_hash_of_a_fixed_document_is_the_sha256_of_its_canonical_json():
    canonical = (
        '{"design":{"d":0.001,"w":0.0024},"name":"magnet","seed":7,"trials":[1,2.5,null,true]}'
    )
    assert hashlib.sha256(canonical.encode()).hexdigest() == DOCUMENT_HASH
    assert content_hash(DOCUMENT) == DOCUMENT_HASH


def test_content_hash_is_the_same_in_another_process():
    code = "import sys, json; from gripopt.search.store import content_hash; "
    code += "print(content_hash(json.loads(sys.argv[1])))"
    environment = dict(os.environ, PYTHONHASHSEED="12345")
    output = subprocess.run(
        [sys.executable, "-c", code, json.dumps(DOCUMENT)],
        capture_output=True,
        text=True,
        check=True,
        env=environment,
        cwd=Path(__file__).parents[2],
    )
    assert output.stdout.strip() == DOCUMENT_HASH


def test_content_hash_ignores_key_order_and_numpy_scalar_types():
    reordered = {"trials": [1, 2.5, None, True], "name": "magnet", "seed": 7}
    reordered["design"] = {"w": 0.0024, "d": 0.001}
    assert content_hash(reordered) == DOCUMENT_HASH
    as_numpy = dict(DOCUMENT, seed=np.int64(7), design={"d": np.float64(0.001), "w": 0.0024})
    assert content_hash(as_numpy) == DOCUMENT_HASH
    assert content_hash((1, 2)) == content_hash([1, 2])


def test_content_hash_tells_close_floats_and_types_apart():
    assert content_hash({"d": 1.0}) != content_hash({"d": 1.0000000001})
    assert content_hash({"d": 1.0}) != content_hash({"d": 1})
    assert content_hash({"d": True}) != content_hash({"d": 1})
    assert content_hash({"d": 0.1 + 0.2}) != content_hash({"d": 0.3})
    assert content_hash(float("nan")) == content_hash(np.nan)
    assert content_hash(float("inf")) != content_hash(float("-inf"))


def test_content_hash_of_arrays_depends_on_values_dtype_and_shape_only():
    array = np.arange(6, dtype=np.float64).reshape(2, 3)
    assert content_hash(array) == content_hash(array.copy())
    assert content_hash(np.asfortranarray(array)) == content_hash(array)
    assert content_hash(array.astype(">f8")) == content_hash(array)  # byte order
    wide = np.arange(12, dtype=np.float64).reshape(2, 6)[:, ::2]  # not contiguous
    assert content_hash(wide) == content_hash(np.ascontiguousarray(wide))
    assert content_hash(array) != content_hash(array.reshape(3, 2))
    assert content_hash(array) != content_hash(array.astype(np.float32))
    assert content_hash(array) != content_hash(array.tolist())
    changed = array.copy()
    changed[1, 2] = np.nextafter(changed[1, 2], np.inf)
    assert content_hash(array) != content_hash(changed)
    assert content_hash({"mesh": array}) == content_hash({"mesh": array.copy()})


def test_content_hash_rejects_what_it_cannot_spell():
    with pytest.raises(TypeError, match=r"document\.design"):
        content_hash({"design": {1, 2}})
    with pytest.raises(TypeError, match="must be str"):
        content_hash({1: "a"})
    with pytest.raises(TypeError, match="dtype"):
        content_hash(np.array(["a"]))


# --- evaluations and trials ------------------------------------------------------------


def test_put_get_round_trip_keeps_floats_and_arrays_exactly(tmp_path):
    document = {
        "objective": 0.1 + 0.2,
        "indices": {"S": 1 / 3, "A": float("nan")},
        "pose": np.array([[1e-300, -0.0], [np.pi, 2.5]]),
        "counts": np.array([1, 2, 3], dtype=np.int32),
        "seed": np.int64(7),
    }
    trials = [{"held": True, "pose": np.arange(3.0)}, {"held": False, "pose": np.zeros(3)}]
    key = content_hash({"design": {"d": 0.001}})
    with Store(tmp_path) as store:
        assert store.get_evaluation(key) is None
        assert store.get_trials(key) == []
        store.put_evaluation(key, document, trials)
        stored = store.get_evaluation(key)
        stored_trials = store.get_trials(key)
    assert stored["objective"] == 0.1 + 0.2
    assert stored["indices"]["S"] == 1 / 3
    assert np.isnan(stored["indices"]["A"])
    assert stored["pose"].dtype == np.float64
    np.testing.assert_array_equal(stored["pose"], document["pose"])
    assert np.signbit(stored["pose"][0, 1])
    assert stored["counts"].dtype == np.int32
    assert stored["seed"] == 7
    assert [trial["held"] for trial in stored_trials] == [True, False]
    np.testing.assert_array_equal(stored_trials[0]["pose"], np.arange(3.0))


def test_put_evaluation_is_idempotent(tmp_path):
    with Store(tmp_path) as store:
        store.put_evaluation("k", {"objective": 0.5}, [{"i": 0}, {"i": 1}])
        store.put_evaluation("k", {"objective": 0.9}, [{"i": 7}])
        assert store.get_evaluation("k") == {"objective": 0.5}  # the first write wins
        assert store.get_trials("k") == [{"i": 0}, {"i": 1}]
        assert store.n_evaluations_written == 1
        assert store.n_evaluations() == 1


def test_a_failed_put_writes_nothing(tmp_path):
    with Store(tmp_path) as store:
        with pytest.raises(TypeError):
            store.put_evaluation("k", {"objective": 0.5}, [{"i": 0}, {"bad": object()}])
        assert store.get_evaluation("k") is None
        assert store.n_evaluations() == 0
        assert store.n_evaluations_written == 0


def test_a_write_interrupted_inside_its_transaction_leaves_nothing_and_blocks_nothing(
    tmp_path,
):
    """Ctrl-C between a transaction's BEGIN and its end (outside the ``with`` that would
    roll it back) left it open, and the run's next write, marking it interrupted, failed
    with "cannot start a transaction within a transaction" (exit 2 instead of 130)."""
    with Store(tmp_path) as store:
        transaction = store._transaction()
        transaction.__enter__()  # interrupted before __exit__ could run
        transaction.cursor.execute(
            "INSERT INTO evaluations (key, document, n_trials, created) VALUES ('x', '{}', 0, '')"
        )
        store.put_evaluation("k", {"objective": 0.5}, [{"i": 0}])
        assert store.evaluation_keys() == ["k"]  # the interrupted write is gone
        assert store.get_trials("k") == [{"i": 0}]
    with Store(tmp_path) as reopened:
        assert reopened.evaluation_keys() == ["k"]


def test_two_stores_in_sequence_share_the_file(tmp_path):
    with Store(tmp_path / "results") as first:
        first.put_evaluation("k", {"objective": 0.5}, [])
        assert first.path == tmp_path / "results" / FILE_NAME
    with Store(tmp_path / "results" / FILE_NAME) as second:
        assert second.get_evaluation("k") == {"objective": 0.5}
        second.put_evaluation("k", {"objective": 0.5}, [])
        assert second.n_evaluations_written == 0  # "a second optimize simulated nothing"
        assert second.n_evaluations() == 1


def test_the_store_uses_write_ahead_logging(tmp_path):
    with Store(tmp_path):
        pass
    connection = sqlite3.connect(tmp_path / FILE_NAME)
    assert connection.execute("PRAGMA journal_mode").fetchone() == ("wal",)
    assert dict(connection.execute("SELECT name, value FROM meta")) == {
        "application": "gripopt",
        "schema_version": str(gripopt.search.store.SCHEMA_VERSION),
    }
    connection.close()


# --- runs ------------------------------------------------------------------------------


def point(index, objective):
    return {"index": index, "values": {"d": 0.001 * index}, "objective": objective}


def test_runs_are_listed_with_their_summary(tmp_path):
    with Store(tmp_path) as store:
        store.start_run("r1", "magnet", "coordinate", {"n_points": 5}, "results/magnet/r1")
        for index, objective in enumerate([0.1, 0.4, 0.3]):
            store.add_run_point("r1", index, f"key{index}", point(index, objective))
        store.finish_run("r1", point(1, 0.4), "completed")
        store.start_run("r2", "cube", "nelder-mead", {}, "results/cube/r2")
        runs = store.runs()
    assert [run["run_id"] for run in runs] == ["r1", "r2"]
    first, second = runs
    assert first["task"] == "magnet"
    assert first["method"] == "coordinate"
    assert first["status"] == "completed"
    assert first["best_objective"] == 0.4
    assert first["best"] == point(1, 0.4)
    assert first["run_dir"] == "results/magnet/r1"
    assert first["n_points"] == 3
    assert first["settings"] == {"n_points": 5}
    date = datetime.fromisoformat(first["date"])
    assert date.tzinfo == timezone.utc
    assert abs((datetime.now(timezone.utc) - date).total_seconds()) < 60
    assert second["status"] == "running"
    assert second["best_objective"] is None
    assert second["n_points"] == 0


def test_run_points_are_append_only_and_replay_is_a_no_op(tmp_path):
    with Store(tmp_path) as store:
        store.start_run("r", "magnet", "coordinate", {"n_points": 5}, "run")
        store.add_run_point("r", 0, "a", point(0, 0.1))
        store.add_run_point("r", 1, "b", point(1, 0.2))
        with pytest.raises(StoreError, match="append-only: the next point index is 2. Got 5"):
            store.add_run_point("r", 5, "c", point(5, 0.3))
        store.add_run_point("r", 0, "a", point(0, 0.1))  # a resumed run replays its history
        with pytest.raises(StoreError, match="diverged"):
            store.add_run_point("r", 1, "b", point(1, 0.25))
        with pytest.raises(StoreError, match="Unknown run 'nope'"):
            store.add_run_point("nope", 0, "a", point(0, 0.1))
        points = store.run_points("r")
    assert [(p["index"], p["key"], p["point"]) for p in points] == [
        (0, "a", point(0, 0.1)),
        (1, "b", point(1, 0.2)),
    ]


def test_a_run_resumes_with_the_same_settings_only(tmp_path):
    with Store(tmp_path) as store:
        store.start_run("r", "magnet", "coordinate", {"n_points": 5}, "run")
        store.add_run_point("r", 0, "a", point(0, 0.1))
        store.finish_run("r", point(0, 0.1), "interrupted")
    with Store(tmp_path) as store:
        store.start_run("r", "magnet", "coordinate", {"n_points": 5}, "run")
        run = store.get_run("r")
        assert run["status"] == "running"
        assert run["n_points"] == 1
        store.add_run_point("r", 1, "b", point(1, 0.2))
        with pytest.raises(StoreError, match="Cannot resume run 'r'"):
            store.start_run("r", "magnet", "coordinate", {"n_points": 7}, "run")
        assert store.get_run("missing") is None


def test_finish_run_checks_status_and_run(tmp_path):
    with Store(tmp_path) as store:
        store.start_run("r", "magnet", "coordinate", {}, "run")
        with pytest.raises(ValueError, match="'status' parameter of Store.finish_run"):
            store.finish_run("r", {}, "done")
        with pytest.raises(StoreError, match="Unknown run"):
            store.finish_run("other", {}, "completed")


# --- refusing files that are not gripopt stores ----------------------------------------


def test_a_corrupt_file_is_refused_with_its_path(tmp_path):
    path = tmp_path / FILE_NAME
    path.write_bytes(b"this is not an SQLite database, just some bytes" * 100)
    with pytest.raises(StoreError, match=str(path)):
        Store(tmp_path)


def test_another_sqlite_database_is_refused(tmp_path):
    path = tmp_path / "other.sqlite"
    connection = sqlite3.connect(path)
    connection.execute("CREATE TABLE customers (name TEXT)")
    connection.commit()
    connection.close()
    with pytest.raises(StoreError, match="not a gripopt store"):
        Store(path)


def test_a_store_from_a_newer_gripopt_is_refused(tmp_path):
    with Store(tmp_path):
        pass
    connection = sqlite3.connect(tmp_path / FILE_NAME)
    connection.execute("UPDATE meta SET value = '999' WHERE name = 'schema_version'")
    connection.commit()
    connection.close()
    with pytest.raises(StoreError, match="newer gripopt"):
        Store(tmp_path)


def test_an_uncreatable_location_is_refused_with_its_path(tmp_path):
    blocker = tmp_path / "results"
    blocker.write_text("a file where the results directory should be")
    with pytest.raises(StoreError, match=str(blocker)):
        Store(blocker / "gripopt.sqlite")


# --- no pickle -------------------------------------------------------------------------


def test_everything_is_stored_as_json_text_never_pickle(tmp_path):
    tree = ast.parse(Path(gripopt.search.store.__file__).read_text())
    imported = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.Import)
        for alias in node.names
    }
    imported |= {node.module for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)}
    assert not imported & {"pickle", "cPickle", "dill", "cloudpickle", "marshal", "shelve"}
    with Store(tmp_path) as store:
        store.put_evaluation("k", {"pose": np.eye(2)}, [{"pose": np.zeros(2)}])
        store.start_run("r", "magnet", "coordinate", {"n_points": 5}, "run")
        store.add_run_point("r", 0, "k", point(0, 0.5))
        store.finish_run("r", point(0, 0.5), "completed")
    connection = sqlite3.connect(tmp_path / FILE_NAME)
    columns = [
        ("evaluations", "document"),
        ("trials", "document"),
        ("runs", "settings"),
        ("runs", "best"),
        ("run_points", "point"),
    ]
    for table, column in columns:
        rows = connection.execute(f"SELECT typeof({column}), {column} FROM {table}").fetchall()
        assert rows
        for kind, text in rows:
            assert kind == "text"
            json.loads(text)
    connection.close()
