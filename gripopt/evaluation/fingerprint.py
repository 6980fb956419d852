"""The code that computes an evaluation's numbers, as a digest in every evaluation key.

An evaluation is stored under a content hash of what its numbers depend on: the physics
settings, the part, the design, the trial set — and the code. A change to any source
file of the simulator (``sim/``), the finger and part geometry (``geometry/``,
``part_shaped/``), the scoring (``evaluation/``) or the helpers they share (``common/``)
makes new keys, so a result stored before a physics or geometry fix is never served
after it: the next run simulates again. The engines' versions are in the key beside it
(``sim.engine_version``). Runs made before stay readable: their points name the keys
they were made with (``docs/reliability.md``).
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

#: The subpackages whose source goes into the fingerprint.
FINGERPRINTED = ("common", "evaluation", "geometry", "part_shaped", "sim")

#: The installed package's directory.
PACKAGE = Path(__file__).resolve().parents[1]


def code_fingerprint(package: Path = PACKAGE, subpackages: tuple[str, ...] = FINGERPRINTED) -> str:
    """SHA-256 of every ``*.py`` file of ``subpackages`` under ``package``: their paths
    (relative, sorted) and their bytes."""
    digest = hashlib.sha256()
    for name in subpackages:
        for path in sorted((package / name).rglob("*.py")):
            digest.update(path.relative_to(package).as_posix().encode() + b"\0")
            digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def current_code_fingerprint() -> str:
    """:func:`code_fingerprint` of this installation (read once per process)."""
    return code_fingerprint()
