"""Measuring real grasp trials with a camera: calibration, marker and silhouette poses.

The only package that imports OpenCV (``cv2``). :mod:`.calibration` turns chessboard
photographs into a camera file, :mod:`.pose` finds a part's pose in one photograph,
:mod:`.measure` turns a trials file of photographs into the real trials CSV that
``gripopt compare`` reads, and :mod:`.synthetic` renders photographs at known poses for
the tests and the bundled example.
"""

from gripopt.common.errors import GripoptError


class CameraError(GripoptError, ValueError):
    """A problem with camera input the user can fix: names the file, exit 2.

    Defined here, away from OpenCV, so that the command line can catch it without
    importing ``cv2``.
    """
