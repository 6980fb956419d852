"""``gripopt plan``: grasp planning on a user's part."""

from __future__ import annotations

from pathlib import Path

from gripopt.cli._common import (
    UserError,
    add_command,
    output_file,
)
from gripopt.common.files import write_bytes_atomic, write_text_atomic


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
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a task field (task files only)",
    )
    parser.add_argument(
        "--units", choices=("mm", "m"), default=None,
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
    parser.set_defaults(run=run_plan)


def run_plan(args) -> int:
    import yaml

    from gripopt.common.files import MAX_MESH_BYTES, input_file_problem
    from gripopt.common.perturb import make_rng
    from gripopt.planning import grasps as plan
    from gripopt.task import Gripper, TaskError, integer, load_task, option_value, quantity

    option_value("--top", args.top, integer(5, 1, 1000))
    if args.scale is not None:
        option_value(
            "--scale", args.scale, quantity("dimensionless", 1.0, 0.0, 1e6, lower_open=True)
        )
    out_path = output_file(args.out, "--out")
    plot_path = output_file(args.plot, "--plot")
    path = Path(args.part)
    if path.suffix.lower() in (".yaml", ".yml"):
        task = load_task(path, args.overrides)
        mesh = plan.part_mesh(task)
        grasps = plan.plan_for_task(task, top_k=args.top)
        gripper, width = task.gripper, task.design.B
    else:
        problem = "not found" if not path.exists() else input_file_problem(path, MAX_MESH_BYTES)
        if problem:
            raise UserError(f"{path}: part file {problem}")
        try:
            mesh = plan.load_part(path, units=args.units, scale=args.scale)
        except ValueError as error:
            raise TaskError(str(error)) from None
        except OSError as error:  # e.g. a mesh named by a URDF, unreadable
            raise TaskError(f"{path}: {error}") from None
        gripper, width = Gripper(), 0.025
        grasps = plan.plan_grasps(
            mesh,
            stroke=gripper.stroke,
            finger_width=width,
            finger_length=gripper.finger_length,
            finger_thickness=gripper.finger_thickness,
            tcp_offset=gripper.tcp_offset,
            support=args.support == "table",
            top_k=args.top,
            rng=make_rng(0),
        )
    print(
        f"{len(grasps)} grasps of {path.name} from {grasps.n_feasible} feasible of "
        f"{grasps.n_candidates} candidates; design process time {grasps.planning_time:.2f} s"
    )
    for rank, grasp in enumerate(grasps, start=1):
        fragment = grasp.to_fragment()
        print(
            f"{rank}. score {grasp.score:.3f} (quality {grasp.quality:.3f}, robust "
            f"{grasp.robust_quality:.3f}), width {grasp.width * 1e3:.1f} mm, position "
            f"[{', '.join(fragment['position'])}], rotation [{', '.join(fragment['rotation'])}]"
        )
    if not grasps:
        raise UserError(
            f"no feasible grasp of {path.name} for a {gripper.stroke * 1e3:g} mm "
            "stroke; check the part's units and the gripper's stroke"
        )
    if args.out:
        document = {
            "grasps": [
                {"rank": i + 1, "score": round(g.score, 4), "grasp": g.to_fragment()}
                for i, g in enumerate(grasps)
            ]
        }
        header = "# Ranked grasps from gripopt plan; copy one 'grasp:' block into a task file.\n"
        write_text_atomic(out_path, header + yaml.safe_dump(document, sort_keys=False))
        print(f"wrote {args.out}")
    if args.plot:
        from gripopt.report import grasps as grasp_plots
        from gripopt.report import plots

        data = grasp_plots.grasps_data(
            mesh,
            list(grasps),
            finger_width=width,
            finger_length=gripper.finger_length,
            tcp_offset=gripper.tcp_offset,
        )
        write_bytes_atomic(plot_path, plots.figure_png_bytes(grasp_plots.plot_grasps(data)))
        print(f"wrote {args.plot}")
    return 0
