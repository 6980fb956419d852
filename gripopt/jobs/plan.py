"""``plan``: ranked parallel-jaw grasps of a part (a task, a mesh or a URDF)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gripopt.jobs._base import (
    JobError,
    JobResult,
    checked_output_file,
    forwarded,
    note,
    warn,
    wrote_lines,
)

#: Finger width (m) planned with for a mesh or URDF part (gripopt's default gripper).
DEFAULT_FINGER_WIDTH = 0.025

_HEADER = "# Ranked grasps from gripopt plan; copy one 'grasp:' block into a task file.\n"


@dataclass(frozen=True, repr=False)
class PlanResult(JobResult):
    """The ranked grasps of one part, best first, and the files written."""

    name: str  # the part's file name, as the summary names it
    grasps: Any  # GraspList
    mesh: Any  # trimesh.Trimesh, m, the part's mesh frame
    gripper: Any  # task.Gripper
    finger_width: float  # m
    files: tuple[Path, ...] = ()

    def __len__(self) -> int:
        return len(self.grasps)

    def __getitem__(self, index):
        return self.grasps[index]

    def __iter__(self):
        return iter(self.grasps)

    @property
    def best(self):
        """The top-ranked :class:`~gripopt.planning.grasps.Grasp` (None without grasps)."""
        return self.grasps[0] if self.grasps else None

    planning_time = forwarded(
        "grasps.planning_time",
        "Wall time of the planning, s (the design process time of the grasp stage).",
    )

    n_candidates = forwarded(
        "grasps.n_candidates", "Candidate grasps closed (grid positions × direction pairs)."
    )

    n_feasible = forwarded("grasps.n_feasible", "Candidates that passed every rejection test.")

    def grasp(self, rank: int = 1):
        """The grasp of ``rank`` (1 = the best)."""
        if not isinstance(rank, int) or not 1 <= rank <= len(self.grasps):
            raise JobError(f"rank {rank!r}: the ranks are 1 to {len(self.grasps)}")
        return self.grasps[rank - 1]

    def task_fragment(self, rank: int = 1) -> dict:
        """The task file's ``grasp:`` block of the grasp of ``rank`` (1 = the best):
        ``{"grasp": {"position": ["0 mm", ...], "rotation": ["90 deg", ...], "support":
        "none"}}``, to merge into a task document (``document.update(...)``) before
        ``yaml.safe_dump``. The pose is the part's in the TCP frame; it was planned for
        this result's gripper and finger width (``finger.B`` of a task)."""
        return {"grasp": self.grasp(rank).to_fragment()}

    def document(self) -> dict:
        """The grasps YAML document (``--out``): rank, score and ``grasp:`` block each."""
        return {
            "grasps": [
                {"rank": i + 1, "score": round(g.score, 4), "grasp": g.to_fragment()}
                for i, g in enumerate(self.grasps)
            ]
        }

    def yaml_text(self) -> str:
        """The text of the grasps YAML (``--out``)."""
        import yaml

        return _HEADER + yaml.safe_dump(self.document(), sort_keys=False)

    def plot_png(self) -> bytes:
        """A picture of the grasps (``--plot``), PNG bytes."""
        from gripopt.report import grasps as grasp_plots
        from gripopt.report import plots

        data = grasp_plots.grasps_data(
            self.mesh,
            list(self.grasps),
            finger_width=self.finger_width,
            finger_length=self.gripper.finger_length,
            tcp_offset=self.gripper.tcp_offset,
        )
        return plots.figure_png_bytes(grasp_plots.plot_grasps(data))

    def write(self, out=None, plot=None) -> list[Path]:
        """Write the grasps YAML to ``out`` and, with ``plot``, their picture (PNG);
        returns the paths written."""
        from gripopt.common.files import write_bytes_atomic, write_text_atomic

        out_path = checked_output_file(out, "--out")
        plot_path = checked_output_file(plot, "--plot")
        written = []
        if out_path is not None:
            written.append(write_text_atomic(out_path, self.yaml_text()))
        if plot_path is not None:
            written.append(write_bytes_atomic(plot_path, self.plot_png()))
        return [Path(path) for path in written]

    def _head(self) -> str:
        import math

        mu = self.grasps.friction
        lines = [
            f"{len(self.grasps)} grasps of {self.name} from {self.n_feasible} feasible of "
            f"{self.n_candidates} candidates; design process time {self.planning_time:.2f} s; "
            f"friction test at μ {mu:g} (atan μ = {math.degrees(math.atan(mu)):.1f}°)"
        ]
        rejected = self.grasps.n_outside_cone
        if rejected:
            lines.append(
                f"rejected {rejected} candidates that cannot hold by friction: the closing "
                "direction leaves a friction cone, so the faces would squeeze the part out"
            )
        return "\n".join(lines)

    def summary(self) -> str:
        import numpy as np

        lines = [self._head()]
        for rank, grasp in enumerate(self.grasps, start=1):
            fragment = grasp.to_fragment()
            lines.append(
                f"{rank}. score {grasp.score:.3f} (quality {grasp.quality:.3f}, robust "
                f"{grasp.robust_quality:.3f}, friction margin "
                f"{np.degrees(grasp.friction_margin):.1f}°, wedge "
                f"{np.degrees(grasp.wedge_angle):.1f}°), width {grasp.width * 1e3:.1f} mm, "
                f"position [{', '.join(fragment['position'])}], rotation "
                f"[{', '.join(fragment['rotation'])}]"
            )
        lines += wrote_lines(self.files)
        return "\n".join(lines)

    def tables(self) -> dict[str, list[dict]]:
        """``grasps``: one row per grasp, best first; position (part origin in the TCP
        frame) and width in m, rotation (XYZ fixed-axis angles), the friction margin, the
        wedge and the cone angles in rad."""
        rows = []
        for rank, grasp in enumerate(self.grasps, start=1):
            row = {
                "rank": rank,
                "score": float(grasp.score),
                "quality": float(grasp.quality),
                "robust_quality": float(grasp.robust_quality),
                "friction_margin": float(grasp.friction_margin),
                "wedge_angle": float(grasp.wedge_angle),
                "cone_angle_left": float(grasp.cone_angles[0]),
                "cone_angle_right": float(grasp.cone_angles[1]),
                "width": float(grasp.width),
            }
            row.update({axis: float(v) for axis, v in zip(("x", "y", "z"), grasp.position)})
            row.update({axis: float(v) for axis, v in zip(("Rx", "Ry", "Rz"), grasp.rotation)})
            row["support"] = "table" if grasp.is_supported else "none"
            rows.append(row)
        return {"grasps": rows}


def plan(
    part,
    *,
    top_k: int = 5,
    units: str | None = None,
    scale: float | None = None,
    support: str = "none",
    overrides=(),
    out=None,
    plot=None,
) -> PlanResult:
    """Plan parallel-jaw grasps of a part and rank them.

    The fast automated finger design method's sampling: PCA volume, a grid at the
    robot's repeatability, contact-normal quality, robustness under pose noise and
    diversity. A task plans with its gripper, fingers (``finger.B``) and pose
    uncertainty; a mesh or URDF with gripopt's default gripper and 25 mm wide fingers.

    Parameters
    ----------
    part : Task or path
        A task (or its ``.yaml`` file), a mesh file (STL/OBJ/PLY) or a URDF (its
        collision mesh and scale).
    top_k : int
        Grasps to keep, 1 to 1000 (``--top``).
    units : {"mm", "m"} or None
        Units of a mesh file (default m: STL carries no unit; most CAD exports are mm).
    scale : float, optional
        Factor from file units to m, instead of ``units``; for a URDF an extra factor.
    support : {"none", "table"}
        For a mesh or URDF: the part lies on a table (its +z up).
    overrides : sequence of str
        Task field overrides (task files only; ignored with a warning for a mesh), e.g.
        ``["finger.B=20 mm"]``.
    out : path, optional
        Write the grasps as YAML, each a task file's ``grasp:`` block.
    plot : path, optional
        Write a picture of the top grasps (PNG).

    Returns
    -------
    PlanResult
        The grasps best first (``result[0]``, ``result.best``); ``task_fragment(rank)``
        gives the ``grasp:`` block of one for a task file.

    Raises
    ------
    JobError
        No feasible grasp, a part file missing or unreadable, or an unwritable output.
    TaskError
        A bad task file, or a mesh that cannot be used (units, size, unrepairable).

    Examples
    --------
    >>> import gripopt
    >>> grasps = gripopt.plan("part.stl", units="mm", support="table", top_k=3,
    ...                       plot="grasps.png")
    >>> grasps.task_fragment(rank=1)  # the grasp: block of a task file on part.stl
    """
    from gripopt.task import Task, integer, option_value, quantity

    option_value("--top", top_k, integer(5, 1, 1000))
    if scale is not None:
        option_value("--scale", scale, quantity("dimensionless", 1.0, 0.0, 1e6, lower_open=True))
    if support not in ("none", "table"):
        raise JobError(f"support {support!r}: accepted are 'none' and 'table'")
    checked_output_file(out, "--out")
    checked_output_file(plot, "--plot")
    if isinstance(part, Task) or Path(part).suffix.lower() in (".yaml", ".yml"):
        result = _plan_task(part, top_k, overrides)
    else:
        if overrides:
            warn(f"overrides apply to a task file, not to {Path(part).name}: ignored")
        result = _plan_mesh(Path(part), top_k, units, scale, support)
    if not result.grasps:
        note(result._head())
        if result.grasps.n_outside_cone:
            raise JobError(
                f"no grasp of {result.name} holds by friction at μ "
                f"{result.grasps.friction:g}: every candidate that closed has a face "
                "steeper than the friction cone under a finger; plan it resting on "
                "another side (--support none, or the task's grasp), or give the grasp "
                "if part-shaped fingers carry it on a ledge"
            )
        raise JobError(
            f"no feasible grasp of {result.name} for a {result.gripper.stroke * 1e3:g} mm "
            "stroke; check the part's units and the gripper's stroke"
        )
    if out is None and plot is None:
        return result
    files = tuple(result.write(out, plot))
    return PlanResult(
        result.name, result.grasps, result.mesh, result.gripper, result.finger_width, files
    )


def _plan_task(task, top_k: int, overrides) -> PlanResult:
    from gripopt.planning import grasps as planning
    from gripopt.task import Task, load_task

    if isinstance(task, Task):
        if overrides:
            raise JobError("overrides apply to a task file: pass its path, not a loaded Task")
        name = Path(task.source).name
    else:
        name = Path(task).name
        task = load_task(task, list(overrides))
    return PlanResult(
        name,
        planning.plan_for_task(task, top_k=top_k),
        planning.part_mesh(task),
        task.gripper,
        task.design.B,
    )


def _plan_mesh(path: Path, top_k: int, units, scale, support: str) -> PlanResult:
    from gripopt.common.files import MAX_MESH_BYTES, input_file_problem
    from gripopt.common.perturb import make_rng
    from gripopt.geometry.part_file import load_part
    from gripopt.planning import grasps as planning
    from gripopt.task import Gripper, TaskError

    problem = "not found" if not path.exists() else input_file_problem(path, MAX_MESH_BYTES)
    if problem:
        raise JobError(f"{path}: part file {problem}")
    try:
        mesh = load_part(path, units=units, scale=scale)
    except ValueError as error:
        raise TaskError(str(error)) from None
    except OSError as error:  # e.g. a mesh named by a URDF, unreadable
        raise TaskError(f"{path}: {error}") from None
    gripper, width = Gripper(), DEFAULT_FINGER_WIDTH
    grasps = planning.plan_grasps(
        mesh,
        stroke=gripper.stroke,
        finger_width=width,
        finger_length=gripper.finger_length,
        finger_thickness=gripper.finger_thickness,
        tcp_offset=gripper.tcp_offset,
        support=support == "table",
        top_k=top_k,
        rng=make_rng(0),
    )
    return PlanResult(os.fspath(path.name), grasps, mesh, gripper, width)
