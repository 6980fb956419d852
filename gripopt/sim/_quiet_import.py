"""Import pybullet without its banner.

pybullet's C extension prints "pybullet build time: ..." to standard error when it is
imported, which would end up in the middle of gripopt's output (once per loky worker).
The banner is swallowed by pointing file descriptors 1 and 2 at /dev/null for the
import only. Only this module imports pybullet directly; the rest of gripopt/sim/
imports it from here.
"""

import ctypes
import os
import sys


def _import_quietly():
    sys.stdout.flush()
    sys.stderr.flush()
    saved = {fd: os.dup(fd) for fd in (1, 2)}
    try:
        with open(os.devnull, "w") as devnull:
            for fd in saved:
                os.dup2(devnull.fileno(), fd)
            import pybullet

            # Flush C's buffers while the descriptors still point at /dev/null.
            ctypes.CDLL(None).fflush(None)
    finally:
        for fd, copy in saved.items():
            os.dup2(copy, fd)
            os.close(copy)
    return pybullet


pybullet = _import_quietly()
