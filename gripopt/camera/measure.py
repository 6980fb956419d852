"""Real grasp trials from photographs: the trials file in, the real trials CSV out.

A trials file (YAML, ``docs/real_trials.md``) lists a reference photograph (the part
held after the unperturbed grasp) and, per trial, the commanded offset and the
photographs after closure and after the motion sequence. Each photograph gives the
part's pose in the camera frame (:mod:`gripopt.camera.pose`); the camera is fixed
relative to the fingers whenever a photograph is taken, so the pose relative to the
reference's is the part's displacement in the grasp, expressed in the reference part's
frame. From it: position and rotation errors after closure and after the motion, and the
outcome, judged as the simulation judges it (``failure``: slipped more than the drop
distance between the two photographs; ``misaligned``: held, but after the motion farther
from the reference than the position or angle tolerance; ``success`` otherwise). When a
photograph needed for the verdict shows no marker, the outcome is left empty for the
user — never guessed.
"""

from __future__ import annotations

import csv
import datetime
import io
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from gripopt.camera.calibration import CameraError, CameraModel, read_camera
from gripopt.camera.pose import (
    MarkerTarget,
    marker_not_found_message,
    marker_pose,
    parse_grid,
    read_image,
    silhouette_pose,
)
from gripopt.common.perturb import AXES
from gripopt.common.poses import matrix_from_xyz_angles
from gripopt.common.units import UNITS, UnitError, to_si
from gripopt.evidence.outcomes import OUTCOMES
from gripopt.evidence.sweep_sets import axis_dimension

METHODS = ("marker", "silhouette")
_TOP_KEYS = ("task", "reference", "object_in_marker", "marker_id", "plane_distance", "trials")
_TRIAL_KEYS = ("id", "axis", "offset", "after_close", "after_motion", "outcome", "notes")


@dataclass(frozen=True)
class Tolerances:
    """What separates success, misaligned and failure (the task's ``evaluation`` fields).

    Attributes
    ----------
    position : float, m
    angle : float, rad
    drop_distance : float, m
    source : str
        Where they came from (a task file, or the defaults of a task file).
    """

    position: float
    angle: float
    drop_distance: float
    source: str

    @classmethod
    def from_task(cls, task_path: str | os.PathLike | None) -> Tolerances:
        from gripopt.task import Evaluation, load_task

        if task_path is None:
            e = Evaluation()
            return cls(e.position_tolerance, e.angle_tolerance, e.drop_distance, "task defaults")
        e = load_task(task_path).evaluation
        return cls(e.position_tolerance, e.angle_tolerance, e.drop_distance, str(task_path))

    def describe(self) -> str:
        return (
            f"position {self.position * 1e3:g} mm, angle {math.degrees(self.angle):g} deg, "
            f"drop distance {self.drop_distance * 1e3:g} mm ({self.source})"
        )


def classify(
    position_error_motion: float, rotation_error_motion: float, slip: float, tolerances: Tolerances
) -> str:
    """The outcome of one measured trial, as the simulation classifies its trials.

    Parameters
    ----------
    position_error_motion : float, m
        Distance of the part after the motion from its reference pose.
    rotation_error_motion : float, rad
        Rotation of the part after the motion from its reference orientation.
    slip : float, m
        Distance the part moved in the fingers between closure and the end of the motion.
    tolerances : Tolerances

    Returns
    -------
    str
        ``failure`` (slip > drop distance), ``misaligned`` (an error beyond its
        tolerance) or ``success``.
    """
    if slip > tolerances.drop_distance:
        return "failure"
    aligned = (
        position_error_motion <= tolerances.position and rotation_error_motion <= tolerances.angle
    )
    return "success" if aligned else "misaligned"


# --------------------------------------------------------------------------- trials file


@dataclass(frozen=True)
class PlannedTrial:
    """One grasp of the trials file.

    Attributes
    ----------
    trial_id : str
    axis : str
        One of x, y, z, Rx, Ry, Rz.
    offset : float, m or rad
    after_close, after_motion : Path or None
        The photographs (resolved against the trials file's folder).
    outcome : str or None
        Set by the user: taken as is instead of the measured one.
    notes : str
    """

    trial_id: str
    axis: str
    offset: float
    after_close: Path | None
    after_motion: Path | None
    outcome: str | None
    notes: str


@dataclass(frozen=True)
class TrialsFile:
    """A trials file read and checked; paths resolved, quantities in SI.

    Attributes
    ----------
    path : Path
    reference : Path
        Photograph of the part held after the unperturbed grasp.
    task : Path or None
        Task file whose tolerances classify the outcomes.
    marker_from_object : (4, 4) float, m
        The part's frame in the marker's (board's) frame.
    marker_id : int or None
    plane_distance : float or None, m
        Camera to the plane of the part's outline (silhouette method).
    trials : tuple of PlannedTrial
    """

    path: Path
    reference: Path
    task: Path | None
    marker_from_object: np.ndarray
    marker_id: int | None
    plane_distance: float | None
    trials: tuple[PlannedTrial, ...]


def _unknown_keys(mapping: Mapping, allowed: tuple[str, ...], where: str) -> None:
    import difflib

    for key in mapping:
        if key not in allowed:
            close = difflib.get_close_matches(str(key), allowed, n=1)
            hint = f" — did you mean {close[0]!r}?" if close else ""
            raise CameraError(
                f"{where}: unknown key {key!r}{hint} (accepted: {', '.join(allowed)})"
            )


def _quantity(value: Any, dimension: str, where: str) -> float:
    try:
        return to_si(value, dimension)
    except UnitError as error:
        raise CameraError(f"{where}: {error}") from None


def _vector(value: Any, dimension: str, where: str) -> np.ndarray:
    if not (isinstance(value, list) and len(value) == 3):
        raise CameraError(f"{where}: expected a list of 3 {dimension}s, e.g. [0 mm, 0 mm, -1.5 mm]")
    return np.array([_quantity(v, dimension, f"{where}[{i}]") for i, v in enumerate(value)])


def read_trials_file(path: str | os.PathLike) -> TrialsFile:
    """Read a trials file (format: ``docs/real_trials.md``, "How to record real trials").

    Raises
    ------
    CameraError
        Naming the file and the field, with the accepted values.
    """
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise CameraError(f"{path}: trials file not found") from None
    except (OSError, UnicodeDecodeError) as error:
        raise CameraError(f"{path}: cannot read the trials file ({error})") from None
    except yaml.YAMLError as error:
        raise CameraError(f"{path}: YAML syntax error ({error})") from None
    if not isinstance(document, dict):
        raise CameraError(f"{path}: a trials file is a mapping with reference and trials")
    _unknown_keys(document, _TOP_KEYS, str(path))
    folder = path.parent

    def image_path(value: Any, where: str) -> Path:
        if not isinstance(value, str) or not value.strip():
            raise CameraError(f"{path}, field {where!r}: expected the path of a photograph")
        return folder / value

    if "reference" not in document:
        raise CameraError(
            f"{path}: missing field 'reference' (the photograph of the reference grasp)"
        )
    reference = image_path(document["reference"], "reference")
    task = document.get("task")
    if task is not None and not isinstance(task, str):
        raise CameraError(f"{path}, field 'task': expected the path of a task file")
    marker_from_object = np.eye(4)
    transform = document.get("object_in_marker")
    if transform is not None:
        if not isinstance(transform, dict):
            raise CameraError(f"{path}, field 'object_in_marker': expected position and rotation")
        _unknown_keys(transform, ("position", "rotation"), f"{path}, field 'object_in_marker'")
        position = _vector(
            transform.get("position", [0, 0, 0]),
            "length",
            f"{path}, field 'object_in_marker.position'",
        )
        rotation = _vector(
            transform.get("rotation", [0, 0, 0]),
            "angle",
            f"{path}, field 'object_in_marker.rotation'",
        )
        marker_from_object = matrix_from_xyz_angles(position, rotation)
    marker_id = document.get("marker_id")
    if marker_id is not None and not (isinstance(marker_id, int) and marker_id >= 0):
        raise CameraError(
            f"{path}, field 'marker_id': expected a whole number ≥ 0. Got {marker_id!r}"
        )
    plane_distance = document.get("plane_distance")
    if plane_distance is not None:
        plane_distance = _quantity(plane_distance, "length", f"{path}, field 'plane_distance'")
        if plane_distance <= 0:
            raise CameraError(f"{path}, field 'plane_distance': must be > 0")
    raw_trials = document.get("trials")
    if not isinstance(raw_trials, list) or not raw_trials:
        raise CameraError(f"{path}, field 'trials': expected a list of trials (axis, offset, ...)")
    trials = []
    for index, raw in enumerate(raw_trials):
        where = f"{path}, field 'trials[{index}]"
        if not isinstance(raw, dict):
            raise CameraError(f"{where}': expected a mapping with axis, offset, after_close, ...")
        _unknown_keys(raw, _TRIAL_KEYS, f"{where}'")
        axis_text = str(raw.get("axis", ""))
        axis = {a.lower(): a for a in AXES}.get(axis_text.lower())
        if axis is None:
            raise CameraError(f"{where}.axis': {axis_text!r} is not one of {', '.join(AXES)}")
        if "offset" not in raw:
            raise CameraError(f"{where}.offset': missing (e.g. offset: 0.5 mm)")
        offset = _quantity(raw["offset"], axis_dimension(axis), f"{where}.offset'")
        outcome = raw.get("outcome")
        if outcome is not None:
            outcome = str(outcome).lower()
            if outcome not in OUTCOMES:
                raise CameraError(
                    f"{where}.outcome': {raw['outcome']!r} is not one of {', '.join(OUTCOMES)}"
                )
        images = {}
        for key in ("after_close", "after_motion"):
            images[key] = image_path(raw[key], f"trials[{index}].{key}") if key in raw else None
        if outcome is None and (images["after_close"] is None or images["after_motion"] is None):
            raise CameraError(
                f"{where}': needs both after_close and after_motion photographs, or an outcome"
            )
        trials.append(
            PlannedTrial(
                trial_id=str(raw.get("id", index + 1)),
                axis=axis,
                offset=offset,
                after_close=images["after_close"],
                after_motion=images["after_motion"],
                outcome=outcome,
                notes=" ".join(str(raw.get("notes", "")).split()),
            )
        )
    return TrialsFile(
        path=path,
        reference=reference,
        task=Path(os.path.normpath(folder / task)) if task else None,
        marker_from_object=marker_from_object,
        marker_id=marker_id,
        plane_distance=plane_distance,
        trials=tuple(trials),
    )


# --------------------------------------------------------------------------- measuring


@dataclass(frozen=True)
class MeasuredTrial:
    """One grasp measured from its photographs.

    Attributes
    ----------
    plan : PlannedTrial
    outcome : str
        The outcome written to the CSV: the user's, else the measured one, else ""
        (left for the user: see ``problems``).
    measured_outcome : str
        What the photographs say ("" when they cannot say).
    position_error_close, position_error_motion : float, m
        Distance of the part's origin from its reference position (NaN: not measured).
    rotation_error_close, rotation_error_motion : float, rad
        Rotation from the reference orientation (NaN: not measured). For the silhouette
        method, the in-plane angle only.
    slip : float, m
        Movement in the fingers between the two photographs (NaN: not measured).
    problems : tuple of str
        Photographs in which the part was not found, each naming the file.
    """

    plan: PlannedTrial
    outcome: str
    measured_outcome: str
    position_error_close: float
    rotation_error_close: float
    position_error_motion: float
    rotation_error_motion: float
    slip: float
    problems: tuple[str, ...]


@dataclass(frozen=True)
class Measurement:
    """The result of :func:`measure`: every trial, and the real trials CSV it makes.

    Attributes
    ----------
    trials : tuple of MeasuredTrial
    trials_file : str
    camera : str
    method : str
    target : str
        What was tracked (the marker, board or silhouette).
    tolerances : Tolerances
    """

    trials: tuple[MeasuredTrial, ...]
    trials_file: str
    camera: str
    method: str
    target: str
    tolerances: Tolerances

    @property
    def undetermined(self) -> tuple[MeasuredTrial, ...]:
        """Trials whose outcome is left for the user."""
        return tuple(t for t in self.trials if not t.outcome)

    def csv_text(self) -> str:
        """The real trials CSV (``docs/real_trials.md``), offsets in mm and deg."""
        buffer = io.StringIO()
        for line in (
            f"Measured by gripopt measure from {self.trials_file} with camera {self.camera}, "
            f"{datetime.date.today().isoformat()}.",
            f"Method: {self.method}, {self.target}.",
            f"Outcomes classified with the tolerances: {self.tolerances.describe()}.",
        ):
            buffer.write(f"# {line}\n")
        if self.undetermined:
            buffer.write(
                "# Rows with an empty outcome could not be measured (see their notes): fill "
                "them in before 'gripopt compare'.\n"
            )
        writer = csv.writer(buffer, lineterminator="\n")
        writer.writerow(
            [
                "trial_id",
                "axis",
                "offset",
                "unit",
                "outcome",
                "rotation_error_close [deg]",
                "rotation_error_motion [deg]",
                "notes",
            ]
        )
        for trial in self.trials:
            plan = trial.plan
            unit = "mm" if axis_dimension(plan.axis) == "length" else "deg"
            offset = plan.offset / UNITS[axis_dimension(plan.axis)][unit]
            writer.writerow(
                [
                    plan.trial_id,
                    plan.axis,
                    f"{offset:.6g}",
                    unit,
                    trial.outcome,
                    _degrees(trial.rotation_error_close),
                    _degrees(trial.rotation_error_motion),
                    _notes(trial),
                ]
            )
        return buffer.getvalue()

    def write(self, out: str | os.PathLike) -> Path:
        """Write the CSV to ``out`` (atomically)."""
        from gripopt.common.files import write_text_atomic

        return write_text_atomic(out, self.csv_text())

    def summary(self) -> str:
        """One line per trial and the counts of the outcomes."""
        lines = [f"{self.method}: {self.target}; tolerances {self.tolerances.describe()}"]
        for trial in self.trials:
            plan = trial.plan
            unit = "mm" if axis_dimension(plan.axis) == "length" else "deg"
            offset = plan.offset / UNITS[axis_dimension(plan.axis)][unit]
            lines.append(
                f"trial {plan.trial_id:>4}  {plan.axis:<2} {offset:+8.3f} {unit:<3}  "
                f"{trial.outcome or '?':<10}  after motion {_mm(trial.position_error_motion)}, "
                f"{_deg(trial.rotation_error_motion)}"
            )
        counts = {o: sum(t.outcome == o for t in self.trials) for o in OUTCOMES}
        tally = ", ".join(f"{n} {o}" for o, n in counts.items())
        lines.append(f"{len(self.trials)} trials: {tally}, {len(self.undetermined)} left for you")
        return "\n".join(lines)


def _degrees(angle: float) -> str:
    return "" if math.isnan(angle) else f"{math.degrees(angle):.3f}"


def _mm(length: float) -> str:
    return "—" if math.isnan(length) else f"{length * 1e3:.3f} mm"


def _deg(angle: float) -> str:
    return "—" if math.isnan(angle) else f"{math.degrees(angle):.3f} deg"


def _notes(trial: MeasuredTrial) -> str:
    parts = [trial.plan.notes] if trial.plan.notes else []
    if not math.isnan(trial.position_error_motion) or not math.isnan(trial.position_error_close):
        parts.append(
            f"position error {_mm(trial.position_error_close)} after closure, "
            f"{_mm(trial.position_error_motion)} after motion; slip {_mm(trial.slip)}"
        )
    if trial.plan.outcome and trial.measured_outcome and trial.measured_outcome != trial.outcome:
        parts.append(f"outcome set in the trials file; measured {trial.measured_outcome}")
    parts.extend(trial.problems)
    return "; ".join(parts)


def measure(
    trials: str | os.PathLike,
    camera: str | os.PathLike | CameraModel,
    marker: float | str = "20 mm",
    dictionary: str = "4x4_50",
    board: str | tuple[int, int] | None = None,
    separation: float | str | None = None,
    method: str = "marker",
    task: str | os.PathLike | None = None,
) -> Measurement:
    """Measure real grasp trials from photographs.

    Parameters
    ----------
    trials : path-like
        The trials file (YAML): reference photograph, trials with axis, offset and
        photographs after closure and after motion (``docs/real_trials.md``).
    camera : path-like or CameraModel
        The camera file written by :func:`gripopt.calibrate`.
    marker : float (m) or str
        Side of a marker's black square, e.g. ``"20 mm"`` (marker method).
    dictionary : str
        ArUco dictionary, e.g. ``"4x4_50"``.
    board : str or (columns, rows), optional
        A grid board of markers instead of one, e.g. ``"2x3"`` (the SMS paper's).
    separation : float (m) or str, optional
        Gap between the board's markers; default a quarter of ``marker``.
    method : {"marker", "silhouette"}
        ``silhouette``: no marker, the part's outline in a top view (x, y and the
        in-plane angle only; needs ``plane_distance`` in the trials file).
    task : path-like, optional
        Task file whose tolerances classify the outcomes; default the trials file's
        ``task``, else the defaults of a task file.

    Returns
    -------
    Measurement
        ``.write(out)`` writes the real trials CSV; ``.undetermined`` lists the trials
        whose outcome is left for the user.

    Raises
    ------
    CameraError
        A bad trials or camera file, an unreadable photograph or one of another
        resolution, or the part not found in the reference photograph.

    Examples
    --------
    >>> result = measure("trials.yaml", "camera.yaml", marker="10 mm")  # doctest: +SKIP
    >>> result.write("real_trials.csv")  # doctest: +SKIP
    """
    if method not in METHODS:
        raise CameraError(f"--method must be one of {', '.join(METHODS)}. Got {method!r} instead.")
    plan = read_trials_file(trials)
    model = camera if isinstance(camera, CameraModel) else read_camera(camera)
    tolerances = Tolerances.from_task(task if task is not None else plan.task)
    if method == "marker":
        length = _quantity(marker, "length", "--marker")
        grid = parse_grid(board, "--board") if isinstance(board, str) else board
        gap = length / 4 if separation is None else _quantity(separation, "length", "--separation")
        target = MarkerTarget(dictionary, length, grid, gap, plan.marker_id)
        description = target.describe()

        def locate(path: Path) -> tuple[np.ndarray | None, str]:
            image = read_image(path, model)
            estimate = marker_pose(image, model, target, str(path))
            if estimate is None:
                return None, marker_not_found_message(image, target, str(path))
            return estimate.pose @ plan.marker_from_object, ""

    else:
        if plan.plane_distance is None:
            raise CameraError(
                f"{plan.path}: the silhouette method needs 'plane_distance' (camera to the "
                "plane of the part's outline, e.g. plane_distance: 250 mm)"
            )
        description = (
            f"silhouette on the plane {plan.plane_distance * 1e3:g} mm from the camera "
            "(3-DoF: x, y, in-plane angle)"
        )

        def locate(path: Path) -> tuple[np.ndarray | None, str]:
            image = read_image(path, model)
            found = silhouette_pose(image, model, plan.plane_distance)
            if found is None:
                return None, f"{path}: no part outline found clear of the image border"
            pose = matrix_from_xyz_angles(
                [found.position[0], found.position[1], plan.plane_distance], [0.0, 0.0, found.angle]
            )
            return pose, ""

    reference, problem = locate(plan.reference)
    if reference is None:
        raise CameraError(
            f"{problem} (the reference photograph: nothing can be measured without it)"
        )
    results = []
    for trial in plan.trials:
        poses, problems = {}, []
        for key in ("after_close", "after_motion"):
            image_path = getattr(trial, key)
            if image_path is None:
                continue
            pose, problem = locate(image_path)
            if pose is None:
                problems.append(problem)
            else:
                poses[key] = _nearest_symmetric(pose, reference) if method == "silhouette" else pose
        errors = {key: _errors(reference, pose) for key, pose in poses.items()}
        nan2 = (math.nan, math.nan)
        position_close, rotation_close = errors.get("after_close", nan2)
        position_motion, rotation_motion = errors.get("after_motion", nan2)
        slip = math.nan
        if len(poses) == 2:
            slip = float(np.linalg.norm(poses["after_motion"][:3, 3] - poses["after_close"][:3, 3]))
        measured = ""
        if len(poses) == 2:
            measured = classify(position_motion, rotation_motion, slip, tolerances)
        results.append(
            MeasuredTrial(
                plan=trial,
                outcome=trial.outcome or measured,
                measured_outcome=measured,
                position_error_close=position_close,
                rotation_error_close=rotation_close,
                position_error_motion=position_motion,
                rotation_error_motion=rotation_motion,
                slip=slip,
                problems=tuple(problems),
            )
        )
    return Measurement(
        trials=tuple(results),
        trials_file=str(plan.path),
        camera=str(model.source or "(in memory)"),
        method=method,
        target=description,
        tolerances=tolerances,
    )


def _errors(reference: np.ndarray, pose: np.ndarray) -> tuple[float, float]:
    """Position (m) and rotation (rad) of ``pose`` relative to ``reference``, both (4, 4)."""
    relative = np.linalg.inv(reference) @ pose
    cosine = np.clip((np.trace(relative[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)
    return float(np.linalg.norm(relative[:3, 3])), float(math.acos(cosine))


def _nearest_symmetric(pose: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """A rectangle's pose turned by 180° in-plane when that is nearer the reference's."""
    turned = pose.copy()
    turned[:3, :2] = -pose[:3, :2]
    return min((pose, turned), key=lambda p: _errors(reference, p)[1])
