"""Where the benchmark ran and what it held: the machine (cores, versions, load), CPU and
wall time, and peak memory, this process's and its workers' (``/proc`` probes where there
is a ``/proc``, ``getrusage`` elsewhere); and the worker pool's shutdown the stages use
for cold starts.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
import resource
import sys
import time
from collections.abc import Callable, Sequence
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from gripopt.evaluation.parallel import default_jobs

MB = 1024.0  # ru_maxrss and VmHWM are KiB on Linux


def machine() -> dict:
    """Where the benchmark ran: cores, platform, versions, date, load."""
    return {
        "cpu_count": os.cpu_count(),
        "usable_cores": default_jobs(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "implementation": sys.implementation.name,
        "pybullet": _version("pybullet"),
        "numpy": np.__version__,
        "joblib": _version("joblib"),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "load_average_start": load_average(),
    }


def peak_rss_mb(children_peaks_kib: Sequence[Sequence[int]] = ()) -> dict:
    """Peak resident memory (MB) of this process and of its worker processes.

    ``children_peaks_kib`` holds samples taken while the workers ran, each the live
    workers' own peaks (``VmHWM``, KiB): the largest worker is the largest of them, the
    workers' total the largest sum of one sample. Where ``/proc`` is missing (no
    samples), both come from ``ru_maxrss`` of RUSAGE_CHILDREN, the largest child reaped
    so far (the worker pool is shut down first), once per usable core for the total.
    That is an upper bound: a forked child's ``ru_maxrss`` counts the parent's memory it
    held before it executed the worker, so every worker reads at least as large as this
    process was when the pool started.
    """
    shutdown_worker_pool()
    process = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / MB
    largest_child = max((max(sample, default=0) for sample in children_peaks_kib), default=0) / MB
    workers = max((sum(sample) for sample in children_peaks_kib), default=0) / MB
    if workers == 0.0:
        largest_child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / MB
        workers = largest_child * default_jobs()
    return {
        "process": process,
        "largest_child": largest_child,
        "workers": workers,
        "total": process + workers,
    }


def seconds_of(function: Callable, *args) -> float:
    """Wall time (s) of one call."""
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def cpu_seconds() -> float:
    """User + system CPU time (s) of this process so far."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def shutdown_worker_pool() -> None:
    """Stop joblib's reusable loky workers (and reap them, for RUSAGE_CHILDREN)."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)


def live_children_peaks_kib() -> list[int]:
    """The peak RSS (VmHWM, KiB) of each of this process's live children; none without
    /proc."""
    peaks = []
    for pid in _children_pids():
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:  # exited meanwhile
            continue
        peaks += [int(line.split()[1]) for line in status.splitlines() if line.startswith("VmHWM:")]
    return peaks


def _children_pids() -> list[int]:
    pids: list[int] = []
    try:
        for task in Path("/proc/self/task").iterdir():
            pids += [int(p) for p in (task / "children").read_text().split()]
    except OSError:
        return []
    return pids
