"""``gripopt evaluate``: one design's trial set, outcomes and quality indices."""

from __future__ import annotations

from gripopt.cli._common import (
    add_command,
    add_design_argument,
    add_engine_argument,
    add_task_arguments,
    add_worker_arguments,
)
from gripopt.cli._job import Job


def add_evaluate(subparsers) -> None:
    parser = add_command(
        subparsers,
        "evaluate",
        help="simulate the trial set for one design and print its quality indices",
        description="Simulate the task's trial set for its current design (or --design) and "
        "print the outcome counts and the quality indices.",
        epilog="example: gripopt evaluate tasks/magnet.yaml --design "
        "d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg --json eval.json",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    add_design_argument(parser)
    parser.add_argument("--trials", type=int, default=None, help="perturbed trials per variant")
    parser.add_argument("--seed", type=int, default=None, help="seed of the trial set")
    parser.add_argument("--robustness", action="store_true", help="also compute R")
    add_worker_arguments(parser)
    parser.add_argument("--json", default=None, help="write the evaluation as JSON")
    parser.add_argument("--trials-csv", default=None, help="write one row per trial")
    parser.set_defaults(run=Job("gripopt.jobs.evaluate:evaluate", ("task", "design")))
