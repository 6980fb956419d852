"""Atomic file writes (a reader, or a crash, sees the old file or the new, never half)
and checked reads of input files."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from gripopt.common.errors import GripoptError

#: Largest mesh file read, bytes (a 10-million-triangle binary STL is 500 MB).
MAX_MESH_BYTES = 500 * 2**20
#: Largest input text file read (task files, best.yaml, real-trial CSVs, URDFs), bytes.
MAX_INPUT_BYTES = 10 * 2**20


class InputFileError(GripoptError, ValueError):
    """An input file cannot be read as text; the message names it and the problem."""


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


def read_text_file(
    path: str | os.PathLike, what: str = "file", max_bytes: int = MAX_INPUT_BYTES
) -> str:
    """The UTF-8 text of an input file, checked before and while it is read.

    The file must be a regular file (a FIFO or a device is refused without opening it, so
    nothing hangs or reads forever), at most ``max_bytes`` long, free of NUL bytes (a
    binary file) and valid UTF-8 (a leading byte-order mark is dropped).

    Parameters
    ----------
    path : str or path-like
    what : str
        What the file is, for the message ("task file", "real-trials CSV").
    max_bytes : int, bytes

    Raises
    ------
    InputFileError
        ``"<path>: <what> ... "`` naming the problem.
    """
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise InputFileError(f"{path}: {what} not found")
    problem = input_file_problem(path, max_bytes)
    if problem:
        raise InputFileError(f"{path}: {what} {problem}")
    try:
        with open(path, "rb") as file:
            # in chunks: read(max_bytes + 1) would allocate the whole cap for a small file;
            # the cap still holds for a file that grows, or reports size 0, while read
            chunks, n_read = [], 0
            while n_read <= max_bytes:
                chunk = file.read(min(2**20, max_bytes + 1 - n_read))
                if not chunk:
                    break
                chunks.append(chunk)
                n_read += len(chunk)
            data = b"".join(chunks)
    except OSError as error:
        raise InputFileError(f"{path}: cannot read the {what} ({error.strerror})") from None
    if len(data) > max_bytes:  # it grew since the check
        raise InputFileError(f"{path}: {what} is larger than {max_bytes // 2**20} MB")
    if b"\0" in data:
        raise InputFileError(f"{path}: {what} is a binary file, not text")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise InputFileError(
            f"{path}: {what} is not UTF-8 text (byte 0x{data[error.start]:02x} at offset "
            f"{error.start}); save it as UTF-8"
        ) from None
