"""Camera intrinsics and lens distortion from chessboard photographs (OpenCV's calibration).

The camera file is YAML written by :meth:`CameraModel.write` and read back by
:func:`read_camera`: the image size it was calibrated at (px), the camera matrix (px),
OpenCV's five distortion coefficients k1 k2 p1 p2 k3, the RMS reprojection error (px),
the board and the photographs used.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import yaml

from gripopt.camera import CameraError
from gripopt.common.files import write_text_atomic
from gripopt.common.units import UnitError, to_si

#: Fewest photographs with the board found that make a calibration: each view fixes the
#: board's 6 pose parameters and the camera has 9 (fx, fy, cx, cy, k1 k2 p1 p2 k3);
#: OpenCV solves with 3, but the focal length is then poorly constrained.
MIN_VIEWS = 5


@dataclass(frozen=True, eq=False)
class CameraModel:
    """A calibrated pinhole camera with lens distortion (OpenCV's model).

    Attributes
    ----------
    image_size : (width, height), px
    camera_matrix : (3, 3) float, px
    distortion : (5,) float
        k1, k2, p1, p2, k3.
    reprojection_error : float, px
        RMS over all corners of all views.
    board : str
        The chessboard, inner corners ``COLUMNSxROWS``.
    square : float, m
    views : tuple of str
        Photographs the board was found in.
    view_errors : tuple of float, px
        RMS reprojection error per view.
    skipped : tuple of str
        Photographs the board was not found in (left out).
    source : str
        The file read, or "" for a camera not yet written.
    """

    image_size: tuple[int, int]
    camera_matrix: np.ndarray
    distortion: np.ndarray
    reprojection_error: float
    board: str = ""
    square: float = 0.0
    views: tuple[str, ...] = ()
    view_errors: tuple[float, ...] = ()
    skipped: tuple[str, ...] = ()
    source: str = field(default="")

    @property
    def focal_length(self) -> tuple[float, float]:
        """fx, fy in px."""
        return float(self.camera_matrix[0, 0]), float(self.camera_matrix[1, 1])

    def to_yaml(self) -> str:
        """The camera file's text."""
        document = {
            "image_size": [int(v) for v in self.image_size],
            "camera_matrix": [[float(v) for v in row] for row in self.camera_matrix],
            "distortion": [float(v) for v in self.distortion],
            "reprojection_error": float(self.reprojection_error),
            "board": self.board,
            "square": f"{self.square * 1e3:g} mm",
            "views": [
                {"image": image, "reprojection_error": round(float(error), 4)}
                for image, error in zip(self.views, self.view_errors)
            ],
            "skipped": list(self.skipped),
        }
        header = (
            "# gripopt camera calibration (OpenCV pinhole model): image_size in px (width,\n"
            "# height), camera_matrix in px, distortion k1 k2 p1 p2 k3, RMS reprojection\n"
            "# error in px. Written by 'gripopt calibrate'; read by 'gripopt measure'.\n"
        )
        return header + yaml.safe_dump(document, sort_keys=False, allow_unicode=True)

    def write(self, path: str | os.PathLike) -> Path:
        """Write the camera file (atomically)."""
        return write_text_atomic(path, self.to_yaml())

    def summary(self) -> str:
        """Readable lines: views, focal length, principal point, reprojection error."""
        fx, fy = self.focal_length
        lines = [
            f"{len(self.views)} views of the {self.board} board"
            + (f" ({len(self.skipped)} photographs without it left out)" if self.skipped else ""),
            f"image {self.image_size[0]}x{self.image_size[1]} px; focal length fx {fx:.1f} px, "
            f"fy {fy:.1f} px; principal point {self.camera_matrix[0, 2]:.1f}, "
            f"{self.camera_matrix[1, 2]:.1f} px",
            "distortion k1 k2 p1 p2 k3: " + " ".join(f"{v:.4g}" for v in self.distortion),
            f"reprojection error {self.reprojection_error:.3f} px RMS "
            f"(worst view {max(self.view_errors, default=0.0):.3f} px)",
        ]
        return "\n".join(lines)


def _chessboard_object_points(inner_corners: tuple[int, int], square: float) -> np.ndarray:
    columns, rows = inner_corners
    grid = np.zeros((rows * columns, 3), np.float32)
    grid[:, :2] = np.mgrid[0:columns, 0:rows].T.reshape(-1, 2) * square
    return grid


def find_chessboard(image: np.ndarray, inner_corners: tuple[int, int]) -> np.ndarray | None:
    """(n, 1, 2) sub-pixel corner positions of the chessboard, or None when not found."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    found, corners = cv2.findChessboardCorners(image, inner_corners, flags=flags)
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
    refined = cv2.cornerSubPix(image, corners, (7, 7), (-1, -1), criteria)
    return refined.reshape(-1, 1, 2)  # OpenCV 5 returns (n, 2), OpenCV 4 (n, 1, 2)


def charuco_board(
    inner_corners: tuple[int, int], square: float, marker: float, dictionary: str
) -> cv2.aruco.CharucoBoard:
    """OpenCV's ChArUco board with ``inner_corners`` (columns, rows) of chessboard corners.

    The current (OpenCV ≥ 4.6) layout; boards from older generators with an even number
    of rows differ (OpenCV's ``setLegacyPattern``).
    """
    from gripopt.camera.pose import DICTIONARIES

    squares = (inner_corners[0] + 1, inner_corners[1] + 1)
    aruco = cv2.aruco.getPredefinedDictionary(DICTIONARIES[dictionary])
    return cv2.aruco.CharucoBoard(squares, square, marker, aruco)


def find_charuco(
    image: np.ndarray, board: cv2.aruco.CharucoBoard
) -> tuple[np.ndarray, np.ndarray] | None:
    """Object points (n, 3) and image points (n, 1, 2) of the ChArUco corners seen, or None.

    A view needs at least 6 corners not all on one line (a homography has 8 unknowns).
    """
    corners, ids, _, _ = cv2.aruco.CharucoDetector(board).detectBoard(image)
    if ids is None or len(ids) < 6 or board.checkCharucoCornersCollinear(ids):
        return None
    object_points, image_points = board.matchImagePoints(corners, ids)
    return (
        object_points.reshape(-1, 3).astype(np.float32),
        image_points.reshape(-1, 1, 2).astype(np.float32),
    )


def calibrate(
    images: Sequence[str | os.PathLike],
    board: str = "9x6",
    square: float | str = "25 mm",
    charuco_marker: float | str | None = None,
    dictionary: str = "4x4_50",
) -> CameraModel:
    """Calibrate a camera from photographs of a chessboard or a ChArUco board.

    Parameters
    ----------
    images : sequence of path-like
        Photographs of the board from different directions (tilted by 20–40°, filling
        different parts of the image); all of one resolution.
    board : str
        Inner corners ``COLUMNSxROWS`` as OpenCV counts them (a board of 10 × 7 squares
        has 9 × 6 inner corners), for a chessboard and a ChArUco board alike.
    square : float (m) or str
        Side of one square, e.g. ``"25 mm"``.
    charuco_marker : float (m) or str, optional
        Side of the markers of a ChArUco board; None = a plain chessboard. A ChArUco
        board is found when partly hidden or out of the frame.
    dictionary : str
        The ChArUco board's ArUco dictionary.

    Returns
    -------
    CameraModel
        Write it with :meth:`CameraModel.write`.

    Raises
    ------
    CameraError
        An image missing or unreadable, of another size than the first, fewer than
        :data:`MIN_VIEWS` photographs with the board found (those without it named), or
        a bad ``board``/``square``.
    """
    from gripopt.camera.pose import parse_grid, read_image

    inner_corners = parse_grid(board, "--board")
    if min(inner_corners) < 2:
        raise CameraError(f"--board needs at least 2x2 inner corners. Got {board!r}")
    try:
        square_m = to_si(square, "length")
    except UnitError as error:
        raise CameraError(f"--square: {error}") from None
    if not (math.isfinite(square_m) and square_m > 0):
        raise CameraError(f"--square must be a length > 0. Got {square!r}")
    if len(images) == 0:
        raise CameraError("no photographs given to calibrate from")
    board_points = _chessboard_object_points(inner_corners, square_m)
    charuco = None
    if charuco_marker is not None:
        from gripopt.camera.pose import DICTIONARIES

        try:
            marker_m = to_si(charuco_marker, "length")
        except UnitError as error:
            raise CameraError(f"--charuco: {error}") from None
        if not (0 < marker_m < square_m):
            raise CameraError(
                f"--charuco: the markers must be smaller than the squares ({square}). "
                f"Got {charuco_marker!r}"
            )
        if dictionary not in DICTIONARIES:
            raise CameraError(
                f"--dictionary must be one of {', '.join(DICTIONARIES)}. Got {dictionary!r}"
            )
        charuco = charuco_board(inner_corners, square_m, marker_m, dictionary)
    size = None
    first = ""
    views, skipped, image_points, object_points = [], [], [], []
    for path in images:
        image = read_image(path)
        height, width = image.shape
        if size is None:
            size, first = (width, height), str(path)
        elif (width, height) != size:
            raise CameraError(
                f"{path}: the image is {width}×{height} px but {first} is {size[0]}×{size[1]} "
                "px; every photograph of a calibration must come from the camera at one "
                "resolution"
            )
        if charuco is None:
            corners = find_chessboard(image, inner_corners)
            found = None if corners is None else (board_points, corners)
        else:
            found = find_charuco(image, charuco)
        if found is None:
            skipped.append(str(path))
        else:
            views.append(str(path))
            object_points.append(found[0])
            image_points.append(found[1])
    if len(views) < MIN_VIEWS:
        missing = f"; not found in {', '.join(skipped)}" if skipped else ""
        kind = "chessboard" if charuco is None else "ChArUco board"
        raise CameraError(
            f"the {board} {kind} was found in {len(views)} of {len(images)} photographs, "
            f"at least {MIN_VIEWS} are needed{missing} (check --board: inner corners, "
            "columns x rows)"
        )
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 200, 1e-12)
    rms, matrix, distortion, rvecs, tvecs = cv2.calibrateCamera(
        object_points, image_points, size, None, None, criteria=criteria
    )
    view_errors = []
    for points, corners, rvec, tvec in zip(object_points, image_points, rvecs, tvecs):
        projected, _ = cv2.projectPoints(points, rvec, tvec, matrix, distortion)
        view_errors.append(float(np.sqrt(np.mean(np.sum((projected - corners) ** 2, axis=2)))))
    return CameraModel(
        image_size=size,
        camera_matrix=np.asarray(matrix, float),
        distortion=np.asarray(distortion, float).ravel()[:5],
        reprojection_error=float(rms),
        board=f"{inner_corners[0]}x{inner_corners[1]}"
        + ("" if charuco is None else f" ChArUco {dictionary}"),
        square=square_m,
        views=tuple(views),
        view_errors=tuple(view_errors),
        skipped=tuple(skipped),
    )


def read_camera(path: str | os.PathLike) -> CameraModel:
    """Read a camera file written by :meth:`CameraModel.write`.

    Raises
    ------
    CameraError
        Naming the file and the field that is missing or malformed.
    """
    name = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise CameraError(
            f"{name}: camera file not found (make one with 'gripopt calibrate')"
        ) from None
    except (OSError, UnicodeDecodeError) as error:
        raise CameraError(f"{name}: cannot read the camera file ({error})") from None
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise CameraError(f"{name}: not a YAML camera file ({error})") from None
    if not isinstance(document, dict):
        raise CameraError(f"{name}: a camera file is a mapping with image_size, camera_matrix, ...")

    def number_array(key: str, shape: tuple[int, ...]) -> np.ndarray:
        if key not in document:
            raise CameraError(f"{name}: missing field {key!r}")
        try:
            array = np.asarray(document[key], float)
        except (TypeError, ValueError):
            array = None
        if array is None or array.shape != shape or not np.all(np.isfinite(array)):
            raise CameraError(
                f"{name}, field {key!r}: expected {' × '.join(map(str, shape))} finite numbers"
            )
        return array

    size = number_array("image_size", (2,))
    if np.any(size < 1) or np.any(size != np.round(size)):
        raise CameraError(f"{name}, field 'image_size': expected two whole numbers ≥ 1 (px)")
    matrix = number_array("camera_matrix", (3, 3))
    if matrix[0, 0] <= 0 or matrix[1, 1] <= 0:
        raise CameraError(f"{name}, field 'camera_matrix': the focal lengths must be > 0")
    distortion = number_array("distortion", (5,))
    views = document.get("views") or []
    return CameraModel(
        image_size=(int(size[0]), int(size[1])),
        camera_matrix=matrix,
        distortion=distortion,
        reprojection_error=float(document.get("reprojection_error") or math.nan),
        board=str(document.get("board", "")),
        square=_square(document.get("square")),
        views=tuple(str(v.get("image", "")) for v in views if isinstance(v, dict)),
        view_errors=tuple(
            float(v.get("reprojection_error", math.nan)) for v in views if isinstance(v, dict)
        ),
        skipped=tuple(str(s) for s in document.get("skipped") or []),
        source=name,
    )


def _square(value) -> float:
    try:
        return to_si(value, "length") if value is not None else 0.0
    except UnitError:
        return 0.0
