"""What the commands share: the common arguments (and the job options they make), the
progress display and the exit code of a user error."""

from __future__ import annotations

import argparse
import sys
import time

EXIT_USAGE = 2


def add_command(subparsers, name: str, **kwargs) -> argparse.ArgumentParser:
    """A subcommand; its help epilog (with the example) is printed as written."""
    return subparsers.add_parser(
        name, formatter_class=argparse.RawDescriptionHelpFormatter, **kwargs
    )


def add_task_arguments(parser: argparse.ArgumentParser, several: bool = False) -> None:
    if several:
        parser.add_argument("task", nargs="+", help="task file(s) (YAML)")
    else:
        parser.add_argument("task", help="task file (YAML)")
    add_set_argument(
        parser, "override a task field, e.g. --set gripper.max_force='5 N' (repeatable)"
    )


def add_set_argument(parser: argparse.ArgumentParser, help: str) -> None:
    """``--set KEY=VALUE`` (repeatable): the task overrides, as ``args.overrides``."""
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help=help
    )


def add_engine_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--engine",
        choices=("pybullet", "mujoco"),
        default=None,
        help="physics engine of the trials (default: the task's evaluation.engine, pybullet)",
    )


def add_worker_arguments(parser: argparse.ArgumentParser) -> None:
    """``--jobs``, ``--backend`` and ``--scheduler``: the job's workers (:func:`worker_options`)."""
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="worker processes (default: all cores; at most 4 per core)",
    )
    parser.add_argument("--backend", default="loky", help="loky (local, default) or dask")
    parser.add_argument("--scheduler", default=None, help="Dask scheduler, e.g. tcp://HOST:8786")


def worker_options(args):
    """The :class:`~gripopt.jobs._workers.WorkerOptions` of :func:`add_worker_arguments`."""
    from gripopt.jobs._workers import WorkerOptions

    return WorkerOptions(jobs=args.jobs, backend=args.backend, scheduler=args.scheduler)


def add_out_directory_argument(parser: argparse.ArgumentParser) -> None:
    """``--out DIR`` (required), for the jobs that write a directory of files."""
    parser.add_argument("--out", required=True, help="output directory")


def add_units_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--units",
        choices=("mm", "m"),
        default="mm",
        help="unit of the finger STLs (default mm, what slicers read; the URDF stays in SI)",
    )


def add_design_argument(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--design",
        default=None,
        help="design values, e.g. d=1mm,w=2.4mm; a best.yaml; or 'best': the best design of "
        "the latest finished run of this task in the store",
    )
    parser.add_argument(
        "--run",
        dest="from_run",
        default=None,
        metavar="RUN_DIR",
        help="use the best design of this run directory (its best.yaml)",
    )


def progress_bar(total: int, description: str):
    """A progress bar on a terminal; without one, a line every 10 % (logs, CI)."""
    from tqdm import tqdm

    if not sys.stderr.isatty():
        return ProgressLines(total, description)
    return tqdm(total=total, desc=description, unit="trial", file=sys.stderr, leave=False)


class ProgressLines:
    """Progress for a stderr that is no terminal: a line per step instead of a bar that
    would print nothing for minutes. Steps are every 10 % of ``total`` (``update``) or
    what the caller marks (``line``); each line gives done / total, the elapsed time and
    an estimate of the time left."""

    def __init__(self, total: int, description: str):
        self.total, self.description = max(int(total), 0), description
        self.done, self.start, self.next_tenth = 0, time.perf_counter(), 1

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        return False

    def update(self, n: int = 1) -> None:
        self.done += n
        if self.total and self.done * 10 >= self.next_tenth * self.total:
            self.next_tenth = self.done * 10 // self.total + 1
            self.line()

    def line(self, extra: str = "", at: float | None = None) -> None:
        """Print the line now; ``at`` (a ``time.perf_counter()``) dates what it reports
        when that happened earlier (default: now)."""
        elapsed = (time.perf_counter() if at is None else at) - self.start
        remaining = ""
        if 0 < self.done < self.total:
            remaining = f", about {elapsed / self.done * (self.total - self.done):.0f} s left"
        text = f"{self.description}: {self.done}/{self.total}{extra}, {elapsed:.0f} s{remaining}"
        print(text, file=sys.stderr, flush=True)


class TerminalProgress:
    """The CLI's ``progress(what, done, total)``: a bar per unit on a terminal, a line
    every 10 % elsewhere (:func:`progress_bar`); as a context manager, its bars are
    closed at the end of the block."""

    def __init__(self):
        self.bars: dict[str, tuple[object, int]] = {}

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        self.close()
        return False

    def __call__(self, what: str, done: int, total: int) -> None:
        bar, shown = self.bars.get(what) or (progress_bar(total, what), 0)
        if done > shown:
            bar.update(done - shown)
        self.bars[what] = (bar, done)
        if done >= total:
            self.close(what)

    def close(self, what: str | None = None) -> None:
        for name in [what] if what else list(self.bars):
            bar, _ = self.bars.pop(name, (None, 0))
            if bar is not None and hasattr(bar, "close"):
                bar.close()
