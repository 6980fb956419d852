"""The sections of a task file as declared dataclasses, and the validated task.

Each section (``object``, ``gripper``, ``grasp``, ``uncertainty``, ``finger``,
``objective``, ``evaluation``, ``optimizer``, ``sms``) is a frozen dataclass whose fields
are declared with the language of :mod:`gripopt.task.fields`; :data:`TOP_LEVEL` maps the
keys of a task file to them. :class:`Task` is what :func:`gripopt.task.load_task`
returns: every section read, in SI units, with its meshes loaded.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gripopt.task.design import FAMILY_VARIABLES, Bound, Design
from gripopt.task.errors import TaskError
from gripopt.task.fields import (
    REQUIRED,
    choice,
    declared_field,
    flag,
    integer,
    quantity,
    section,
    text,
    vector,
)
from gripopt.task.meshes import MeshData
from gripopt.task.mount import MOUNT_PRESETS


@dataclass(frozen=True)
class Material:
    youngs_modulus: float = quantity(
        "pressure",
        1.7e9,
        1e6,
        1e12,
        "finger material Young's modulus (PA12 ≈ 1.7 GPa)",
        lower_open=True,
    )
    stress_limit: float = quantity(
        "pressure",
        25e6,
        0.0,
        1e10,
        "allowed bending stress of the finger material",
        lower_open=True,
    )
    poisson_ratio: float = quantity(
        "dimensionless", 0.4, 0.0, 0.5, "finger material Poisson's ratio (contact patch)"
    )
    density: float = quantity(
        "density",
        1010.0,
        0.0,
        25000.0,
        "finger material density, for the printed fingers' mass (PA12 ≈ 1.01 g/cm^3)",
        lower_open=True,
    )


@dataclass(frozen=True)
class Counterbore:
    """A counterbore at a through hole's head end (the face opposite the jaw)."""

    diameter: float = quantity("length", 0.0, 0.0, 0.2, "counterbore diameter (0: none)")
    depth: float = quantity("length", 0.0, 0.0, 0.2, "counterbore depth")


@dataclass(frozen=True)
class MountHole:
    """One hole of the jaw interface (docs/mount.md): a bolt hole or a locating-pin hole."""

    at: tuple = field(
        default=REQUIRED,
        metadata=dict(
            kind="vector",
            dimension="length",
            n=2,
            help="position in the plane normal to the axis (axis x: y, z; axis z: x, y)",
        ),
    )
    diameter: float = quantity("length", REQUIRED, 0.0, 0.1, "hole diameter", lower_open=True)
    depth: float | None = quantity(
        "length",
        None,
        0.0,
        1.0,
        "blind depth from the jaw face (omitted: through the finger)",
        lower_open=True,
    )
    counterbore: Counterbore = section(Counterbore, "a counterbore at the head end")


@dataclass(frozen=True)
class Mount:
    """The jaw interface cut into both fingers (docs/mount.md); no holes: no mount."""

    axis: str = choice(
        "x",
        ("x", "z"),
        "hole axis in the finger frame: x (through the finger, closing direction; the jaw "
        "against its outer face) or z (into its base end, the jaw at the base)",
    )
    origin: str = choice(
        "tcp",
        ("tcp", "base"),
        "where the positions are measured from: the TCP (the finger frame) or, along z, "
        "the finger's base end",
    )
    holes: tuple = field(default=(), metadata=dict(kind="list", cls=MountHole, help="bolt holes"))
    pins: tuple = field(
        default=(), metadata=dict(kind="list", cls=MountHole, help="locating-pin holes")
    )

    @property
    def is_empty(self) -> bool:
        return not (self.holes or self.pins)


@dataclass(frozen=True)
class Gripper:
    stroke: float = quantity("length", 0.05, 1e-3, 1.0, "total opening of the two fingers")
    max_force: float = quantity("force", 50.0, 0.0, 1e4, "grip force limit of the finger drive")
    closing_speed: float = quantity(
        "speed", 0.05, 0.0, 2.0, "closing speed of each finger", lower_open=True
    )
    finger_length: float = quantity("length", 0.1, 0.005, 1.0, "finger length along z")
    finger_thickness: float = quantity("length", 0.02, 0.001, 0.2, "finger thickness along x")
    tcp_offset: float = quantity(
        "length", 0.075, 0.0, 1.0, "distance from the finger base to the TCP along z"
    )
    mount: Mount = section(
        Mount,
        "the jaw interface cut into both fingers: a mapping, a preset name "
        f"({', '.join(MOUNT_PRESETS)}) or a YAML file",
    )
    min_wall: float = quantity(
        "length",
        1.5e-3,
        0.0,
        0.05,
        "thinnest printable wall around holes and cutouts",
        lower_open=True,
    )


@dataclass(frozen=True)
class ObjectSpec:
    mesh: str = text(
        REQUIRED,
        "part mesh (STL/OBJ/PLY, or a URDF: its first collision geometry), relative to the "
        "task file",
    )
    units: str = choice(REQUIRED, ("mm", "m"), "length unit of the mesh files")
    primitive: str = choice(
        "none",
        ("none", "box", "cylinder", "sphere"),
        "simulate the part as this exact primitive fitted to the mesh (cylinder axis = mesh z)",
    )
    mass: float = quantity("mass", REQUIRED, 0.0, 100.0, "mass of the part", lower_open=True)
    friction: float = quantity("dimensionless", 0.5, 0.0, 5.0, "friction coefficient finger–part")
    support_friction: float = quantity(
        "dimensionless", 0.5, 0.0, 5.0, "friction coefficient part–support"
    )
    contact_patch_radius: float | None = quantity(
        "length",
        None,
        0.0,
        0.05,
        "radius of the finger–part contact patch (torsional friction); 'auto' = Hertz "
        "estimate at the grip force",
        lower_open=True,
        allows_auto=True,
    )
    youngs_modulus: float = quantity(
        "pressure",
        200e9,
        1e6,
        1e13,
        "part material Young's modulus (contact patch)",
        lower_open=True,
    )
    poisson_ratio: float = quantity(
        "dimensionless", 0.3, 0.0, 0.5, "part material Poisson's ratio (contact patch)"
    )
    variants: tuple = field(
        default=(),
        metadata=dict(kind="paths", help="worn or damaged variants of the part (meshes)"),
    )


@dataclass(frozen=True)
class Grasp:
    mode: str = choice(
        "given", ("given", "auto"), "'auto' plans the grasp (gripopt plan) instead of stating it"
    )
    planning_step: float = quantity(
        "length",
        1e-3,
        0.0,
        0.1,
        "grid step of grasp planning (the robot's repeatability)",
        lower_open=True,
    )
    position: tuple = vector("length", (0.0, 0.0, 0.0), "part origin in the TCP frame")
    rotation: tuple = vector(
        "angle", (0.0, 0.0, 0.0), "part orientation in the TCP frame, XYZ fixed-axis angles"
    )
    support: str = choice(
        "none", ("none", "table"), "a table behind the part (at its far side along z)"
    )
    planning_seed: int = integer(
        0, 0, 2**32 - 1, "seed of grasp planning (grasp: auto); the trial set has its own"
    )


@dataclass(frozen=True)
class AxisBounds:
    x: float = quantity("length", 0.0, 0.0, 0.05)
    y: float = quantity("length", 0.0, 0.0, 0.05)
    z: float = quantity("length", 0.0, 0.0, 0.05)
    Rx: float = quantity("angle", 0.0, 0.0, math.pi / 2)
    Ry: float = quantity("angle", 0.0, 0.0, math.pi / 2)
    Rz: float = quantity("angle", 0.0, 0.0, math.pi / 2)

    def as_array(self) -> np.ndarray:
        """(6,) bounds in the order x, y, z, Rx, Ry, Rz (m, rad)."""
        return np.array([self.x, self.y, self.z, self.Rx, self.Ry, self.Rz])


@dataclass(frozen=True)
class Uncertainty:
    generator: str = choice(
        "sobol", ("sobol", "random", "sweep", "factorial"), "how perturbations are drawn"
    )
    distribution: str = choice(
        "uniform",
        ("uniform", "gaussian"),
        "uniform ±bound, or Gaussian with σ = bound (truncated at 3σ)",
    )
    bounds: AxisBounds = section(AxisBounds, "half-range (uniform) or σ (Gaussian) per axis")
    sweep_points: int = integer(11, 2, 1001, "offsets per axis for the sweep generator")
    robustness_scale: float = quantity(
        "dimensionless",
        2.0,
        0.0,
        100.0,
        "perturbation scale of the robustness trial set",
        lower_open=True,
    )


@dataclass(frozen=True)
class Finger:
    family: str = choice("cutout", tuple(FAMILY_VARIABLES), "finger family")
    cut_position: float = quantity("length", 0.0, -1.0, 1.0, "z of the cutout centre, TCP frame")
    material: Material = section(Material)
    # The design variables (B, t, d, w, alpha1, alpha2) are parsed by
    # gripopt.task.design.parse_design.


@dataclass(frozen=True)
class Weights:
    S: float = quantity("dimensionless", 0.1, 0.0, 1e6)
    C: float = quantity("dimensionless", 0.0, 0.0, 1e6)
    A: float = quantity("dimensionless", 1.0, 0.0, 1e6)
    W: float = quantity("dimensionless", 0.1, 0.0, 1e6)
    R: float = quantity("dimensionless", 0.0, 0.0, 1e6)
    T: float = quantity("dimensionless", 0.01, 0.0, 1e6)
    V: float = quantity("dimensionless", 0.01, 0.0, 1e6)
    K: float = quantity("dimensionless", 0.0, 0.0, 1e6)

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Objective:
    weights: Weights = section(Weights, "weights of the quality indices (cutout paper, Table 2)")
    volume_limit: float = quantity(
        "volume", 200e-6, 0.0, 1.0, "finger volume at which V reaches 0", lower_open=True
    )
    wrench_model: str = choice(
        "soft_finger",
        ("soft_finger", "point"),
        "contact model of W: soft finger (torsional friction of the contact patch) or "
        "point contacts",
    )


@dataclass(frozen=True)
class Evaluation:
    n_trials: int = integer(40, 1, 100000, "perturbed trials per variant")
    seed: int = integer(0, 0, 2**32 - 1, "seed of the trial set")
    timestep: float = quantity("time", 1e-3, 1e-5, 1e-2, "simulation step", lower_open=True)
    solver_iterations: int = integer(50, 1, 1000, "constraint solver iterations per step")
    carry_timestep: float | None = quantity(
        "time",
        None,
        1e-5,
        1e-2,
        "simulation step of the carry (lift, motion, hold) once the grasp has settled "
        "(omitted: timestep; 2 ms fails the physics validation tests, docs/performance.md)",
        lower_open=True,
    )
    approach_gap: float = quantity(
        "length",
        1.0e-3,
        0.0,
        1.0,
        "the simulated close starts with the fingers moved over their free approach to "
        "this distance from the part, once the part rests (on a support: once it has "
        "settled there); a gap wider than the stroke simulates the whole approach "
        "(docs/performance.md)",
        lower_open=True,
    )
    engine: str = choice(
        "pybullet",
        ("pybullet", "mujoco"),
        "physics engine of the trials: pybullet (the project's) or mujoco (second opinion)",
    )
    lift_distance: float = quantity("length", 0.05, 0.0, 1.0, "lift after closing")
    lift_speed: float = quantity("speed", 0.1, 0.0, 5.0, "lift speed", lower_open=True)
    acceleration: float = quantity(
        "acceleration", 2.0, 0.0, 1000.0, "ramp of the lift speed", lower_open=True
    )
    motion_distance: float = quantity(
        "length", 0.3, 0.0, 5.0, "linear move after lifting, then back (SMS paper: 300 mm)"
    )
    motion_speed: float = quantity(
        "speed",
        7.0 / 60.0,
        0.0,
        10.0,
        "speed of the move (SMS paper: 7000 mm/min)",
        lower_open=True,
    )
    motion_acceleration: float = quantity(
        "acceleration", 10.0, 0.0, 1000.0, "acceleration and braking of the move", lower_open=True
    )
    hold_time: float = quantity("time", 0.2, 0.0, 60.0, "hold at the end")
    skip_cruise: bool = flag(
        True,
        "cut a constant-speed cruise short once the part rests relative to the fingers "
        "(exact: the gripper frame is inertial there; ramps are always simulated)",
    )
    rest_time: float = quantity(
        "time",
        0.05,
        0.0,
        1.0,
        "rest window: a cruise is sampled this often before it is cut short, and the hold "
        "ends once the part has rested this long relative to the fingers (20 ms agrees "
        "statistically with 50 ms, docs/performance.md)",
        lower_open=True,
    )
    drop_distance: float = quantity(
        "length", 0.01, 0.0, 1.0, "slip relative to the fingers counted as a drop", lower_open=True
    )
    position_tolerance: float = quantity(
        "length",
        1e-3,
        0.0,
        1.0,
        "final-pose position deviation counted as misaligned",
        lower_open=True,
    )
    angle_tolerance: float = quantity(
        "angle",
        math.radians(5.0),
        0.0,
        math.pi,
        "final-pose angle deviation counted as misaligned",
        lower_open=True,
    )
    coverage_position_radius: float = quantity(
        "length", 1e-3, 0.0, 1.0, "approach poses closer than this merge (C index)", lower_open=True
    )
    coverage_angle_radius: float = quantity(
        "angle",
        math.radians(15.0),
        0.0,
        math.pi,
        "approach poses closer than this merge (C index)",
        lower_open=True,
    )


@dataclass(frozen=True)
class Optimizer:
    method: str = choice(
        "auto",
        ("auto", "coordinate", "nelder-mead", "differential-evolution"),
        "search method (auto: screen, race on more trials, refine, call ties)",
    )
    n_points: int = integer(5, 2, 101, "grid points per slice (coordinate search)")
    max_passes: int = integer(2, 1, 20, "passes over all variables (coordinate search)")
    refine: int = integer(0, 0, 10, "shrinking refinement rounds around the optimum")
    max_evaluations: int = integer(60, 1, 100000, "evaluation budget (nelder-mead, DE)")
    budget: int = integer(
        0, 0, 10**8, "trials the auto search may use (0: 24 designs' worth of the trial set)"
    )


@dataclass(frozen=True)
class SMSSettings:
    """Stage 1 of uncertainty-aware fingers (SMS paper §3.2–3.4, docs/concepts.md)."""

    holding_force: float = quantity(
        "force", 20.0, 0.0, 1e4, "required holding force F_H", lower_open=True
    )
    allowable_pressure: float = quantity(
        "pressure",
        0.1e6,
        0.0,
        1e9,
        "allowable contact pressure of the insert p_allow",
        lower_open=True,
    )
    insert_youngs_modulus: float = quantity(
        "pressure", 10e6, 0.0, 1e10, "Young's modulus of the compliant insert", lower_open=True
    )
    insert_thickness: float = quantity(
        "length", 3e-3, 0.0, 0.05, "insert thickness b", lower_open=True
    )
    stiffness_ratio: float = quantity(
        "dimensionless", 2.0, 0.0, 100.0, "k_finger / k_insert, α of eq. 4", lower_open=True
    )
    insert_damping_ratio: float = quantity(
        "dimensionless", 1.0, 0.0, 10.0, "damping ratio of the insert's contacts"
    )
    safety_offset: float = quantity("length", 2e-3, 0.0, 0.1, "clearance to the support plane")
    alignment_tolerance: float = quantity(
        "length",
        2e-3,
        0.0,
        0.1,
        "largest offset of the two contact patches' centroids",
        lower_open=True,
    )
    print_resolution: float = quantity(
        "length", 0.4e-3, 0.0, 0.01, "slivers thinner than this are removed", lower_open=True
    )
    grid_points: int = integer(12, 2, 200, "grid points per axis of the (B, t) sweep")


@dataclass(frozen=True, eq=False)
class Task:
    """A validated task, everything in SI units."""

    name: str
    source: Path
    object: ObjectSpec
    part: MeshData
    variants: tuple[MeshData, ...]
    gripper: Gripper
    grasp: Grasp
    uncertainty: Uncertainty
    finger: Finger
    design: Design
    free: tuple[Bound, ...]
    objective: Objective
    evaluation: Evaluation
    optimizer: Optimizer
    sms: SMSSettings
    output: Path
    raw: dict  # the task document after overrides, for task.resolved.yaml

    def __getstate__(self) -> dict:
        # What a job keeps on the task (its finger builder, with every finger built) is
        # not the task: a worker that unpickles the task builds its own.
        return {k: v for k, v in self.__dict__.items() if not k.startswith("_")}

    @property
    def notes(self) -> tuple[str, ...]:
        """What loading changed that the user should know: the part's and the variants'
        mesh repairs."""
        return tuple(mesh.repair for mesh in (self.part, *self.variants) if mesh.repair)

    def with_engine(self, engine: str) -> Task:
        """This task on another physics engine (``evaluation.engine``), as if the file
        said so: its resolved document says it too."""
        accepted = declared_field(Evaluation, "engine").metadata["choices"]
        if engine not in accepted:
            raise TaskError(
                f"{self.source}: evaluation.engine must be one of "
                f"{', '.join(accepted)}; got {engine!r}"
            )
        raw = {**self.raw, "evaluation": {**(self.raw.get("evaluation") or {}), "engine": engine}}
        evaluation = dataclasses.replace(self.evaluation, engine=engine)
        return dataclasses.replace(self, evaluation=evaluation, raw=raw)


TOP_LEVEL = {
    "name": "task name (default: the file name)",
    "object": ObjectSpec,
    "gripper": Gripper,
    "grasp": Grasp,
    "uncertainty": Uncertainty,
    "finger": Finger,
    "objective": Objective,
    "evaluation": Evaluation,
    "optimizer": Optimizer,
    "sms": SMSSettings,
    "output": "output root directory, relative to the working directory (default: results)",
}
