"""The result store: evaluations, trials and runs in one SQLite file.

``results/gripopt.sqlite`` (docs/decisions.md) holds

- **evaluations**, keyed by a content hash of everything that determines them (physics
  settings, object, design, trial set), so a repeated design costs nothing;
- the **trials** of each evaluation;
- **runs**: the settings of an optimization and its append-only history of points, so an
  interrupted run is resumed by replaying it against the stored evaluations and ends
  with the same history (the house style; optuna's storages).

Everything is stored as JSON text — numpy arrays as tagged lists, never pickle — so the
file is readable by any SQLite client and safe to open. Only the coordinating process
writes; workers never see the store.
"""

from __future__ import annotations

import hashlib
import json
import math
import sqlite3
from datetime import datetime, timezone
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from gripopt.common.errors import GripoptError

__all__ = [
    "FILE_NAME",
    "RUN_STATUSES",
    "SCHEMA_VERSION",
    "Store",
    "StoreError",
    "content_hash",
    "database_file",
]

#: File name of the store inside a results directory.
FILE_NAME = "gripopt.sqlite"
#: A path ending in one of these names the SQLite file itself; any other path is a
#: results directory holding ``FILE_NAME``.
_FILE_SUFFIXES = (".sqlite", ".sqlite3", ".db")


def database_file(path: str | Path) -> Path:
    """The SQLite file a store path names: the path itself when it ends in ``.sqlite``,
    ``.sqlite3`` or ``.db``, else ``FILE_NAME`` in that directory."""
    path = Path(path)
    return path if path.suffix in _FILE_SUFFIXES else path / FILE_NAME


#: Version of the table layout below; a store written by a newer layout is refused.
SCHEMA_VERSION = 1
#: What ``meta.application`` holds in every gripopt store.
_APPLICATION = "gripopt"
#: Statuses a run can have; ``start_run`` sets "running", ``finish_run`` one of the others.
RUN_STATUSES = ("running", "completed", "interrupted", "failed")
#: Tag of a numpy array inside a stored JSON document.
_ARRAY_TAG = "__ndarray__"

_SCHEMA = """
CREATE TABLE IF NOT EXISTS evaluations (
    key TEXT PRIMARY KEY,
    document TEXT NOT NULL,
    n_trials INTEGER NOT NULL,
    created TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS trials (
    key TEXT NOT NULL REFERENCES evaluations(key),
    trial_index INTEGER NOT NULL,
    document TEXT NOT NULL,
    PRIMARY KEY (key, trial_index)
);
CREATE TABLE IF NOT EXISTS runs (
    run_id TEXT PRIMARY KEY,
    task_name TEXT NOT NULL,
    method TEXT NOT NULL,
    settings TEXT NOT NULL,
    run_dir TEXT NOT NULL,
    status TEXT NOT NULL,
    best TEXT,
    created TEXT NOT NULL,
    finished TEXT
);
CREATE TABLE IF NOT EXISTS run_points (
    run_id TEXT NOT NULL REFERENCES runs(run_id),
    point_index INTEGER NOT NULL,
    key TEXT NOT NULL,
    point TEXT NOT NULL,
    created TEXT NOT NULL,
    PRIMARY KEY (run_id, point_index)
);
"""


class StoreError(GripoptError):
    """The store file cannot be used (not a gripopt store, not writable, corrupt) or a
    write would break its rules (a run's history is append-only)."""


# --- canonical JSON and content hashes ------------------------------------------------


def _canonical(obj: Any, where: str) -> Any:
    """Turn ``obj`` into plain JSON types with one spelling per value, for hashing."""
    if obj is None or isinstance(obj, (bool, str)):
        return obj
    if isinstance(obj, (int, np.integer)) and not isinstance(obj, np.bool_):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        # json writes floats with repr, which round-trips exactly; NaN/inf get their own
        # tags because JSON has no spelling for them
        value = float(obj)
        return value if math.isfinite(value) else {"__float__": repr(value)}
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(
                f"content_hash: the array at {where} must have a bool, int or float dtype. "
                f"Got {obj.dtype} instead."
            )
        # little-endian bytes of a C-ordered copy: the same array gives the same bytes
        # on every machine
        array = np.ascontiguousarray(obj, dtype=obj.dtype.newbyteorder("<"))
        return {_ARRAY_TAG: [array.dtype.str, list(array.shape), array.tobytes().hex()]}
    if isinstance(obj, dict):
        canonical = {}
        for key, value in obj.items():
            if not isinstance(key, str):
                raise TypeError(
                    f"content_hash: the keys of the dict at {where} must be str. "
                    f"Got {key!r} instead."
                )
            canonical[key] = _canonical(value, f"{where}.{key}")
        return canonical
    if isinstance(obj, (list, tuple)):
        return [_canonical(value, f"{where}[{i}]") for i, value in enumerate(obj)]
    raise TypeError(
        f"content_hash: the value at {where} must be a dict, list, tuple, str, int, float, "
        f"bool, None or numpy array. Got {type(obj).__name__} instead."
    )


def content_hash(obj: Any) -> str:
    """SHA-256 of a canonical JSON spelling of ``obj``, as 64 hex digits.

    The hash is the same in every process, run and machine: dict keys are sorted, floats
    are written exactly (``repr``), numpy scalars count as Python numbers and numpy arrays
    as dtype + shape + little-endian bytes. Ints and floats stay distinct (``1`` and
    ``1.0`` hash differently) so large integers such as seeds never collide; convert at
    the edge if a quantity may arrive as either. Tuples hash like lists.

    Parameters
    ----------
    obj : nested dict (str keys) / list / tuple / str / int / float / bool / None /
        numpy.ndarray (bool, int or float dtype)

    Returns
    -------
    str
        64 lowercase hex digits.
    """
    text = json.dumps(
        _canonical(obj, "document"),
        sort_keys=True,
        separators=(",", ":"),
        ensure_ascii=True,
        allow_nan=False,
    )
    return hashlib.sha256(text.encode("ascii")).hexdigest()


# --- JSON documents with arrays -------------------------------------------------------


def _default(obj: Any) -> Any:
    """JSON encoder fallback: numpy scalars as Python numbers, arrays as tagged lists."""
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind not in "biuf":
            raise TypeError(f"Cannot store an array of dtype {obj.dtype}; use bool, int or float.")
        return {
            _ARRAY_TAG: {
                "dtype": obj.dtype.str,
                "shape": list(obj.shape),
                "data": obj.ravel().tolist(),
            }
        }
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.floating):
        return float(obj)
    raise TypeError(f"Cannot store a {type(obj).__name__} as JSON: {obj!r}")


def _object_hook(obj: dict) -> Any:
    if len(obj) == 1 and _ARRAY_TAG in obj:
        array = obj[_ARRAY_TAG]
        return np.array(array["data"], dtype=np.dtype(array["dtype"])).reshape(array["shape"])
    return obj


def _dumps(document: Any) -> str:
    # Python's JSON reads back the NaN/Infinity it writes, and floats round-trip via repr
    return json.dumps(document, default=_default, sort_keys=True, separators=(",", ":"))


def _loads(text: str | None) -> Any:
    return None if text is None else json.loads(text, object_hook=_object_hook)


def _damaged(path: Path, problem: str) -> StoreError:
    """The error for a store that cannot be trusted, with the remedy."""
    return StoreError(
        f"the result store {path} is damaged ({problem}). Move it aside, e.g. "
        f"'mv {path} {path}.damaged', and run again: results are rebuilt by re-running "
        "(nothing in it is used while it is damaged)"
    )


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# --- the store ------------------------------------------------------------------------


class Store:
    """The SQLite result store; a context manager that closes the connection.

    Parameters
    ----------
    path : str or Path
        A file ending in ``.sqlite``, ``.sqlite3`` or ``.db``, or else a results
        directory, in which case the store is ``path / "gripopt.sqlite"``. Missing
        directories are created; a missing file is created with the current schema.

    Attributes
    ----------
    path : Path
        The SQLite file.
    n_evaluations_written : int
        Evaluations this object inserted (idempotent repeats not counted) — lets a test
        assert that a second optimization simulated nothing new.

    Raises
    ------
    StoreError
        When the file is not a gripopt store (another database, a newer schema, not
        SQLite at all) or cannot be created or written.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = database_file(path)
        self.n_evaluations_written = 0
        self._connection: sqlite3.Connection | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            # autocommit mode; every write opens its own explicit transaction
            self._connection = sqlite3.connect(self.path, isolation_level=None, timeout=30.0)
            self._initialize()
        except sqlite3.DatabaseError as error:
            self.close()
            if "malformed" in str(error) or "not a database" in str(error):
                raise _damaged(self.path, f"SQLite: {error}") from None
            raise StoreError(f"Cannot open the result store {self.path}: {error}") from None
        except (OSError, sqlite3.Error) as error:
            self.close()
            raise StoreError(f"Cannot open the result store {self.path}: {error}") from None
        except StoreError:
            self.close()
            raise

    def _initialize(self) -> None:
        connection = self._require_open()
        # A damaged file is refused before anything is read from it or written to it.
        problems = [row[0] for row in connection.execute("PRAGMA quick_check(5)")]
        if problems != ["ok"]:
            raise _damaged(self.path, "SQLite quick_check: " + "; ".join(problems))
        tables = {
            row[0]
            for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")
        }
        if tables and "meta" not in tables:
            raise StoreError(
                f"{self.path} is an SQLite database but not a gripopt store "
                f"(it has tables {sorted(tables)} and no 'meta' table)."
            )
        # WAL: readers (a report, a second look) do not block the coordinating writer
        connection.execute("PRAGMA journal_mode = WAL")
        connection.execute("PRAGMA foreign_keys = ON")
        if not tables:
            with self._transaction() as cursor:
                cursor.execute("CREATE TABLE meta (name TEXT PRIMARY KEY, value TEXT NOT NULL)")
                cursor.executemany(
                    "INSERT INTO meta (name, value) VALUES (?, ?)",
                    [("application", _APPLICATION), ("schema_version", str(SCHEMA_VERSION))],
                )
                for statement in _SCHEMA.split(";"):
                    if statement.strip():
                        cursor.execute(statement)
            return
        meta = dict(connection.execute("SELECT name, value FROM meta"))
        if meta.get("application") != _APPLICATION:
            raise StoreError(f"{self.path} is an SQLite database but not a gripopt store.")
        version = int(meta.get("schema_version", "0"))
        if version > SCHEMA_VERSION:
            raise StoreError(
                f"{self.path} was written by a newer gripopt (store schema {version}; this "
                f"version reads up to {SCHEMA_VERSION}). Upgrade gripopt or use another "
                "results directory."
            )
        # Creating an absent table is the only migration so far; it also proves the file
        # is writable now rather than at the first put.
        with self._transaction() as cursor:
            for statement in _SCHEMA.split(";"):
                if statement.strip():
                    cursor.execute(statement)

    # --- plumbing ---

    def _require_open(self) -> sqlite3.Connection:
        if self._connection is None:
            raise StoreError(f"The result store {self.path} is closed.")
        return self._connection

    class _Transaction:
        def __init__(self, store: Store) -> None:
            self.store = store

        def __enter__(self) -> sqlite3.Cursor:
            connection = self.store._require_open()
            if connection.in_transaction:
                # an earlier write interrupted (Ctrl-C) between its BEGIN and its end: it
                # was never committed, so nothing of it is lost that a resume won't redo
                connection.execute("ROLLBACK")
            # IMMEDIATE takes the write lock up front, so a transaction never fails half-way
            # for lack of it
            connection.execute("BEGIN IMMEDIATE")
            self.cursor = connection.cursor()
            return self.cursor

        def __exit__(self, kind: type | None, error: BaseException | None, tb: Any) -> None:
            connection = self.store._require_open()
            if kind is not None:
                connection.execute("ROLLBACK")
                return
            try:
                connection.execute("COMMIT")
            except sqlite3.Error:
                # a failed COMMIT (disk full, I/O error) can leave the transaction open;
                # close it so the next write starts clean
                if connection.in_transaction:
                    connection.execute("ROLLBACK")
                raise

    def _transaction(self) -> Store._Transaction:
        return Store._Transaction(self)

    def _document(self, text: str | None, where: str) -> Any:
        """A stored JSON document; one that does not parse means a damaged store."""
        try:
            return _loads(text)
        except (ValueError, KeyError, TypeError) as error:
            raise _damaged(self.path, f"{where} is not valid JSON: {error}") from None

    def _query(self, sql: str, parameters: tuple = ()) -> list[tuple]:
        try:
            return self._require_open().execute(sql, parameters).fetchall()
        except sqlite3.Error as error:
            raise StoreError(f"Cannot read the result store {self.path}: {error}") from error

    def close(self) -> None:
        """Close the connection (idempotent)."""
        if self._connection is not None:
            self._connection.close()
            self._connection = None

    def __enter__(self) -> Store:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Store({str(self.path)!r})"

    # --- evaluations ---

    def get_evaluation(self, key: str) -> dict | None:
        """The evaluation document stored under a content-hash ``key``, or None."""
        rows = self._query("SELECT document FROM evaluations WHERE key = ?", (key,))
        return self._document(rows[0][0], f"evaluation {key}") if rows else None

    def put_evaluation(self, key: str, document: dict, trials: list[dict]) -> None:
        """Store an evaluation and its trials in one transaction.

        Idempotent: when ``key`` is already stored nothing is written (the first write
        wins — the key is a content hash, so both writes describe the same computation).

        Parameters
        ----------
        key : str
            Content hash of what determines the evaluation (see ``content_hash``).
        document : dict
            The evaluation (indices, objective, seed, ...); JSON types and numpy arrays.
        trials : list of dict
            One document per trial, in trial order.
        """
        document_text = _dumps(document)
        trial_texts = [_dumps(trial) for trial in trials]
        try:
            with self._transaction() as cursor:
                cursor.execute(
                    "INSERT OR IGNORE INTO evaluations (key, document, n_trials, created) "
                    "VALUES (?, ?, ?, ?)",
                    (key, document_text, len(trial_texts), _now()),
                )
                if cursor.rowcount == 0:
                    return
                cursor.executemany(
                    "INSERT INTO trials (key, trial_index, document) VALUES (?, ?, ?)",
                    [(key, index, text) for index, text in enumerate(trial_texts)],
                )
        except sqlite3.Error as error:
            raise StoreError(f"Cannot write to the result store {self.path}: {error}") from error
        self.n_evaluations_written += 1

    def get_trials(self, key: str) -> list[dict]:
        """The trial documents of an evaluation, in trial order (empty when unknown)."""
        rows = self._query("SELECT document FROM trials WHERE key = ? ORDER BY trial_index", (key,))
        return [self._document(row[0], f"a trial of evaluation {key}") for row in rows]

    def evaluation_keys(self) -> list[str]:
        """The keys of every stored evaluation, oldest first."""
        return [row[0] for row in self._query("SELECT key FROM evaluations ORDER BY rowid")]

    def n_evaluations(self) -> int:
        """Number of evaluations in the file (from every session)."""
        return int(self._query("SELECT COUNT(*) FROM evaluations")[0][0])

    # --- runs ---

    def start_run(
        self, run_id: str, task_name: str, method: str, settings: dict, run_dir: str
    ) -> None:
        """Register a new run, or reopen an existing one to resume it.

        A resumed run must have the same task, method and settings — otherwise replaying
        it could not give the same history — and gets the status "running" again.

        Raises
        ------
        StoreError
            When ``run_id`` exists with another task, method or settings.
        """
        settings_text = _dumps(settings)
        try:
            with self._transaction() as cursor:
                row = cursor.execute(
                    "SELECT task_name, method, settings FROM runs WHERE run_id = ?", (run_id,)
                ).fetchone()
                if row is None:
                    cursor.execute(
                        "INSERT INTO runs (run_id, task_name, method, settings, run_dir, "
                        "status, created) VALUES (?, ?, ?, ?, ?, 'running', ?)",
                        (run_id, task_name, method, settings_text, str(run_dir), _now()),
                    )
                    return
                if row != (task_name, method, settings_text):
                    raise StoreError(
                        f"Cannot resume run '{run_id}' in {self.path}: it was started with "
                        f"task '{row[0]}', method '{row[1]}' and settings {row[2]}, not task "
                        f"'{task_name}', method '{method}' and settings {settings_text}."
                    )
                cursor.execute(
                    "UPDATE runs SET status = 'running', finished = NULL WHERE run_id = ?",
                    (run_id,),
                )
        except sqlite3.Error as error:
            raise StoreError(f"Cannot write to the result store {self.path}: {error}") from error

    def create_run(
        self, run_id: str, task_name: str, method: str, settings: dict, runs_dir: str
    ) -> str:
        """Register a new run under ``run_id`` — or ``run_id-2``, ``-3``, … when taken.

        The id is chosen and inserted in one write transaction, so two runs started in the
        same second with the same settings (in one process or two) never share an id, and
        a new run never reopens an old one.

        Parameters
        ----------
        run_id : str
            The preferred id (e.g. a UTC time stamp and a settings digest).
        task_name, method, settings
            As for :meth:`start_run`.
        runs_dir : str
            The directory that holds run directories; the run's is ``runs_dir/<id>``.

        Returns
        -------
        str
            The id registered.
        """
        settings_text = _dumps(settings)
        try:
            with self._transaction() as cursor:
                taken = {
                    row[0]
                    for row in cursor.execute(
                        "SELECT run_id FROM runs WHERE run_id = ? OR run_id LIKE ?",
                        (run_id, run_id + "-%"),
                    )
                }
                chosen, number = run_id, 1
                while chosen in taken:
                    number += 1
                    chosen = f"{run_id}-{number}"
                cursor.execute(
                    "INSERT INTO runs (run_id, task_name, method, settings, run_dir, "
                    "status, created) VALUES (?, ?, ?, ?, ?, 'running', ?)",
                    (
                        chosen,
                        task_name,
                        method,
                        settings_text,
                        str(Path(runs_dir) / chosen),
                        _now(),
                    ),
                )
        except sqlite3.Error as error:
            raise StoreError(f"Cannot write to the result store {self.path}: {error}") from None
        return chosen

    def add_run_point(self, run_id: str, point_index: int, key: str, point: dict) -> None:
        """Append one point to the history of a run.

        The history is append-only: ``point_index`` must be the next index, or an index
        already stored with the identical key and point — which is what replaying a
        resumed run produces, and is then a no-op.

        Parameters
        ----------
        run_id : str
        point_index : int
            Position of the point in the run's history, from 0.
        key : str
            Content hash of the point's evaluation.
        point : dict
            The point (e.g. ``Point.to_dict()``); must be deterministic — no timestamps
            (the store records its own).

        Raises
        ------
        StoreError
            When the run is unknown, the index skips ahead, or a replayed point differs
            from the stored one (the resumed run diverged).
        """
        point_text = _dumps(point)
        try:
            with self._transaction() as cursor:
                if (
                    cursor.execute("SELECT 1 FROM runs WHERE run_id = ?", (run_id,)).fetchone()
                    is None
                ):
                    raise StoreError(f"Unknown run '{run_id}' in {self.path}; start_run first.")
                existing = cursor.execute(
                    "SELECT key, point FROM run_points WHERE run_id = ? AND point_index = ?",
                    (run_id, point_index),
                ).fetchone()
                if existing is not None:
                    if existing != (key, point_text):
                        raise StoreError(
                            f"Point {point_index} of run '{run_id}' in {self.path} differs "
                            f"from the stored one: the resumed run diverged from the "
                            f"interrupted one (stored key {existing[0]}, new key {key})."
                        )
                    return
                (n_points,) = cursor.execute(
                    "SELECT COUNT(*) FROM run_points WHERE run_id = ?", (run_id,)
                ).fetchone()
                if point_index != n_points:
                    raise StoreError(
                        f"The history of run '{run_id}' in {self.path} is append-only: the "
                        f"next point index is {n_points}. Got {point_index} instead."
                    )
                cursor.execute(
                    "INSERT INTO run_points (run_id, point_index, key, point, created) "
                    "VALUES (?, ?, ?, ?, ?)",
                    (run_id, point_index, key, point_text, _now()),
                )
        except sqlite3.Error as error:
            raise StoreError(f"Cannot write to the result store {self.path}: {error}") from error

    def run_points(self, run_id: str) -> list[dict]:
        """The history of a run in order: dicts with ``index``, ``key``, ``point``,
        ``created`` (UTC ISO time the point was first stored)."""
        rows = self._query(
            "SELECT point_index, key, point, created FROM run_points WHERE run_id = ? "
            "ORDER BY point_index",
            (run_id,),
        )
        return [
            {
                "index": index,
                "key": key,
                "point": self._document(point, f"point {index} of run {run_id}"),
                "created": created,
            }
            for index, key, point, created in rows
        ]

    def finish_run(self, run_id: str, best: dict, status: str) -> None:
        """Record the end of a run: its best point and its final status.

        Parameters
        ----------
        run_id : str
        best : dict
            The best point (e.g. ``Point.to_dict()``); its ``"objective"`` is listed by
            ``runs()``.
        status : {"completed", "interrupted", "failed", "running"}
        """
        if status not in RUN_STATUSES:
            raise ValueError(
                f"The 'status' parameter of Store.finish_run must be a str among "
                f"{set(RUN_STATUSES)}. Got {status!r} instead."
            )
        best_text = _dumps(best)
        try:
            with self._transaction() as cursor:
                cursor.execute(
                    "UPDATE runs SET best = ?, status = ?, finished = ? WHERE run_id = ?",
                    (best_text, status, _now(), run_id),
                )
                if cursor.rowcount == 0:
                    raise StoreError(f"Unknown run '{run_id}' in {self.path}; start_run first.")
        except sqlite3.Error as error:
            raise StoreError(f"Cannot write to the result store {self.path}: {error}") from error

    _RUN_COLUMNS = (
        "SELECT r.run_id, r.task_name, r.method, r.settings, r.run_dir, r.status, r.best, "
        "r.created, r.finished, "
        "(SELECT COUNT(*) FROM run_points p WHERE p.run_id = r.run_id) FROM runs r"
    )

    def _run_from_row(self, row: tuple) -> dict:
        run_id, task, method, settings, run_dir, status, best, created, finished, n_points = row
        best = self._document(best, f"the best point of run {run_id}")
        settings = self._document(settings, f"the settings of run {run_id}")
        return {
            "run_id": run_id,
            "task": task,
            "method": method,
            "settings": settings,
            "run_dir": run_dir,
            "status": status,
            "best": best,
            "best_objective": best.get("objective") if isinstance(best, dict) else None,
            "date": created,
            "finished": finished,
            "n_points": n_points,
        }

    def runs(self) -> list[dict]:
        """Every run, oldest first: run_id, task, date (UTC ISO start), method, status,
        best_objective (None until finished), run_dir, n_points, settings, best,
        finished."""
        rows = self._query(self._RUN_COLUMNS + " ORDER BY r.created, r.run_id")
        return [self._run_from_row(row) for row in rows]

    def get_run(self, run_id: str) -> dict | None:
        """One run as in ``runs()``, or None when unknown."""
        rows = self._query(self._RUN_COLUMNS + " WHERE r.run_id = ?", (run_id,))
        return self._run_from_row(rows[0]) if rows else None
