"""``export``: a design's printable finger STLs and a gripper URDF."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.jobs._base import (
    JobError,
    JobResult,
    check_buildable,
    check_units,
    check_writable,
    resolve_task_and_design,
    shared_parameters,
)


@dataclass(frozen=True, repr=False)
class ExportResult(JobResult):
    """The fingers of one design: their geometry, volume and the files written."""

    task: Any  # Task
    design: Any  # Design
    geometry: Any  # FingerGeometry or ConformalFingers
    units: str
    files: tuple[Path, ...] = ()
    printability: tuple[str, ...] = ()  # one line per STL written, then its problems

    @property
    def volume(self) -> float:
        """Finger volume, m³ (each finger; the larger side of an asymmetric pair)."""
        return float(self.geometry.volume)

    def write(self, out, units: str | None = None) -> list[Path]:
        """Write the finger STLs (in ``units``, default the result's), their print sheet
        and ``gripper.urdf`` into ``out``; returns the paths, meshes first."""
        return [Path(out) / name for name in self._write(out, units).names]

    def _write(self, out, units: str | None):
        from gripopt.evaluation.finger_files import write_fingers

        out = check_writable(Path(out))
        try:
            return write_fingers(
                self.geometry, self.design, self.task, out, units=units or self.units
            )
        except OSError as error:
            raise JobError(f"cannot write the fingers to {out} ({error.strerror})") from None

    def summary(self) -> str:
        from gripopt.common.units import format_si

        lines = [
            f"design: {self.design.family} {self.design.describe()}",
            f"finger volume {format_si(self.volume, 'volume')} (each, the larger side)",
            *self.printability,
        ]
        return "\n".join([*lines, *(str(path) for path in self.files)])


@shared_parameters
def export(
    task,
    design=None,
    *,
    run=None,
    out=None,
    units: str = "mm",
    overrides=(),
) -> ExportResult:
    """Build a design's fingers and, with ``out``, write their STLs and a gripper URDF.

    Parameters
    ----------
    {task}
    {design}
    {run}
    out : path, optional
        Directory for ``left.stl``, ``right.stl`` (and an insert for SMS fingers) and
        ``gripper.urdf``; nothing is written without it.
    units : {"mm", "m"}
        Unit of the STLs (mm is what slicers read); the URDF stays in SI.
    overrides : sequence of str
        Task field overrides, e.g. ``["gripper.finger_length=80 mm"]``.

    Examples
    --------
    >>> import gripopt
    >>> fingers = gripopt.export("tasks/magnet.yaml", design="d=5mm,w=0mm", out="fingers")
    >>> fingers.volume  # m³
    """

    check_units(units)
    if out is not None:
        check_writable(Path(out))
    task, builder, chosen = resolve_task_and_design(task, design, run, overrides)
    check_buildable(task, builder, chosen)
    result = ExportResult(task, chosen, builder.geometry(chosen), units)
    if out is None:
        return result
    written = result._write(out, units)
    return dataclasses.replace(
        result,
        files=tuple(Path(out) / name for name in written.names),
        printability=written.lines(task.gripper.min_wall),
    )
