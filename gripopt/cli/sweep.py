"""``gripopt sweep`` and ``gripopt compare``: offset sweeps and simulation beside real trials."""

from __future__ import annotations

from gripopt.cli._common import (
    add_command,
    add_design_argument,
    add_engine_argument,
    add_task_arguments,
)
from gripopt.cli._job import Job
from gripopt.cli._store import add_store_backed_arguments, call_store_backed


def add_sweep(subparsers) -> None:
    parser = add_command(
        subparsers,
        "sweep",
        help="offset the grasp one axis at a time and chart the outcome per offset",
        description="Simulate the reference grasp offset along one axis at a time (the "
        "cutout paper's §4 experiments) and write sweep.csv and plots/sweep.png (stacked "
        "success / misaligned / failure per offset, the paper's Fig. 6). Ranges default to "
        "twice the task's uncertainty bounds, steps to a fifth of the range.",
        epilog="example: gripopt sweep tasks/magnet.yaml --axes x,z,Rx,Ry "
        "--range z=3mm,Rx=10deg --step 0.5mm,1deg --out sweep/",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument(
        "--axes",
        default=None,
        help="axes to sweep, e.g. y,z,Rx (default: the axes the task's uncertainty perturbs)",
    )
    parser.add_argument(
        "--range", default=None, help="half-range: 3mm (all linear axes) or z=3mm,Rx=10deg"
    )
    parser.add_argument("--step", default=None, help="offset step, same syntax as --range")
    add_design_argument(parser)
    add_store_backed_arguments(parser)
    parser.set_defaults(
        run=Job(
            "gripopt.jobs.sweep:sweep",
            ("task", "design"),
            dests={"ranges": "range", "steps": "step"},
            call=call_store_backed,
        )
    )


def add_compare(subparsers) -> None:
    parser = add_command(
        subparsers,
        "compare",
        help="set simulated outcomes beside real grasp trials (sim-vs-real report)",
        description="Read real grasp trials (CSV, docs/real_trials.md), simulate the same "
        "offsets (or re-use them from the store) and write plots/raw.png (real above, "
        "simulated below), plots/filtered.png (success probability after a 1 mm / 2 deg "
        "median filter) and report.html with the agreement figures per axis.",
        epilog="example: gripopt compare tasks/magnet.yaml --real "
        "tasks/magnet_real_trials_example.csv --out compare/",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    parser.add_argument("--real", required=True, help="CSV file of real trials")
    add_design_argument(parser)
    add_store_backed_arguments(parser)
    parser.set_defaults(
        run=Job("gripopt.jobs.compare:compare", ("task", "real", "design"), call=call_store_backed)
    )
