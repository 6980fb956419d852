"""``gripopt runs`` and ``gripopt report``: the runs in the store and their reports."""

from __future__ import annotations

from pathlib import Path

from gripopt.cli._common import (
    UserError,
    add_command,
    add_units_argument,
)


def add_runs(subparsers) -> None:
    parser = add_command(
        subparsers,
        "runs",
        help="list the runs in the store",
        epilog="example: gripopt runs --out results",
    )
    parser.add_argument("--out", default="results", help="output root holding gripopt.sqlite")
    parser.set_defaults(run=run_runs)


def run_runs(args) -> int:
    from gripopt.search.store import FILE_NAME, Store

    path = Path(args.out) / FILE_NAME
    if not path.is_file():
        raise UserError(f"no store at {path}: run 'gripopt optimize' first or pass --out")
    with Store(path) as store:
        runs = store.runs()
    if not runs:
        print("no runs")
        return 0
    print(
        f"{'task':<16} {'date (UTC)':<20} {'method':<12} {'status':<11} {'best f':>7}"
        "  run directory"
    )
    for run in runs:
        best = run.get("best_objective")
        shown = f"{best:7.4f}" if isinstance(best, (int, float)) else "      -"
        print(
            f"{run['task']:<16} {run['date'][:19]:<20} {run['method']:<12} "
            f"{run['status']:<11} {shown}  {run['run_dir']}"
        )
    return 0


def add_report(subparsers) -> None:
    parser = add_command(
        subparsers,
        "report",
        help="rebuild a run's report, plots and files from the store",
        epilog="example: gripopt report results/magnet/20261213T040000Z-1a2b3c4d",
    )
    parser.add_argument("run_dir", help="the run directory")
    add_units_argument(parser)
    parser.set_defaults(run=run_report)


def run_report(args) -> int:
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.parallel import Executor
    from gripopt.jobs.optimize import RESOLVED_TASK, write_outputs
    from gripopt.search.store import FILE_NAME, Store
    from gripopt.task import load_task

    run_dir = Path(args.run_dir).resolve()
    store_path = run_dir.parent.parent / FILE_NAME
    if not store_path.is_file() or not (run_dir / RESOLVED_TASK).is_file():
        raise UserError(
            f"{run_dir} is not a run directory (expected {RESOLVED_TASK} in it and {store_path})"
        )
    with Store(store_path) as store:
        run = next((r for r in store.runs() if Path(r["run_dir"]) == run_dir), None)
        if run is None:
            raise UserError(f"the store {store_path} has no run with directory {run_dir}")
        task = load_task(run_dir / RESOLVED_TASK)
        with Executor(n_jobs=1) as executor:
            write_outputs(store, run["run_id"], task, Evaluator(task, executor), units=args.units)
    print(f"rebuilt {run_dir}/report.html")
    return 0
