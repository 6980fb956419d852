"""``sms``: stage 1 of uncertainty-aware fingers and its outputs (docs/concepts.md).

Envelope, (B, t) selection and thickness come from :class:`FingerBuilder.stage`; this
module writes what an engineer prints and checks: the base and insert STLs of both
fingers, ``selection.json`` (the choice and every grid cell with its area and the
reason it failed) and the feasibility and envelope pictures.
"""

from __future__ import annotations

import dataclasses
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.evaluation.finger_files import write_fingers
from gripopt.evaluation.fingers import FingerBuilder, SMSStage
from gripopt.jobs._base import (
    JobResult,
    check_units,
    check_writable,
    forwarded,
    resolve_task,
    warn,
)
from gripopt.part_shaped.stage1 import SMSError
from gripopt.task import STAGE1_FAMILIES, Task

__all__ = ["SMSError", "SMSResult", "sms", "write_stage1"]

#: What stage 1 writes besides the finger STLs and the URDF, relative to ``out``.
STAGE1_FILES = ("selection.json", "plots/feasibility.png", "plots/envelope.png")


@dataclass(frozen=True, repr=False)
class SMSResult(JobResult):
    """Stage 1 of SMS fingers: the selected (B*, t*), the finger sizing and the files."""

    task: Any  # Task
    stage: SMSStage  # envelope, selection grid, poses
    design: Any  # Design at (B*, t*)
    geometry: Any  # the fingers' geometry (rigid bases and compliant inserts)
    units: str  # unit of the STLs written ("mm" or "m")
    geometry_time: float  # s, base, cavity, insert, convex pieces
    bound_warnings: tuple[str, ...] = ()  # B* or t* on a bound of its grid
    files: tuple[Path, ...] = ()
    printability: tuple[str, ...] = ()  # one line per STL written, then its problems

    selection = forwarded(
        "stage.selection",
        "The stage-1 :class:`~gripopt.part_shaped.stage1.Selection` (every grid cell).",
    )

    B = forwarded("selection.B", "Selected finger width B*, m.", float)

    t = forwarded("selection.t", "Selected immersion depth t*, m.", float)

    A = forwarded("selection.A", "Contact area of the selected cell, m².", float)

    Amin = forwarded("selection.Amin", "Least contact area that holds the part (eq. 2), m².", float)

    H = forwarded("selection.H", "Rigid finger thickness of eq. 4, m.", float)

    total_thickness = forwarded("selection.total_thickness", "H + t* + b, m.", float)

    @property
    def counts(self) -> dict[str, int]:
        """Grid cells per reason ("feasible" or the first violated constraint)."""
        return self.selection.counts()

    stage_time = forwarded(
        "stage.wall_time", "Wall time of the envelope and the selection, s.", float
    )

    def write(self, out, units: str | None = None) -> list[Path]:
        """Write the base and insert STLs (in ``units``, default the result's),
        ``gripper.urdf``, ``selection.json`` and the plots into ``out``; returns the
        paths, meshes first."""
        return self._write(out, units)[0]

    def _write(self, out, units: str | None):
        """:meth:`write`'s paths, and the fingers' printability lines."""
        out = check_writable(Path(out))
        written = write_fingers(
            self.geometry, self.design, self.task, out, units=units or self.units
        )
        write_stage1(self.stage, out)
        paths = [out / name for name in (*written.names, *STAGE1_FILES)]
        return paths, written.lines(self.task.gripper.min_wall)

    def summary(self) -> str:
        lines = [
            f"stage 1: B* = {self.B * 1e3:.2f} mm, t* = {self.t * 1e3:.2f} mm, "
            f"A* = {self.A * 1e6:.1f} mm² (Amin {self.Amin * 1e6:.1f} mm²)",
            f"finger: H = {self.H * 1e3:.2f} mm (eq. 4), total thickness "
            f"{self.total_thickness * 1e3:.2f} mm",
            "grid cells: " + ", ".join(f"{k} {v}" for k, v in self.counts.items()),
            f"envelope + selection {self.stage_time:.2f} s, fingers {self.geometry_time:.2f} s",
            *self.printability,
        ]
        return "\n".join([*lines, *(str(path) for path in self.files)])

    def tables(self) -> dict[str, list[dict]]:
        grid = self.selection.grid
        cells = [
            {
                "B_m": float(grid.B[i]),
                "t_m": float(grid.t[i]),
                "A_m2": float(grid.A[i]),
                "area_left_m2": float(grid.area_left[i]),
                "area_right_m2": float(grid.area_right[i]),
                "reason": str(grid.reasons[i]),
            }
            for i in range(len(grid.B))
        ]
        return {"cells": cells}


def write_stage1(stage: SMSStage, out: Path) -> dict[str, bytes]:
    """Write ``selection.json`` and the feasibility and envelope plots; returns the PNGs."""
    from gripopt.common.files import write_bytes_atomic, write_text_atomic
    from gripopt.report import plots, sms_plots

    document = stage.selection.to_document()
    document["stage_time_s"] = stage.wall_time
    document["n_poses"] = stage.n_poses
    write_text_atomic(out / "selection.json", json.dumps(document, indent=1) + "\n")
    pictures = {
        "feasibility.png": plots.figure_png_bytes(
            sms_plots.plot_feasibility(sms_plots.feasibility_data(stage.selection))
        ),
        "envelope.png": plots.figure_png_bytes(
            sms_plots.plot_envelope(
                sms_plots.envelope_data(stage.nominal, list(stage.variants), stage.envelope)
            )
        ),
    }
    for name, png in pictures.items():
        write_bytes_atomic(out / "plots" / name, png)
    return pictures


def _stage1(task: Task, builder: FingerBuilder | None, units: str) -> SMSResult:
    """Stage 1 and the fingers at (B*, t*), nothing written."""
    if task.design.family not in STAGE1_FAMILIES:
        raise SMSError(
            f"{task.source}: gripopt sms needs finger.family: "
            f"{' or '.join(STAGE1_FAMILIES)}; the task's family is {task.design.family!r}"
        )
    builder = builder or FingerBuilder.of(task)
    stage = builder.stage
    design = builder.stage1_design(task.design)
    start = time.perf_counter()
    geometry = builder.geometry(design)
    geometry_time = time.perf_counter() - start
    problem = builder.mount_problem(geometry)
    if problem is not None:
        raise SMSError(
            f"{task.source}: the fingers at stage 1's (B*, t*) = "
            f"({design.B * 1e3:.2f} mm, {design.t * 1e3:.2f} mm): {problem}"
        )
    return SMSResult(
        task, stage, design, geometry, units, geometry_time, tuple(builder.stage1_bound_warnings())
    )


def sms(task, *, out=None, units: str = "mm", engine: str | None = None, overrides=()) -> SMSResult:
    """Stage 1 of part-shaped (SMS) fingers: the envelope of the part and its worn
    variants over the pose bounds, the most compact feasible (B, t), the finger sized by
    stiffness, and with ``out`` the printable base and insert STLs.

    Parameters
    ----------
    task : Task or path
        A task with ``finger.family: sms`` (or its YAML file).
    out : path, optional
        Directory for ``left_base.stl``, ``right_base.stl``, ``left_insert.stl``,
        ``right_insert.stl``, ``gripper.urdf``, ``selection.json`` and
        ``plots/feasibility.png``, ``plots/envelope.png``; nothing is written without it.
    units : {"mm", "m"}
        Unit of the STLs (mm is what slicers read); the URDF and JSON stay in SI.
    engine : {"pybullet", "mujoco"}, optional
        The task's physics engine (stage 1 itself simulates nothing).
    overrides : sequence of str
        Task field overrides, e.g. ``["sms.holding_force=20 N"]``.

    Returns
    -------
    SMSResult
        B*, t* (m), A*, Amin (m²), H and the total thickness (m), the grid's counts.

    Examples
    --------
    >>> import gripopt
    >>> stage1 = gripopt.sms("tasks/trapezoid_eol.yaml", out="sms")
    >>> stage1.B, stage1.t  # m
    """
    check_units(units)
    task = resolve_task(task, overrides, engine)
    if out is not None:
        check_writable(Path(out))
    result = _stage1(task, None, units)
    for warning in result.bound_warnings:
        warn(warning)
    if out is None:
        return result
    paths, printability = result._write(out, None)
    return dataclasses.replace(result, files=tuple(paths), printability=printability)
