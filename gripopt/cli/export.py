"""``gripopt export``: the design's finger STLs and a gripper URDF."""

from __future__ import annotations

from gripopt.cli._common import (
    add_command,
    add_design_argument,
    add_out_directory_argument,
    add_task_arguments,
    add_units_argument,
)
from gripopt.cli._job import Job


def add_export(subparsers) -> None:
    parser = add_command(
        subparsers,
        "export",
        help="write the task's finger STLs, their print sheet and a gripper URDF",
        description="Write left.stl, right.stl (with the task's gripper.mount cut into "
        "them), print_sheet.yaml (printability of each STL) and gripper.urdf "
        "for the task's current design.",
        epilog="examples:\n  gripopt export tasks/magnet.yaml --out fingers/\n"
        "  gripopt export tasks/magnet.yaml --out fingers/ "
        "--set gripper.mount=generic_m4",
    )
    add_task_arguments(parser)
    add_out_directory_argument(parser)
    add_design_argument(parser)
    add_units_argument(parser)
    parser.set_defaults(run=Job("gripopt.jobs.export:export", ("task", "design")))
