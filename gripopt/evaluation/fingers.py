"""From a task's designs to finger geometry: the one dispatch on the finger family.

Parametric families (``flat``, ``cutout``) need only the gripper. Part-shaped families
(``nominal_cut``, ``sms``) need the part in the grasp frame and, for ``sms``, stage 1 of
the SMS pipeline (worst-case mesh, envelope, (B, t) selection — docs/concepts.md), which a
:class:`FingerBuilder` computes once per task and keeps.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import partial

import numpy as np
import trimesh

from gripopt.common.perturb import TRUNCATION
from gripopt.common.poses import matrix_from_xyz_angles
from gripopt.common.stages import long_step
from gripopt.common.units import format_si
from gripopt.evaluation.parallel import Executor, WorkerDeath
from gripopt.geometry.finger import TOLERANCE, FingerGeometry, cutout_finger, flat_finger
from gripopt.geometry.mesh import GeometryError
from gripopt.geometry.mount import Hole, mount_problems
from gripopt.part_shaped import stage1
from gripopt.part_shaped.envelope import (
    check_variants_overlap,
    pose_transforms,
    sms_envelope,
    worst_case_mesh,
)
from gripopt.part_shaped.insert import sms_finger_side
from gripopt.part_shaped.nominal_cut import nominal_cut_finger_side
from gripopt.part_shaped.patches import contact_patches
from gripopt.part_shaped.sides import SIDES, ConformalFingers, FingerSide, join_sides
from gripopt.part_shaped.sizing import finger_thickness, insert_stiffness
from gripopt.task import DESIGN_VARIABLES, STAGE1_FAMILIES, Design, Gripper, MeshData, Task

Fingers = FingerGeometry | ConformalFingers

#: The attribute of a Task that holds its builder (:meth:`FingerBuilder.of`).
TASK_ATTRIBUTE = "_finger_builder"


def canonical_design(design: Design) -> Design:
    """The one design that names the same finger as ``design``.

    A slot no deeper than the geometry tolerance is no slot (the geometry drops it), so
    its width and wall angles shape nothing: every such design of a slotted family
    (``cutout``, ``sms_cutout``) is one finger, keyed, built and simulated once. Its
    slot variables are set to d = 0 and the defaults of w, α1 and α2.
    """
    if "d" not in design.values() or design.d > TOLERANCE:
        return design
    return dataclasses.replace(
        design,
        d=0.0,
        **{name: DESIGN_VARIABLES[name].default for name in ("w", "alpha1", "alpha2")},
    )


def finger_geometry(design: Design, gripper: Gripper, cut_position: float = 0.0) -> FingerGeometry:
    """Watertight finger meshes and exact convex pieces of a parametric design.

    Parameters
    ----------
    design : Design
        Family ``flat`` or ``cutout`` and the design vector (m, rad).
    gripper : Gripper
        Finger length, thickness and TCP offset (m).
    cut_position : float, m
        z of the cutout centre in the TCP frame.
    """
    common = dict(
        length=gripper.finger_length,
        width=design.B,
        thickness=gripper.finger_thickness,
        tcp_offset=gripper.tcp_offset,
    )
    if design.family == "flat":
        return flat_finger(**common)
    if design.family == "cutout":
        return cutout_finger(
            design.d, design.w, design.alpha1, design.alpha2, cut_position=cut_position, **common
        )
    raise ValueError(
        f"finger family {design.family!r} is shaped by the part: build it with FingerBuilder"
    )


def mount_holes(gripper: Gripper) -> tuple[Hole, ...]:
    """The task's mount (``gripper.mount``) as holes in the left-finger frame: bolt
    holes first, then pin holes, each numbered from 1."""
    mount = gripper.mount
    # origin: base measures z from the finger's base end, at z = -tcp_offset.
    z_shift = -gripper.tcp_offset if mount.origin == "base" and mount.axis == "x" else 0.0
    holes = []
    for kind, label in ((mount.holes, "hole"), (mount.pins, "pin")):
        for i, hole in enumerate(kind, start=1):
            a, b = hole.at
            holes.append(
                Hole(
                    f"{label} {i}",
                    mount.axis,
                    (a, b + z_shift),
                    hole.diameter,
                    hole.depth,
                    hole.counterbore.diameter,
                    hole.counterbore.depth,
                )
            )
    return tuple(holes)


def mesh_in_grasp_frame(task: Task, mesh: MeshData) -> trimesh.Trimesh:
    """A part mesh placed at the task's grasp pose (TCP frame, m)."""
    pose = matrix_from_xyz_angles(task.grasp.position, task.grasp.rotation)
    vertices = mesh.vertices @ pose[:3, :3].T + pose[:3, 3]
    return trimesh.Trimesh(vertices, mesh.faces, process=False)


@dataclass(frozen=True, eq=False)
class SMSStage:
    """Stage 1 of the SMS fingers of a task (docs/concepts.md–7.5)."""

    nominal: trimesh.Trimesh  # TCP frame
    variants: tuple[trimesh.Trimesh, ...]
    envelope: trimesh.Trimesh
    selection: stage1.Selection
    n_poses: int
    support_z: float | None  # TCP z of the support plane
    finger_z_range: tuple[float, float]
    wall_time: float  # s

    @property
    def design_bounds(self) -> dict[str, tuple[float, float]]:
        return {
            "B": (float(self.selection.grid.B.min()), float(self.selection.grid.B.max())),
            "t": (float(self.selection.grid.t.min()), float(self.selection.grid.t.max())),
        }


class FingerBuilder:
    """Finger geometry of any design of one task (part-shaped families included).

    Geometry is a pure function of the design; results are kept per design. A job gets
    the task's one builder with :meth:`of`, so that stage 1 and each design's fingers
    are computed once per task, whoever asks (the planned grasp's check, the job).
    """

    @classmethod
    def of(cls, task: Task) -> FingerBuilder:
        """The builder of ``task``: made on first use and kept on the task, so that it
        lives as long as the task and no longer (``Task`` leaves it out of a pickle)."""
        builder = task.__dict__.get(TASK_ATTRIBUTE)
        if builder is None:
            builder = cls(task)
            object.__setattr__(task, TASK_ATTRIBUTE, builder)  # a frozen dataclass
        return builder

    def __init__(self, task: Task):
        self.task = task
        self._geometries: dict[Design, Fingers] = {}
        self._failures: dict[Design, str] = {}  # why a design's fingers cannot be built
        self._stage: SMSStage | None = None
        self._areas: dict[tuple[float, float], float] = {}
        self._nominal: trimesh.Trimesh | None = None
        self.holes = mount_holes(task.gripper)
        self._contact_z_range: tuple[float, float] | None = None

    # -- the part and stage 1 ---------------------------------------------------------

    @property
    def nominal(self) -> trimesh.Trimesh:
        if self._nominal is None:
            self._nominal = mesh_in_grasp_frame(self.task, self.task.part)
        return self._nominal

    def finger_z_range(self, support_z: float | None) -> tuple[float, float]:
        """z range the fingers may occupy: their length, stopped short of the support."""
        g = self.task.gripper
        z0, z1 = -g.tcp_offset, g.finger_length - g.tcp_offset
        if support_z is not None:
            z1 = min(z1, support_z - self.task.sms.safety_offset)
        return z0, z1

    @property
    def stage(self) -> SMSStage:
        """SMS stage 1: envelope and (B, t) selection (computed on first use)."""
        if self._stage is None:
            with long_step("SMS stage 1: the envelope and the (B, t) selection"):
                self._stage = self._sms_stage()
        return self._stage

    def _sms_stage(self) -> SMSStage:
        task, s = self.task, self.task.sms
        start = time.perf_counter()
        variants = tuple(mesh_in_grasp_frame(task, m) for m in task.variants)
        check_variants_overlap(self.nominal, list(variants))
        worst = worst_case_mesh([self.nominal, *variants])
        transforms = pose_transforms(task.uncertainty.bounds.as_array(), mode="factorial")
        envelope = sms_envelope(worst, transforms)
        support_z = float(envelope.bounds[1][2]) if task.grasp.support == "table" else None
        z_range = self.finger_z_range(support_z)
        grid_B, grid_t = self._grid()
        selection = stage1.select_fingers(
            envelope,
            grid_B,
            grid_t,
            **self._constraints(support_z, z_range),
            E_insert=s.insert_youngs_modulus,
            insert_thickness=s.insert_thickness,
            E_finger=task.finger.material.youngs_modulus,
            finger_length=task.gripper.finger_length,
            alpha=s.stiffness_ratio,
        )
        return SMSStage(
            self.nominal,
            variants,
            envelope,
            selection,
            len(transforms),
            support_z,
            z_range,
            time.perf_counter() - start,
        )

    def _constraints(self, support_z, finger_z_range) -> dict:
        """The stage-1 constraints of a cell (SMS paper §3.3), as keyword arguments."""
        task, s = self.task, self.task.sms
        return dict(
            F_H=s.holding_force,
            mu=task.object.friction,
            p_allow=s.allowable_pressure,
            stroke=task.gripper.stroke,
            support_z=support_z,
            safety_offset=s.safety_offset,
            finger_z_range=finger_z_range,
            alignment_tolerance=s.alignment_tolerance,
        )

    def _grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The (B, t) grid: the free bounds of the task (else the variables' bounds)."""
        n = self.task.sms.grid_points
        free = {b.name: (b.lower, b.upper) for b in self.task.free}
        axes = []
        for name in ("B", "t"):
            variable = DESIGN_VARIABLES[name]
            lower, upper = free.get(name, (variable.lower, variable.upper))
            # t = 0 touches nothing: the grid starts one step in.
            low = lower if lower > 0 else (upper - lower) / n
            axes.append(np.linspace(low, upper, n))
        return axes[0], axes[1]

    # -- designs ----------------------------------------------------------------------

    def geometry(self, design: Design) -> Fingers:
        """The fingers of ``design`` (built on first use and kept).

        Raises
        ------
        GeometryError
            If a boolean gives no valid solid (also when that happened in a worker of
            :meth:`build_all`).
        """
        design = canonical_design(design)
        if design in self._failures:
            raise GeometryError(self._failures[design])
        if design not in self._geometries:
            try:
                self._geometries[design] = self._build(design)
            except GeometryError as error:
                self._failures[design] = str(error)
                raise
        return self._geometries[design]

    def build_all(self, designs: Sequence[Design], executor: Executor) -> None:
        """Build the part-shaped fingers of ``designs`` not built yet on the executor's workers.

        Their manifold3d booleans take 1–3 s a design, before the designs' trials, when
        the workers are idle; each side of a pair is built on its own worker (the two
        are independent) and the pairs are joined here. The results are the same as
        :meth:`geometry`'s (a pure function of the design), and a design whose fingers
        cannot be built keeps its error for :meth:`geometry` and :meth:`build_problem`.
        Parametric fingers are left to :meth:`geometry`: they take milliseconds.
        """
        missing = []
        for design in map(canonical_design, designs):
            if (
                design.family not in ("flat", "cutout")
                and design not in missing
                and design not in self._geometries
                and design not in self._failures
            ):
                missing.append(design)
        if not missing or executor.n_jobs == 1:
            return  # geometry() builds them here on first use
        recipes = [self._recipe(design) for design in missing]
        with long_step(
            f"building the fingers of {len(missing)} design"
            f"{'s' * (len(missing) > 1)} on {executor.n_jobs} workers"
        ):
            # survive: a side whose boolean crashes its worker is that design's failure
            built = iter(
                executor.map(
                    _build_sides, [side for sides, _ in recipes for side in sides], survive=True
                )
            )
        for design, (sides, join) in zip(missing, recipes):
            results = [next(built) for _ in sides]
            results = [
                f"the geometry kernel crashed: {result.reason}"
                if isinstance(result, WorkerDeath)
                else result
                for result in results
            ]
            problems = [result for result in results if isinstance(result, str)]
            if problems:
                self._failures[design] = problems[0]
            else:
                self._geometries[design] = join(*results)

    def _build(self, design: Design) -> Fingers:
        if design.family in ("flat", "cutout"):
            return finger_geometry(design, self.task.gripper, self.task.finger.cut_position)
        sides, join = self._recipe(design)
        # Parametric fingers take milliseconds; part-shaped ones can take minutes.
        with long_step(f"building the {design.family} fingers of {design.describe()}"):
            return join(*(side() for side in sides))

    def _recipe(self, design: Design) -> tuple[list[Callable[[], FingerSide]], Callable]:
        """How a part-shaped design's fingers are built: one call per side (picklable:
        they run in workers too), and the join of the two sides' results."""
        task, g = self.task, self.task.gripper
        join = partial(join_sides, finger_length=g.finger_length, tcp_offset=g.tcp_offset)
        if design.family == "nominal_cut":
            return [
                partial(
                    nominal_cut_finger_side,
                    self.nominal,
                    side,
                    B=design.B,
                    t=design.t,
                    thickness=g.finger_thickness,
                    finger_length=g.finger_length,
                    tcp_offset=g.tcp_offset,
                )
                for side in SIDES
            ], join
        if design.family in STAGE1_FAMILIES:
            stage = self.stage
            slot = None
            if design.family == "sms_cutout":
                slot = (design.d, design.w, design.alpha1, design.alpha2)
            return [
                partial(
                    sms_finger_side,
                    stage.nominal,
                    stage.envelope,
                    side,
                    B=design.B,
                    t=design.t,
                    b=task.sms.insert_thickness,
                    H=self.rigid_thickness(design),
                    finger_length=g.finger_length,
                    tcp_offset=g.tcp_offset,
                    print_resolution=task.sms.print_resolution,
                    slot=slot,
                )
                for side in SIDES
            ], join
        raise ValueError(f"unknown finger family {design.family!r}")

    def contact_area(self, design: Design) -> float:
        """A(B, t) of the SMS envelope (eq. 1), m² (kept per (B, t): H and the insert's
        stiffness both need it)."""
        key = (design.B, design.t)
        if key not in self._areas:
            stage = self.stage
            area_left, area_right, _, _ = contact_patches(
                stage.envelope, design.B, design.t, stage.finger_z_range
            )
            self._areas[key] = min(area_left, area_right)
        return self._areas[key]

    def rigid_thickness(self, design: Design) -> float:
        """H of eq. 4 for this design's contact area (the stage-1 H at (B*, t*))."""
        s = self.task.sms
        area = max(self.contact_area(design), 1e-9)
        return finger_thickness(
            s.insert_youngs_modulus,
            area,
            s.insert_thickness,
            self.task.gripper.finger_length,
            self.task.finger.material.youngs_modulus,
            design.B,
            s.stiffness_ratio,
        )

    def stage1_design(self, design: Design) -> Design | None:
        """``design`` moved to stage 1's (B*, t*), for the families that have a stage 1
        (``sms``); None for the others. Stage 2 and every command without ``--design``
        start there."""
        if design.family not in STAGE1_FAMILIES:
            return None
        selection = self.stage.selection
        return design.with_values({"B": selection.B, "t": selection.t})

    def stage1_bound_warnings(self) -> list[str]:
        """A sentence for each of B*, t* that sits on a bound of its stage-1 grid (the
        bound is then probably too tight); empty for families without a stage 1."""
        if self.task.design.family not in STAGE1_FAMILIES:
            return []
        selection, bounds = self.stage.selection, self.stage.design_bounds
        warnings = []
        for name, value in (("B", selection.B), ("t", selection.t)):
            low, high = bounds[name]
            for bound, side, change in (
                (low, "lower", "lower finger.{0}'s min"),
                (high, "upper", "raise finger.{0}'s max"),
            ):
                if math.isclose(value, bound, rel_tol=1e-9, abs_tol=1e-12):
                    warnings.append(
                        f"stage 1's {name}* = {format_si(value, 'length')} sits on the {side} "
                        f"bound of its grid: the bound is probably too tight; "
                        + change.format(name)
                    )
        return warnings

    def infeasibility(self, design: Design) -> str | None:
        """The first stage-1 constraint an ``sms`` design violates, or None."""
        if design.family not in STAGE1_FAMILIES:
            return None
        task, s, stage = self.task, self.task.sms, self.stage
        grid = stage1.feasibility_grid(
            stage.envelope,
            [design.B],
            [design.t],
            F_H=s.holding_force,
            mu=task.object.friction,
            p_allow=s.allowable_pressure,
            stroke=task.gripper.stroke,
            support_z=stage.support_z,
            safety_offset=s.safety_offset,
            finger_z_range=stage.finger_z_range,
            alignment_tolerance=s.alignment_tolerance,
        )
        reason = str(grid.reasons[0])
        return None if reason == "feasible" else reason

    def build_problem(self, design: Design) -> str | None:
        """Why ``design``'s fingers cannot be built or bolted on, or None (they are built
        and kept).

        The geometry steps raise :class:`GeometryError` when a boolean gives no valid
        solid (e.g. a manifold3d union that leaves a ceiling in an undercut-free sweep);
        for one design of a search that is a design to score 0, not the end of the search.
        So is a design whose cutout or cavity leaves no room for the task's mount
        (:meth:`mount_problem`). Any other error is a bug and propagates.
        """
        try:
            geometry = self.geometry(design)
        except GeometryError as error:
            return f"its fingers could not be built: {error}"
        return self.mount_problem(geometry)

    def mount_problem(self, geometry: Fingers) -> str | None:
        """Why the task's mount does not fit these fingers, or None (also without a
        mount): the first problem :func:`~gripopt.geometry.mount.mount_problems` finds."""
        if not self.holes:
            return None
        bodies = (
            [geometry.left]
            if isinstance(geometry, FingerGeometry)
            else [geometry.left_base, geometry.right_base]
        )
        for body in bodies:
            problems = mount_problems(
                body, self.holes, self.task.gripper.min_wall, self.contact_z_range
            )
            if problems:
                more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
                return f"the mount does not fit: {problems[0]}{more}"
        return None

    @property
    def contact_z_range(self) -> tuple[float, float]:
        """The z range (TCP frame, m) over which the part can touch the fingers: the z range
        of the part and its variants at the grasp pose, widened by the largest pose error of
        any trial.

        A trial moves the part by its perturbation in the part's frame, about the mesh
        origin (``grasp @ delta``). So a translation bound b_i moves TCP z by at most
        |R[2, i]|·b_i, where R is the grasp rotation. A rotation of θ (at most the sum
        of the Rx, Ry and Rz bounds) moves a point at distance r from the origin by at
        most 2r·sin(θ/2). The bounds are the robustness set's when it is the wider one.
        A Gaussian set's are 3σ (its truncation).
        """
        if self._contact_z_range is None:
            task, u = self.task, self.task.uncertainty
            bounds = u.bounds.as_array() * max(1.0, u.robustness_scale)
            if u.distribution == "gaussian":
                bounds = TRUNCATION * bounds
            rotation = matrix_from_xyz_angles(task.grasp.position, task.grasp.rotation)[:3, :3]
            meshes = [task.part, *task.variants]
            radius = max(float(np.linalg.norm(m.vertices, axis=1).max()) for m in meshes)
            angle = min(float(bounds[3:].sum()), math.pi)
            margin = float(np.abs(rotation[2]) @ bounds[:3]) + 2 * radius * math.sin(angle / 2)
            z = np.concatenate([mesh_in_grasp_frame(task, m).vertices[:, 2] for m in meshes])
            self._contact_z_range = (float(z.min() - margin), float(z.max() + margin))
        return self._contact_z_range

    def insert_contact(self, design: Design, part_mass: float) -> tuple[float | None, float | None]:
        """Contact stiffness (N/m) and damping (N s/m) of the compliant insert, or None.

        k_insert = E_insert·A/b (SMS paper eq. 4); damping = 2ζ√(k m) for the part's mass.
        """
        if design.family not in STAGE1_FAMILIES:
            return None, None
        s = self.task.sms
        k = insert_stiffness(s.insert_youngs_modulus, self.contact_area(design), s.insert_thickness)
        return k, 2.0 * s.insert_damping_ratio * math.sqrt(k * part_mass)


def _build_sides(sides: list[Callable[[], FingerSide]]) -> list[FingerSide | str]:
    """Worker side of :meth:`FingerBuilder.build_all`: each finger side, or why it cannot
    be built (any other error is a bug and propagates)."""
    built: list[FingerSide | str] = []
    for side in sides:
        try:
            built.append(side())
        except GeometryError as error:
            built.append(str(error))
    return built


def finger_pieces(
    geometry: Fingers,
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...] | None]:
    """Convex pieces of the left finger, and of the right one when it differs."""
    if isinstance(geometry, ConformalFingers):
        return geometry.left_pieces, geometry.right_pieces
    return geometry.pieces, None
