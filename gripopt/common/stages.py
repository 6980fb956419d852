"""Long steps that say they are running: no silent minutes.

A step that is usually quick but can take minutes (a part's convex decomposition, SMS
stage 1, building part-shaped fingers) runs inside :func:`long_step`. Quick steps stay
silent; one that is still running after :data:`FIRST_NOTICE` seconds says so, again
every :data:`REPEAT_NOTICE` seconds, and says how long it took when it ends. The lines
are notes of the ``gripopt`` logger marked for stderr (the CLI prints them there, on a
terminal and without one; a notebook shows them when logging is configured).
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
from collections.abc import Iterator

__all__ = ["FIRST_NOTICE", "REPEAT_NOTICE", "long_step"]

#: s: a step still running after this long says so.
FIRST_NOTICE = 2.0
#: s: and again at this interval.
REPEAT_NOTICE = 10.0

_logger = logging.getLogger("gripopt")


def _say(message: str) -> None:
    _logger.info(message, extra={"gripopt_stderr": True})


@contextlib.contextmanager
def long_step(
    what: str, first: float = FIRST_NOTICE, repeat: float = REPEAT_NOTICE
) -> Iterator[None]:
    """Run the body as the step ``what`` ("decomposing the part 'gear.stl' (2,552 faces)").

    Parameters
    ----------
    what : str
        The step's name, as the user reads it.
    first, repeat : float, s
        When the first notice comes, and the interval of the next ones.
    """
    start = time.perf_counter()
    done = threading.Event()

    def notices() -> None:
        wait = first
        while not done.wait(wait):
            _say(f"{what}: running, {time.perf_counter() - start:.0f} s")
            wait = repeat

    thread = threading.Thread(target=notices, name="gripopt-long-step", daemon=True)
    thread.start()
    ended = "stopped after"  # an error or an interruption: not "done"
    try:
        yield
        ended = "done in"
    finally:
        done.set()
        thread.join()
        elapsed = time.perf_counter() - start
        if elapsed >= first:
            _say(f"{what}: {ended} {elapsed:.1f} s")
