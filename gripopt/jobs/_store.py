"""What the store-backed evidence jobs (sweep, compare, baselines) share: the store root,
the writing of a result's files, and the error of files that could not be written after
the work."""

from __future__ import annotations

import contextlib
import dataclasses
from pathlib import Path

from gripopt.common.errors import GripoptError


class WorkInStoreError(GripoptError, OSError):
    """Writing a job's files failed after the work; the simulated trials are kept in the
    store :attr:`store` (the database file), so running the job again simulates nothing.

    An :class:`OSError` with the ``errno``, ``strerror`` and ``filename`` of the failed
    write; the CLI adds how to re-run the command to its message.
    """

    store: Path


def store_root(store, task) -> Path:
    """The store's root: ``store`` (a directory or a database file) or the task's output
    directory; the directory of its database file is checked to be writable before the
    work (and made if need be: a database file's name never becomes a directory)."""
    from gripopt.search.run import check_output_root
    from gripopt.search.store import database_file

    root = Path(store) if store else task.output
    check_output_root(database_file(root).parent)
    return root


def with_files_written(result, out):
    """``result`` (a store-backed job's, its database file as ``result.store``) with the
    files ``result.write(out)`` wrote; ``result`` itself without ``out``. A failed write
    raises a :class:`WorkInStoreError`: the work is in the store."""
    if out is None:
        return result
    with kept_in_store(result.store):
        files = result.write(out)
    return dataclasses.replace(result, files=tuple(files))


@contextlib.contextmanager
def kept_in_store(store: Path):
    """Turn an :class:`OSError` of the writes in the block into a :class:`WorkInStoreError`
    naming ``store``."""
    try:
        yield
    except WorkInStoreError:
        raise
    except OSError as error:
        from gripopt.search.store import FILE_NAME

        kept = WorkInStoreError(error.errno, error.strerror, error.filename)
        store = Path(store)
        kept.store = store if store.suffix == ".sqlite" else store / FILE_NAME
        raise kept from error
