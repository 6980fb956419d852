"""``gripopt runs`` and ``gripopt report``: the runs in the store and their reports."""

from __future__ import annotations

from gripopt.cli._common import add_command, add_units_argument
from gripopt.cli._job import Job


def add_runs(subparsers) -> None:
    parser = add_command(
        subparsers,
        "runs",
        help="list the runs in the store",
        epilog="example: gripopt runs --out results",
    )
    parser.add_argument("--out", default="results", help="output root holding gripopt.sqlite")
    parser.set_defaults(run=Job("gripopt.jobs.runs:runs", ("out",)))


def add_report(subparsers) -> None:
    parser = add_command(
        subparsers,
        "report",
        help="rebuild a run's report, plots and files from the store",
        epilog="example: gripopt report results/magnet/20261213T040000Z-1a2b3c4d",
    )
    parser.add_argument("run_dir", help="the run directory")
    add_units_argument(parser)
    parser.set_defaults(run=Job("gripopt.jobs.runs:rebuild_report", ("run_dir",)))
