"""``gripopt replay``: one trial rendered as an animated GIF."""

from __future__ import annotations

from gripopt.cli._common import add_command, add_design_argument, add_task_arguments
from gripopt.cli._job import Job
from gripopt.jobs.replay import MAX_FRAMES


def add_replay(subparsers) -> None:
    parser = add_command(
        subparsers,
        "replay",
        help="render one trial headless into an animated GIF, to see why a grasp failed",
        description="Re-simulate trial K of the task's trial set (0 = the unperturbed "
        "reference; the numbering of 'evaluate --json' and --trials-csv) and render it "
        "from two viewpoints with pybullet's TinyRenderer.",
        epilog="example: gripopt replay tasks/magnet.yaml --trial 3 --out trial3.gif",
    )
    add_task_arguments(parser)
    parser.add_argument("--trial", type=int, required=True, help="trial index K")
    parser.add_argument("--out", required=True, help="GIF file, or a directory for PNG frames")
    add_design_argument(parser)
    parser.add_argument("--trials", type=int, default=None, help="as for evaluate")
    parser.add_argument("--seed", type=int, default=None, help="as for evaluate")
    parser.add_argument(
        "--frames",
        type=int,
        default=40,
        help=f"number of frames (default 40, at most {MAX_FRAMES})",
    )
    parser.set_defaults(run=Job("gripopt.jobs.replay:replay", ("task", "trial", "design")))
