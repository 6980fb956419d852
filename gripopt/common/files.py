"""Atomic file writes: a reader (or a crash) sees the old file or the new, never half."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

#: Largest mesh file read, bytes (a 10-million-triangle binary STL is 500 MB).
MAX_MESH_BYTES = 500 * 2**20


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory.

    ``os.replace`` is atomic within one file system, hence the same directory; on failure
    the temporary file is removed. Missing parent directories are created.

    Raises
    ------
    OSError
        Whose ``filename`` is ``path`` — never the temporary file's name, which means
        nothing to the user.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(
            dir=path.parent, prefix=f".{path.name}.", suffix=".tmp"
        )
    except OSError as error:
        raise _naming(error, path) from None
    try:
        with os.fdopen(handle, "wb") as file:
            file.write(data)
        # mkstemp makes the file private (0600); results are for sharing
        os.chmod(temporary, 0o644)
        os.replace(temporary, path)
    except OSError as error:
        Path(temporary).unlink(missing_ok=True)
        raise _naming(error, path) from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return path


def output_file_problem(path: str | os.PathLike) -> str | None:
    """Why a result cannot be written to ``path``, or None when it can — checked before
    the work, so a typo does not cost a simulation.

    The path must not be a directory or a special file (a FIFO, a device), and its
    nearest existing ancestor must be a writable directory (missing directories are
    created at write time).
    """
    path = Path(path)
    if path.is_dir():
        return "is a directory; give a file name"
    if path.exists() and not path.is_file():
        return "is not a regular file (a FIFO, socket or device)"
    if path.exists() and not os.access(path, os.W_OK):
        return "is not writable (permission denied)"
    ancestor = path.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        return f"cannot be created: {ancestor} is a file, not a directory"
    if not os.access(ancestor, os.W_OK | os.X_OK):
        return f"cannot be created: the directory {ancestor} is not writable"
    return None


def _naming(error: OSError, path: Path) -> OSError:
    """``error`` about ``path`` instead of whatever file (a temporary one) it named."""
    if error.filename is None:
        return error
    return type(error)(error.errno, error.strerror, str(path))


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """:func:`write_bytes_atomic` for UTF-8 text."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def input_file_problem(path: Path, max_bytes: int | None = None) -> str | None:
    """Why ``path`` cannot be read as an input file, or None when it can.

    Looks only at the file's metadata (``stat``), so a FIFO or a device is refused
    without being opened: nothing hangs waiting for a writer or reads forever.
    """
    try:
        status = path.stat()
    except FileNotFoundError:
        return "does not exist"
    except OSError as error:
        return f"cannot be read ({error.strerror})"
    if stat.S_ISDIR(status.st_mode):
        return "is a directory, not a file"
    if not stat.S_ISREG(status.st_mode):
        return "is not a regular file (a FIFO, socket or device); give the path of a file"
    if max_bytes is not None and status.st_size > max_bytes:
        return f"is larger than {max_bytes // 2**20} MB ({status.st_size} bytes)"
    if not os.access(path, os.R_OK):
        return "is not readable (permission denied)"
    return None
