"""Make the synthetic photographs of tests/data/camera/ (deterministic: same seed, same files).

A camera (800 × 600 px, focal length 900 px, mild barrel distortion) photographs
- calibration/: a 9 × 6 chessboard (25 mm squares) from 8 directions, 0.55–0.7 m away;
- trials/: the magnet (a Ø15 × 3 mm disc) with a 10 mm ArUco marker (4x4_50, id 7) on its
  top face, held 100 mm below the camera: the reference grasp, and three trials whose
  true displacement in the grasp is written to truth.yaml beside trials.yaml.
Every photograph has a lighting gradient, blur, noise and JPEG compression.

Run from the repository root: ``python tests/data/camera/make_images.py``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[3]
sys.path.insert(0, str(ROOT))

from gripopt.camera import synthetic  # noqa: E402
from gripopt.common.poses import matrix_from_xyz_angles  # noqa: E402

HERE = Path(__file__).resolve().parent
#: The last JPEG compression is the file's own (see _write).
NUISANCES = synthetic.Nuisances(noise=1.5, jpeg_quality=None)
CAMERA_MATRIX = np.array([[900.0, 0.0, 402.0], [0.0, 900.0, 297.0], [0.0, 0.0, 1.0]])
DISTORTION = np.array([-0.08, 0.03, 0.0, 0.0, 0.0])
IMAGE_SIZE = (800, 600)
MARKER_LENGTH = 0.010
MARKER_ID = 7
#: The disc's centre is 1.5 mm below its top face, where the marker is printed.
MARKER_FROM_OBJECT = matrix_from_xyz_angles([0.0, 0.0, -0.0015], [0.0, 0.0, 0.0])
#: The reference grasp: the part 150 mm from the camera, seen slightly obliquely.
CAMERA_FROM_REFERENCE = synthetic.look_at_pose(0.1, (0.15, -0.1), 0.4, (0.004, -0.003))

#: Per trial: id, commanded offset, true displacement in the grasp after closure and
#: after the motion (x, y, z in m; Rx, Ry, Rz in rad, the object frame), what to expect.
TRIALS = [
    (
        1,
        "y",
        "0.5 mm",
        (0.0002, 0.0001, 0.0, 0.0, 0.01, 0.0),
        (0.0003, 0.0001, 0.0, 0.0, 0.012, 0.0),
    ),
    (
        2,
        "y",
        "1.0 mm",
        (0.0012, 0.0008, 0.0, 0.0, 0.10, 0.02),
        (0.0013, 0.0009, 0.0, 0.0, 0.11, 0.02),
    ),
    (3, "y", "2.0 mm", (0.0010, 0.0, 0.0, 0.05, 0.0, 0.0), (0.0010, 0.0, 0.013, 0.05, 0.0, 0.0)),
]


def _photograph(camera_from_object: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    disc = synthetic.marker_texture(
        "4x4_50", MARKER_LENGTH, (0.015, 0.015), marker_id=MARKER_ID, part_shape="disc"
    )
    table = synthetic.plain_texture((0.2, 0.2), 90, px_per_m=2000.0)
    camera_from_table = camera_from_object.copy()
    camera_from_table[:3, 3] += camera_from_object[:3, :3] @ np.array([0.0, 0.0, -0.02])
    planes = [
        (table, camera_from_table),
        (disc, camera_from_object @ np.linalg.inv(MARKER_FROM_OBJECT)),
    ]
    return synthetic.render(
        CAMERA_MATRIX, DISTORTION, IMAGE_SIZE, planes, background=60, nuisances=NUISANCES, rng=rng
    )


def _write(path: Path, image: np.ndarray) -> str:
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), image, [cv2.IMWRITE_JPEG_QUALITY, 85])
    return path.name


def main(out: Path = HERE) -> None:
    """Write the photographs, trials.yaml and truth.yaml under ``out``."""
    rng = np.random.default_rng(17)
    chessboard = synthetic.chessboard_texture((9, 6), 0.025)
    for view in range(8):
        pose = synthetic.look_at_pose(
            rng.uniform(0.55, 0.7),
            (rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)),
            rng.uniform(-0.3, 0.3),
            (rng.uniform(-0.04, 0.04), rng.uniform(-0.03, 0.03)),
        )
        image = synthetic.render(
            CAMERA_MATRIX,
            DISTORTION,
            IMAGE_SIZE,
            [(chessboard, pose)],
            background=150,
            nuisances=NUISANCES,
            rng=rng,
        )
        _write(out / "calibration" / f"view{view + 1:02d}.jpg", image)
    _write(out / "trials" / "reference.jpg", _photograph(CAMERA_FROM_REFERENCE, rng))
    trials, truth = [], {}
    for trial_id, axis, offset, close, motion in TRIALS:
        names = {}
        for key, delta in (("after_close", close), ("after_motion", motion)):
            displacement = matrix_from_xyz_angles(delta[:3], delta[3:])
            image = _photograph(CAMERA_FROM_REFERENCE @ displacement, rng)
            names[key] = _write(out / "trials" / f"trial{trial_id}_{key.split('_')[1]}.jpg", image)
            truth.setdefault(trial_id, {})[key] = {
                "position_error": float(np.linalg.norm(delta[:3])),
                "rotation_error": float(np.linalg.norm(delta[3:])),
            }
        trials.append({"id": trial_id, "axis": axis, "offset": offset, **names})
    trials.append(
        {
            "id": 4,
            "axis": "Rz",
            "offset": "10 deg",
            "outcome": "failure",
            "notes": "dropped during the lift, no photographs",
        }
    )
    document = {
        "task": "../../../../tasks/magnet.yaml",
        "reference": "reference.jpg",
        "marker_id": MARKER_ID,
        "object_in_marker": {"position": ["0 mm", "0 mm", "-1.5 mm"], "rotation": ["0 deg"] * 3},
        "trials": trials,
    }
    header = (
        "# Synthetic trials of the magnet (made by make_images.py; not a real experiment).\n"
        "# Measure: gripopt measure --camera camera.yaml --marker 10mm --trials trials.yaml "
        "--out real_trials.csv\n"
    )
    (out / "trials" / "trials.yaml").write_text(header + yaml.safe_dump(document, sort_keys=False))
    (out / "trials" / "truth.yaml").write_text(
        "# True displacements of the part in the grasp (m, rad), for the tests.\n"
        + yaml.safe_dump({"camera_matrix": CAMERA_MATRIX.tolist(), "trials": truth})
    )


if __name__ == "__main__":
    main()
