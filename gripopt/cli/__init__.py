"""The ``gripopt`` command: one module per command, each adding its parser with a
``run`` (a :class:`~gripopt.cli._job.Job`, or a function ``run(args) -> int`` where the
command does more than call its job), over the job functions of :mod:`gripopt.jobs`.

The CLI is the only part of gripopt that prints. User errors print one clear message and
exit 2 without a traceback (``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import traceback
import warnings

from gripopt.cli._common import EXIT_USAGE
from gripopt.cli.baselines import add_baselines
from gripopt.cli.bench import add_bench
from gripopt.cli.camera import add_calibrate, add_measure
from gripopt.cli.crosscheck import add_crosscheck
from gripopt.cli.evaluate import add_evaluate
from gripopt.cli.export import add_export
from gripopt.cli.optimize import add_optimize
from gripopt.cli.plan import add_plan
from gripopt.cli.replay import add_replay
from gripopt.cli.runs import add_report, add_runs
from gripopt.cli.sms import add_sms
from gripopt.cli.sweep import add_compare, add_sweep
from gripopt.common.errors import GripoptError
from gripopt.jobs._base import GripoptWarning


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gripopt",
        description="Design 3D-printable fingers for parallel-jaw grippers by simulation.",
        epilog="example: gripopt optimize tasks/magnet.yaml\n"
        "run 'gripopt COMMAND --help' for the options of a command",
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in (
        add_optimize,
        add_evaluate,
        add_export,
        add_replay,
        add_sweep,
        add_compare,
        add_calibrate,
        add_measure,
        add_crosscheck,
        add_sms,
        add_baselines,
        add_plan,
        add_bench,
        add_runs,
        add_report,
    ):
        add(subparsers)
    return parser


class _NoteHandler(logging.Handler):
    """Prints the jobs' notes: stdout, or stderr for the notes marked so."""

    def emit(self, record: logging.LogRecord) -> None:
        stream = sys.stderr if getattr(record, "gripopt_stderr", False) else sys.stdout
        print(record.getMessage(), file=stream)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    if issubclass(category, GripoptWarning):
        print(f"warning: {message}", file=sys.stderr)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


@contextlib.contextmanager
def _job_messages():
    """While a command runs, the jobs' notes and warnings are printed (each warning every
    time it is raised), and restored after."""
    logger = logging.getLogger("gripopt")
    handler, level, propagate = _NoteHandler(), logger.level, logger.propagate
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", GripoptWarning)
            warnings.showwarning = _show_warning
            yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(level)
        logger.propagate = propagate


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)  # to repeat the command
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    try:
        with _job_messages():
            return args.run(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except OSError as error:
        if error.filename is None:
            raise  # not about a file the user named: a bug or the machine
        if args.debug:
            traceback.print_exc()
        # a file could not be read or written (disk full, permissions, a path removed
        # under us); after the work, the command said where its results are kept
        remedy = getattr(args, "after_work", None)
        print(
            f"gripopt {args.command}: error: cannot use {error.filename} ({error.strerror})"
            + (f"; {remedy}" if remedy else ""),
            file=sys.stderr,
        )
        return EXIT_USAGE
    except GripoptError as error:  # any other exception is a bug: its traceback helps fix it
        if args.debug:
            traceback.print_exc()
        print(f"gripopt {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USAGE
