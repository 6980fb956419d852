"""What the store-backed commands (sweep, compare, baselines) share."""

from __future__ import annotations

from gripopt.cli._common import TerminalProgress, store_remedy


def run_store_backed(args, job, *arguments, **options):
    """Run a store-backed job with the options every such command shares; when its
    files cannot be written after the work, the error says how to re-run it."""
    from gripopt.jobs._store import WorkInStoreError

    progress = TerminalProgress()
    try:
        return job(
            *arguments,
            **options,
            out=args.out,
            store=args.store,
            overrides=args.overrides,
            engine=args.engine,
            jobs=args.jobs,
            backend=args.backend,
            scheduler=args.scheduler,
            progress=progress,
        )
    except WorkInStoreError as error:
        args.after_work = store_remedy(args, error.store)
        raise
    finally:
        progress.close()
