"""``gripopt sms``: stage 1 of the part-shaped (SMS) fingers."""

from __future__ import annotations

from gripopt.cli._common import (
    add_command,
    add_engine_argument,
    add_out_directory_argument,
    add_task_arguments,
    add_units_argument,
)
from gripopt.cli._job import Job


def add_sms(subparsers) -> None:
    parser = add_command(
        subparsers,
        "sms",
        help="uncertainty-aware fingers: SMS envelope, (B, t) selection, base + insert STLs",
        description="Stage 1 of the Skin Model Shape fingers (SMS paper, docs/concepts.md): unite "
        "the part and its worn variants, sweep them over the pose bounds, choose the "
        "most compact feasible (B, t), size the finger by stiffness and build the rigid "
        "base with an undercut-free cavity and the compliant insert. Writes "
        "left_base.stl, right_base.stl, left_insert.stl, right_insert.stl, gripper.urdf, "
        "selection.json, plots/feasibility.png and plots/envelope.png.",
        epilog="example: gripopt sms tasks/trapezoid_eol.yaml --out sms/",
    )
    add_task_arguments(parser)
    add_engine_argument(parser)
    add_out_directory_argument(parser)
    add_units_argument(parser)
    parser.set_defaults(run=Job("gripopt.jobs.sms:sms"))
