"""``gripopt crosscheck``: the second engine's verdict on the same trials."""

from __future__ import annotations

from gripopt.cli._common import (
    add_command,
    add_out_directory_argument,
    add_task_arguments,
    add_worker_arguments,
)
from gripopt.cli._job import call_job


def add_crosscheck(subparsers) -> None:
    parser = add_command(
        subparsers,
        "crosscheck",
        help="run the same trials on pybullet and MuJoCo and compare the verdicts",
        description="Evaluate designs on both engines with one trial set: per design the "
        "confusion matrix of the outcomes, agreement and Cohen's kappa, final-pose and "
        "rotation-error differences, every index and f side by side; with --slice the "
        "objective along that variable's slice on both engines and its rank correlation. "
        "Writes report.html and plots/ to --out. With several tasks: each task's report "
        "in --out/<task name>/, each --design checked on the tasks whose finger family "
        "takes it, and the agreement over all their trials.",
        epilog="examples:\n"
        "  gripopt crosscheck tasks/magnet.yaml --design d=7.5mm --trials 20 --slice d "
        "--out crosscheck/\n"
        "  gripopt crosscheck tasks/magnet.yaml tasks/trapezoid_eol.yaml --concepts "
        "--out crosscheck/",
    )
    add_task_arguments(parser, several=True)
    parser.add_argument(
        "--design",
        action="append",
        default=None,
        help="design values, e.g. d=1mm,w=2.4mm, or a best.yaml (repeatable; default: "
        "the task's design)",
    )
    parser.add_argument(
        "--concepts",
        action="store_true",
        help="also the finger concepts of 'gripopt baselines' (flat, cutout, nominal cut, SMS)",
    )
    parser.add_argument("--trials", type=int, default=None, help="perturbed trials per variant")
    parser.add_argument(
        "--slice",
        default=None,
        metavar="VAR",
        help="also compare f along the slice of this design variable",
    )
    add_out_directory_argument(parser)
    parser.add_argument("--json", default=None, help="write every figure as JSON")
    add_worker_arguments(parser)
    parser.set_defaults(run=run_crosscheck)


def run_crosscheck(args) -> int:
    from gripopt.jobs._base import JobError
    from gripopt.jobs.crosscheck import crosscheck, crosscheck_tasks

    if len(args.task) == 1:
        result = call_job(crosscheck, args, args.task[0], args.design)
    elif args.slice is not None:
        raise JobError("--slice takes one task: a slice is of one task's design variable")
    else:
        result = call_job(crosscheck_tasks, args, args.task, args.design)
    print(result.summary())
    return 0
