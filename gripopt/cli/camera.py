"""``gripopt calibrate`` and ``gripopt measure``: camera calibration and part pose measurement."""

from __future__ import annotations

import sys

from gripopt.cli._common import EXIT_USAGE, add_command
from gripopt.cli._job import Job


def add_calibrate(subparsers) -> None:
    parser = add_command(
        subparsers,
        "calibrate",
        help="camera intrinsics and lens distortion from chessboard photographs",
        description="Find the chessboard (or ChArUco board, --charuco) in each photograph, "
        "calibrate the camera (OpenCV) "
        "and write the camera file that 'gripopt measure' reads. Photographs without the "
        "board are left out and named; at least 5 views are needed.",
        epilog="example: gripopt calibrate calib/*.jpg --board 9x6 --square 25mm --out camera.yaml",
    )
    parser.add_argument("images", nargs="+", help="photographs of the chessboard")
    parser.add_argument(
        "--board", default="9x6", help="inner corners, columns x rows (default 9x6)"
    )
    parser.add_argument("--square", default="25mm", help="side of a square (default 25mm)")
    parser.add_argument(
        "--charuco", default=None, metavar="MARKER", help="a ChArUco board with markers this big"
    )
    parser.add_argument(
        "--dictionary", default="4x4_50", help="the ChArUco board's ArUco dictionary"
    )
    parser.add_argument("--out", required=True, help="camera file to write (YAML)")
    parser.set_defaults(run=Job("gripopt.jobs.camera:calibrate", ("images",)))


def add_measure(subparsers) -> None:
    parser = add_command(
        subparsers,
        "measure",
        help="measure real grasp trials from photographs into the real trials CSV",
        description="Find the part in the reference photograph and in each trial's "
        "photographs after closure and after motion (an ArUco marker or board, or the "
        "silhouette), compute its position and rotation errors and classify the outcome "
        "with the task's tolerances; write the real trials CSV that 'gripopt compare' "
        "reads (docs/real_trials.md). A trial whose photograph shows no marker is written "
        "with an empty outcome and named here; the exit code is then 2.",
        epilog="example: gripopt measure --camera camera.yaml --marker 20mm "
        "--trials trials.yaml --out real_trials.csv",
    )
    parser.add_argument("--camera", required=True, help="camera file from 'gripopt calibrate'")
    parser.add_argument("--trials", required=True, help="trials file (YAML)")
    parser.add_argument("--out", required=True, help="real trials CSV to write")
    parser.add_argument(
        "--method", default="marker", help="marker (ArUco, default) or silhouette (3-DoF)"
    )
    parser.add_argument("--marker", default="20mm", help="side of a marker (default 20mm)")
    parser.add_argument("--dictionary", default="4x4_50", help="ArUco dictionary (default 4x4_50)")
    parser.add_argument(
        "--board", default=None, help="grid board of markers, columns x rows, e.g. 2x3"
    )
    parser.add_argument(
        "--separation", default=None, help="gap between a board's markers (default marker/4)"
    )
    parser.add_argument(
        "--task", default=None, help="task file for the tolerances (default: the trials file's)"
    )
    parser.set_defaults(
        run=Job("gripopt.jobs.camera:measure", ("trials", "camera"), finish=_measure_problems)
    )


def _measure_problems(args, result) -> int:
    """Each trial without a finding named on stderr; exit 2 when any is undetermined."""
    for problem in result.problems:
        print(f"gripopt measure: {problem}", file=sys.stderr)
    return EXIT_USAGE if result.undetermined else 0
