"""``gripopt optimize``: the main job, a search of the design space."""

from __future__ import annotations

import sys
from pathlib import Path

from gripopt.cli._common import (
    ProgressLines,
    add_command,
    add_engine_argument,
    add_parallel_arguments,
    add_task_arguments,
    add_units_argument,
    executor_from_args,
    task_from_args,
)
from gripopt.jobs._base import warn_limits


def add_optimize(subparsers) -> None:
    parser = add_command(
        subparsers,
        "optimize",
        help="search the design space and write the best fingers with their evidence",
        description="Search the free design variables of the task's finger family on one "
        "trial set and write OUT/<task>/<run-id>/: the best fingers (STL, URDF), best.yaml, "
        "history.csv, plots/slices.png and report.html. Evaluations are kept in "
        "OUT/gripopt.sqlite: a design evaluated before costs nothing, and an interrupted "
        "run (Ctrl-C) continues with --resume.",
        epilog="examples:\n  gripopt optimize tasks/magnet.yaml\n"
        "  gripopt optimize tasks/magnet.yaml --method nelder-mead --jobs 2\n"
        "  gripopt optimize tasks/magnet.yaml --resume",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument("--out", default=None, help="output root (default: the task's output)")
    parser.add_argument(
        "--method", default=None, help="coordinate | nelder-mead | differential-evolution"
    )
    parser.add_argument(
        "--resume", action="store_true", help="continue the last interrupted run of this task"
    )
    add_parallel_arguments(parser)
    add_units_argument(parser)
    parser.set_defaults(run=run_optimize)


def run_optimize(args) -> int:
    from tqdm import tqdm

    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.jobs.optimize import check_output_root, planned_evaluations, run_optimization
    from gripopt.search.store import Store
    from gripopt.task import Optimizer, declared_field, option_value

    option_value("--method", args.method, declared_field(Optimizer, "method"))
    task = task_from_args(args)
    root = Path(args.out) if args.out else task.output
    check_output_root(root)
    method = args.method or task.optimizer.method
    with executor_from_args(args) as executor, Store(root) as store:
        evaluator = Evaluator(task, executor)
        if task.free:
            warn_limits(evaluator, evaluator.fingers.stage1_design(task.design) or task.design)
            for warning in evaluator.fingers.stage1_bound_warnings():
                print(f"warning: {warning}", file=sys.stderr)
        total = planned_evaluations(task, method) if task.free else 0
        is_terminal = sys.stderr.isatty()
        bar_type = tqdm if is_terminal else None
        with (bar_type(total=total, desc="evaluations", unit="design", file=sys.stderr,
                       leave=False) if is_terminal
              else ProgressLines(total, "evaluations")) as bar:
            best = {"f": -1.0, "stage": None, "trials": 0}

            def stage_line() -> None:
                bar.line(f" after {best['stage']}, {best['trials']} trials, "
                         f"best f {best['f']:.3f}")

            def on_point(point) -> None:
                if is_terminal:
                    best["f"] = max(best["f"], point.objective)
                    bar.update(1)
                    bar.set_postfix(best_f=f"{best['f']:.3f}")
                    return
                # One line per slice / simplex step / generation: a new stage marks the
                # previous one finished (its trials are all simulated by then).
                if best["stage"] is not None and point.stage != best["stage"]:
                    stage_line()
                best["stage"] = point.stage
                best["f"] = max(best["f"], point.objective)
                best["trials"] = evaluator.n_trials_simulated
                bar.done += 1

            summary = run_optimization(
                task,
                evaluator,
                store,
                root,
                method=args.method,
                resume=args.resume,
                units=args.units,
                on_point=on_point,
            )
            if not is_terminal and best["stage"] is not None:
                stage_line()
    reused = summary.n_evaluations_reused
    print(
        f"run {summary.run_id}: {summary.status}, {summary.n_points} points, "
        f"{summary.n_evaluations_simulated} designs simulated "
        f"({summary.n_trials_simulated} trials), {reused} taken from the store, "
        + (
            f"{summary.n_evaluations_infeasible} outside the SMS feasible set, "
            if summary.n_evaluations_infeasible
            else ""
        )
        + f"{summary.wall_time:.1f} s"
    )
    if summary.status == "interrupted":
        print(
            f"interrupted; continue with: gripopt optimize {args.task} --resume"
            + (f" --out {args.out}" if args.out else ""),
            file=sys.stderr,
        )
        return 130
    best_design = task.design.with_values(summary.best.values)
    print(f"best: {best_design.describe()}  f = {summary.best.objective:.4f}")
    print(
        "indices: " + ", ".join(f"{k} {v:.3f}" for k, v in summary.best.indices.items() if v == v)
    )
    from gripopt.jobs.optimize import validation_lines

    for line in validation_lines(summary.validation):
        print(line)
    if summary.stop_reason == "zero_objective":
        print("stopped early: the start and every design of the first slice scored f = 0")
    for reason in summary.zero_reasons:
        print(f"why f = 0: {reason}")
    print(f"results: {summary.run_dir}/report.html")
    return 0
