"""``gripopt sms``: stage 1 of the part-shaped (SMS) fingers."""

from __future__ import annotations

import sys
from pathlib import Path

from gripopt.cli._common import (
    add_command,
    add_engine_argument,
    add_task_arguments,
    add_units_argument,
    task_from_args,
)
from gripopt.jobs._base import check_writable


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
    parser.add_argument("--out", required=True, help="output directory")
    add_units_argument(parser)
    parser.set_defaults(run=run_sms)


def run_sms(args) -> int:
    from gripopt.jobs.sms import run_sms_stage

    task = task_from_args(args)
    out = Path(args.out)
    check_writable(out)
    outcome = run_sms_stage(task, out, units=args.units)
    print(
        f"stage 1: B* = {outcome.B * 1e3:.2f} mm, t* = {outcome.t * 1e3:.2f} mm, "
        f"A* = {outcome.A * 1e6:.1f} mm² (Amin {outcome.Amin * 1e6:.1f} mm²)"
    )
    print(
        f"finger: H = {outcome.H * 1e3:.2f} mm (eq. 4), total thickness "
        f"{outcome.total_thickness * 1e3:.2f} mm"
    )
    print("grid cells: " + ", ".join(f"{k} {v}" for k, v in outcome.counts.items()))
    for warning in outcome.bound_warnings:
        print(f"warning: {warning}", file=sys.stderr)
    print(f"envelope + selection {outcome.stage_time:.2f} s, fingers {outcome.geometry_time:.2f} s")
    for name in outcome.files:
        print(out / name)
    return 0
