"""What the store-backed commands (sweep, compare, baselines) share."""

from __future__ import annotations

import shlex

from gripopt.cli._common import TerminalProgress, add_worker_arguments, worker_options


def add_store_backed_arguments(parser) -> None:
    """What :func:`run_store_backed` reads besides the task's: ``--out``, ``--store`` and
    the workers."""
    parser.add_argument("--out", required=True, help="output directory")
    parser.add_argument(
        "--store",
        default=None,
        help="the result store: a directory (its gripopt.sqlite) or a .sqlite file "
        "(default: the task's output)",
    )
    add_worker_arguments(parser)


def run_store_backed(args, job, *arguments, **options):
    """Run a store-backed job with the options every such command shares; when its
    files cannot be written after the work, the error says how to re-run it."""
    from gripopt.jobs._store import WorkInStoreError

    try:
        with TerminalProgress() as progress:
            return job(
                *arguments,
                **options,
                out=args.out,
                store=args.store,
                overrides=args.overrides,
                engine=args.engine,
                workers=worker_options(args),
                progress=progress,
            )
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
