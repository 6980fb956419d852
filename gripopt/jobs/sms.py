"""``gripopt sms``: stage 1 of uncertainty-aware fingers and its outputs (docs/concepts.md).

Envelope, (B, t) selection and thickness come from :class:`FingerBuilder.stage`; this
module writes what an engineer prints and checks: the base and insert STLs of both
fingers, ``selection.json`` (the choice and every grid cell with its area and the
reason it failed) and the feasibility and envelope pictures.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from pathlib import Path

from gripopt.evaluation.fingers import FingerBuilder, SMSStage, write_fingers
from gripopt.part_shaped.stage1 import SMSError
from gripopt.task import STAGE1_FAMILIES, Task

__all__ = ["SMSOutcome", "run_sms_stage", "SMSError"]


@dataclass(frozen=True)
class SMSOutcome:
    """What ``gripopt sms`` measured and wrote."""

    B: float  # m
    t: float  # m
    A: float  # m²
    Amin: float  # m²
    H: float  # m, rigid thickness of eq. 4
    total_thickness: float  # m, H + t + b
    counts: dict[str, int]  # grid cells per reason
    files: tuple[str, ...]
    stage_time: float  # s, envelope + selection
    geometry_time: float  # s, base, cavity, insert, convex pieces
    bound_warnings: tuple[str, ...] = ()  # B* or t* on a bound of its grid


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


def run_sms_stage(
    task: Task, out: Path, builder: FingerBuilder | None = None, units: str = "mm"
) -> SMSOutcome:
    """Run stage 1 for an ``sms`` task and write its outputs into ``out`` (STLs in
    ``units``)."""
    if task.design.family not in STAGE1_FAMILIES:
        raise SMSError(
            f"{task.source}: gripopt sms needs finger.family: "
            f"{' or '.join(STAGE1_FAMILIES)}; the task's family is {task.design.family!r}"
        )
    builder = builder or FingerBuilder(task)
    stage = builder.stage
    selection = stage.selection
    design = builder.stage1_design(task.design)
    start = time.perf_counter()
    geometry = builder.geometry(design)
    geometry_time = time.perf_counter() - start
    files = write_fingers(geometry, design, task.gripper, out, units=units)
    write_stage1(stage, out)
    return SMSOutcome(
        B=selection.B,
        t=selection.t,
        A=selection.A,
        Amin=selection.Amin,
        H=selection.H,
        total_thickness=selection.total_thickness,
        counts=selection.counts(),
        files=(*files, "selection.json", "plots/feasibility.png", "plots/envelope.png"),
        stage_time=stage.wall_time,
        geometry_time=geometry_time,
        bound_warnings=tuple(builder.stage1_bound_warnings()),
    )
