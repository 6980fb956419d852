"""``gripopt baselines``: standard finger concepts side by side."""

from __future__ import annotations

from gripopt.cli._common import (
    add_command,
    add_engine_argument,
    add_task_arguments,
)
from gripopt.cli._job import Job
from gripopt.cli._store import add_store_backed_arguments, call_store_backed


def add_baselines(subparsers) -> None:
    parser = add_command(
        subparsers,
        "baselines",
        help="compare flat, cutout, nominal_cut and sms fingers on one trial set",
        description="Evaluate the standard flat finger, a cutout (the task's, a run's best, "
        "or the cutout paper's optimum), the state-of-the-art nominal_cut finger and the "
        "SMS finger (stage 1's B*, t*) on the same trial set for every part variant; "
        "write baselines.csv, plots/rotation_error.png (the SMS paper's Fig. 7 form) and "
        "report.html.",
        epilog="example: gripopt baselines tasks/trapezoid_eol.yaml --out baselines/",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument(
        "--cutout",
        default=None,
        help="the cutout to compare: d=1mm,w=2.4mm,... or a run's best.yaml",
    )
    add_store_backed_arguments(parser)
    parser.set_defaults(run=Job("gripopt.jobs.baselines:baselines", call=call_store_backed))
