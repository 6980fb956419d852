"""Cruise skipping: when a constant-speed cruise of the carry may be cut short.

During a cruise the gripper frame is inertial, so once the part rests relative to the
fingers (or repeats itself in a steady cycle, or jitters in place within the drift
budget) the rest of the cruise changes nothing that is measured in the TCP frame. The
rules here decide that from the part's poses in the TCP frame, sampled every rest window
(``TrialSpec.rest_time``) of the cruise; the protocol (:mod:`gripopt.sim.protocol`) runs
them (docs/decisions.md, "Cruise skipping").
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from gripopt.common.poses import rotation_angle_between
from gripopt.sim.spec import TrialSpec

REST_WINDOW = TrialSpec.rest_time
"""s, the default rest window between two samples (``TrialSpec.rest_time``)."""

CRUISE_DRIFT_POSITION = 2.5e-5
"""m, see :data:`CRUISE_DRIFT_ANGLE`."""

CRUISE_DRIFT_ANGLE = math.radians(0.025)
"""rad: a cruise is cut short only when the part's pose relative to the fingers, drifting
on at its fastest rate of the last two rest windows, would change by less
than this (and :data:`CRUISE_DRIFT_POSITION`) over the cruise time skipped. The hold's
velocity rule is not used here: step-to-step chatter on a compliant insert (~4 mm/s,
~0.07 rad/s, the pose unchanged) never passes it, and a creep it passes (up to
:data:`gripopt.sim.protocol.REST_SPEED`) would add up over a cruise of seconds."""

MAX_CYCLE = 8
"""Longest cycle, in samples one rest window apart, that cruise skipping looks for. A part
rocking in a compliant insert can settle into a steady cycle instead of coming to rest
(measured on a worn trapezoid: its pose repeats every 3 samples to 0.01 um and 0.0005 deg
while samples 1 apart differ by 4-7 um); whole cycles can then be skipped exactly."""

CYCLE_POSITION = 1.0e-6
"""m, see :data:`CYCLE_ANGLE`."""

CYCLE_ANGLE = math.radians(0.002)
"""rad: a cycle longer than one sample counts only when the pose comes back to within
this (and :data:`CYCLE_POSITION`) over each of the two spans compared: a part that
keeps moving without a cycle (swings of 10-30 um) passes the extrapolated drift budget
now and then by chance, a true cycle closes a hundred times tighter."""

JITTER_SAMPLES = 8
"""Samples (one rest window apart: 0.4 s at 50 ms) over which a part that neither rests nor
cycles is checked for jittering in place (:func:`jitters_in_place`). Measured on the
trapezoid in fingers 30 mm wide: a part moves up to 34 um and 0.026 deg between samples
through a 2.5 s cruise while staying within 25 um and 0.033 deg of where the cruise
began, so neither rule above fires and the cruise runs whole
(``python benchmarks/cruise_jitter_check.py trace=60``)."""

JITTER_ANGLE = 0.5 * CRUISE_DRIFT_ANGLE
"""rad, how far from their mean orientation the jittering poses may lie. Half the drift
budget: skipping starts the braking from another moment of the jitter, and the braking
turns an orientation difference into a larger one. With the whole budget one of the
68 trapezoid trials in 30 mm fingers ended 0.054 deg from where the full cruise left
it; with half, every one within 0.035 deg (``python benchmarks/cruise_jitter_check.py``)."""


def cruise_steps(speeds: np.ndarray) -> tuple[int, int]:
    """Steps ``[start, end)`` of the constant-speed cruise of a profile from
    :func:`gripopt.sim.protocol.speed_profile` (its plateau; empty for a triangular or
    empty profile)."""
    if len(speeds) == 0:
        return 0, 0
    magnitudes = np.abs(speeds)
    plateau = np.flatnonzero(magnitudes == magnitudes.max())
    if len(plateau) < 2:
        return 0, 0
    return int(plateau[0]), int(plateau[-1]) + 1


def is_settled(
    poses: Sequence[np.ndarray], skipped_time: float, cycle: int = 1, rest_time: float = REST_WINDOW
) -> bool:
    """Whether ``skipped_time`` s of a cruise may be skipped, the part repeating itself
    every ``cycle`` samples (1: at rest).

    ``poses`` are (7,) object poses in the TCP frame, ``rest_time`` apart, the last
    one now; the last three ``cycle`` samples apart are compared. The drift over each of
    their two spans, extrapolated over ``skipped_time``, must stay within
    :data:`CRUISE_DRIFT_POSITION` and :data:`CRUISE_DRIFT_ANGLE`; a longer cycle must
    also close on itself within :data:`CYCLE_POSITION` and :data:`CYCLE_ANGLE`. Angles go
    through scipy, which normalises the quaternions: pybullet's are unit only to ~1e-8,
    and 2 arccos|q1 . q2| turns that into a phantom 0.03 deg.
    """
    if len(poses) < 2 * cycle + 1:
        return False
    compared = poses[-(2 * cycle + 1) :: cycle]
    spans = list(zip(compared[:-1], compared[1:]))
    scale = skipped_time / (cycle * rest_time)
    shift_limit = CYCLE_POSITION if cycle > 1 else math.inf  # a cycle must close on itself
    turn_limit = CYCLE_ANGLE if cycle > 1 else math.inf
    shift = max(float(np.linalg.norm(b[:3] - a[:3])) for a, b in spans)
    if shift * scale > CRUISE_DRIFT_POSITION or shift > shift_limit:
        return False  # the cheap test first: the angles need scipy
    turn = max(rotation_angle_between(a, b) for a, b in spans)
    return turn * scale <= CRUISE_DRIFT_ANGLE and turn <= turn_limit


def settled_cycle(
    poses: Sequence[np.ndarray], skipped_time: float, rest_time: float = REST_WINDOW
) -> int:
    """The shortest cycle, in samples up to :data:`MAX_CYCLE`, over which the part's pose
    repeats itself (:func:`is_settled`); 0 if none does."""
    for cycle in range(1, MAX_CYCLE + 1):
        if is_settled(poses, skipped_time, cycle, rest_time):
            return cycle
    return 0


def jitters_in_place(
    poses: Sequence[np.ndarray], skipped_time: float, rest_time: float = REST_WINDOW
) -> bool:
    """Whether the part jitters about a fixed pose, so that ``skipped_time`` s of a
    cruise may be skipped although it neither rests nor cycles.

    Over the last :data:`JITTER_SAMPLES` poses (see :func:`is_settled`) every pose must
    lie within :data:`CRUISE_DRIFT_POSITION` and :data:`JITTER_ANGLE` of their mean, and
    the drift of the mean from the window's first half to its second, extrapolated over
    ``skipped_time``, within :data:`CRUISE_DRIFT_POSITION` and :data:`CRUISE_DRIFT_ANGLE`.
    The relative motion during a cruise is autonomous, so the skipped time would have
    kept the part in that band; the braking starts from another moment of the same
    jitter, not from the same state, which is why the band is held to the drift budget.
    """
    if len(poses) < JITTER_SAMPLES:
        return False
    window = np.asarray(poses[-JITTER_SAMPLES:])
    positions = window[:, :3]
    if np.linalg.norm(positions - positions.mean(axis=0), axis=1).max() > CRUISE_DRIFT_POSITION:
        return False
    rotations = Rotation.from_quat(window[:, 3:])
    if (rotations.mean().inv() * rotations).magnitude().max() > JITTER_ANGLE:
        return False
    half = JITTER_SAMPLES // 2
    scale = skipped_time / (half * rest_time)
    shift = float(np.linalg.norm(positions[half:].mean(axis=0) - positions[:half].mean(axis=0)))
    turn = float((rotations[:half].mean().inv() * rotations[half:].mean()).magnitude())
    return shift * scale <= CRUISE_DRIFT_POSITION and turn * scale <= CRUISE_DRIFT_ANGLE
