"""Run many trials in parallel through joblib: loky locally, Dask on a cluster.

The work items are chunks of trials (tens per task) so that scheduling overhead stays
small against the trials (docs/performance.md gives their cost). Results come back in
submission order, so the outcome of a map never depends on the backend or the number of
workers.

A worker can die in native code (a physics engine's step, a manifold3d boolean, a
segfault or an abort that no ``except`` catches). That must end the item, not the run:
the executor replaces its workers and runs the unfinished chunks again; the first
unfinished chunk runs item by item, each alone, so an item that kills its worker once
more is the one that did. A map called with ``survive=True`` returns a
:class:`WorkerDeath` in that item's place (the evaluator scores its design 0 with the
reason); without it the map raises :class:`WorkerDiedError`. Either way the executor
goes on working.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import joblib
from joblib.externals.loky.process_executor import TerminatedWorkerError

from gripopt.common.errors import GripoptError

BACKENDS = ("loky", "dask")
CHUNKS_PER_WORKER = 4  # the first chunks: a few per worker, so the pool starts at once
MAX_CHUNK = 32
#: A chunk holds at most the remaining items / (this × workers): the last chunks shrink,
#: so that no worker is left with a long chunk while the others idle at the end.
TAIL_SHARE = 2


def equal_chunk_sizes(n_items: int, size: int) -> list[int]:
    """``n_items`` cut into chunks of ``size`` items, the last one holding the rest."""
    return [size] * (n_items // size) + ([n_items % size] if n_items % size else [])


def finish_time(costs: Sequence[float], sizes: Sequence[int], n_workers: int) -> float:
    """When the last of ``n_workers`` workers is done with items of these ``costs`` (s)
    cut into chunks of these ``sizes``, each chunk going to the first worker free, as
    joblib hands them out: how well a way of chunking balances (``benchmarks/chunk_balance.py``).
    """
    free, start = [0.0] * n_workers, 0
    for size in sizes:
        worker = free.index(min(free))
        free[worker] += sum(costs[start : start + size])
        start += size
    return max(free)


class ParallelError(GripoptError, RuntimeError):
    """The requested backend cannot run (missing extra, unreachable scheduler)."""


class WorkerDiedError(GripoptError, RuntimeError):
    """An item of a map killed the worker process running it (a crash in native code)."""


@dataclass(frozen=True)
class WorkerDeath:
    """In a ``survive=True`` map, the result of an item whose worker died running it.

    Parameters
    ----------
    reason : str
        How it died, e.g. "its worker process died: SIGSEGV(-11)".
    """

    reason: str


def _worker_deaths(backend: str) -> tuple[type[BaseException], ...]:
    """The exceptions by which a backend reports a dead worker."""
    if backend == "dask":
        from distributed import KilledWorker  # the dask extra, there when dask runs

        return (TerminatedWorkerError, KilledWorker)
    return (TerminatedWorkerError,)


def death_reason(error: BaseException) -> str:
    """A clause for a worker's death: the signal or exit code loky reports, if any."""
    codes = re.search(r"exit codes of the workers are \{([^}]*)\}", str(error))
    how = f": {codes.group(1)}" if codes else ""
    return f"its worker process died{how}"


def default_jobs() -> int:
    """All cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


#: Most worker processes per core ``--jobs`` starts; more only add memory and switching.
JOBS_PER_CORE = 4


def max_jobs() -> int:
    """The largest ``--jobs``: :data:`JOBS_PER_CORE` × the cores this process may use."""
    return JOBS_PER_CORE * default_jobs()


class Executor:
    """A pool of workers kept for the whole command (workers start once).

    Parameters
    ----------
    n_jobs : int or None
        Number of worker processes (None = all cores). ``1`` runs in this process,
        unless ``isolate``.
    backend : {"loky", "dask"}
    scheduler : str or None
        Dask scheduler address, e.g. ``tcp://127.0.0.1:8786`` (backend "dask" only).
    connect_timeout : float, s
        How long to wait for the scheduler before giving up with a clear error.
    isolate : bool
        With ``n_jobs`` 1, run the work in one worker process all the same, so that a
        crash in native code ends its item and not this process (the commands do).
    """

    def __init__(
        self,
        n_jobs: int | None = None,
        backend: str = "loky",
        scheduler: str | None = None,
        connect_timeout: float = 5.0,
        isolate: bool = False,
    ):
        if backend not in BACKENDS:
            raise ParallelError(f"unknown backend {backend!r}; accepted: {', '.join(BACKENDS)}")
        if n_jobs is not None and n_jobs < 1:
            raise ParallelError(f"--jobs must be at least 1; got {n_jobs}")
        self.backend = backend
        self.scheduler = scheduler
        self.connect_timeout = connect_timeout
        self.isolate = isolate
        self._client = None
        self._parallel: joblib.Parallel | None = None
        self._config = None
        if backend == "dask":
            self._client = self._connect()
            self.n_jobs = max(1, sum(self._client.nthreads().values()))
        else:
            self.n_jobs = n_jobs or default_jobs()

    def _connect(self):
        try:
            from distributed import Client
        except ImportError:
            raise ParallelError(
                "the dask backend needs the 'dask' extra: pip install -e '.[dask]'"
            ) from None
        if not self.scheduler:
            raise ParallelError("--backend dask needs --scheduler tcp://HOST:PORT")
        try:
            return Client(self.scheduler, timeout=self.connect_timeout, set_as_default=False)
        except (OSError, TimeoutError) as error:
            raise ParallelError(
                f"cannot reach the Dask scheduler at {self.scheduler} within "
                f"{self.connect_timeout:g} s ({error.__class__.__name__}); is it running?"
            ) from None

    @property
    def in_process(self) -> bool:
        """Whether the work runs in this process (``n_jobs`` 1, not isolated)."""
        return self.n_jobs == 1 and self.backend == "loky" and not self.isolate

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._parallel is not None:
            self._parallel.__exit__(None, None, None)
            self._parallel = None
        if self._config is not None:
            self._config.__exit__(None, None, None)
            self._config = None
        if self._client is not None:
            self._client.close()
            self._client = None

    def chunk_sizes(self, n_items: int) -> list[int]:
        """Items per task, in order: a few chunks per worker (at most :data:`MAX_CHUNK`
        items), shrinking towards the end when there are several workers (guided
        scheduling).

        Trials differ in cost severalfold (a part that keeps moving in wide fingers runs
        its cruises whole), and equal chunks leave one worker busy with the last of them
        while the others wait (``benchmarks/chunk_balance.py``, docs/performance.md).
        """
        first = max(1, min(MAX_CHUNK, math.ceil(n_items / (self.n_jobs * CHUNKS_PER_WORKER))))
        if self.n_jobs == 1:  # one worker waits for nobody: equal chunks, the fewest
            return equal_chunk_sizes(n_items, first)
        sizes, remaining = [], n_items
        while remaining > 0:
            size = min(first, math.ceil(remaining / (TAIL_SHARE * self.n_jobs)))
            sizes.append(size)
            remaining -= size
        return sizes

    def imap(
        self,
        chunk_function: Callable[[list[Any]], list[Any]],
        items: Sequence[Any],
        *,
        survive: bool = False,
    ) -> Iterator[list[Any]]:
        """Apply ``chunk_function`` to chunks of the items; yield each chunk's results in order.

        ``chunk_function`` maps a list of items to the list of their results (so a chunk can
        share per-process set-up, e.g. one simulator connection). It must be a picklable
        module-level function of picklable items.

        An item that kills its worker (the module's docstring) gives a
        :class:`WorkerDeath` in its place when ``survive`` is true, and otherwise raises
        :class:`WorkerDiedError`; the other items' results are unchanged.
        """
        items = list(items)
        if not items:
            return
        chunks, start = [], 0
        for size in self.chunk_sizes(len(items)):
            chunks.append(items[start : start + size])
            start += size
        if self.in_process:
            for chunk in chunks:
                yield chunk_function(chunk)
            return
        deaths = _worker_deaths(self.backend)
        while chunks:
            finished = 0
            try:
                for result in self._pool()(
                    joblib.delayed(chunk_function)(chunk) for chunk in chunks
                ):
                    yield result
                    finished += 1
                return
            except deaths:
                # Every unfinished chunk died with the pool, the killer among them: the
                # first runs item by item alone (a death now is its own), the rest again.
                self._restart()
                first, chunks = chunks[finished], chunks[finished + 1 :]
                yield [self._alone(chunk_function, item, survive, deaths) for item in first]

    def _alone(self, chunk_function, item, survive: bool, deaths) -> Any:
        """``chunk_function([item])``'s one result, run alone on a worker."""
        try:
            [[result]] = self._pool()([joblib.delayed(chunk_function)([item])])
        except deaths as error:
            self._restart()
            if not survive:
                raise WorkerDiedError(f"a work item crashed: {death_reason(error)}") from None
            return WorkerDeath(death_reason(error))
        return result

    def _restart(self) -> None:
        """Drop the broken pool; the next map starts fresh workers."""
        if self._parallel is not None:
            # a dead pool may fail to close; it is gone either way
            with contextlib.suppress(Exception):
                self._parallel.__exit__(None, None, None)
            self._parallel = None
        if self._config is not None:  # the dask backend's, entered again with the pool
            self._config.__exit__(None, None, None)
            self._config = None

    def map(
        self,
        chunk_function: Callable[[list[Any]], list[Any]],
        items: Sequence[Any],
        *,
        survive: bool = False,
    ) -> list[Any]:
        """Like :meth:`imap`, all results as one list."""
        return [
            result
            for chunk in self.imap(chunk_function, items, survive=survive)
            for result in chunk
        ]

    def _pool(self) -> joblib.Parallel:
        if self._parallel is None:
            if self.backend == "dask":
                # joblib's dask backend takes the client we connected through this config.
                self._config = joblib.parallel_config(backend="dask", client=self._client)
                self._config.__enter__()
                self._parallel = joblib.Parallel(return_as="generator")
            elif self.n_jobs == 1:  # isolated: joblib would run one job in this process
                self._parallel = _OneWorker()
            else:
                self._parallel = joblib.Parallel(
                    n_jobs=self.n_jobs, backend="loky", return_as="generator"
                )
            self._parallel.__enter__()
        return self._parallel


class _OneWorker:
    """One loky worker process behind joblib.Parallel's interface (called with
    ``joblib.delayed`` tasks, results yielded in order)."""

    def __init__(self) -> None:
        from joblib.externals.loky import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(max_workers=1)

    def __enter__(self) -> _OneWorker:
        return self

    def __exit__(self, *exc) -> None:
        self._pool.shutdown(wait=True)

    def __call__(self, tasks) -> Iterator[Any]:
        for function, args, kwargs in tasks:
            yield self._pool.submit(function, *args, **kwargs).result()
