"""What the store-backed commands (sweep, compare, baselines) share: their arguments and
how their job is called."""

from __future__ import annotations

import shlex

from gripopt.cli._common import add_out_directory_argument, add_worker_arguments
from gripopt.cli._job import call_job


def add_store_backed_arguments(parser) -> None:
    """What a store-backed job reads besides the task's: ``--out``, ``--store`` and the
    workers."""
    add_out_directory_argument(parser)
    parser.add_argument(
        "--store",
        default=None,
        help="the result store: a directory (its gripopt.sqlite) or a .sqlite file "
        "(default: the task's output)",
    )
    add_worker_arguments(parser)


def call_store_backed(job, args, *positional, **options):
    """:func:`~._job.call_job` for a store-backed job (the ``call`` of its
    :class:`~._job.Job`): when its files cannot be written after the work, the error
    says how to re-run it."""
    from gripopt.jobs._store import WorkInStoreError

    try:
        return call_job(job, args, *positional, **options)
    except WorkInStoreError as error:
        args.after_work = store_remedy(args, error.store)
        raise


def store_remedy(args, store) -> str:
    """What to tell the user when a store-backed command could not write its files."""
    return (
        f"the simulated trials are in the store {store}: fix the output and run "
        f"'{shlex.join(['gripopt', *args.argv])}' again; it takes them from the store "
        "(nothing is simulated again)"
    )
