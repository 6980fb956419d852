"""``gripopt plan``: grasp planning on a user's part."""

from __future__ import annotations

from gripopt.cli._common import add_command, add_set_argument
from gripopt.cli._job import Job


def add_plan(subparsers) -> None:
    parser = add_command(
        subparsers,
        "plan",
        help="propose grasps of a part (a task, a mesh or a URDF) and rank them",
        description="Plan parallel-jaw grasps of a part (the fast automated finger design "
        "method's sampling: PCA volume, grid at the robot's repeatability, contact-normal "
        "quality, robustness under pose noise, diversity) and write them as task-file "
        "'grasp:' fragments. A task file plans with its gripper and fingers; a mesh "
        "(STL/OBJ/PLY) or a URDF (its collision mesh and scale) with gripopt's default "
        "gripper.",
        epilog="examples:\n  gripopt plan tasks/magnet.yaml --plot grasps.png\n"
        "  gripopt plan part.stl --units mm --top 3 --out grasps.yaml\n"
        "  gripopt plan duck.urdf --support table",
    )
    parser.add_argument("part", help="task file (.yaml), mesh file or URDF")
    add_set_argument(parser, "override a task field (task files only)")
    parser.add_argument(
        "--units",
        choices=("mm", "m"),
        default=None,
        help="units of a mesh file (default m: STL carries no unit; most CAD exports are mm)",
    )
    parser.add_argument("--scale", type=float, default=None, help="factor from file units to m")
    parser.add_argument(
        "--support",
        choices=("none", "table"),
        default="none",
        help="for a mesh or URDF: the part lies on a table (its +z up)",
    )
    parser.add_argument("--top", type=int, default=5, help="grasps to keep (default 5)")
    parser.add_argument("--out", default=None, help="write the grasps as YAML")
    parser.add_argument("--plot", default=None, help="write a picture of the top grasps (PNG)")
    parser.set_defaults(run=Job("gripopt.jobs.plan:plan", ("part",), dests={"top_k": "top"}))
