"""``calibrate`` and ``measure``: the camera file from chessboard photographs, and real
grasp trials measured from photographs into the real trials CSV.

Thin jobs over :mod:`gripopt.camera` (OpenCV is imported when a job runs, not when this
module is).
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.jobs._base import (
    JobResult,
    checked_output_file,
    forwarded,
    warn,
    wrote_lines,
)


def _length(value):
    """A command-line length (``"25mm"``) as the camera functions take it; numbers (m)
    and ``"25 mm"`` pass."""
    from gripopt.task import spaced_unit

    return spaced_unit(value) if isinstance(value, str) else value


# ---------------------------------------------------------------------------------------
# calibrate


@dataclass(frozen=True, repr=False)
class CalibrationResult(JobResult):
    """A calibrated camera (intrinsics and lens distortion) and the camera file written."""

    camera: Any  # gripopt.camera.calibration.CameraModel
    files: tuple[Path, ...] = ()

    focal_length = forwarded("camera.focal_length", "fx, fy in px.")

    camera_matrix = forwarded("camera.camera_matrix", "(3, 3) camera matrix, px.")

    distortion = forwarded("camera.distortion", "(5,) distortion coefficients k1, k2, p1, p2, k3.")

    image_size = forwarded("camera.image_size", "(width, height) of the photographs, px.")

    reprojection_error = forwarded(
        "camera.reprojection_error", "RMS reprojection error over all corners of all views, px."
    )

    views = forwarded("camera.views", "Photographs the board was found in.")

    skipped = forwarded("camera.skipped", "Photographs the board was not found in (left out).")

    def to_yaml(self) -> str:
        """The camera file's text."""
        return self.camera.to_yaml()

    def write(self, out) -> list[Path]:
        """Write the camera file (YAML) that :func:`measure` reads; returns its path."""
        return [Path(self.camera.write(out))]

    def summary(self) -> str:
        return "\n".join([self.camera.summary(), *wrote_lines(self.files)])

    def tables(self) -> dict[str, list[dict]]:
        """``views``: the photographs used, with their RMS reprojection error (px)."""
        return {
            "views": [
                {"image": image, "reprojection_error": float(error)}
                for image, error in zip(self.camera.views, self.camera.view_errors)
            ]
        }


def calibrate(
    images,
    *,
    board: str = "9x6",
    square="25mm",
    charuco=None,
    dictionary: str = "4x4_50",
    out=None,
) -> CalibrationResult:
    """Calibrate a camera from photographs of a chessboard or a ChArUco board (OpenCV).

    Photographs without the board are left out, each with a warning; at least 5 views
    are needed.

    Parameters
    ----------
    images : sequence of path
        Photographs of the board from different directions, all of one resolution
        (e.g. ``sorted(glob.glob("calib/*.jpg"))``).
    board : str
        Inner corners ``COLUMNSxROWS`` (a board of 10 × 7 squares has 9 × 6).
    square : float (m) or str
        Side of a square, e.g. ``"25mm"`` or ``0.025``.
    charuco : float (m) or str, optional
        Side of the markers of a ChArUco board (``--charuco``); None: a chessboard.
    dictionary : str
        The ChArUco board's ArUco dictionary, e.g. ``"4x4_50"``.
    out : path, optional
        The camera file to write (YAML); nothing is written without it.

    Returns
    -------
    CalibrationResult
        ``focal_length`` (px), ``reprojection_error`` (px), ``write(out)``; pass it as
        the ``camera`` of :func:`measure`.

    Raises
    ------
    CameraError
        A missing or unreadable photograph, one of another size, fewer than 5 views
        with the board found, or a bad ``board``/``square``.
    JobError
        An ``out`` that cannot be written.

    Examples
    --------
    >>> import glob, gripopt
    >>> camera = gripopt.calibrate(sorted(glob.glob("calib/*.jpg")), board="9x6",
    ...                            square="25mm", out="camera.yaml")
    >>> camera.focal_length  # px
    """
    from gripopt.camera.calibration import calibrate as calibrate_camera

    checked_output_file(out, "--out")
    if isinstance(images, (str, os.PathLike)):  # one photograph, not its characters
        images = [images]
    camera = calibrate_camera(
        list(images),
        board=board,
        square=_length(square),
        charuco_marker=None if charuco is None else _length(charuco),
        dictionary=dictionary,
    )
    for skipped in camera.skipped:
        warn(f"{skipped}: the {camera.board} board not found, left out")
    result = CalibrationResult(camera)
    if out is None:
        return result
    return CalibrationResult(camera, tuple(result.write(out)))


# ---------------------------------------------------------------------------------------
# measure


@dataclass(frozen=True, repr=False)
class MeasurementResult(JobResult):
    """Real grasp trials measured from photographs, and the real trials CSV written."""

    measurement: Any  # gripopt.camera.measure.Measurement
    files: tuple[Path, ...] = ()

    trials = forwarded(
        "measurement.trials",
        "Every trial measured (:class:`~gripopt.camera.measure.MeasuredTrial`).",
    )

    undetermined = forwarded(
        "measurement.undetermined",
        "Trials whose outcome is left for the user (a photograph without the part).",
    )

    method = forwarded("measurement.method", "``marker`` or ``silhouette``.")

    target = forwarded("measurement.target", "What was tracked (the marker, board or silhouette).")

    tolerances = forwarded(
        "measurement.tolerances",
        "The :class:`~gripopt.camera.measure.Tolerances` the outcomes were classified by.",
    )

    @property
    def problems(self) -> list[str]:
        """One line per trial whose outcome is left empty, naming its photographs."""
        return [
            f"trial {trial.plan.trial_id}: {'; '.join(trial.problems)} — outcome left "
            "empty; fill it in the CSV or set 'outcome:' in the trials file"
            for trial in self.undetermined
        ]

    def csv_text(self) -> str:
        """The real trials CSV (``docs/real_trials.md``)."""
        return self.measurement.csv_text()

    def write(self, out) -> list[Path]:
        """Write the real trials CSV that ``compare`` reads; returns its path."""
        return [Path(self.measurement.write(out))]

    def summary(self) -> str:
        return "\n".join([self.measurement.summary(), *wrote_lines(self.files)])

    def tables(self) -> dict[str, list[dict]]:
        """``trials``: one row per trial; offset in m (x, y, z) or rad (Rx, Ry, Rz),
        errors in m and rad (NaN: not measured), slip in m."""
        rows = []
        for trial in self.trials:
            rows.append(
                {
                    "trial_id": trial.plan.trial_id,
                    "axis": trial.plan.axis,
                    "offset": float(trial.plan.offset),
                    "outcome": trial.outcome,
                    "measured_outcome": trial.measured_outcome,
                    "position_error_close": float(trial.position_error_close),
                    "rotation_error_close": float(trial.rotation_error_close),
                    "position_error_motion": float(trial.position_error_motion),
                    "rotation_error_motion": float(trial.rotation_error_motion),
                    "slip": float(trial.slip),
                    "problems": "; ".join(trial.problems),
                }
            )
        return {"trials": rows}


def measure(
    trials,
    camera,
    *,
    marker="20mm",
    dictionary: str = "4x4_50",
    board=None,
    separation=None,
    method: str = "marker",
    task=None,
    out=None,
) -> MeasurementResult:
    """Measure real grasp trials from photographs into the real trials CSV.

    The part is found in the reference photograph and in each trial's photographs after
    closure and after motion (an ArUco marker or board, or the silhouette); its position
    and rotation errors classify the outcome with the task's tolerances. A trial whose
    photograph shows no part gets an empty outcome (``result.undetermined``).

    Parameters
    ----------
    trials : path
        The trials file (YAML, ``docs/real_trials.md``).
    camera : path, CalibrationResult or CameraModel
        The camera file from :func:`calibrate`, or its result.
    marker : float (m) or str
        Side of a marker's black square, e.g. ``"20mm"`` (marker method).
    dictionary : str
        ArUco dictionary, e.g. ``"4x4_50"``.
    board : str or (columns, rows), optional
        A grid board of markers instead of one, e.g. ``"2x3"``.
    separation : float (m) or str, optional
        Gap between a board's markers; default a quarter of ``marker``.
    method : {"marker", "silhouette"}
        ``silhouette``: the part's outline in a top view (x, y and the in-plane angle).
    task : path, optional
        Task file for the tolerances; default the trials file's ``task``.
    out : path, optional
        The real trials CSV to write; nothing is written without it.

    Returns
    -------
    MeasurementResult
        ``trials`` (errors in m and rad), ``undetermined``, ``write(out)``.

    Raises
    ------
    CameraError
        A bad trials or camera file, an unreadable photograph, or the part not found in
        the reference photograph.
    JobError
        An ``out`` that cannot be written.

    Examples
    --------
    >>> import gripopt
    >>> real = gripopt.measure("trials.yaml", "camera.yaml", marker="10mm",
    ...                        out="real_trials.csv")
    >>> [trial.outcome for trial in real.trials]
    """
    from gripopt.camera.measure import measure as measure_trials

    checked_output_file(out, "--out")
    if isinstance(camera, CalibrationResult):
        camera = camera.camera
    measurement = measure_trials(
        trials,
        camera,
        marker=_length(marker),
        dictionary=dictionary,
        board=board,
        separation=None if separation is None else _length(separation),
        method=method,
        task=task,
    )
    result = MeasurementResult(measurement)
    if out is None:
        return result
    return MeasurementResult(measurement, tuple(result.write(out)))
